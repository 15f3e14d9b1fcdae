//! Cheap second-order corrections by projection.
//!
//! A correction `p` of a trial step makes the constraints of a set `S` (equality rows and the
//! inequality rows and bounds active in the QP solution) hold to first order at the trial point,
//! with the smallest weighted norm:
//!
//! ```text
//! min 1/2 p' D p   s.t.   J_S p = -c_S(x + d),        D = 1, or 1e8 on active bounds / fixed
//! ```
//!
//! solved through the quasi-definite system `[D J_S^T; J_S -eps I] [p; y] = [0; -c_S]` by QDLDL
//! (one factorisation per SQP iteration, one triangular solve per correction), with `J` the
//! Jacobian at the current iterate. This is the Nocedal-Wright minimum-norm correction; it is far
//! cheaper than re-solving the QP, so several corrections can be afforded per iteration.

use crate::qp::QpLayout;
use crate::sparse::csc_pattern;
use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettingsBuilder};

/// Weight that pins active bounds and fixed variables in the projection.
const PIN: f64 = 1e8;

/// Reusable projection workspace.
pub(crate) struct Projector {
    n: usize,
    m: usize,
    /// Slot of diagonal entry `i` (`i < n + m`) in `kkt.nzval`.
    diag_pos: Vec<usize>,
    /// Slot of each Jacobian entry.
    jac_pos: Vec<usize>,
    kkt: CscMatrix<f64>,
    ldl: Option<QDLDLFactorisation<f64>>,
    all_idx: Vec<usize>,
    /// Whether the current factorisation matches the current iterate.
    pub valid: bool,
    rhs: Vec<f64>,
}

impl Projector {
    pub fn new(layout: &QpLayout) -> Self {
        let (n, m) = (layout.n, layout.m_eq + layout.m_ineq);
        let mut entries: Vec<(usize, usize)> = (0..n + m).map(|i| (i, i)).collect();
        entries.extend(
            layout
                .jac_rows
                .iter()
                .zip(&layout.jac_cols)
                .map(|(&r, &c)| (c, n + r)),
        );
        let (mut kkt, pos) = csc_pattern(n + m, n + m, &entries);
        for (i, &p) in pos[..n + m].iter().enumerate() {
            kkt.nzval[p] = if i < n { 1.0 } else { -1.0 };
        }
        let nnz = kkt.nnz();
        let opts = QDLDLSettingsBuilder::default()
            .regularize_enable(false)
            .build()
            .ok();
        let ldl = if n + m == 0 {
            None
        } else {
            QDLDLFactorisation::new(&kkt, opts).ok()
        };
        Self {
            n,
            m,
            diag_pos: pos[..n + m].to_vec(),
            jac_pos: pos[n + m..].to_vec(),
            kkt,
            ldl,
            all_idx: (0..nnz).collect(),
            valid: false,
            rhs: vec![0.0; n + m],
        }
    }

    /// Factors the projection matrix for the Jacobian values `jac`, the row set `in_set` and
    /// the pinned variables `pinned`. Returns false if the factorisation failed.
    pub fn factor(&mut self, layout: &QpLayout, jac: &[f64], in_set: &[bool], pinned: &[bool]) -> bool {
        self.valid = false;
        let Some(ldl) = self.ldl.as_mut() else {
            return false;
        };
        let (n, m) = (self.n, self.m);
        let jmax = jac.iter().fold(1.0f64, |a, v| a.max(v.abs()));
        let eps = 1e-10 * jmax * jmax;
        let v = &mut self.kkt.nzval;
        for i in 0..n {
            v[self.diag_pos[i]] = if pinned[i] { PIN } else { 1.0 };
        }
        for r in 0..m {
            v[self.diag_pos[n + r]] = if in_set[r] { -eps } else { -1.0 };
        }
        for &p in &self.jac_pos {
            v[p] = 0.0;
        }
        for (k, &p) in self.jac_pos.iter().enumerate() {
            if in_set[layout.jac_rows[k]] {
                v[p] += jac[k];
            }
        }
        ldl.update_values(&self.all_idx, &self.kkt.nzval);
        self.valid = ldl.refactor().is_ok() && ldl.D.iter().all(|d| d.is_finite() && *d != 0.0);
        self.valid
    }

    /// Correction `p` (written to `out`) with `J_S p = -resid_S`; rows outside the set are
    /// ignored. Returns false if no valid factorisation is available.
    pub fn correct(&mut self, resid: &[f64], in_set: &[bool], out: &mut [f64]) -> bool {
        if !self.valid {
            return false;
        }
        let Some(ldl) = self.ldl.as_mut() else {
            return false;
        };
        let n = self.n;
        self.rhs[..n].fill(0.0);
        for r in 0..self.m {
            self.rhs[n + r] = if in_set[r] { -resid[r] } else { 0.0 };
        }
        ldl.solve(&mut self.rhs);
        out.copy_from_slice(&self.rhs[..n]);
        out.iter().all(|v| v.is_finite())
    }
}
