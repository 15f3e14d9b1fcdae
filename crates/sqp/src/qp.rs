//! The QP subproblem: its fixed sparse layout, data buffers and the reusable Clarabel solvers.
//!
//! Clarabel solves `min 1/2 y'Py + q'y  s.t.  A y + s = b,  s in K`. The SQP step `d` is posed as
//!
//! ```text
//! rows (A y + s = b)                               cone
//! -J_E d            (+ p - n)    + s = c_E          Zero        (linearised equalities)
//! -d_i                           + s = x_i - lb_i   Zero        (fixed variables, lb = ub)
//! -J_I d            (- t)        + s = c_I          Nonneg      (linearised inequalities)
//! -d_i                           + s = x_i - lb_i   Nonneg      (finite lower bounds)
//! +d_i                           + s = ub_i - x_i   Nonneg      (finite upper bounds)
//! (-p, -n, -t                    + s = 0)           Nonneg      (elastic slacks >= 0)
//! ```
//!
//! The bracketed parts exist only in the elastic (Sl1QP) form, whose objective adds
//! `rho * 1'(p + n + t)`. Slack columns come after `d` and slack rows after all others, so the
//! plain form is exactly the leading block of the elastic one: the first `n` columns of both
//! `A` have identical CSC entries and `P` has no entries in slack columns. One value buffer
//! therefore serves both forms (the plain form uses prefixes).
//!
//! With this sign choice Clarabel's duals `z` are the SQP multipliers directly:
//! `g + H d = J^T z_rows + nu` with `nu = z_fixed + z_lower - z_upper`.

use crate::settings::SqpSettings;
use crate::sparse::csc_pattern;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// Which of the two QP shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum QpForm {
    Plain = 0,
    Elastic = 1,
}

/// Fixed sparsity layout of the QP, derived once from the NLP's structure and bound pattern.
pub(crate) struct QpLayout {
    pub n: usize,
    pub m_eq: usize,
    pub m_ineq: usize,
    /// Variables with `lb == ub`.
    pub fixed: Vec<usize>,
    /// Variables with a finite lower bound (not fixed).
    pub lower: Vec<usize>,
    /// Variables with a finite upper bound (not fixed).
    pub upper: Vec<usize>,
    pub row_ineq0: usize,
    pub row_lower0: usize,
    pub row_upper0: usize,
    pub m_plain: usize,
    pub m_elastic: usize,
    pub n_elastic: usize,
    /// Templates (pattern + scratch values) handed to Clarabel when a solver is built.
    pub p_elastic: CscMatrix<f64>,
    pub p_plain: CscMatrix<f64>,
    pub a_elastic: CscMatrix<f64>,
    pub a_plain: CscMatrix<f64>,
    /// Slot in `P.nzval` of each Hessian structure entry (`None`: touches a fixed variable).
    pub hess_pos: Vec<Option<usize>>,
    /// Slot in `P.nzval` of each diagonal entry `(i, i)`, `i < n`.
    pub diag_pos: Vec<usize>,
    /// `lb == ub` per variable.
    pub is_fixed: Vec<bool>,
    /// Jacobian entries by constraint row: `jac_row_k[jac_row_ptr[i]..jac_row_ptr[i + 1]]`.
    pub jac_row_ptr: Vec<usize>,
    /// See `jac_row_ptr`.
    pub jac_row_k: Vec<usize>,
    /// Whether row `i`'s `J_i^T J_i` is in the pattern of `P`.
    pub row_augmentable: Vec<bool>,
    /// `aug_pairs[aug_ptr[i]..aug_ptr[i + 1]]`: `(P slot, k1, k2)` products of row `i`.
    pub aug_ptr: Vec<usize>,
    /// See `aug_ptr`.
    pub aug_pairs: Vec<(usize, usize, usize)>,
    /// Slot in `A.nzval` of each Jacobian structure entry (same in both forms).
    pub jac_pos: Vec<usize>,
    /// `A.nzval` (elastic) with the constant +-1 entries filled and Jacobian slots zero.
    pub a_const: Vec<f64>,
    /// Jacobian structure, kept for `J d` products and `J^T lambda`.
    pub jac_rows: Vec<usize>,
    /// See `jac_rows`.
    pub jac_cols: Vec<usize>,
}

