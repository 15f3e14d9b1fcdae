//! The joint-space Hermite-Simpson NLP (the paper's (5)-(7) with state (q, qdot)) as an
//! [`sqp::Nlp`].
//!
//! # Variables
//!
//! Node j (0..=N) owns the 3n variables `z_j = (q_j, qdot_j, tau_j)` at `3n j .. 3n (j + 1)`.
//! Every limit is a variable bound: `q_min <= q <= q_max`, `|qdot_i| <= v_max,i`,
//! `|tau_i| <= tau_max,i` at every node (infinite limits are absent bounds).
//!
//! # Rows
//!
//! - `2n j .. 2n (j + 1)` (j < N): the defect of interval j,
//!   `x_j+1 - x_j - h/6 (f_j + 4 f_c + f_j+1)` with x = (q, qdot), f = (qdot, qddot), q rows first;
//! - `2n N .. 2n N + 2n`: node 0's state minus the start state; then node N's minus the end
//!   state. No inequality rows.
//!
//! # Derivatives
//!
//! Exact, from [`super::kernel`] on the 3n inputs of one grid point and the chain rule through
//! the Hermite-Simpson formulas, as the task-space NLP (`crate::nlp`): the midpoint
//! `z_c = ((q_j + q_k)/2 + h/8 (v_j - v_k), (v_j + v_k)/2 + h/8 (a_j - a_k), (u_j + u_k)/2)`
//! (k = j + 1) is linear in the node variables except through a_j, a_k, so
//!
//! ```text
//! d2 Phi(z_c) / d(z_j, z_k)^2 = Jc^T (d2 Phi / dz_c^2) Jc + sum_m dPhi/dv_c,m h/8 (d2 a_j,m - d2 a_k,m)
//! ```
//!
//! with `Jc = d z_c / d(z_j, z_k)`; the second term is folded into the weights of the node
//! Hessians, so every grid point needs exactly one weighted Hessian.

use super::JointProblem;
use super::kernel::{PointKernel, new_kernel};
use crate::problem::ProblemError;
use robot::Chain;
use robot::chain::{self, Data};
use sqp::{EvalError, Nlp};
use std::cell::RefCell;

/// Which of the per-point quantities the workspace holds for its key point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Level {
    None,
    Values,
    Gradients,
}

/// Preallocated buffers, so the evaluations allocate nothing.
#[derive(Debug)]
struct Workspace {
    kernel: Box<dyn PointKernel>,
    key: Vec<f64>,
    level: Level,
    /// Node values, (N + 1) x (n + 1): a then L.
    node_val: Vec<f64>,
    /// Node gradients, (N + 1) x (n + 1) x 3n.
    node_grad: Vec<f64>,
    /// Midpoint inputs z_c, N x 3n.
    mid_z: Vec<f64>,
    mid_val: Vec<f64>,
    mid_grad: Vec<f64>,
    /// Per-node weights on a (n) and L in the Lagrangian Hessian, (N + 1) x (n + 1).
    wnode: Vec<f64>,
    /// One point's weighted Hessian (3n x 3n).
    hpt: Vec<f64>,
    /// Midpoint Jacobian Jc (3n x 6n) and Hphi Jc (3n x 6n).
    jc: Vec<f64>,
    bjc: Vec<f64>,
    /// d a_c / d(z_j, z_k) (n x 6n).
    acj: Vec<f64>,
    /// Gradient of phi at a midpoint (3n) and the weights (n).
    gphi: Vec<f64>,
    wmid: Vec<f64>,
}

/// The Hermite-Simpson collocation NLP of one [`JointProblem`] on one serial chain (paper
/// (5)-(7) in joint space; docs/method.md §7).
///
/// Implements [`sqp::Nlp`]; see the [module documentation](self) for the layout. Evaluations
/// at the same point share their work through an internal cache.
#[derive(Debug)]
pub struct JointCollocation {
    chain: Chain,
    problem: JointProblem,
    n: usize,
    ws: RefCell<Workspace>,
}

