//! The Hermite-Simpson NLP (the paper's (5)-(7), docs/method.md §3) as an [`sqp::Nlp`].
//!
//! # Variables
//!
//! Node j (0..=N) owns the nine variables `z_j = (x_j, xdot_j, tau_j)` at `9 j .. 9 j + 9`
//! (x = (x, y, phi) first, then its velocity, then the three joint torques). With a free final
//! time the last variable is tf (h = tf / N).
//!
//! # Rows
//!
//! - `6 j .. 6 j + 6` (j < N): the defect of interval j, `x_j+1 - x_j - h/6 (f_j + 4 f_c + f_j+1)`,
//!   position rows first;
//! - `6 N .. 6 N + 6`: node 0's state minus the start state; `6 N + 6 .. 6 N + 12`: node N's
//!   state minus the end state;
//! - inequalities, two per node j: `q2(IK(x_j)) - q2_min >= 0` and `q2_max - q2(IK(x_j)) >= 0`.
//!
//! Torque limits are variable bounds.
//!
//! # Derivatives
//!
//! Exact, by num-dual on the nine inputs of one grid point ([`crate::point`]) and the chain rule
//! through the Hermite-Simpson formulas written out here. With f = (xdot, a(z)),
//! `x_c = (x_j + x_k)/2 + h/8 (f_j - f_k)` and `u_c = (u_j + u_k)/2` (k = j + 1), the midpoint
//! point `z_c` is linear in `(z_j, z_k)` except through `a_j, a_k`, so for any scalar
//! `Phi(z_c)` of an interval
//!
//! ```text
//! d2 Phi(z_c) / d(z_j, z_k)^2 = Jc^T (d2 Phi / dz_c^2) Jc + sum_m dPhi/dv_c,m * h/8 (d2 a_j,m (+) -d2 a_k,m)
//! ```
//!
//! with `Jc = d z_c / d(z_j, z_k)`. The second term is folded into the weights of the node
//! Hessians, so each node's 9x9 Hessians are formed once with weights collected from both of
//! its intervals. A free tf adds a dense last row and column, from the same pieces.

use crate::point::{NOUT, NZ, OUT_L, OUT_Q2, Point1, Point2, eval0, eval1, eval2};
use crate::problem::{FREE_TF_FACTORS, OcpProblem, ProblemError};
use robot::Planar3;
use sqp::{EvalError, Nlp};
use std::cell::RefCell;

/// Rows of one interval's defect (the state dimension).
const NS: usize = 6;
/// Variables of an interval (two nodes).
const NY: usize = 2 * NZ;
/// Hessian entries of one node's upper-triangular diagonal block.
const NODE_HESS: usize = NZ * (NZ + 1) / 2;
/// Hessian entries of one interval's off-diagonal block (node j rows, node j+1 columns).
const LINK_HESS: usize = NZ * NZ;

/// Which of the per-point quantities the workspace holds for its key point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Level {
    /// Nothing valid.
    None,
    /// Values at nodes and midpoints.
    Values,
    /// Values and gradients at nodes and midpoints.
    Gradients,
}

/// Preallocated buffers, so the evaluations allocate nothing.
#[derive(Debug)]
struct Workspace {
    /// The point the cached quantities belong to.
    key: Vec<f64>,
    level: Level,
    /// Node values (and gradients at `Level::Gradients`).
    node: Vec<Point1>,
    /// Midpoint inputs z_c per interval.
    mid_z: Vec<[f64; NZ]>,
    /// Midpoint values (and gradients).
    mid: Vec<Point1>,
    /// Node second-order data (Hessian pass only).
    node2: Vec<Point2>,
    /// Midpoint second-order data of the interval at hand.
    mid2: Box<Point2>,
    /// Per-node weights on the three accelerations, L and q2 in the Lagrangian Hessian.
    wnode: Vec<[f64; NOUT]>,
    /// Mixed second derivatives of the Lagrangian with tf (free tf only).
    tcol: Vec<f64>,
}

/// The Hermite-Simpson collocation NLP of one [`OcpProblem`] on one robot (paper (5)-(7)).
///
/// Implements [`sqp::Nlp`]; see the `nlp` module documentation for the variable and row
/// layout. Evaluations at the same point share their work through an internal cache (the
/// solver calls objective, gradient, constraints, Jacobian and Hessian at each iterate).
#[derive(Debug)]
pub struct Collocation {
    arm: Planar3,
    problem: OcpProblem,
    ws: RefCell<Workspace>,
}