impl QpLayout {
    /// `jac`/`hess` must already be range-checked.
    pub fn new(
        (n, m_eq, m_ineq): (usize, usize, usize),
        lb: &[f64],
        ub: &[f64],
        jac: &[(usize, usize)],
        hess: &[(usize, usize)],
        aug_max_row_nnz: usize,
    ) -> Self {
        let (mut fixed, mut lower, mut upper) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..n {
            if lb[i] == ub[i] {
                fixed.push(i);
            } else {
                if lb[i].is_finite() {
                    lower.push(i);
                }
                if ub[i].is_finite() {
                    upper.push(i);
                }
            }
        }
        let n_zero = m_eq + fixed.len();
        let row_ineq0 = n_zero;
        let row_lower0 = row_ineq0 + m_ineq;
        let row_upper0 = row_lower0 + lower.len();
        let m_plain = row_upper0 + upper.len();
        let n_slack = 2 * m_eq + m_ineq;
        let m_elastic = m_plain + n_slack;
        let n_elastic = n + n_slack;

        let mut is_fixed = vec![false; n];
        for &i in &fixed {
            is_fixed[i] = true;
        }

        // Jacobian by rows (entry indices), for row norms, J^T c and J^T J.
        let m = m_eq + m_ineq;
        let mut jac_row_ptr = vec![0usize; m + 1];
        for &(r, _) in jac {
            jac_row_ptr[r + 1] += 1;
        }
        for i in 0..m {
            jac_row_ptr[i + 1] += jac_row_ptr[i];
        }
        let mut fill = jac_row_ptr.clone();
        let mut jac_row_k = vec![0usize; jac.len()];
        for (k, &(r, _)) in jac.iter().enumerate() {
            jac_row_k[fill[r]] = k;
            fill[r] += 1;
        }
        // Rows whose J_i^T J_i may be added to P: not too dense (fill-in), not only in fixed
        // columns (their steps are zero anyway).
        let row_augmentable: Vec<bool> = (0..m)
            .map(|i| {
                let ks = &jac_row_k[jac_row_ptr[i]..jac_row_ptr[i + 1]];
                ks.len() <= aug_max_row_nnz && ks.iter().any(|&k| !is_fixed[jac[k].1])
            })
            .collect();

        // P: Hessian entries (upper triangle; a lower-triangle entry is mirrored), every
        // diagonal (the shift needs it) and the pattern of J_i^T J_i of augmentable rows.
        let mut p_entries: Vec<(usize, usize)> = hess.iter().map(|&(r, c)| (r.min(c), r.max(c))).collect();
        p_entries.extend((0..n).map(|i| (i, i)));
        let mut pair_src: Vec<(usize, usize)> = Vec::new();
        let mut aug_ptr = vec![0usize; m + 1];
        for i in 0..m {
            if row_augmentable[i] {
                let ks = &jac_row_k[jac_row_ptr[i]..jac_row_ptr[i + 1]];
                for &k1 in ks {
                    for &k2 in ks {
                        let (c1, c2) = (jac[k1].1, jac[k2].1);
                        if c1 <= c2 && !is_fixed[c1] && !is_fixed[c2] {
                            p_entries.push((c1, c2));
                            pair_src.push((k1, k2));
                        }
                    }
                }
            }
            aug_ptr[i + 1] = pair_src.len();
        }
        let (p_elastic, p_pos) = csc_pattern(n_elastic, n_elastic, &p_entries);
        let nh = hess.len();
        // Hessian entries touching a fixed variable are dropped: its step is zero, so they
        // cannot change the QP, but they could make P indefinite.
        let hess_pos: Vec<Option<usize>> = (0..nh)
            .map(|k| {
                let (r, c) = hess[k];
                (!is_fixed[r] && !is_fixed[c]).then_some(p_pos[k])
            })
            .collect();
        let diag_pos = p_pos[nh..nh + n].to_vec();
        let aug_pairs: Vec<(usize, usize, usize)> = pair_src
            .iter()
            .enumerate()
            .map(|(t, &(k1, k2))| (p_pos[nh + n + t], k1, k2))
            .collect();
        let p_plain = CscMatrix::new(
            n,
            n,
            p_elastic.colptr[..=n].to_vec(),
            p_elastic.rowval.clone(),
            p_elastic.nzval.clone(),
        );

        // A: Jacobian rows remapped, then the constant entries.
        let jac_row_map = |r: usize| if r < m_eq { r } else { row_ineq0 + (r - m_eq) };
        let mut a_entries: Vec<(usize, usize)> = jac.iter().map(|&(r, c)| (jac_row_map(r), c)).collect();
        let mut a_const_entries: Vec<((usize, usize), f64)> = Vec::new();
        for (k, &i) in fixed.iter().enumerate() {
            a_const_entries.push(((m_eq + k, i), -1.0));
        }
        for (k, &i) in lower.iter().enumerate() {
            a_const_entries.push(((row_lower0 + k, i), -1.0));
        }
        for (k, &i) in upper.iter().enumerate() {
            a_const_entries.push(((row_upper0 + k, i), 1.0));
        }
        for i in 0..m_eq {
            a_const_entries.push(((i, n + i), 1.0)); // p
            a_const_entries.push(((i, n + m_eq + i), -1.0)); // n
        }
        for j in 0..m_ineq {
            a_const_entries.push(((row_ineq0 + j, n + 2 * m_eq + j), -1.0)); // t
        }
        for k in 0..n_slack {
            a_const_entries.push(((m_plain + k, n + k), -1.0)); // slack >= 0
        }
        a_entries.extend(a_const_entries.iter().map(|&(rc, _)| rc));
        let (a_elastic, a_pos) = csc_pattern(m_elastic, n_elastic, &a_entries);
        let jac_pos = a_pos[..jac.len()].to_vec();
        let mut a_const = vec![0.0; a_elastic.nnz()];
        for (k, &(_, v)) in a_const_entries.iter().enumerate() {
            a_const[a_pos[jac.len() + k]] = v;
        }
        let nnz_plain = a_elastic.colptr[n];
        let a_plain = CscMatrix::new(
            m_plain,
            n,
            a_elastic.colptr[..=n].to_vec(),
            a_elastic.rowval[..nnz_plain].to_vec(),
            vec![0.0; nnz_plain],
        );
        let (jac_rows, jac_cols) = jac.iter().copied().unzip();

        Self {
            n,
            m_eq,
            m_ineq,
            fixed,
            lower,
            upper,
            row_ineq0,
            row_lower0,
            row_upper0,
            m_plain,
            m_elastic,
            n_elastic,
            p_elastic,
            p_plain,
            a_elastic,
            a_plain,
            hess_pos,
            diag_pos,
            is_fixed,
            jac_row_ptr,
            jac_row_k,
            row_augmentable,
            aug_ptr,
            aug_pairs,
            jac_pos,
            a_const,
            jac_rows,
            jac_cols,
        }
    }