impl JointCollocation {
    /// Poses the NLP of `problem` for `chain`: checks the problem against the chain (number of
    /// joints, boundary states inside the position and velocity limits).
    pub fn new(chain: &Chain, problem: JointProblem) -> Result<Self, ProblemError> {
        let n = chain.dof();
        problem.validate(n)?;
        for (which, s) in [("start", &problem.start), ("end", &problem.end)] {
            for (i, jt) in chain.model.joints.iter().enumerate() {
                let (q, v) = (s.q[i], s.qd[i]);
                if q < jt.q_min || q > jt.q_max {
                    return Err(ProblemError::OutsideLimits {
                        which,
                        joint: jt.name.clone(),
                        what: format!("q = {q} outside [{}, {}]", jt.q_min, jt.q_max),
                    });
                }
                if v.abs() > jt.v_max {
                    return Err(ProblemError::OutsideLimits {
                        which,
                        joint: jt.name.clone(),
                        what: format!("qdot = {v} beyond the velocity limit {}", jt.v_max),
                    });
                }
            }
        }
        let kernel = new_kernel(&chain.model, problem.cost)?;
        let nn = problem.intervals;
        let (nz, nout) = (3 * n, n + 1);
        let ws = Workspace {
            kernel,
            key: vec![f64::NAN; nz * (nn + 1)],
            level: Level::None,
            node_val: vec![0.0; (nn + 1) * nout],
            node_grad: vec![0.0; (nn + 1) * nout * nz],
            mid_z: vec![0.0; nn * nz],
            mid_val: vec![0.0; nn * nout],
            mid_grad: vec![0.0; nn * nout * nz],
            wnode: vec![0.0; (nn + 1) * nout],
            hpt: vec![0.0; nz * nz],
            jc: vec![0.0; nz * 2 * nz],
            bjc: vec![0.0; nz * 2 * nz],
            acj: vec![0.0; n * 2 * nz],
            gphi: vec![0.0; nz],
            wmid: vec![0.0; n],
        };
        Ok(JointCollocation {
            chain: chain.clone(),
            problem,
            n,
            ws: RefCell::new(ws),
        })
    }

    /// The problem this NLP discretises.
    pub fn problem(&self) -> &JointProblem {
        &self.problem
    }

    /// The robot.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// Number of joints n.
    pub fn dof(&self) -> usize {
        self.n
    }

    /// Number of intervals N.
    pub fn intervals(&self) -> usize {
        self.problem.intervals
    }

    /// Index of variable `i` of node `j`: i in 0..n is q_i, n..2n qdot, 2n..3n tau.
    pub fn var(&self, j: usize, i: usize) -> usize {
        3 * self.n * j + i
    }

    /// Step h = tf / N.
    pub fn step(&self) -> f64 {
        self.problem.tf / self.problem.intervals as f64
    }

    /// The initial guess (docs/method.md §7): q and qdot each linear in time
    /// between the boundary states, and the torque that holds the guessed posture against
    /// gravity, tau_j = G(q_j), which makes the default cost zero at the guess.
    pub fn initial_guess(&self) -> Vec<f64> {
        let (n, nn) = (self.n, self.problem.intervals);
        let mut z = vec![0.0; self.n_vars()];
        let mut data = Data::<f64>::new(&self.chain.model);
        let (a, b) = (&self.problem.start, &self.problem.end);
        for j in 0..=nn {
            let s = j as f64 / nn as f64;
            for i in 0..n {
                z[self.var(j, i)] = (1.0 - s) * a.q[i] + s * b.q[i];
                z[self.var(j, n + i)] = (1.0 - s) * a.qd[i] + s * b.qd[i];
            }
            let q0 = self.var(j, 0);
            chain::gravity(&self.chain.model, &mut data, &z[q0..q0 + n]);
            for i in 0..n {
                z[self.var(j, 2 * n + i)] = data.tau[i];
            }
        }
        z
    }

