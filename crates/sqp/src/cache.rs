//! [`SqpCache`]: everything a solve allocates, reusable across solves of same-shaped NLPs.

use crate::convexify::Convexifier;
use crate::nlp::Nlp;
use crate::qp::{QpData, QpLayout, QpSolvers};
use crate::soc::Projector;
use crate::status::SqpError;

/// Constraint rows with more Jacobian entries than this are never augmented (their
/// `J_i^T J_i` would fill `P` densely); their curvature is handled by the shift alone.
pub const AUG_MAX_ROW_NNZ: usize = 256;

/// Reusable workspace of the SQP solver: problem-sized buffers, the QP sparsity layout and its
/// index maps, the positive-definiteness factorisation and the Clarabel solvers (one per QP
/// shape, built at the first QP and then updated in place).
///
/// Create it once per problem shape with [`SqpCache::new`] and hand it to
/// [`SqpOptimizer::new`](crate::SqpOptimizer::new) for every solve. If a later NLP has a
/// different shape (dimensions, sparsity or which bounds are finite/fixed), the solver rebuilds
/// the cache itself.
pub struct SqpCache {
    pub(crate) n: usize,
    pub(crate) m: usize,
    pub(crate) jac_structure: Vec<(usize, usize)>,
    pub(crate) hess_structure: Vec<(usize, usize)>,
    pub(crate) layout: QpLayout,
    pub(crate) data: QpData,
    pub(crate) solvers: QpSolvers,
    pub(crate) convex: Convexifier,
    /// Clarabel-relevant settings the solvers were built with.
    pub(crate) qp_key: Option<QpKey>,

    pub(crate) lb: Vec<f64>,
    pub(crate) ub: Vec<f64>,
    pub(crate) x: Vec<f64>,
    pub(crate) x_trial: Vec<f64>,
    pub(crate) f: f64,
    pub(crate) f_trial: f64,
    pub(crate) c: Vec<f64>,
    pub(crate) c_trial: Vec<f64>,
    pub(crate) g: Vec<f64>,
    pub(crate) g_trial: Vec<f64>,
    pub(crate) jac: Vec<f64>,
    pub(crate) jac_trial: Vec<f64>,
    pub(crate) hess: Vec<f64>,
    /// Hessian weights `-lambda` passed to the NLP.
    pub(crate) weights: Vec<f64>,
    pub(crate) lambda: Vec<f64>,
    pub(crate) nu: Vec<f64>,
    pub(crate) lambda_qp: Vec<f64>,
    pub(crate) nu_qp: Vec<f64>,
    pub(crate) d: Vec<f64>,
    pub(crate) d_soc: Vec<f64>,
    /// `J d` over all constraint rows.
    pub(crate) jd: Vec<f64>,
    /// Stationarity residual.
    pub(crate) resid: Vec<f64>,
    /// Masked Hessian on the `P` pattern.
    pub(crate) p_base: Vec<f64>,
    /// Normalised `sum J_i^T J_i` (and bound unit terms) of the augmented set, `P` pattern.
    pub(crate) p_aug: Vec<f64>,
    /// Linear term of the augmentation (per unit `gamma`).
    pub(crate) q_aug: Vec<f64>,
    /// Rows in the augmented set.
    pub(crate) aug_row: Vec<bool>,
    /// Bounds in the augmented set: -1 lower, +1 upper, 0 none.
    pub(crate) aug_bound: Vec<i8>,
    /// Watchdog reference point.
    pub(crate) wd: WatchdogBuffers,
    /// Projection for second-order corrections.
    pub(crate) proj: Projector,
    /// Rows in the projection set.
    pub(crate) soc_set: Vec<bool>,
    /// Variables pinned by the projection (active bounds, fixed).
    pub(crate) soc_pinned: Vec<bool>,
    /// Projection correction.
    pub(crate) soc_corr: Vec<f64>,
    /// QP row of variable `i`'s lower / upper bound (`usize::MAX`: none).
    pub(crate) lower_row: Vec<usize>,
    /// See `lower_row`.
    pub(crate) upper_row: Vec<usize>,
}

