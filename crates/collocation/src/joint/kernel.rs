//! The nonlinear functions of one joint-space grid point z = (q, qdot, tau) (3n inputs) and
//! their exact derivatives, from the generic chain code (`robot::chain`).
//!
//! The outputs are the forward dynamics a = qddot (n rows: `aba(q, qdot, tau - F(qdot))`, the
//! lower half of f in the paper's (7)) and the running cost L (one row).
//!
//! # Derivatives through the inverse dynamics
//!
//! Forward dynamics is differentiated through inverse dynamics, which is cheaper to carry
//! dual numbers through than ABA and gives every block at once. With X = (q, qdot, a(z)) and
//! ID(X) = M(q) qddot + C qdot + G + F (`chain::inverse_dynamics`), ID(X(z)) = tau
//! identically, so
//!
//! ```text
//! da/d(q, qdot) = -M^-1 dID/d(q, qdot),   da/dtau = M^-1,   M = dID/dqddot,
//! w^T d2a/dz2  = -dX^T (sum_k y_k d2 ID_k/dX2) dX,   y = M^-1 w,   dX = dX/dz,
//! ```
//!
//! the second line from differentiating ID(X(z)) = tau twice (tau is linear in z) and weighting
//! by y (only the qddot block of X has second derivatives, and dID/dqddot = M). The solver needs
//! only weighted sums of the Hessians (the Lagrangian's), so each grid point costs one
//! second-order pass over its 3n inputs whatever n is. First derivatives use num-dual's
//! `DualSVec64` over X, second derivatives the flat jets of [`crate::jet`]; the sizes are
//! const generics dispatched once by the number of joints ([`new_kernel`]).

use crate::jet::Jet2;
use crate::problem::{CostKind, ProblemError};
use num_dual::DualSVec64;
use robot::chain::{self, Data, Model};
use sqp::EvalError;

/// The largest number of joints the joint-space NLP is compiled for.
pub const MAX_JOINT_DOF: usize = 8;

/// One grid point's evaluations. `val` has n + 1 entries (a, then L), `grad` is row-major
/// (n + 1) x 3n, Hessians are dense 3n x 3n.
pub(crate) trait PointKernel: std::fmt::Debug {
    /// a and L at z.
    fn eval0(&mut self, z: &[f64], val: &mut [f64]) -> Result<(), EvalError>;
    /// a, L and their gradients at z.
    fn eval1(&mut self, z: &[f64], val: &mut [f64], grad: &mut [f64]) -> Result<(), EvalError>;
    /// `out = sum_m w_m d2 a_m / dz2 + wl d2 L / dz2` at z, given `val` and `grad` from
    /// [`eval1`](PointKernel::eval1) at the same z.
    fn hessian(
        &mut self,
        z: &[f64],
        val: &[f64],
        grad: &[f64],
        w: &[f64],
        wl: f64,
        out: &mut [f64],
    ) -> Result<(), EvalError>;
}

/// The kernel for a chain of `n` joints: `N2 = 2n`, `H2 = N2 (N2 + 1) / 2`, `N1 = n`,
/// `H1 = n (n + 1) / 2`.
#[derive(Debug)]
struct Kernel<const N2: usize, const H2: usize, const N1: usize, const H1: usize> {
    model: Model,
    /// The same chain without gravity: `rnea` on it at qdot = 0 is M(q) qddot.
    weightless: Model,
    cost: CostKind,
    n: usize,
    d0: Data<f64>,
    /// First derivatives over (q, qdot).
    d1: Data<DualSVec64<N2>>,
    /// Second derivatives over (q, qdot).
    d2: Data<Jet2<N2, H2>>,
    /// First derivatives over q (of M(q) y).
    dm: Data<DualSVec64<N1>>,
    /// Second derivatives over q (of G(q)).
    dg: Data<Jet2<N1, H1>>,
    x1: Vec<DualSVec64<N2>>,
    a1: Vec<DualSVec64<N2>>,
    x2: Vec<Jet2<N2, H2>>,
    a2: Vec<Jet2<N2, H2>>,
    xm: Vec<DualSVec64<N1>>,
    ym: Vec<DualSVec64<N1>>,
    zm: Vec<DualSVec64<N1>>,
    xg: Vec<Jet2<N1, H1>>,
    /// tau - F(qdot) for the f64 ABA.
    tau_f: Vec<f64>,
    /// Cholesky factor of M (lower, row-major n x n).
    chol: Vec<f64>,
    /// M^-1 (row-major n x n).
    minv: Vec<f64>,
    /// dID/d(q, qdot), row-major n x 2n.
    did: Vec<f64>,
    /// Weighted Hessian of ID (dense 3n x 3n) and the product with dX.
    hid: Vec<f64>,
    hdx: Vec<f64>,
    /// y = M^-1 w.
    y: Vec<f64>,
}