    /// Number of zero-cone rows (equalities and fixed variables), the same in both forms.
    pub fn n_zero_rows(&self) -> usize {
        self.m_eq + self.fixed.len()
    }

    fn cones(&self, form: QpForm) -> Vec<SupportedConeT<f64>> {
        let m = match form {
            QpForm::Plain => self.m_plain,
            QpForm::Elastic => self.m_elastic,
        };
        let nz = self.n_zero_rows();
        let mut cones = Vec::with_capacity(2);
        if nz > 0 {
            cones.push(SupportedConeT::ZeroConeT(nz));
        }
        if m > nz {
            cones.push(SupportedConeT::NonnegativeConeT(m - nz));
        }
        cones
    }
}

/// QP data buffers (elastic size; the plain form uses prefixes copied into `*_plain`).
pub(crate) struct QpData {
    pub p: Vec<f64>,
    pub a: Vec<f64>,
    pub q: Vec<f64>,
    pub b: Vec<f64>,
    a_plain: Vec<f64>,
    q_plain: Vec<f64>,
    b_plain: Vec<f64>,
}

impl QpData {
    pub fn new(layout: &QpLayout) -> Self {
        Self {
            p: vec![0.0; layout.p_elastic.nnz()],
            a: layout.a_const.clone(),
            q: vec![0.0; layout.n_elastic],
            b: vec![0.0; layout.m_elastic],
            a_plain: vec![0.0; layout.a_plain.nnz()],
            q_plain: vec![0.0; layout.n],
            b_plain: vec![0.0; layout.m_plain],
        }
    }
}

