//! The NLP's exact derivatives against central finite differences of its own values, its
//! sparsity structures against what the differences find, and its behaviour off the domain.

mod common;

use collocation::{Collocation, CostKind, OcpProblem};
use sqp::{EvalError, Nlp};
use std::collections::HashSet;

/// Small grids keep the dense checks fast; every kind of term appears already at N = 5.
fn problems() -> Vec<(&'static str, OcpProblem)> {
    let base = OcpProblem::paper().with_intervals(5);
    vec![
        ("paper", base.clone()),
        (
            "effort",
            OcpProblem {
                cost: CostKind::Effort,
                ..base.clone()
            },
        ),
        (
            "free tf",
            OcpProblem {
                time_weight: Some(0.5),
                ..base.clone()
            },
        ),
        (
            "free tf, effort",
            OcpProblem {
                time_weight: Some(2.0),
                cost: CostKind::Effort,
                tf: 0.8,
                ..base
            },
        ),
    ]
}

fn fd_step(x: f64) -> f64 {
    1e-6 * x.abs().max(1.0)
}

/// Central differences of a vector function, column by column: out[i][r] = d F_r / d x_i.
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

/// Dense m x n from triplets (duplicates summed).
fn dense(m: usize, n: usize, s: &[(usize, usize)], v: &[f64]) -> Vec<Vec<f64>> {
    let mut a = vec![vec![0.0; n]; m];
    for (&(r, c), &x) in s.iter().zip(v) {
        a[r][c] += x;
    }
    a
}