/// The kernel for `model`'s number of joints (1..=[`MAX_JOINT_DOF`]).
pub(crate) fn new_kernel(model: &Model, cost: CostKind) -> Result<Box<dyn PointKernel>, ProblemError> {
    macro_rules! k {
        ($n:literal) => {
            Box::new(Kernel::<
                { 2 * $n },
                { 2 * $n * (2 * $n + 1) / 2 },
                $n,
                { $n * ($n + 1) / 2 },
            >::new(model, cost))
        };
    }
    Ok(match model.nq() {
        1 => k!(1),
        2 => k!(2),
        3 => k!(3),
        4 => k!(4),
        5 => k!(5),
        6 => k!(6),
        7 => k!(7),
        8 => k!(8),
        n => {
            return Err(ProblemError::UnsupportedDof {
                dof: n,
                max: MAX_JOINT_DOF,
            });
        }
    })
}

impl<const N2: usize, const H2: usize, const N1: usize, const H1: usize> Kernel<N2, H2, N1, H1> {
    fn new(model: &Model, cost: CostKind) -> Self {
        let n = model.nq();
        debug_assert_eq!(N2, 2 * n);
        debug_assert_eq!(N1, n);
        let mut weightless = model.clone();
        weightless.gravity = [0.0; 3];
        Kernel {
            model: model.clone(),
            weightless,
            cost,
            n,
            d0: Data::new(model),
            d1: Data::new(model),
            d2: Data::new(model),
            dm: Data::new(model),
            dg: Data::new(model),
            x1: vec![DualSVec64::from_re(0.0); N2],
            a1: vec![DualSVec64::from_re(0.0); N1],
            x2: vec![Jet2::cst(0.0); N2],
            a2: vec![Jet2::cst(0.0); N1],
            xm: vec![DualSVec64::from_re(0.0); N1],
            ym: vec![DualSVec64::from_re(0.0); N1],
            zm: vec![DualSVec64::from_re(0.0); N1],
            xg: vec![Jet2::cst(0.0); N1],
            tau_f: vec![0.0; n],
            chol: vec![0.0; n * n],
            minv: vec![0.0; n * n],
            did: vec![0.0; n * N2],
            hid: vec![0.0; 9 * n * n],
            hdx: vec![0.0; 9 * n * n],
            y: vec![0.0; n],
        }
    }

    /// Cholesky of `m` (n x n, row-major) into `chol`, then `minv = m^-1`.
    fn invert(&mut self, m: impl Fn(usize, usize) -> f64) -> Result<(), EvalError> {
        let n = self.n;
        let l = &mut self.chol;
        for i in 0..n {
            for j in 0..=i {
                let mut s = m(i, j);
                for k in 0..j {
                    s -= l[i * n + k] * l[j * n + k];
                }
                if i == j {
                    if s.is_nan() || s <= 0.0 {
                        return Err(EvalError::Other(
                            "the mass matrix is not positive definite at this state".into(),
                        ));
                    }
                    l[i * n + i] = s.sqrt();
                } else {
                    l[i * n + j] = s / l[j * n + j];
                }
            }
        }
        // columns of the inverse: L L^T x = e_c
        for c in 0..n {
            let x = &mut self.y;
            for i in 0..n {
                let mut s = if i == c { 1.0 } else { 0.0 };
                for k in 0..i {
                    s -= l[i * n + k] * x[k];
                }
                x[i] = s / l[i * n + i];
            }
            for i in (0..n).rev() {
                let mut s = x[i];
                for k in i + 1..n {
                    s -= l[k * n + i] * x[k];
                }
                x[i] = s / l[i * n + i];
            }
            for i in 0..n {
                self.minv[i * n + c] = x[i];
            }
        }
        Ok(())
    }