impl Collocation {
    /// Poses the NLP of `problem` for `arm`.
    pub fn new(arm: Planar3, problem: OcpProblem) -> Result<Self, ProblemError> {
        problem.validate()?;
        let n = problem.intervals;
        let nvar = NZ * (n + 1) + problem.time_weight.is_some() as usize;
        let ws = Workspace {
            key: vec![f64::NAN; nvar],
            level: Level::None,
            node: vec![Point1::default(); n + 1],
            mid_z: vec![[0.0; NZ]; n],
            mid: vec![Point1::default(); n],
            node2: vec![Point2::default(); n + 1],
            mid2: Box::default(),
            wnode: vec![[0.0; NOUT]; n + 1],
            tcol: vec![0.0; nvar],
        };
        Ok(Collocation {
            arm,
            problem,
            ws: RefCell::new(ws),
        })
    }

    /// The problem this NLP discretises.
    pub fn problem(&self) -> &OcpProblem {
        &self.problem
    }

    /// The robot.
    pub fn arm(&self) -> &Planar3 {
        &self.arm
    }

    /// Number of intervals N.
    pub fn intervals(&self) -> usize {
        self.problem.intervals
    }

    /// Whether tf is a decision variable (the last one).
    pub fn free_time(&self) -> bool {
        self.problem.time_weight.is_some()
    }

    /// Index of variable `i` (0..9: x, y, phi, xdot, ydot, phidot, tau1, tau2, tau3) of node `j`.
    pub fn var(j: usize, i: usize) -> usize {
        NZ * j + i
    }

    /// Index of the tf variable (free tf only).
    pub fn tf_index(&self) -> Option<usize> {
        self.free_time().then(|| NZ * (self.problem.intervals + 1))
    }

    /// The final time of a solution vector: its last variable with free tf, else the fixed tf.
    pub fn final_time(&self, z: &[f64]) -> f64 {
        match self.tf_index() {
            Some(i) => z[i],
            None => self.problem.tf,
        }
    }

    /// Bounds of the free tf: `FREE_TF_FACTORS` times the initial tf.
    pub fn tf_bounds(&self) -> (f64, f64) {
        (
            FREE_TF_FACTORS.0 * self.problem.tf,
            FREE_TF_FACTORS.1 * self.problem.tf,
        )
    }

    /// docs/method.md §3's initial guess: positions and velocities each linear in time between the two
    /// boundary states, torques zero (and tf at its given value when free).
    pub fn initial_guess(&self) -> Vec<f64> {
        let n = self.problem.intervals;
        let mut z = vec![0.0; self.n_vars()];
        for j in 0..=n {
            let s = j as f64 / n as f64;
            for i in 0..NS {
                z[Self::var(j, i)] = (1.0 - s) * self.problem.start[i] + s * self.problem.end[i];
            }
        }
        if let Some(i) = self.tf_index() {
            z[i] = self.problem.tf;
        }
        z
    }

    /// Step h = tf / N at `z`.
    fn step(&self, z: &[f64]) -> f64 {
        self.final_time(z) / self.problem.intervals as f64
    }

    /// Row of the first inequality (q2 - q2_min) of node j.
    fn ineq_row(&self, j: usize) -> usize {
        self.n_eq() + 2 * j
    }