    /// Ensures the workspace holds `level` for the point `z`.
    fn prepare(&self, z: &[f64], level: Level) -> Result<std::cell::RefMut<'_, Workspace>, EvalError> {
        let mut ws = self.ws.borrow_mut();
        if ws.level >= level && ws.key.as_slice() == z {
            return Ok(ws);
        }
        ws.level = Level::None;
        let (n, nn) = (self.n, self.problem.intervals);
        let (nz, nout) = (3 * n, n + 1);
        let h = self.step();
        let w = &mut *ws;
        for j in 0..=nn {
            let zj = &z[nz * j..nz * (j + 1)];
            let val = &mut w.node_val[nout * j..nout * (j + 1)];
            if level == Level::Gradients {
                let grad = &mut w.node_grad[nout * nz * j..nout * nz * (j + 1)];
                w.kernel.eval1(zj, val, grad)?;
            } else {
                w.kernel.eval0(zj, val)?;
            }
        }
        for j in 0..nn {
            let zc = &mut w.mid_z[nz * j..nz * (j + 1)];
            let (aj, ak) = (&w.node_val[nout * j..], &w.node_val[nout * (j + 1)..]);
            midpoint(n, h, &z[nz * j..nz * (j + 2)], aj, ak, zc);
            let val = &mut w.mid_val[nout * j..nout * (j + 1)];
            if level == Level::Gradients {
                let grad = &mut w.mid_grad[nout * nz * j..nout * nz * (j + 1)];
                w.kernel.eval1(zc, val, grad)?;
            } else {
                w.kernel.eval0(zc, val)?;
            }
        }
        w.key.copy_from_slice(z);
        w.level = level;
        Ok(ws)
    }

    /// The node accelerations a_j (row-major (N + 1) x n) at `z`.
    pub(crate) fn node_accelerations(&self, z: &[f64]) -> Result<Vec<f64>, EvalError> {
        let ws = self.prepare(z, Level::Values)?;
        let nout = self.n + 1;
        Ok(ws
            .node_val
            .chunks(nout)
            .flat_map(|v| v[..self.n].iter().copied())
            .collect())
    }

    /// Number of structural nonzeros of the constraint Jacobian.
    fn jacobian_nnz(&self) -> usize {
        let (n, nn) = (self.n, self.problem.intervals);
        nn * 2 * n * 6 * n + 4 * n
    }

    /// Number of structural nonzeros of the Hessian (upper triangle).
    fn hessian_nnz(&self) -> usize {
        let (nz, nn) = (3 * self.n, self.problem.intervals);
        nz * (nz + 1) / 2 * (nn + 1) + nz * nz * nn
    }
}

/// Hermite-Simpson midpoint (paper (6)-(7)) of the interval whose two nodes' variables are
/// `zz` (6n): q_c = (q_j + q_k)/2 + h/8 (v_j - v_k), v_c = (v_j + v_k)/2 + h/8 (a_j - a_k),
/// u_c = (u_j + u_k)/2.
fn midpoint(n: usize, h: f64, zz: &[f64], aj: &[f64], ak: &[f64], zc: &mut [f64]) {
    let nz = 3 * n;
    let (zj, zk) = (&zz[..nz], &zz[nz..2 * nz]);
    for i in 0..n {
        zc[i] = 0.5 * (zj[i] + zk[i]) + h / 8.0 * (zj[n + i] - zk[n + i]);
        zc[n + i] = 0.5 * (zj[n + i] + zk[n + i]) + h / 8.0 * (aj[i] - ak[i]);
        zc[2 * n + i] = 0.5 * (zj[2 * n + i] + zk[2 * n + i]);
    }
}

/// `Jc = d z_c / d(z_j, z_k)` (3n x 6n, row-major) from the node acceleration gradients
/// (`gj`, `gk`: the a rows, n x 3n).
fn midpoint_jacobian(n: usize, h: f64, gj: &[f64], gk: &[f64], jc: &mut [f64]) {
    let nz = 3 * n;
    let ny = 2 * nz;
    jc.fill(0.0);
    for i in 0..n {
        jc[i * ny + i] = 0.5;
        jc[i * ny + nz + i] = 0.5;
        jc[i * ny + n + i] = h / 8.0;
        jc[i * ny + nz + n + i] = -h / 8.0;
        let r = (n + i) * ny;
        for c in 0..nz {
            jc[r + c] = h / 8.0 * gj[i * nz + c];
            jc[r + nz + c] = -h / 8.0 * gk[i * nz + c];
        }
        jc[r + n + i] += 0.5;
        jc[r + nz + n + i] += 0.5;
        let r = (2 * n + i) * ny;
        jc[r + 2 * n + i] = 0.5;
        jc[r + nz + 2 * n + i] = 0.5;
    }
}