    /// L and, when `grad` is given, its gradient row (3n) at z.
    fn cost(&mut self, z: &[f64], grad: Option<&mut [f64]>) -> f64 {
        let n = self.n;
        let tau = &z[2 * n..3 * n];
        match self.cost {
            CostKind::Effort => {
                if let Some(g) = grad {
                    g[..2 * n].fill(0.0);
                    for l in 0..n {
                        g[2 * n + l] = 2.0 * tau[l];
                    }
                }
                tau.iter().map(|t| t * t).sum()
            }
            CostKind::EffortAboveGravity => match grad {
                None => {
                    chain::gravity(&self.model, &mut self.d0, &z[..n]);
                    (0..n).map(|i| (tau[i] - self.d0.tau[i]).powi(2)).sum()
                }
                Some(g) => {
                    self.gravity_jets(z);
                    g.fill(0.0);
                    let mut l = 0.0;
                    for i in 0..n {
                        let gi = &self.dg.tau[i];
                        let r = tau[i] - gi.re;
                        l += r * r;
                        for c in 0..n {
                            g[c] -= 2.0 * r * gi.g[c];
                        }
                        g[2 * n + i] = 2.0 * r;
                    }
                    l
                }
            },
        }
    }

    /// G(q) with its first and second derivatives in q, into `dg.tau`.
    fn gravity_jets(&mut self, z: &[f64]) {
        for i in 0..N1 {
            self.xg[i] = Jet2::var(z[i], i);
        }
        chain::gravity(&self.model, &mut self.dg, &self.xg);
    }
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl<const N2: usize, const H2: usize, const N1: usize, const H1: usize> PointKernel
    for Kernel<N2, H2, N1, H1>
{
    fn eval0(&mut self, z: &[f64], val: &mut [f64]) -> Result<(), EvalError> {
        let n = self.n;
        if !finite(z) {
            return Err(EvalError::NonFinite("grid point"));
        }
        let (q, qd, tau) = (&z[..n], &z[n..2 * n], &z[2 * n..3 * n]);
        chain::friction(&self.model, &mut self.d0, qd);
        for i in 0..n {
            self.tau_f[i] = tau[i] - self.d0.tau[i];
        }
        chain::aba(&self.model, &mut self.d0, q, qd, &self.tau_f);
        val[..n].copy_from_slice(&self.d0.qdd);
        val[n] = self.cost(z, None);
        if finite(val) {
            Ok(())
        } else {
            Err(EvalError::NonFinite("joint accelerations"))
        }
    }

    fn eval1(&mut self, z: &[f64], val: &mut [f64], grad: &mut [f64]) -> Result<(), EvalError> {
        let n = self.n;
        let nz = 3 * n;
        self.eval0(z, val)?;
        // dID/d(q, qdot) at X = (q, qdot, a), and M = dID/dqddot by CRBA
        for i in 0..N2 {
            self.x1[i] = DualSVec64::from_re(z[i]).derivative(i);
        }
        for i in 0..n {
            self.a1[i] = DualSVec64::from_re(val[i]);
        }
        let (q, qd) = self.x1.split_at(n);
        chain::inverse_dynamics(&self.model, &mut self.d1, q, qd, &self.a1);
        for k in 0..n {
            let row = &mut self.did[k * N2..(k + 1) * N2];
            match &self.d1.tau[k].eps.0 {
                Some(e) => row.copy_from_slice(e.as_slice()),
                None => row.fill(0.0),
            }
        }
        chain::crba(&self.model, &mut self.d0, &z[..n]);
        let m = std::mem::take(&mut self.d0.m);
        let inverted = self.invert(|r, c| m[r * n + c]);
        self.d0.m = m;
        inverted?;
        for m in 0..n {
            let row = &mut grad[m * nz..(m + 1) * nz];
            for c in 0..N2 {
                row[c] = -(0..n)
                    .map(|k| self.minv[m * n + k] * self.did[k * N2 + c])
                    .sum::<f64>();
            }
            row[N2..].copy_from_slice(&self.minv[m * n..(m + 1) * n]);
        }
        val[n] = self.cost(z, Some(&mut grad[n * nz..(n + 1) * nz]));
        if finite(val) && finite(grad) {
            Ok(())
        } else {
            Err(EvalError::NonFinite("joint acceleration gradients"))
        }
    }

    fn hessian(
        &mut self,
        z: &[f64],
        val: &[f64],
        grad: &[f64],
        w: &[f64],
        wl: f64,
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        let n = self.n;
        out[..9 * n * n].fill(0.0);
        let nz = 3 * n;
        if w.iter().any(|&v| v != 0.0) {
            // y = M^-1 w (M^-1 is da/dtau, the last n columns of the a rows of grad)
            for k in 0..n {
                self.y[k] = (0..n).map(|m| grad[k * nz + 2 * n + m] * w[m]).sum();
            }
            // The Hessian of y^T ID over X = (q, qdot, qddot): ID is affine in qddot, so the
            // (qdot, qddot) and (qddot, qddot) blocks vanish and the (q, qddot) block is
            // d(M(q) y)/dq; the rest comes from jets over (q, qdot) at qddot = a.
            for i in 0..N2 {
                self.x2[i] = Jet2::var(z[i], i);
            }
            for i in 0..n {
                self.a2[i] = Jet2::cst(val[i]);
            }
            let (q, qd) = self.x2.split_at(n);
            chain::inverse_dynamics(&self.model, &mut self.d2, q, qd, &self.a2);
            let mut packed = [0.0; H2];
            for k in 0..n {
                let (yk, h) = (self.y[k], &self.d2.tau[k].h);
                for (p, v) in packed.iter_mut().zip(h) {
                    *p += yk * v;
                }
            }
            self.hid.fill(0.0);
            let mut p = 0;
            for r in 0..N2 {
                for c in r..N2 {
                    self.hid[r * nz + c] = packed[p];
                    self.hid[c * nz + r] = packed[p];
                    p += 1;
                }
            }
            for i in 0..n {
                self.xm[i] = DualSVec64::from_re(z[i]).derivative(i);
                self.ym[i] = DualSVec64::from_re(self.y[i]);
                self.zm[i] = DualSVec64::from_re(0.0);
            }
            chain::rnea(&self.weightless, &mut self.dm, &self.xm, &self.zm, &self.ym);
            for b in 0..n {
                if let Some(e) = &self.dm.tau[b].eps.0 {
                    for a in 0..n {
                        self.hid[a * nz + 2 * n + b] = e[a];
                        self.hid[(2 * n + b) * nz + a] = e[a];
                    }
                }
            }
            // hdx = hid dX, dX = dX/dz: identity on (q, qdot), the a rows of grad for qddot
            for r in 0..nz {
                for c in 0..nz {
                    let mut s = if c < 2 * n { self.hid[r * nz + c] } else { 0.0 };
                    for m in 0..n {
                        s += self.hid[r * nz + 2 * n + m] * grad[m * nz + c];
                    }
                    self.hdx[r * nz + c] = s;
                }
            }
            // out = -dX^T hdx
            for r in 0..nz {
                for c in r..nz {
                    let mut s = if r < 2 * n { self.hdx[r * nz + c] } else { 0.0 };
                    for m in 0..n {
                        s += grad[m * nz + r] * self.hdx[(2 * n + m) * nz + c];
                    }
                    out[r * nz + c] = -s;
                    out[c * nz + r] = -s;
                }
            }
        }
        if wl != 0.0 {
            let tau = &z[2 * n..3 * n];
            match self.cost {
                CostKind::Effort => {
                    for l in 0..n {
                        out[(2 * n + l) * nz + 2 * n + l] += 2.0 * wl;
                    }
                }
                CostKind::EffortAboveGravity => {
                    // L = |r|^2, r = tau - G(q): 2 dr^T dr + 2 sum_i r_i d2 r_i, d2 r_i = -d2 G_i
                    self.gravity_jets(z);
                    for i in 0..n {
                        let gi = &self.dg.tau[i];
                        let ri = tau[i] - gi.re;
                        for a in 0..n {
                            for b in 0..n {
                                out[a * nz + b] += wl * 2.0 * (gi.g[a] * gi.g[b] - ri * gi.hess(a, b));
                            }
                            out[a * nz + 2 * n + i] -= wl * 2.0 * gi.g[a];
                            out[(2 * n + i) * nz + a] -= wl * 2.0 * gi.g[a];
                        }
                        out[(2 * n + i) * nz + 2 * n + i] += 2.0 * wl;
                    }
                }
            }
        }
        if finite(&out[..9 * n * n]) {
            Ok(())
        } else {
            Err(EvalError::NonFinite("joint-space Hessian"))
        }
    }
}