    /// Ensures the workspace holds `level` for the point `z`.
    fn prepare(&self, z: &[f64], level: Level) -> Result<std::cell::RefMut<'_, Workspace>, EvalError> {
        let mut ws = self.ws.borrow_mut();
        if ws.level >= level && ws.key.as_slice() == z {
            return Ok(ws);
        }
        ws.level = Level::None;
        let n = self.problem.intervals;
        let h = self.step(z);
        if !h.is_finite() {
            return Err(EvalError::NonFinite("final time"));
        }
        let cost = self.problem.cost;
        let w = &mut *ws;
        for j in 0..=n {
            let zj = node_slice(z, j);
            if level == Level::Gradients {
                eval1(&self.arm, cost, &zj, &mut w.node[j])?;
            } else {
                w.node[j].val = eval0(&self.arm, cost, &zj)?;
            }
        }
        for j in 0..n {
            let zc = midpoint(z, j, h, &w.node[j].val, &w.node[j + 1].val);
            w.mid_z[j] = zc;
            if level == Level::Gradients {
                eval1(&self.arm, cost, &zc, &mut w.mid[j])?;
            } else {
                w.mid[j].val = eval0(&self.arm, cost, &zc)?;
            }
        }
        w.key.copy_from_slice(z);
        w.level = level;
        Ok(ws)
    }

    /// Values of the node accelerations (the lower half of f at the nodes) at `z`.
    pub(crate) fn node_values(&self, z: &[f64]) -> Result<Vec<[f64; NOUT]>, EvalError> {
        let ws = self.prepare(z, Level::Values)?;
        Ok(ws.node.iter().map(|p| p.val).collect())
    }
}

/// The nine variables of node j.
fn node_slice(z: &[f64], j: usize) -> [f64; NZ] {
    std::array::from_fn(|i| z[NZ * j + i])
}

/// Hermite-Simpson midpoint (paper (6)-(7)): x_c = (x_j + x_k)/2 + h/8 (f_j - f_k),
/// u_c = (u_j + u_k)/2, with f = (xdot, a).
fn midpoint(z: &[f64], j: usize, h: f64, aj: &[f64; NOUT], ak: &[f64; NOUT]) -> [f64; NZ] {
    let (zj, zk) = (&z[NZ * j..NZ * j + NZ], &z[NZ * (j + 1)..NZ * (j + 1) + NZ]);
    std::array::from_fn(|i| match i {
        0..3 => 0.5 * (zj[i] + zk[i]) + h / 8.0 * (zj[i + 3] - zk[i + 3]),
        3..6 => 0.5 * (zj[i] + zk[i]) + h / 8.0 * (aj[i - 3] - ak[i - 3]),
        _ => 0.5 * (zj[i] + zk[i]),
    })
}

/// `Jc = d z_c / d(z_j, z_k)` (9 x 18) from the node acceleration gradients.
fn midpoint_jacobian(h: f64, gj: &[[f64; NZ]; NOUT], gk: &[[f64; NZ]; NOUT]) -> [[f64; NY]; NZ] {
    let mut jc = [[0.0; NY]; NZ];
    for i in 0..3 {
        // p_c = (p_j + p_k)/2 + h/8 (v_j - v_k)
        jc[i][i] = 0.5;
        jc[i][NZ + i] = 0.5;
        jc[i][3 + i] = h / 8.0;
        jc[i][NZ + 3 + i] = -h / 8.0;
        // v_c = (v_j + v_k)/2 + h/8 (a_j - a_k)
        for c in 0..NZ {
            jc[3 + i][c] = h / 8.0 * gj[i][c];
            jc[3 + i][NZ + c] = -h / 8.0 * gk[i][c];
        }
        jc[3 + i][3 + i] += 0.5;
        jc[3 + i][NZ + 3 + i] += 0.5;
        // u_c = (u_j + u_k)/2
        jc[6 + i][6 + i] = 0.5;
        jc[6 + i][NZ + 6 + i] = 0.5;
    }
    jc
}

/// `delta = d z_c / dh` at fixed node variables: ((v_j - v_k)/8, (a_j - a_k)/8, 0).
fn midpoint_dh(z: &[f64], j: usize, aj: &[f64; NOUT], ak: &[f64; NOUT]) -> [f64; NZ] {
    let (zj, zk) = (&z[NZ * j..NZ * j + NZ], &z[NZ * (j + 1)..NZ * (j + 1) + NZ]);
    std::array::from_fn(|i| match i {
        0..3 => (zj[i + 3] - zk[i + 3]) / 8.0,
        3..6 => (aj[i - 3] - ak[i - 3]) / 8.0,
        _ => 0.0,
    })
}

/// `Jc^T v` for a 9-vector v.
fn jc_t_vec(jc: &[[f64; NY]; NZ], v: &[f64; NZ]) -> [f64; NY] {
    std::array::from_fn(|c| (0..NZ).map(|r| jc[r][c] * v[r]).sum())
}

