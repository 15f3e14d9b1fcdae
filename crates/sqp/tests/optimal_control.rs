//! A trajectory-optimisation sized problem: Hermite-Simpson collocation of a nonlinear 3-joint
//! arm (N = 40 intervals, 369 variables, 252 equalities, 41 nonlinear inequalities, torque and
//! joint bounds), the shape the collocation crate will produce. Derivatives come from num-dual
//! (independently of the solver); the solution is checked by an independent KKT test.
// Index loops mirror the formulas of the test problems.
#![allow(clippy::needless_range_loop)]

mod common;

use common::assert_kkt;
use nalgebra::SVector;
use num_dual::{Dual2SVec64, DualNum, DualSVec64, gradient, hessian, jacobian};
use sqp::{EvalError, Nlp, SolveStatus, SqpCache, SqpOptimizer, SqpSettings};

const NX: usize = 6;
const NU: usize = 3;
const NV: usize = NX + NU;
const NZ: usize = 2 * NV;
const LEN: [f64; 3] = [0.4, 0.3, 0.1];
const GRAV: [f64; 3] = [6.0, 2.5, 0.3];
const MASS: [f64; 3] = [0.6, 0.25, 0.03];
const DAMP: [f64; 3] = [0.2, 0.15, 0.05];

/// Gravity-like joint torques of a planar chain: G_i = sum_{k >= i} g_k cos(q_1 + ... + q_k).
fn gravity<T: DualNum<Primitive = f64> + Copy>(q: &[T]) -> [T; 3] {
    let a1 = q[0];
    let a2 = a1 + q[1];
    let a3 = a2 + q[2];
    let (c1, c2, c3) = (a1.cos() * GRAV[0], a2.cos() * GRAV[1], a3.cos() * GRAV[2]);
    [c1 + c2 + c3, c2 + c3, c3]
}

/// State derivative (q', v') with a configuration-dependent inertia on joint 1.
fn dynamics<T: DualNum<Primitive = f64> + Copy>(x: &[T], u: &[T]) -> [T; NX] {
    let g = gravity(&x[..3]);
    let m1 = x[1].cos() * 0.2 + MASS[0];
    let mut f = [x[3], x[4], x[5], x[3], x[4], x[5]];
    f[3] = (u[0] - g[0] - x[3] * DAMP[0]) / m1;
    f[4] = (u[1] - g[1] - x[4] * DAMP[1]) / MASS[1];
    f[5] = (u[2] - g[2] - x[5] * DAMP[2]) / MASS[2];
    f
}

fn midpoint<T: DualNum<Primitive = f64> + Copy>(z: &[T], h: f64) -> ([T; NX], [T; NU], [T; NX], [T; NX]) {
    let (x0, u0, x1, u1) = (&z[..NX], &z[NX..NV], &z[NV..NV + NX], &z[NV + NX..]);
    let f0 = dynamics(x0, u0);
    let f1 = dynamics(x1, u1);
    let mut xc = [x0[0]; NX];
    for k in 0..NX {
        xc[k] = (x0[k] + x1[k]) * 0.5 + (f0[k] - f1[k]) * (h / 8.0);
    }
    let mut uc = [u0[0]; NU];
    for k in 0..NU {
        uc[k] = (u0[k] + u1[k]) * 0.5;
    }
    (xc, uc, f0, f1)
}

/// Hermite-Simpson defect of one interval, z = (x_j, u_j, x_j+1, u_j+1).
fn defect<T: DualNum<Primitive = f64> + Copy>(z: &[T], h: f64) -> [T; NX] {
    let (xc, uc, f0, f1) = midpoint(z, h);
    let fc = dynamics(&xc, &uc);
    let mut d = [z[0]; NX];
    for k in 0..NX {
        d[k] = z[NV + k] - z[k] - (f0[k] + fc[k] * 4.0 + f1[k]) * (h / 6.0);
    }
    d
}

/// Simpson's rule of |u - G(q)|^2 over one interval.
fn stage_cost<T: DualNum<Primitive = f64> + Copy>(z: &[T], h: f64) -> T {
    let l = |x: &[T], u: &[T]| {
        let g = gravity(&x[..3]);
        (0..NU).fold(T::zero(), |s, k| s + (u[k] - g[k]).powi(2))
    };
    let (xc, uc, _, _) = midpoint(z, h);
    (l(&z[..NX], &z[NX..NV]) + l(&xc, &uc) * 4.0 + l(&z[NV..NV + NX], &z[NV + NX..])) * (h / 6.0)
}

/// Tip height minus a floor, must be >= 0 at every node.
fn tip_clearance<T: DualNum<Primitive = f64> + Copy>(q: &[T]) -> T {
    let a1 = q[0];
    let a2 = a1 + q[1];
    let a3 = a2 + q[2];
    a1.sin() * LEN[0] + a2.sin() * LEN[1] + a3.sin() * LEN[2] + 0.05
}