impl SqpCache {
    /// Builds the cache for `nlp`: queries its dimensions, sparsity structures and bounds,
    /// checks them and precomputes the QP layout. Fails on out-of-range structure entries or
    /// invalid bounds (`lb > ub` or NaN).
    pub fn new<N: Nlp + ?Sized>(nlp: &N) -> Result<Self, SqpError> {
        let n = nlp.n_vars();
        let (m_eq, m_ineq) = (nlp.n_eq(), nlp.n_ineq());
        let m = m_eq + m_ineq;
        let mut lb = vec![f64::NEG_INFINITY; n];
        let mut ub = vec![f64::INFINITY; n];
        nlp.bounds(&mut lb, &mut ub);
        check_bounds(&lb, &ub)?;
        let jac_structure = nlp.jacobian_structure();
        let hess_structure = nlp.hessian_structure();
        for (k, &(r, c)) in jac_structure.iter().enumerate() {
            if r >= m || c >= n {
                return Err(SqpError::Structure {
                    what: "Jacobian",
                    index: k,
                    row: r,
                    col: c,
                });
            }
        }
        for (k, &(r, c)) in hess_structure.iter().enumerate() {
            if r >= n || c >= n {
                return Err(SqpError::Structure {
                    what: "Hessian",
                    index: k,
                    row: r,
                    col: c,
                });
            }
        }
        let layout = QpLayout::new(
            (n, m_eq, m_ineq),
            &lb,
            &ub,
            &jac_structure,
            &hess_structure,
            AUG_MAX_ROW_NNZ,
        );
        let data = QpData::new(&layout);
        let convex = Convexifier::new(&layout);
        let proj = Projector::new(&layout);
        let (nj, nh) = (jac_structure.len(), hess_structure.len());
        let np = layout.p_plain.nnz();
        let mut lower_row = vec![usize::MAX; n];
        let mut upper_row = vec![usize::MAX; n];
        for (k, &i) in layout.lower.iter().enumerate() {
            lower_row[i] = layout.row_lower0 + k;
        }
        for (k, &i) in layout.upper.iter().enumerate() {
            upper_row[i] = layout.row_upper0 + k;
        }
        Ok(Self {
            n,
            m,
            jac_structure,
            hess_structure,
            layout,
            data,
            solvers: QpSolvers::new(),
            convex,
            qp_key: None,
            lb,
            ub,
            x: vec![0.0; n],
            x_trial: vec![0.0; n],
            f: 0.0,
            f_trial: 0.0,
            c: vec![0.0; m],
            c_trial: vec![0.0; m],
            g: vec![0.0; n],
            g_trial: vec![0.0; n],
            jac: vec![0.0; nj],
            jac_trial: vec![0.0; nj],
            hess: vec![0.0; nh],
            weights: vec![0.0; m],
            lambda: vec![0.0; m],
            nu: vec![0.0; n],
            lambda_qp: vec![0.0; m],
            nu_qp: vec![0.0; n],
            d: vec![0.0; n],
            d_soc: vec![0.0; n],
            jd: vec![0.0; m],
            resid: vec![0.0; n],
            p_base: vec![0.0; np],
            p_aug: vec![0.0; np],
            q_aug: vec![0.0; n],
            aug_row: vec![false; m],
            aug_bound: vec![0; n],
            proj,
            soc_set: vec![false; m],
            soc_pinned: vec![false; n],
            soc_corr: vec![0.0; n],
            wd: WatchdogBuffers {
                x: vec![0.0; n],
                c: vec![0.0; m],
                g: vec![0.0; n],
                jac: vec![0.0; nj],
                lambda_qp: vec![0.0; m],
                nu_qp: vec![0.0; n],
                d: vec![0.0; n],
            },
            lower_row,
            upper_row,
        })
    }

    /// Number of Clarabel solvers built so far (first build of each QP shape).
    pub fn solver_builds(&self) -> usize {
        self.solvers.builds
    }

    /// Number of Clarabel solvers rebuilt so far (refused in-place update or recovery).
    pub fn solver_rebuilds(&self) -> usize {
        self.solvers.rebuilds
    }

    /// Refreshes the bounds from `nlp` and reports whether this cache still fits it (same
    /// dimensions, structures and bound pattern). Bound values may change between solves.
    pub(crate) fn refresh<N: Nlp + ?Sized>(&mut self, nlp: &N) -> Result<bool, SqpError> {
        let n = nlp.n_vars();
        if n != self.n
            || nlp.n_eq() != self.layout.m_eq
            || nlp.n_ineq() != self.layout.m_ineq
            || nlp.jacobian_structure() != self.jac_structure
            || nlp.hessian_structure() != self.hess_structure
        {
            return Ok(false);
        }
        let mut lb = vec![f64::NEG_INFINITY; n];
        let mut ub = vec![f64::INFINITY; n];
        nlp.bounds(&mut lb, &mut ub);
        check_bounds(&lb, &ub)?;
        let l = &self.layout;
        let mut fixed = l.fixed.iter().peekable();
        let mut lower = l.lower.iter().peekable();
        let mut upper = l.upper.iter().peekable();
        for i in 0..n {
            let is_fixed = lb[i] == ub[i];
            let same = is_fixed == (fixed.peek() == Some(&&i))
                && (is_fixed || lb[i].is_finite() == (lower.peek() == Some(&&i)))
                && (is_fixed || ub[i].is_finite() == (upper.peek() == Some(&&i)));
            if !same {
                return Ok(false);
            }
            if is_fixed {
                fixed.next();
            } else {
                if lb[i].is_finite() {
                    lower.next();
                }
                if ub[i].is_finite() {
                    upper.next();
                }
            }
        }
        self.lb = lb;
        self.ub = ub;
        Ok(true)
    }
}

/// The Clarabel-relevant settings a cache's solvers were built with: iteration limit, and the
/// bits of the tolerance, equilibration, refinement (on, tolerance) and step fraction.
pub(crate) type QpKey = (u32, u64, bool, bool, u64, u64);

/// Saved state of the watchdog reference point.
pub(crate) struct WatchdogBuffers {
    pub x: Vec<f64>,
    pub c: Vec<f64>,
    pub g: Vec<f64>,
    pub jac: Vec<f64>,
    pub lambda_qp: Vec<f64>,
    pub nu_qp: Vec<f64>,
    pub d: Vec<f64>,
}

fn check_bounds(lb: &[f64], ub: &[f64]) -> Result<(), SqpError> {
    for i in 0..lb.len() {
        // `lb <= ub` is false for NaN as well.
        let ok = lb[i] <= ub[i] && lb[i] < f64::INFINITY && ub[i] > f64::NEG_INFINITY;
        if !ok {
            return Err(SqpError::Bounds {
                index: i,
                lb: lb[i],
                ub: ub[i],
            });
        }
    }
    Ok(())
}