impl Nlp for Collocation {
    fn n_vars(&self) -> usize {
        NZ * (self.problem.intervals + 1) + self.free_time() as usize
    }

    fn n_eq(&self) -> usize {
        NS * self.problem.intervals + 2 * NS
    }

    fn n_ineq(&self) -> usize {
        2 * (self.problem.intervals + 1)
    }

    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        lb.fill(f64::NEG_INFINITY);
        ub.fill(f64::INFINITY);
        for j in 0..=self.problem.intervals {
            for i in 0..3 {
                lb[Self::var(j, 6 + i)] = -self.arm.tau_max[i];
                ub[Self::var(j, 6 + i)] = self.arm.tau_max[i];
            }
        }
        if let Some(i) = self.tf_index() {
            (lb[i], ub[i]) = self.tf_bounds();
        }
    }

    /// Simpson's rule (paper (7)): sum_j h/6 (L_j + 4 L_c + L_j+1), plus w tf with free tf.
    fn objective(&self, z: &[f64]) -> Result<f64, EvalError> {
        let ws = self.prepare(z, Level::Values)?;
        let h = self.step(z);
        let mut f = 0.0;
        for j in 0..self.problem.intervals {
            f += h / 6.0 * (ws.node[j].val[OUT_L] + 4.0 * ws.mid[j].val[OUT_L] + ws.node[j + 1].val[OUT_L]);
        }
        if let Some(w) = self.problem.time_weight {
            f += w * self.final_time(z);
        }
        Ok(f)
    }

    fn gradient(&self, z: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        let ws = self.prepare(z, Level::Gradients)?;
        let n = self.problem.intervals;
        let h = self.step(z);
        g.fill(0.0);
        let mut dh = 0.0;
        for j in 0..n {
            let (nj, nk, mc) = (&ws.node[j], &ws.node[j + 1], &ws.mid[j]);
            let jc = midpoint_jacobian(h, &nj.grad, &nk.grad);
            let gc = jc_t_vec(&jc, &mc.grad[OUT_L]);
            for c in 0..NZ {
                g[Self::var(j, c)] += h / 6.0 * nj.grad[OUT_L][c] + 2.0 * h / 3.0 * gc[c];
                g[Self::var(j + 1, c)] += h / 6.0 * nk.grad[OUT_L][c] + 2.0 * h / 3.0 * gc[NZ + c];
            }
            if self.free_time() {
                let delta = midpoint_dh(z, j, &nj.val, &nk.val);
                let lc_dh: f64 = (0..NZ).map(|i| mc.grad[OUT_L][i] * delta[i]).sum();
                dh += (nj.val[OUT_L] + 4.0 * mc.val[OUT_L] + nk.val[OUT_L]) / 6.0 + 2.0 * h / 3.0 * lc_dh;
            }
        }
        if let (Some(i), Some(w)) = (self.tf_index(), self.problem.time_weight) {
            g[i] = dh / n as f64 + w;
        }
        Ok(())
    }

    /// Defects (paper (7), compressed Hermite-Simpson), boundary rows, then the q2 rows.
    fn constraints(&self, z: &[f64], c: &mut [f64]) -> Result<(), EvalError> {
        let ws = self.prepare(z, Level::Values)?;
        let n = self.problem.intervals;
        let h = self.step(z);
        for j in 0..n {
            let (aj, ak, ac) = (&ws.node[j].val, &ws.node[j + 1].val, &ws.mid[j].val);
            let zc = &ws.mid_z[j];
            for i in 0..3 {
                let (pj, vj) = (z[Self::var(j, i)], z[Self::var(j, 3 + i)]);
                let (pk, vk) = (z[Self::var(j + 1, i)], z[Self::var(j + 1, 3 + i)]);
                c[NS * j + i] = pk - pj - h / 6.0 * (vj + 4.0 * zc[3 + i] + vk);
                c[NS * j + 3 + i] = vk - vj - h / 6.0 * (aj[i] + 4.0 * ac[i] + ak[i]);
            }
        }
        for i in 0..NS {
            c[NS * n + i] = z[Self::var(0, i)] - self.problem.start[i];
            c[NS * n + NS + i] = z[Self::var(n, i)] - self.problem.end[i];
        }
        for j in 0..=n {
            let q2 = ws.node[j].val[OUT_Q2];
            c[self.ineq_row(j)] = q2 - self.arm.q2_min;
            c[self.ineq_row(j) + 1] = self.arm.q2_max - q2;
        }
        Ok(())
    }

    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let n = self.problem.intervals;
        let tf = self.tf_index();
        let mut s = Vec::with_capacity(self.jacobian_nnz());
        for j in 0..n {
            for r in 0..NS {
                for c in 0..NY {
                    s.push((NS * j + r, NZ * j + c));
                }
                if let Some(t) = tf {
                    s.push((NS * j + r, t));
                }
            }
        }
        for i in 0..NS {
            s.push((NS * n + i, Self::var(0, i)));
        }
        for i in 0..NS {
            s.push((NS * n + NS + i, Self::var(n, i)));
        }
        for j in 0..=n {
            for r in 0..2 {
                for c in 0..3 {
                    s.push((self.ineq_row(j) + r, Self::var(j, c)));
                }
            }
        }
        s
    }

    fn jacobian_values(&self, z: &[f64], vals: &mut [f64]) -> Result<(), EvalError> {
        let ws = self.prepare(z, Level::Gradients)?;
        let n = self.problem.intervals;
        let h = self.step(z);
        let free = self.free_time();
        let nf = n as f64;
        let mut k = 0;
        for j in 0..n {
            let (nj, nk, mc) = (&ws.node[j], &ws.node[j + 1], &ws.mid[j]);
            let jc = midpoint_jacobian(h, &nj.grad, &nk.grad);
            let delta = midpoint_dh(z, j, &nj.val, &nk.val);
            // d a_c / d(z_j, z_k) = Ac Jc
            let acj: [[f64; NY]; 3] = std::array::from_fn(|m| {
                std::array::from_fn(|c| (0..NZ).map(|r| mc.grad[m][r] * jc[r][c]).sum())
            });
            for r in 0..NS {
                for c in 0..NY {
                    let (node_j, cc) = if c < NZ { (true, c) } else { (false, c - NZ) };
                    let v = if r < 3 {
                        // d_p = p_k - p_j - h/6 (v_j + 4 v_c + v_k)
                        let e = |i: usize| (cc == i) as i32 as f64;
                        let own = if node_j {
                            -e(r) - h / 6.0 * e(3 + r)
                        } else {
                            e(r) - h / 6.0 * e(3 + r)
                        };
                        own - 4.0 * h / 6.0 * jc[3 + r][c]
                    } else {
                        // d_v = v_k - v_j - h/6 (a_j + 4 a_c + a_k)
                        let m = r - 3;
                        let e = (cc == r) as i32 as f64;
                        let (sign, ga) = if node_j {
                            (-1.0, nj.grad[m][cc])
                        } else {
                            (1.0, nk.grad[m][cc])
                        };
                        sign * e - h / 6.0 * (ga + 4.0 * acj[m][c])
                    };
                    vals[k] = v;
                    k += 1;
                }
                if free {
                    // d/dtf = (1/N) d/dh, with d z_c / dh = delta
                    let d = if r < 3 {
                        let vs =
                            z[Self::var(j, 3 + r)] + 4.0 * ws.mid_z[j][3 + r] + z[Self::var(j + 1, 3 + r)];
                        -vs / 6.0 - 2.0 * h / 3.0 * delta[3 + r]
                    } else {
                        let m = r - 3;
                        let ac_dh: f64 = (0..NZ).map(|i| mc.grad[m][i] * delta[i]).sum();
                        -(nj.val[m] + 4.0 * mc.val[m] + nk.val[m]) / 6.0 - 2.0 * h / 3.0 * ac_dh
                    };
                    vals[k] = d / nf;
                    k += 1;
                }
            }
        }
        for _ in 0..2 * NS {
            vals[k] = 1.0;
            k += 1;
        }
        for j in 0..=n {
            for sign in [1.0, -1.0] {
                for c in 0..3 {
                    vals[k] = sign * ws.node[j].grad[OUT_Q2][c];
                    k += 1;
                }
            }
        }
        debug_assert_eq!(k, vals.len());
        Ok(())
    }

    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        let n = self.problem.intervals;
        let mut s = Vec::with_capacity(self.hessian_nnz());
        for j in 0..=n {
            for r in 0..NZ {
                for c in r..NZ {
                    s.push((Self::var(j, r), Self::var(j, c)));
                }
            }
        }
        for j in 0..n {
            for r in 0..NZ {
                for c in 0..NZ {
                    s.push((Self::var(j, r), Self::var(j + 1, c)));
                }
            }
        }
        if let Some(t) = self.tf_index() {
            for i in 0..=t {
                s.push((i, t));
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
        let n = self.problem.intervals;
        let h = self.step(z);
        if !h.is_finite() {
            return Err(EvalError::NonFinite("final time"));
        }
        let free = self.free_time();
        let nf = n as f64;
        let cost = self.problem.cost;
        // The Hessian pass has its own buffers (node2, mid2) and leaves the value/gradient
        // cache alone: its first-order parts can differ from eval1's in the last bit, and
        // evaluations after a Hessian at the same point (a solver's second-order check, the
        // residuals of a solution) must give the same numbers as without it.
        let mut guard = self.ws.borrow_mut();
        let ws = &mut *guard;
        for j in 0..=n {
            eval2(&self.arm, cost, &node_slice(z, j), &mut ws.node2[j])?;
            // q2 rows: c_lo = q2 - q2_min, c_hi = q2_max - q2
            let wq = lambda[self.ineq_row(j)] - lambda[self.ineq_row(j) + 1];
            ws.wnode[j] = [0.0, 0.0, 0.0, 0.0, wq];
        }
        vals.fill(0.0);
        ws.tcol.fill(0.0);
        let link0 = NODE_HESS * (n + 1);
        let mut htt = 0.0;
        for j in 0..n {
            let (aj, ak) = (ws.node2[j].d1.val, ws.node2[j + 1].d1.val);
            let zc = midpoint(z, j, h, &aj, &ak);
            eval2(&self.arm, cost, &zc, &mut ws.mid2)?;
            let mu_p: [f64; 3] = std::array::from_fn(|i| lambda[NS * j + i]);
            let mu_v: [f64; 3] = std::array::from_fn(|i| lambda[NS * j + 3 + i]);
            // The interval's midpoint scalar is (2h/3) phi(z_c), phi = -mu_v . a + sigma L, plus
            // the term -(2h/3) mu_p . v_c of the position defect, which is linear in z_c.
            let m2 = &ws.mid2;
            let gphi: [f64; NZ] = std::array::from_fn(|i| {
                sigma * m2.d1.grad[OUT_L][i] - (0..3).map(|m| mu_v[m] * m2.d1.grad[m][i]).sum::<f64>()
            });
            let hphi: [[f64; NZ]; NZ] = std::array::from_fn(|r| {
                std::array::from_fn(|c| {
                    sigma * m2.hess[OUT_L][r][c] - (0..3).map(|m| mu_v[m] * m2.hess[m][r][c]).sum::<f64>()
                })
            });
            // Node weights on a_j, a_k: their direct terms in the defects, and the chain through
            // v_c = ... + h/8 (a_j - a_k) with dPsi/dv_c = -(2h/3) mu_p + (2h/3) dphi/dv_c.
            for m in 0..3 {
                let through_vc = h / 8.0 * (2.0 * h / 3.0) * (gphi[3 + m] - mu_p[m]);
                ws.wnode[j][m] += -h / 6.0 * mu_v[m] + through_vc;
                ws.wnode[j + 1][m] += -h / 6.0 * mu_v[m] - through_vc;
            }
            ws.wnode[j][OUT_L] += sigma * h / 6.0;
            ws.wnode[j + 1][OUT_L] += sigma * h / 6.0;
            // (2h/3) Jc^T Hphi Jc, split into the two diagonal blocks and the link block.
            let (gj, gk) = (&ws.node2[j].d1.grad, &ws.node2[j + 1].d1.grad);
            let jc = midpoint_jacobian(h, gj, gk);
            let b: [[f64; NY]; NZ] = std::array::from_fn(|r| {
                std::array::from_fn(|c| (0..NZ).map(|i| hphi[r][i] * jc[i][c]).sum())
            });
            let s = 2.0 * h / 3.0;
            let jtb = |r: usize, c: usize| s * (0..NZ).map(|i| jc[i][r] * b[i][c]).sum::<f64>();
            let mut kj = NODE_HESS * j;
            let mut kk = NODE_HESS * (j + 1);
            for r in 0..NZ {
                for c in r..NZ {
                    vals[kj] += jtb(r, c);
                    vals[kk] += jtb(NZ + r, NZ + c);
                    kj += 1;
                    kk += 1;
                }
            }
            let mut kl = link0 + LINK_HESS * j;
            for r in 0..NZ {
                for c in 0..NZ {
                    vals[kl] += jtb(r, NZ + c);
                    kl += 1;
                }
            }
            if free {
                // Mixed and pure second derivatives in h (then d/dtf = (1/N) d/dh).
                let delta = midpoint_dh(z, j, &aj, &ak);
                let hd: [f64; NZ] = std::array::from_fn(|r| (0..NZ).map(|i| hphi[r][i] * delta[i]).sum());
                let gd: f64 = (0..NZ).map(|i| gphi[i] * delta[i]).sum();
                let dhd: f64 = (0..NZ).map(|i| delta[i] * hd[i]).sum();
                let mpa: f64 = (0..3).map(|m| mu_p[m] * (aj[m] - ak[m])).sum();
                htt += -mpa / 6.0 + 4.0 / 3.0 * gd + 2.0 * h / 3.0 * dhd;
                // Jc^T ((2/3) gphi + (2h/3) Hphi delta)
                let v: [f64; NZ] = std::array::from_fn(|i| 2.0 / 3.0 * gphi[i] + 2.0 * h / 3.0 * hd[i]);
                let mut cr = jc_t_vec(&jc, &v);
                for i in 0..3 {
                    // -(1/2) mu_p . (v_j + v_k), and (2h/3)(1/8) dphi/dp_c . (v_j - v_k)
                    cr[3 + i] += -0.5 * mu_p[i] + h / 12.0 * gphi[i];
                    cr[NZ + 3 + i] += -0.5 * mu_p[i] - h / 12.0 * gphi[i];
                }
                for c in 0..NZ {
                    let mut tj = sigma / 6.0 * gj[OUT_L][c];
                    let mut tk = sigma / 6.0 * gk[OUT_L][c];
                    for m in 0..3 {
                        // -(h/6) mu_p . (a_j - a_k) - (1/6) mu_v . (a_j + a_k) + (h/12) dphi/dv_c . (a_j - a_k)
                        tj += gj[m][c] * (-h / 6.0 * mu_p[m] - mu_v[m] / 6.0 + h / 12.0 * gphi[3 + m]);
                        tk += gk[m][c] * (h / 6.0 * mu_p[m] - mu_v[m] / 6.0 - h / 12.0 * gphi[3 + m]);
                    }
                    cr[c] += tj;
                    cr[NZ + c] += tk;
                }
                for c in 0..NY {
                    ws.tcol[NZ * j + c] += cr[c] / nf;
                }
            }
        }
        // Node Hessians with the weights collected from both neighbouring intervals.
        for j in 0..=n {
            let (w, p) = (&ws.wnode[j], &ws.node2[j]);
            let mut k = NODE_HESS * j;
            for r in 0..NZ {
                for c in r..NZ {
                    vals[k] += (0..NOUT).map(|m| w[m] * p.hess[m][r][c]).sum::<f64>();
                    k += 1;
                }
            }
        }
        if let Some(t) = self.tf_index() {
            let k0 = link0 + LINK_HESS * n;
            vals[k0..k0 + t].copy_from_slice(&ws.tcol[..t]);
            vals[k0 + t] = htt / (nf * nf);
        }
        Ok(())
    }
}

impl Collocation {
    /// Number of structural nonzeros of the constraint Jacobian.
    fn jacobian_nnz(&self) -> usize {
        let n = self.problem.intervals;
        n * NS * (NY + self.free_time() as usize) + 2 * NS + 6 * (n + 1)
    }

    /// Number of structural nonzeros of the Hessian (upper triangle).
    fn hessian_nnz(&self) -> usize {
        let n = self.problem.intervals;
        NODE_HESS * (n + 1) + LINK_HESS * n + self.tf_index().map_or(0, |t| t + 1)
    }
}
