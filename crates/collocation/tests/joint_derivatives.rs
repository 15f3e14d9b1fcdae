//! The joint-space NLP's exact derivatives against central finite differences of its own
//! values, on the Panda, the UR5 and planar3's URDF, with both costs, at perturbed points.

use collocation::CostKind;
use collocation::joint::{JointCollocation, JointProblem, JointState};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot::Chain;
use sqp::{EvalError, Nlp};
use std::path::PathBuf;

fn chain(name: &str) -> Chain {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../robots/{name}.toml"));
    Chain::from_file(&path).expect("shipped robot file loads")
}

fn planar3_problem() -> JointProblem {
    JointProblem {
        start: JointState::at_rest(vec![0.3, 1.2, -0.8]),
        end: JointState {
            q: vec![0.9, 0.8, -0.4],
            qd: vec![0.5, -0.3, 0.2],
        },
        tf: 1.0,
        cost: CostKind::EffortAboveGravity,
        intervals: 3,
    }
}

/// Small grids keep the dense checks fast; every kind of term appears already at N = 3.
fn cases() -> Vec<(&'static str, Chain, JointProblem)> {
    let mut v = Vec::new();
    for (name, p) in [
        ("panda", JointProblem::panda_reach()),
        ("ur5", JointProblem::ur5_reach()),
        ("planar3", planar3_problem()),
    ] {
        let c = chain(name);
        let p = p.with_intervals(3);
        v.push((name, c.clone(), p.clone()));
        v.push((
            name,
            c,
            JointProblem {
                cost: CostKind::Effort,
                ..p
            },
        ));
    }
    v
}

/// The initial guess moved by seeded noise of typical sizes (0.05 rad, 0.3 rad/s, 2 N m), so
/// that velocities and torques are away from the symmetric guess.
fn perturbed(nlp: &JointCollocation, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = nlp.dof();
    let mut z = nlp.initial_guess();
    for j in 0..=nlp.intervals() {
        for i in 0..3 * n {
            let s = [0.05, 0.3, 2.0][i / n];
            z[nlp.var(j, i)] += s * rng.random_range(-1.0..1.0);
        }
    }
    z
}

fn fd_step(x: f64) -> f64 {
    1e-6 * x.abs().max(1.0)
}

/// Central differences: out[i][r] = d F_r / d x_i.
fn fd_columns(z: &[f64], m: usize, f: impl Fn(&[f64], &mut [f64])) -> Vec<Vec<f64>> {
    let mut zp = z.to_vec();
    let (mut fp, mut fm) = (vec![0.0; m], vec![0.0; m]);
    (0..z.len())
        .map(|i| {
            let h = fd_step(z[i]);
            zp[i] = z[i] + h;
            f(&zp, &mut fp);
            zp[i] = z[i] - h;
            f(&zp, &mut fm);
            zp[i] = z[i];
            (0..m).map(|r| (fp[r] - fm[r]) / (2.0 * h)).collect()
        })
        .collect()
}

fn close(a: f64, b: f64, scale: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (scale + b.abs())
}

#[test]
fn gradient_and_jacobian_match_finite_differences() {
    for (name, c, p) in cases() {
        let nlp = JointCollocation::new(&c, p.clone()).unwrap();
        let z = perturbed(&nlp, 7);
        let nv = nlp.n_vars();
        let mut g = vec![0.0; nv];
        nlp.gradient(&z, &mut g).unwrap();
        let fd = fd_columns(&z, 1, |x, out| out[0] = nlp.objective(x).unwrap());
        let gs = g.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for i in 0..nv {
            assert!(
                close(g[i], fd[i][0], gs, 1e-6),
                "{name} {:?}: dJ/dz_{i} = {} vs fd {}",
                p.cost,
                g[i],
                fd[i][0]
            );
        }
        let m = nlp.n_eq();
        let s = nlp.jacobian_structure();
        let mut v = vec![0.0; s.len()];
        nlp.jacobian_values(&z, &mut v).unwrap();
        let mut dense = vec![vec![0.0; nv]; m];
        for (&(r, col), &x) in s.iter().zip(&v) {
            dense[r][col] += x;
        }
        let fd = fd_columns(&z, m, |x, out| nlp.constraints(x, out).unwrap());
        let js = v.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let mut checked_nonzero = 0;
        for col in 0..nv {
            for r in 0..m {
                assert!(
                    close(dense[r][col], fd[col][r], js, 1e-6),
                    "{name} {:?}: dc_{r}/dz_{col} = {} vs fd {}",
                    p.cost,
                    dense[r][col],
                    fd[col][r]
                );
                checked_nonzero += (fd[col][r].abs() > 1e-8) as usize;
            }
        }
        assert!(checked_nonzero > m, "{name}: the Jacobian is not trivial");
    }
}

#[test]
fn hessian_matches_finite_differences_of_the_lagrangian_gradient() {
    for (name, c, p) in cases() {
        let nlp = JointCollocation::new(&c, p.clone()).unwrap();
        let z = perturbed(&nlp, 11);
        let (nv, m) = (nlp.n_vars(), nlp.n_eq());
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let lambda: Vec<f64> = (0..m).map(|_| rng.random_range(-2.0..2.0)).collect();
        let sigma = 0.7;
        let js = nlp.jacobian_structure();
        // grad of sigma f + lambda . c
        let lag_grad = |x: &[f64], out: &mut [f64]| {
            nlp.gradient(x, out).unwrap();
            for v in out.iter_mut() {
                *v *= sigma;
            }
            let mut jv = vec![0.0; js.len()];
            nlp.jacobian_values(x, &mut jv).unwrap();
            for (&(r, col), &x) in js.iter().zip(&jv) {
                out[col] += lambda[r] * x;
            }
        };
        let fd = fd_columns(&z, nv, lag_grad);
        let hs = nlp.hessian_structure();
        let mut hv = vec![0.0; hs.len()];
        nlp.hessian_values(&z, sigma, &lambda, &mut hv).unwrap();
        let mut dense = vec![vec![0.0; nv]; nv];
        for (&(r, col), &x) in hs.iter().zip(&hv) {
            assert!(r <= col, "upper triangle only");
            dense[r][col] += x;
            if r != col {
                dense[col][r] += x;
            }
        }
        let scale = hv.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let mut nonzero = 0;
        for a in 0..nv {
            for b in 0..nv {
                let f = 0.5 * (fd[a][b] + fd[b][a]);
                assert!(
                    close(dense[a][b], f, scale, 1e-5),
                    "{name} {:?}: H[{a}][{b}] = {} vs fd {}",
                    p.cost,
                    dense[a][b],
                    f
                );
                nonzero += (f.abs() > 1e-6) as usize;
            }
        }
        assert!(nonzero > nv, "{name}: the Hessian is not trivial");
    }
}

#[test]
fn a_point_off_the_domain_is_an_eval_error_not_a_panic() {
    let c = chain("panda");
    let nlp = JointCollocation::new(&c, JointProblem::panda_reach().with_intervals(3)).unwrap();
    let mut z = nlp.initial_guess();
    z[nlp.var(1, 0)] = f64::NAN;
    assert!(matches!(nlp.objective(&z), Err(EvalError::NonFinite(_))));
    let mut cv = vec![0.0; nlp.n_eq()];
    assert!(nlp.constraints(&z, &mut cv).is_err());
    let mut g = vec![0.0; nlp.n_vars()];
    assert!(nlp.gradient(&z, &mut g).is_err());
    z[nlp.var(1, 0)] = 0.1;
    z[nlp.var(1, 7 + 2)] = f64::INFINITY;
    assert!(nlp.objective(&z).is_err());
}