struct Arm {
    n_int: usize,
    h: f64,
    start: [f64; NX],
    end: [f64; NX],
    tau_max: [f64; NU],
}

impl Arm {
    fn n_nodes(&self) -> usize {
        self.n_int + 1
    }
    fn local(&self, x: &[f64], j: usize) -> SVector<f64, NZ> {
        SVector::from_column_slice(&x[j * NV..j * NV + NZ])
    }
    fn initial_guess(&self) -> Vec<f64> {
        let mut x = vec![0.0; self.n_nodes() * NV];
        for j in 0..self.n_nodes() {
            let s = j as f64 / self.n_int as f64;
            for k in 0..NX {
                x[j * NV + k] = (1.0 - s) * self.start[k] + s * self.end[k];
            }
        }
        x
    }
}

impl Nlp for Arm {
    fn n_vars(&self) -> usize {
        self.n_nodes() * NV
    }
    fn n_eq(&self) -> usize {
        self.n_int * NX + 2 * NX
    }
    fn n_ineq(&self) -> usize {
        self.n_nodes()
    }
    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        lb.fill(f64::NEG_INFINITY);
        ub.fill(f64::INFINITY);
        for j in 0..self.n_nodes() {
            lb[j * NV + 1] = 0.15;
            ub[j * NV + 1] = std::f64::consts::PI - 0.15;
            for k in 0..NU {
                lb[j * NV + NX + k] = -self.tau_max[k];
                ub[j * NV + NX + k] = self.tau_max[k];
            }
        }
    }
    fn objective(&self, x: &[f64]) -> Result<f64, EvalError> {
        Ok((0..self.n_int)
            .map(|j| stage_cost(self.local(x, j).as_slice(), self.h))
            .sum())
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        g.fill(0.0);
        for j in 0..self.n_int {
            let h = self.h;
            let (_, gr) = gradient(
                |z: SVector<DualSVec64<NZ>, NZ>| stage_cost(z.as_slice(), h),
                &self.local(x, j),
            );
            for k in 0..NZ {
                g[j * NV + k] += gr[k];
            }
        }
        Ok(())
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) -> Result<(), EvalError> {
        for j in 0..self.n_int {
            let d = defect(self.local(x, j).as_slice(), self.h);
            c[j * NX..(j + 1) * NX].copy_from_slice(&d);
        }
        let b = self.n_int * NX;
        let last = self.n_int * NV;
        for k in 0..NX {
            c[b + k] = x[k] - self.start[k];
            c[b + NX + k] = x[last + k] - self.end[k];
        }
        let i0 = self.n_eq();
        for j in 0..self.n_nodes() {
            c[i0 + j] = tip_clearance(&x[j * NV..j * NV + 3]);
        }
        Ok(())
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let mut s = Vec::new();
        for j in 0..self.n_int {
            for r in 0..NX {
                for k in 0..NZ {
                    s.push((j * NX + r, j * NV + k));
                }
            }
        }
        let b = self.n_int * NX;
        for k in 0..NX {
            s.push((b + k, k));
            s.push((b + NX + k, self.n_int * NV + k));
        }
        for j in 0..self.n_nodes() {
            for k in 0..3 {
                s.push((self.n_eq() + j, j * NV + k));
            }
        }
        s
    }
    fn jacobian_values(&self, x: &[f64], vals: &mut [f64]) -> Result<(), EvalError> {
        let mut t = 0;
        for j in 0..self.n_int {
            let h = self.h;
            let (_, jm) = jacobian(
                |z: SVector<DualSVec64<NZ>, NZ>| SVector::from(defect(z.as_slice(), h)),
                &self.local(x, j),
            );
            for r in 0..NX {
                for k in 0..NZ {
                    vals[t] = jm[(r, k)];
                    t += 1;
                }
            }
        }
        for _ in 0..2 * NX {
            vals[t] = 1.0;
            t += 1;
        }
        for j in 0..self.n_nodes() {
            let q = SVector::<f64, 3>::from_column_slice(&x[j * NV..j * NV + 3]);
            let (_, gr) = gradient(|q: SVector<DualSVec64<3>, 3>| tip_clearance(q.as_slice()), &q);
            for k in 0..3 {
                vals[t] = gr[k];
                t += 1;
            }
        }
        Ok(())
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        // Interval blocks overlap at shared nodes: duplicates, summed by the solver.
        let mut s = Vec::new();
        for j in 0..self.n_int {
            for a in 0..NZ {
                for b in a..NZ {
                    s.push((j * NV + a, j * NV + b));
                }
            }
        }
        for j in 0..self.n_nodes() {
            for a in 0..3 {
                for b in a..3 {
                    s.push((j * NV + a, j * NV + b));
                }
            }
        }
        s
    }
    fn hessian_values(
        &self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        vals: &mut [f64],
    ) -> Result<(), EvalError> {
        let mut t = 0;
        for j in 0..self.n_int {
            let h = self.h;
            let w: [f64; NX] = lambda[j * NX..(j + 1) * NX].try_into().unwrap();
            let (_, _, hm) = hessian(
                |z: SVector<Dual2SVec64<NZ>, NZ>| {
                    let d = defect(z.as_slice(), h);
                    (0..NX).fold(stage_cost(z.as_slice(), h) * sigma, |s, k| s + d[k] * w[k])
                },
                &self.local(x, j),
            );
            for a in 0..NZ {
                for b in a..NZ {
                    vals[t] = hm[(a, b)];
                    t += 1;
                }
            }
        }
        for j in 0..self.n_nodes() {
            let wj = lambda[self.n_eq() + j];
            let q = SVector::<f64, 3>::from_column_slice(&x[j * NV..j * NV + 3]);
            let (_, _, hm) = hessian(
                |q: SVector<Dual2SVec64<3>, 3>| tip_clearance(q.as_slice()) * wj,
                &q,
            );
            for a in 0..3 {
                for b in a..3 {
                    vals[t] = hm[(a, b)];
                    t += 1;
                }
            }
        }
        Ok(())
    }
}