/// Outcome of one Clarabel solve, already classified for the SQP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum QpStatus {
    Solved,
    Infeasible,
    Failed,
}

/// Per-solve Clarabel limits.
#[derive(Debug, Clone, Copy)]
pub(crate) struct QpRun {
    /// Gap and feasibility tolerance of this QP.
    pub tol: f64,
    /// Remaining wall time of the SQP solve (seconds), if limited.
    pub time_left: Option<f64>,
}

/// The two lazily built Clarabel solvers and their bookkeeping.
pub(crate) struct QpSolvers {
    plain: Option<DefaultSolver<f64>>,
    elastic: Option<DefaultSolver<f64>>,
    ever_built: [bool; 2],
    pub builds: usize,
    pub rebuilds: usize,
}

impl QpSolvers {
    pub fn new() -> Self {
        Self {
            plain: None,
            elastic: None,
            ever_built: [false; 2],
            builds: 0,
            rebuilds: 0,
        }
    }

    /// Drops both solvers (e.g. when the settings changed); the next solve rebuilds.
    pub fn clear(&mut self) {
        self.plain = None;
        self.elastic = None;
        self.ever_built = [false; 2];
    }

    /// Drops one solver so the next solve rebuilds it with fresh equilibration.
    pub fn invalidate(&mut self, form: QpForm) {
        match form {
            QpForm::Plain => self.plain = None,
            QpForm::Elastic => self.elastic = None,
        }
    }

    pub fn solution(&self, form: QpForm) -> Option<&clarabel::solver::DefaultSolution<f64>> {
        match form {
            QpForm::Plain => self.plain.as_ref().map(|s| &s.solution),
            QpForm::Elastic => self.elastic.as_ref().map(|s| &s.solution),
        }
    }