impl Nlp for JointCollocation {
    fn n_vars(&self) -> usize {
        3 * self.n * (self.problem.intervals + 1)
    }

    fn n_eq(&self) -> usize {
        2 * self.n * (self.problem.intervals + 2)
    }

    fn n_ineq(&self) -> usize {
        0
    }

    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        let n = self.n;
        for j in 0..=self.problem.intervals {
            for (i, jt) in self.chain.model.joints.iter().enumerate() {
                (lb[self.var(j, i)], ub[self.var(j, i)]) = (jt.q_min, jt.q_max);
                (lb[self.var(j, n + i)], ub[self.var(j, n + i)]) = (-jt.v_max, jt.v_max);
                (lb[self.var(j, 2 * n + i)], ub[self.var(j, 2 * n + i)]) = (-jt.tau_max, jt.tau_max);
            }
        }
    }

    /// Simpson's rule (paper (7)): sum_j h/6 (L_j + 4 L_c + L_j+1).
    fn objective(&self, z: &[f64]) -> Result<f64, EvalError> {
        let ws = self.prepare(z, Level::Values)?;
        let (n, nn, h) = (self.n, self.problem.intervals, self.step());
        let nout = n + 1;
        let l = |v: &[f64], j: usize| v[nout * j + n];
        Ok((0..nn)
            .map(|j| h / 6.0 * (l(&ws.node_val, j) + 4.0 * l(&ws.mid_val, j) + l(&ws.node_val, j + 1)))
            .sum())
    }

    fn gradient(&self, z: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        let mut ws = self.prepare(z, Level::Gradients)?;
        let (n, nn, h) = (self.n, self.problem.intervals, self.step());
        let (nz, nout) = (3 * n, n + 1);
        let ny = 2 * nz;
        g.fill(0.0);
        let w = &mut *ws;
        for j in 0..nn {
            let gn = |j: usize| &w.node_grad[nout * nz * j..nout * nz * (j + 1)];
            let (gj, gk) = (gn(j), gn(j + 1));
            midpoint_jacobian(n, h, gj, gk, &mut w.jc);
            let lc = &w.mid_grad[nout * nz * j + n * nz..nout * nz * j + (n + 1) * nz];
            for c in 0..ny {
                let gc: f64 = (0..nz).map(|r| w.jc[r * ny + c] * lc[r]).sum();
                let own = if c < nz {
                    gj[n * nz + c]
                } else {
                    gk[n * nz + c - nz]
                };
                g[nz * j + c] += h / 6.0 * own + 2.0 * h / 3.0 * gc;
            }
        }
        Ok(())
    }

    /// Defects (paper (7), compressed Hermite-Simpson), then the boundary rows.
    fn constraints(&self, z: &[f64], c: &mut [f64]) -> Result<(), EvalError> {
        let ws = self.prepare(z, Level::Values)?;
        let (n, nn, h) = (self.n, self.problem.intervals, self.step());
        let (nz, nout) = (3 * n, n + 1);
        for j in 0..nn {
            let (aj, ak, ac) = (
                &ws.node_val[nout * j..],
                &ws.node_val[nout * (j + 1)..],
                &ws.mid_val[nout * j..],
            );
            let zc = &ws.mid_z[nz * j..];
            for i in 0..n {
                let (pj, vj) = (z[self.var(j, i)], z[self.var(j, n + i)]);
                let (pk, vk) = (z[self.var(j + 1, i)], z[self.var(j + 1, n + i)]);
                c[2 * n * j + i] = pk - pj - h / 6.0 * (vj + 4.0 * zc[n + i] + vk);
                c[2 * n * j + n + i] = vk - vj - h / 6.0 * (aj[i] + 4.0 * ac[i] + ak[i]);
            }
        }
        let (s, e) = (&self.problem.start, &self.problem.end);
        let r0 = 2 * n * nn;
        for i in 0..n {
            c[r0 + i] = z[self.var(0, i)] - s.q[i];
            c[r0 + n + i] = z[self.var(0, n + i)] - s.qd[i];
            c[r0 + 2 * n + i] = z[self.var(nn, i)] - e.q[i];
            c[r0 + 3 * n + i] = z[self.var(nn, n + i)] - e.qd[i];
        }
        Ok(())
    }

    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let (n, nn) = (self.n, self.problem.intervals);
        let nz = 3 * n;
        let mut s = Vec::with_capacity(self.jacobian_nnz());
        for j in 0..nn {
            for r in 0..2 * n {
                for c in 0..2 * nz {
                    s.push((2 * n * j + r, nz * j + c));
                }
            }
        }
        let r0 = 2 * n * nn;
        for i in 0..2 * n {
            s.push((r0 + i, self.var(0, i)));
        }
        for i in 0..2 * n {
            s.push((r0 + 2 * n + i, self.var(nn, i)));
        }
        s
    }

    fn jacobian_values(&self, z: &[f64], vals: &mut [f64]) -> Result<(), EvalError> {
        let mut ws = self.prepare(z, Level::Gradients)?;
        let (n, nn, h) = (self.n, self.problem.intervals, self.step());
        let (nz, nout) = (3 * n, n + 1);
        let ny = 2 * nz;
        let w = &mut *ws;
        let mut k = 0;
        for j in 0..nn {
            let gn = |j: usize| &w.node_grad[nout * nz * j..nout * nz * (j + 1)];
            let (gj, gk) = (gn(j), gn(j + 1));
            midpoint_jacobian(n, h, gj, gk, &mut w.jc);
            let mg = &w.mid_grad[nout * nz * j..nout * nz * (j + 1)];
            // d a_c / d(z_j, z_k) = (d a / dz)(z_c) Jc
            for m in 0..n {
                for c in 0..ny {
                    w.acj[m * ny + c] = (0..nz).map(|r| mg[m * nz + r] * w.jc[r * ny + c]).sum();
                }
            }
            for r in 0..2 * n {
                for c in 0..ny {
                    let (node_j, cc) = if c < nz { (true, c) } else { (false, c - nz) };
                    let e = |i: usize| (cc == i) as u8 as f64;
                    let sign = if node_j { -1.0 } else { 1.0 };
                    vals[k] = if r < n {
                        // d_q = q_k - q_j - h/6 (v_j + 4 v_c + v_k)
                        sign * e(r) - h / 6.0 * e(n + r) - 4.0 * h / 6.0 * w.jc[(n + r) * ny + c]
                    } else {
                        // d_v = v_k - v_j - h/6 (a_j + 4 a_c + a_k)
                        let m = r - n;
                        let ga = if node_j { gj[m * nz + cc] } else { gk[m * nz + cc] };
                        sign * e(r) - h / 6.0 * (ga + 4.0 * w.acj[m * ny + c])
                    };
                    k += 1;
                }
            }
        }
        vals[k..k + 4 * n].fill(1.0);
        debug_assert_eq!(k + 4 * n, vals.len());
        Ok(())
    }

    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        let nn = self.problem.intervals;
        let nz = 3 * self.n;
        let mut s = Vec::with_capacity(self.hessian_nnz());
        for j in 0..=nn {
            for r in 0..nz {
                for c in r..nz {
                    s.push((nz * j + r, nz * j + c));
                }
            }
        }
        for j in 0..nn {
            for r in 0..nz {
                for c in 0..nz {
                    s.push((nz * j + r, nz * (j + 1) + c));
                }
            }
        }
        s
    }

    fn hessian_values(
        &self,
        z: &[f64],
        sigma: f64,
        lambda: &[f64],
        vals: &mut [f64],
    ) -> Result<(), EvalError> {
        let mut guard = self.prepare(z, Level::Gradients)?;
        let (n, nn, h) = (self.n, self.problem.intervals, self.step());
        let (nz, nout) = (3 * n, n + 1);
        let ny = 2 * nz;
        let node_hess = nz * (nz + 1) / 2;
        let link0 = node_hess * (nn + 1);
        let ws = &mut *guard;
        vals.fill(0.0);
        ws.wnode.fill(0.0);
        let s = 2.0 * h / 3.0;
        for j in 0..nn {
            let mu_p = &lambda[2 * n * j..2 * n * j + n];
            let mu_v = &lambda[2 * n * j + n..2 * n * (j + 1)];
            let mg = &ws.mid_grad[nout * nz * j..nout * nz * (j + 1)];
            // The interval's midpoint scalar is (2h/3) phi(z_c), phi = -mu_v . a + sigma L, plus
            // the term -(2h/3) mu_p . v_c of the position defect, which is linear in z_c.
            for i in 0..nz {
                ws.gphi[i] = sigma * mg[n * nz + i] - (0..n).map(|m| mu_v[m] * mg[m * nz + i]).sum::<f64>();
            }
            for m in 0..n {
                ws.wmid[m] = -mu_v[m];
            }
            let (zc, vc) = (
                &ws.mid_z[nz * j..nz * (j + 1)],
                &ws.mid_val[nout * j..nout * (j + 1)],
            );
            ws.kernel.hessian(zc, vc, mg, &ws.wmid, sigma, &mut ws.hpt)?;
            // Node weights on a_j, a_k: their direct terms in the defects, and the chain through
            // v_c = ... + h/8 (a_j - a_k) with dPsi/dv_c = (2h/3) (dphi/dv_c - mu_p).
            for m in 0..n {
                let through_vc = h / 8.0 * s * (ws.gphi[n + m] - mu_p[m]);
                ws.wnode[nout * j + m] += -h / 6.0 * mu_v[m] + through_vc;
                ws.wnode[nout * (j + 1) + m] += -h / 6.0 * mu_v[m] - through_vc;
            }
            ws.wnode[nout * j + n] += sigma * h / 6.0;
            ws.wnode[nout * (j + 1) + n] += sigma * h / 6.0;
            // (2h/3) Jc^T Hphi Jc, split into the two diagonal blocks and the link block.
            let gn = |j: usize| &ws.node_grad[nout * nz * j..nout * nz * (j + 1)];
            midpoint_jacobian(n, h, gn(j), gn(j + 1), &mut ws.jc);
            for r in 0..nz {
                for c in 0..ny {
                    ws.bjc[r * ny + c] = (0..nz).map(|i| ws.hpt[r * nz + i] * ws.jc[i * ny + c]).sum();
                }
            }
            let jtb = |r: usize, c: usize| {
                s * (0..nz)
                    .map(|i| ws.jc[i * ny + r] * ws.bjc[i * ny + c])
                    .sum::<f64>()
            };
            let (mut kj, mut kk) = (node_hess * j, node_hess * (j + 1));
            for r in 0..nz {
                for c in r..nz {
                    vals[kj] += jtb(r, c);
                    vals[kk] += jtb(nz + r, nz + c);
                    kj += 1;
                    kk += 1;
                }
            }
            let mut kl = link0 + nz * nz * j;
            for r in 0..nz {
                for c in 0..nz {
                    vals[kl] += jtb(r, nz + c);
                    kl += 1;
                }
            }
        }
        // Node Hessians with the weights collected from both neighbouring intervals.
        for j in 0..=nn {
            let zj = &z[nz * j..nz * (j + 1)];
            let (val, grad) = (
                &ws.node_val[nout * j..nout * (j + 1)],
                &ws.node_grad[nout * nz * j..nout * nz * (j + 1)],
            );
            let (wa, wl) = (&ws.wnode[nout * j..nout * j + n], ws.wnode[nout * j + n]);
            ws.kernel.hessian(zj, val, grad, wa, wl, &mut ws.hpt)?;
            let mut k = node_hess * j;
            for r in 0..nz {
                for c in r..nz {
                    vals[k] += ws.hpt[r * nz + c];
                    k += 1;
                }
            }
        }
        Ok(())
    }
}