fn arm() -> Arm {
    Arm {
        n_int: 40,
        h: 1.0 / 40.0,
        start: [-0.3, 1.2, 0.3, 0.0, 0.0, 0.0],
        end: [0.9, 0.6, -0.5, 0.4, -0.4, 0.1],
        tau_max: [35.0, 15.0, 1.5],
    }
}

#[test]
fn collocation_sized_problem_converges_fast() {
    let p = arm();
    assert_eq!((p.n_vars(), p.n_eq(), p.n_ineq()), (369, 252, 41));
    let x0 = p.initial_guess();
    common::check_derivatives(
        &p,
        &x0.iter()
            .enumerate()
            .map(|(i, v)| v + 0.01 * (i % 7) as f64)
            .collect::<Vec<_>>(),
        &(0..p.n_eq() + p.n_ineq())
            .map(|i| 0.1 * ((i % 5) as f64 - 2.0))
            .collect::<Vec<_>>(),
    );
    let mut cache = SqpCache::new(&p).unwrap();
    let mut log = Vec::new();
    let sol = SqpOptimizer::new(&p, &mut cache)
        .with_settings(SqpSettings::default().max_iter(100))
        .with_callback(|it| log.push(*it))
        .solve(&x0)
        .unwrap();
    let st = &sol.stats;
    for it in &log {
        eprintln!(
            "{:3} f {:.8e} inf {:.2e} kkt {:.2e} a {:.2e} |d| {:.2e} rho {:.2e} delta {:.1e} qp {} el {} soc {}",
            it.iter,
            it.objective,
            it.infeasibility,
            it.kkt,
            it.step_length,
            it.step_norm,
            it.rho,
            it.delta,
            it.qp_iterations,
            it.elastic,
            it.soc
        );
    }
    eprintln!("arm: {st:?}");
    assert_eq!(st.status, SolveStatus::Converged, "{st:?}");
    assert!(st.constraint_violation <= 1e-8);
    assert_kkt(&p, &sol, 1e-8, 1e-6);
    assert_eq!(st.solver_rebuilds, 0);
    assert!(st.iterations <= 40, "{st:?}");
    // Perturbed starts (deterministic) reach the same optimum through the same cache.
    for seed in 1..=3u64 {
        let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        let mut rnd = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let xp: Vec<f64> = x0.iter().map(|v| v + 0.1 * rnd()).collect();
        let s = SqpOptimizer::new(&p, &mut cache).solve(&xp).unwrap();
        eprintln!("seed {seed}: {:?}", s.stats);
        assert_eq!(
            s.stats.status,
            SolveStatus::Converged,
            "seed {seed}: {:?}",
            s.stats
        );
        assert!((s.stats.objective - st.objective).abs() <= 1e-6 * (1.0 + st.objective.abs()));
        assert_kkt(&p, &s, 1e-8, 1e-6);
        assert_eq!(s.stats.solver_builds + s.stats.solver_rebuilds, 0);
    }
    // Re-solving from the solution converges immediately to the same point.
    let again = SqpOptimizer::new(&p, &mut cache).solve(&sol.x).unwrap();
    assert_eq!(again.stats.status, SolveStatus::Converged);
    assert!(again.stats.iterations <= 2, "{:?}", again.stats);
    assert!((again.stats.objective - st.objective).abs() <= 1e-8 * (1.0 + st.objective.abs()));
}