    /// Loads the current data of `form` into its solver (in place if possible, else by
    /// building one) and solves. Only `q` and `b` are reloaded when `qb_only` (second-order
    /// corrections).
    /// Returns the classified status and the number of Clarabel iterations (of both attempts
    /// if a failed solve was retried with iterative refinement).
    pub fn solve(
        &mut self,
        form: QpForm,
        layout: &mut QpLayout,
        data: &mut QpData,
        settings: &SqpSettings,
        qb_only: bool,
        run: QpRun,
    ) -> (QpStatus, usize) {
        let QpRun { tol, time_left } = run;
        let n = layout.n;
        if form == QpForm::Plain {
            data.a_plain.copy_from_slice(&data.a[..layout.a_plain.nnz()]);
            data.q_plain.copy_from_slice(&data.q[..n]);
            data.b_plain.copy_from_slice(&data.b[..layout.m_plain]);
        }
        let (slot, a, q, b) = match form {
            QpForm::Plain => (&mut self.plain, &data.a_plain, &data.q_plain, &data.b_plain),
            QpForm::Elastic => (&mut self.elastic, &data.a, &data.q, &data.b),
        };

        if let Some(solver) = slot.as_mut() {
            let updated = if qb_only {
                solver.update_q(q).is_ok() && solver.update_b(b).is_ok()
            } else {
                solver.update_P(&data.p).is_ok()
                    && solver.update_A(a).is_ok()
                    && solver.update_q(q).is_ok()
                    && solver.update_b(b).is_ok()
            };
            if !updated {
                // Refused in-place update: fall back to a fresh solver (counted below).
                *slot = None;
            }
        }
        if slot.is_none() {
            let idx = form as usize;
            if self.ever_built[idx] {
                self.rebuilds += 1;
            } else {
                self.builds += 1;
                self.ever_built[idx] = true;
            }
            let (p_t, a_t) = match form {
                QpForm::Plain => (&mut layout.p_plain, &mut layout.a_plain),
                QpForm::Elastic => (&mut layout.p_elastic, &mut layout.a_elastic),
            };
            p_t.nzval.copy_from_slice(&data.p);
            a_t.nzval.copy_from_slice(a);
            let cones = layout.cones(form);
            let (p_t, a_t) = match form {
                QpForm::Plain => (&layout.p_plain, &layout.a_plain),
                QpForm::Elastic => (&layout.p_elastic, &layout.a_elastic),
            };
            match DefaultSolver::new(p_t, q, a_t, b, &cones, clarabel_settings(settings)) {
                Ok(s) => *slot = Some(s),
                Err(_) => return (QpStatus::Failed, 0),
            }
        }
        let solver = slot.as_mut().expect("solver was just built");
        let limit = time_left.map_or(f64::INFINITY, |t| t.max(1e-3));
        let cur = solver.settings();
        if cur.time_limit != limit || cur.tol_feas != tol {
            // Keep a QP from overrunning the solve's wall-clock limit; this QP's tolerance.
            let mut st = cur.clone();
            st.time_limit = limit;
            st.tol_feas = tol;
            st.tol_gap_abs = tol;
            st.tol_gap_rel = tol;
            let _ = solver.update_settings(st);
        }
        solver.solve();
        let mut status = classify(&solver.solution);
        let mut iterations = solver.solution.iterations as usize;
        if status != QpStatus::Solved && !settings.qp_refine {
            // Without iterative refinement the search directions carry the static
            // regularisation's error, which badly scaled QPs (elastic ones with a huge penalty)
            // do not survive: retry this one with refinement before reporting failure.
            let mut st = solver.settings().clone();
            st.iterative_refinement_enable = true;
            if solver.update_settings(st.clone()).is_ok() {
                solver.solve();
                status = classify(&solver.solution);
                iterations += solver.solution.iterations as usize;
                st.iterative_refinement_enable = false;
                let _ = solver.update_settings(st);
            }
        }
        (status, iterations)
    }
}

/// Classifies a Clarabel result for the SQP (a solution with non-finite entries has failed).
fn classify(sol: &clarabel::solver::DefaultSolution<f64>) -> QpStatus {
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            if sol.x.iter().all(|v| v.is_finite()) && sol.z.iter().all(|v| v.is_finite()) {
                QpStatus::Solved
            } else {
                QpStatus::Failed
            }
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => QpStatus::Infeasible,
        _ => QpStatus::Failed,
    }
}

/// Clarabel settings for SQP subproblems: silent, no presolve and no zero dropping (both would
/// forbid in-place data updates), tight tolerances, iterative refinement only if `qp_refine`
/// (to `qp_refine_tol`), the step fraction `qp_max_step_fraction`.
pub(crate) fn clarabel_settings(s: &SqpSettings) -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .max_iter(s.qp_max_iter)
        .tol_gap_abs(s.qp_tol)
        .tol_gap_rel(s.qp_tol)
        .tol_feas(s.qp_tol)
        .equilibrate_enable(s.qp_equilibrate)
        .iterative_refinement_reltol(s.qp_refine_tol)
        .iterative_refinement_abstol(s.qp_refine_tol)
        .iterative_refinement_enable(s.qp_refine)
        .max_step_fraction(s.qp_max_step_fraction)
        .build()
        .expect("valid Clarabel settings")
}