/// Largest error relative to the row's scale: max_c |fd - exact| / max(max_c |exact|, floor).
fn row_relative_error(exact: &[Vec<f64>], fd: impl Fn(usize, usize) -> f64, floor: f64) -> f64 {
    exact
        .iter()
        .enumerate()
        .map(|(r, row)| {
            let scale = row.iter().fold(floor, |m, v| m.max(v.abs()));
            row.iter()
                .enumerate()
                .map(|(c, v)| (fd(r, c) - v).abs() / scale)
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max)
}

#[test]
fn constraint_jacobian_matches_central_differences() {
    for (name, p) in problems() {
        let nlp = common::nlp(p);
        let m = nlp.n_eq() + nlp.n_ineq();
        for seed in 0..3 {
            let z = common::perturbed_guess(&nlp, seed, 0.5);
            let s = nlp.jacobian_structure();
            let mut v = vec![0.0; s.len()];
            nlp.jacobian_values(&z, &mut v).unwrap();
            let jac = dense(m, nlp.n_vars(), &s, &v);
            let fd = fd_columns(&z, m, |x, c| nlp.constraints(x, c).unwrap());
            let err = row_relative_error(&jac, |r, c| fd[c][r], 1e-3);
            eprintln!("{name}, seed {seed}: Jacobian vs FD {err:.2e}");
            assert!(
                err < 1e-6,
                "{name}, seed {seed}: Jacobian vs FD relative error {err:e}"
            );
        }
    }
}

#[test]
fn objective_gradient_matches_central_differences() {
    for (name, p) in problems() {
        let nlp = common::nlp(p);
        for seed in 0..3 {
            let z = common::perturbed_guess(&nlp, 10 + seed, 0.5);
            let mut g = vec![0.0; nlp.n_vars()];
            nlp.gradient(&z, &mut g).unwrap();
            let fd = fd_columns(&z, 1, |x, f| f[0] = nlp.objective(x).unwrap());
            let err = row_relative_error(&[g], |_, c| fd[c][0], 1e-3);
            eprintln!("{name}, seed {seed}: gradient vs FD {err:.2e}");
            assert!(
                err < 1e-6,
                "{name}, seed {seed}: gradient vs FD relative error {err:e}"
            );
        }
    }
}

/// Gradient of `sigma f + lambda . c` (the quantity whose derivative `hessian_values` returns).
fn weighted_gradient(nlp: &Collocation, z: &[f64], sigma: f64, lambda: &[f64], out: &mut [f64]) {
    nlp.gradient(z, out).unwrap();
    out.iter_mut().for_each(|g| *g *= sigma);
    let s = nlp.jacobian_structure();
    let mut v = vec![0.0; s.len()];
    nlp.jacobian_values(z, &mut v).unwrap();
    for (&(r, c), &x) in s.iter().zip(&v) {
        out[c] += lambda[r] * x;
    }
}

#[test]
fn lagrangian_hessian_matches_differences_of_the_exact_gradient() {
    for (name, p) in problems() {
        let nlp = common::nlp(p);
        let n = nlp.n_vars();
        for seed in 0..2 {
            let z = common::perturbed_guess(&nlp, 20 + seed, 0.5);
            let lambda = common::random_multipliers(nlp.n_eq() + nlp.n_ineq(), 30 + seed);
            let sigma = 0.7;
            let s = nlp.hessian_structure();
            let mut v = vec![0.0; s.len()];
            nlp.hessian_values(&z, sigma, &lambda, &mut v).unwrap();
            // the upper triangle, mirrored
            let mirrored: Vec<(usize, usize)> = s.iter().map(|&(r, c)| (c, r)).collect();
            let off: Vec<f64> = s
                .iter()
                .zip(&v)
                .map(|(&(r, c), &x)| if r == c { 0.0 } else { x })
                .collect();
            let mut hm = dense(n, n, &s, &v);
            for (&(r, c), &x) in mirrored.iter().zip(&off) {
                hm[r][c] += x;
            }
            let fd = fd_columns(&z, n, |x, g| weighted_gradient(&nlp, x, sigma, &lambda, g));
            let err = row_relative_error(&hm, |r, c| fd[c][r], 1e-3);
            eprintln!("{name}, seed {seed}: Hessian vs FD {err:.2e}");
            assert!(
                err < 1e-5,
                "{name}, seed {seed}: Hessian vs FD of the gradient, relative error {err:e}"
            );
        }
    }
}

#[test]
fn structures_are_in_range_free_of_duplicates_and_cover_every_nonzero() {
    for (name, p) in problems() {
        let nlp = common::nlp(p);
        let (n, m) = (nlp.n_vars(), nlp.n_eq() + nlp.n_ineq());
        let js = nlp.jacobian_structure();
        let hs = nlp.hessian_structure();
        assert!(
            js.iter().all(|&(r, c)| r < m && c < n),
            "{name}: Jacobian entry out of range"
        );
        assert!(
            hs.iter().all(|&(r, c)| r <= c && c < n),
            "{name}: Hessian entry out of range or below the diagonal"
        );
        let jset: HashSet<_> = js.iter().copied().collect();
        let hset: HashSet<_> = hs.iter().copied().collect();
        assert_eq!(jset.len(), js.len(), "{name}: duplicate Jacobian entries");
        assert_eq!(hset.len(), hs.len(), "{name}: duplicate Hessian entries");

        let z = common::perturbed_guess(&nlp, 40, 0.5);
        let fd = fd_columns(&z, m, |x, c| nlp.constraints(x, c).unwrap());
        for (c, col) in fd.iter().enumerate() {
            for (r, &d) in col.iter().enumerate() {
                if d.abs() > 1e-7 {
                    assert!(
                        jset.contains(&(r, c)),
                        "{name}: Jacobian nonzero ({r}, {c}) = {d:e} not in the structure"
                    );
                }
            }
        }
        let lambda = common::random_multipliers(m, 41);
        let fd = fd_columns(&z, n, |x, g| weighted_gradient(&nlp, x, 1.0, &lambda, g));
        for (c, col) in fd.iter().enumerate() {
            for (r, &d) in col.iter().enumerate() {
                if d.abs() > 1e-5 {
                    let key = (r.min(c), r.max(c));
                    assert!(
                        hset.contains(&key),
                        "{name}: Hessian nonzero {key:?} = {d:e} not in the structure"
                    );
                }
            }
        }
    }
}

/// Every evaluation at `z` must fail with `OutsideDomain`, none may panic or return values.
fn assert_all_reject(nlp: &Collocation, z: &[f64], what: &str) {
    let (n, m) = (nlp.n_vars(), nlp.n_eq() + nlp.n_ineq());
    let outside = |r: Result<(), EvalError>, f: &str| match r {
        Err(EvalError::OutsideDomain(_)) => {}
        other => panic!("{what}: {f} gave {other:?}, expected OutsideDomain"),
    };
    outside(nlp.objective(z).map(|_| ()), "objective");
    outside(nlp.gradient(z, &mut vec![0.0; n]), "gradient");
    outside(nlp.constraints(z, &mut vec![0.0; m]), "constraints");
    outside(
        nlp.jacobian_values(z, &mut vec![0.0; nlp.jacobian_structure().len()]),
        "jacobian",
    );
    let lambda = vec![1.0; m];
    outside(
        nlp.hessian_values(z, 1.0, &lambda, &mut vec![0.0; nlp.hessian_structure().len()]),
        "hessian",
    );
    assert!(
        nlp.trajectory(z).is_err() && nlp.residuals(z).is_err(),
        "{what}: extraction must fail too"
    );
}

#[test]
fn unreachable_points_are_evaluation_errors_not_panics_or_nans() {
    let nlp = common::nlp(OcpProblem::paper().with_intervals(8));
    let good = nlp.initial_guess();
    // a node beyond the arm's reach (l1 + l2 + l3 = 0.8 m)
    let mut z = good.clone();
    z[Collocation::var(3, 0)] = 1.5;
    assert_all_reject(&nlp, &z, "unreachable node");
    // reachable nodes whose Hermite midpoint is not: equal velocities, so x_c is the average
    // of the two poses, whose wrist points (0.36 m out, either side) average to the base
    let mut z = good.clone();
    let l3 = nlp.arm().length[2];
    for (j, w) in [(4, [0.3, 0.2]), (5, [-0.3, -0.2])] {
        let node = [w[0] + l3, w[1], 0.0, 0.1, 0.0, 0.0];
        for (i, v) in node.iter().enumerate() {
            z[Collocation::var(j, i)] = *v;
        }
        let x = [node[0], node[1], node[2]];
        assert!(
            nlp.arm().inverse_kinematics_branch(&x).is_ok(),
            "node {j} itself is reachable"
        );
    }
    assert_all_reject(&nlp, &z, "unreachable midpoint");
    // velocities so large that the smooth friction overflows in dual arithmetic: an error too
    let mut z = good.clone();
    z[Collocation::var(2, 3)] = 1e4;
    let mut g = vec![0.0; nlp.n_vars()];
    assert!(nlp.gradient(&z, &mut g).is_err() || g.iter().all(|v| v.is_finite()));
    // and the cache does not keep a failure: the good point evaluates again
    assert!(nlp.objective(&good).unwrap().is_finite());
    let mut c = vec![0.0; nlp.n_eq() + nlp.n_ineq()];
    nlp.constraints(&good, &mut c).unwrap();
    assert!(c.iter().all(|v| v.is_finite()));
}

#[test]
fn initial_guess_is_the_spec_interpolation() {
    let p = OcpProblem::paper().with_intervals(4);
    let nlp = common::nlp(p.clone());
    let z = nlp.initial_guess();
    assert_eq!(z.len(), 9 * 5);
    for j in 0..=4 {
        let s = j as f64 / 4.0;
        for i in 0..6 {
            let want = p.start[i] + s * (p.end[i] - p.start[i]);
            assert!((z[Collocation::var(j, i)] - want).abs() < 1e-15);
        }
        for i in 6..9 {
            assert_eq!(z[Collocation::var(j, i)], 0.0);
        }
    }
    // boundary rows vanish at the guess, and the torque bounds are the robot's limits
    let mut c = vec![0.0; nlp.n_eq() + nlp.n_ineq()];
    nlp.constraints(&z, &mut c).unwrap();
    assert!(c[6 * 4..6 * 4 + 12].iter().all(|v| v.abs() < 1e-15));
    let (mut lb, mut ub) = (vec![0.0; z.len()], vec![0.0; z.len()]);
    nlp.bounds(&mut lb, &mut ub);
    assert_eq!(
        (lb[Collocation::var(2, 8)], ub[Collocation::var(2, 8)]),
        (-1.5, 1.5)
    );
    assert_eq!(
        (lb[Collocation::var(2, 6)], ub[Collocation::var(2, 6)]),
        (-35.0, 35.0)
    );
    assert!(lb[0].is_infinite() && ub[3].is_infinite());
}
