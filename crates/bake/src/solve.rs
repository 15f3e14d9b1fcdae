//! One entry: pose the collocation NLP, run the SQP, and turn the outcome into a library entry
//! (solved or failed with its reason) plus the wall times that are printed, never stored.

use crate::batch::{BakedEntry, Finished};
use crate::spec::{SolverConfig, SpecEntry};
use library::{Entry, EntryStatus, IntervalSummary, SolveRecord, Trajectory};
use robot::Planar3;
use sqp::Nlp;
use std::time::{Duration, Instant};

/// docs/method.md §3: every defect and boundary residual at most this (max norm) for "solved".
pub const TOL_DEFECT: f64 = 1e-8;
/// docs/method.md §3: KKT stationarity residual at most this, relative to max(1, |grad J|_inf).
pub const TOL_KKT: f64 = 1e-6;

/// Whether `v <= tol`; false for NaN, so that an undefined residual never passes.
pub fn within(v: f64, tol: f64) -> bool {
    v <= tol
}

/// Wall times of one solve (printed in the tables, never stored in the library).
#[derive(Debug, Clone, Default)]
pub struct Timing {
    /// The whole entry: NLP set-up, SQP, post-processing.
    pub wall: Duration,
    /// Gradient, Jacobian and Hessian evaluations.
    pub derivatives: Duration,
    /// QP assembly and Clarabel solves.
    pub qp: Duration,
    /// Trial-point evaluations of the line search.
    pub line_search: Duration,
}

/// One solved (or failed) entry and its timing: a task-space [`Entry`] by default, or a
/// [`library::JointEntry`].
#[derive(Debug, Clone)]
pub struct Outcome<E = Entry> {
    /// The library entry.
    pub entry: E,
    /// Wall times.
    pub timing: Timing,
}

impl<E: BakedEntry> Outcome<E> {
    /// Whether the entry was solved.
    pub fn solved(&self) -> bool {
        *self.entry.status() == EntryStatus::Solved
    }

    /// What a [`crate::Progress`] sees of it.
    pub fn finished(&self) -> Finished<'_> {
        Finished {
            name: self.entry.name(),
            status: self.entry.status(),
            solve: self.entry.solve(),
            timing: &self.timing,
        }
    }
}

/// The stored status of an entry that `--max-time` stopped. `--resume` solves such entries
/// again: the limit depends on the machine, so the failure is not a result of the problem.
pub const STATUS_TIME_LIMIT: &str = "time limit reached";

/// The status of a solve, in words (stored in the library, so no wall time in it).
pub fn status_words(s: &sqp::SolveStatus, max_iter: usize) -> String {
    use sqp::SolveStatus as S;
    // Exhaustive on purpose: a new solver status must get words (and so a stored failure).
    match s {
        S::Converged => "converged".into(),
        S::MaxIterations => format!("iteration limit ({max_iter}) reached"),
        S::MaxTime => STATUS_TIME_LIMIT.into(),
        S::LineSearchFailed => "line search failed".into(),
        S::QpFailed => "QP subproblem failed".into(),
        S::LocallyInfeasible => "locally infeasible".into(),
        S::ConvexificationFailed => "Hessian convexification failed".into(),
        S::EvaluationFailed(e) => format!("evaluation failed ({e})"),
    }
}

/// The per-interval precomputation of the online stage (`deform::summarize_intervals`: sups of
/// the stored velocity and acceleration and an enclosure of q on each interval), kept in this
/// one function so that bake and check compute it the same way.
pub fn summarize_intervals(arm: &Planar3, traj: &Trajectory) -> Result<Vec<IntervalSummary>, String> {
    deform::summarize_intervals(arm, traj).map_err(|e| e.to_string())
}

/// Why a finished solve is not "solved" (docs/method.md §3), or `None` when it is: every status but
/// `Converged` is a failure with its words and the residuals reached, and a converged solve
/// still fails when a residual or the objective is past its tolerance or not finite (NaN never
/// passes [`within`]).
pub fn failure_reason(status: &sqp::SolveStatus, record: &SolveRecord) -> Option<String> {
    let (defect, kkt) = (record.max_defect, record.kkt_residual);
    if !status.is_converged() {
        Some(format!(
            "{} after {} SQP iterations (max defect {defect:.2e}, KKT {kkt:.2e})",
            record.status, record.sqp_iterations
        ))
    } else if !within(defect, TOL_DEFECT) {
        Some(format!(
            "converged, but the max defect {defect:.2e} exceeds {TOL_DEFECT:.0e}"
        ))
    } else if !within(kkt, TOL_KKT) {
        Some(format!(
            "converged, but the relative KKT residual {kkt:.2e} exceeds {TOL_KKT:.0e}"
        ))
    } else if !record.objective.is_finite() {
        Some(format!("converged, but the objective is {}", record.objective))
    } else {
        None
    }
}

/// A reason when any node value of a trajectory is NaN or infinite.
pub fn non_finite(t: &Trajectory) -> Option<String> {
    let rows = [&t.x, &t.xd, &t.xdd, &t.tau];
    let bad_time = t.t.iter().position(|v| !v.is_finite());
    let bad_row = rows
        .iter()
        .filter_map(|r| r.iter().position(|v| v.iter().any(|c| !c.is_finite())))
        .min();
    bad_time
        .into_iter()
        .chain(bad_row)
        .min()
        .map(|j| format!("the solution has a value that is not finite at node {j}"))
}

fn failed_entry(spec: &SpecEntry, reason: String, solve: SolveRecord) -> Entry {
    Entry {
        name: spec.name.clone(),
        problem: spec.problem.clone(),
        problem_hash: spec.hash,
        status: EntryStatus::Failed { reason },
        solve,
        trajectory: None,
        intervals: Vec::new(),
    }
}

fn empty_record(status: &str) -> SolveRecord {
    SolveRecord {
        status: status.into(),
        sqp_iterations: 0,
        qp_iterations: 0,
        objective: f64::NAN,
        max_defect: f64::NAN,
        kkt_residual: f64::NAN,
    }
}

/// Solves one spec entry on `arm`. Never panics on solver trouble: a panic inside the solver
/// becomes a failed entry with its message, so that one bad entry never stops a batch.
pub fn solve_entry(arm: &Planar3, spec: &SpecEntry, solver: &SolverConfig) -> Outcome {
    let t0 = Instant::now();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| solve_inner(arm, spec, solver)));
    let (entry, mut timing) = match result {
        Ok(r) => r,
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| panic.downcast_ref::<&str>().copied())
                .unwrap_or("unknown panic");
            let reason = format!("internal error: the solver panicked ({msg})");
            (
                failed_entry(spec, reason, empty_record("panicked")),
                Timing::default(),
            )
        }
    };
    timing.wall = t0.elapsed();
    Outcome { entry, timing }
}

fn solve_inner(arm: &Planar3, spec: &SpecEntry, solver: &SolverConfig) -> (Entry, Timing) {
    let nlp = match collocation::Collocation::new(arm.clone(), spec.problem.clone()) {
        Ok(n) => n,
        Err(e) => {
            return (
                failed_entry(spec, format!("invalid problem: {e}"), empty_record("not started")),
                Timing::default(),
            );
        }
    };
    let sol = match nlp.solve(solver.settings()) {
        Ok(s) => s,
        Err(e) => {
            return (
                failed_entry(
                    spec,
                    format!("solver refused the problem: {e}"),
                    empty_record("not started"),
                ),
                Timing::default(),
            );
        }
    };
    let st = &sol.sqp.stats;
    let timing = Timing {
        wall: Duration::ZERO,
        derivatives: st.times.derivatives,
        qp: st.times.qp,
        line_search: st.times.line_search,
    };
    // docs/method.md §3's relative KKT measure: the solver reports it absolute.
    let mut g = vec![0.0; nlp.n_vars()];
    let gscale = match nlp.gradient(&sol.sqp.x, &mut g) {
        Ok(()) => g.iter().fold(1.0f64, |m, v| m.max(v.abs())),
        Err(_) => f64::NAN,
    };
    let kkt = st.kkt_residual / gscale;
    let defect = sol
        .residuals
        .as_ref()
        .map_or(st.constraint_violation, |r| r.max_equality());
    let record = SolveRecord {
        status: status_words(&st.status, solver.max_iter),
        sqp_iterations: st.iterations as u32,
        qp_iterations: st.qp_iterations as u32,
        objective: st.objective,
        max_defect: defect,
        kkt_residual: kkt,
    };
    if let Some(reason) = failure_reason(&st.status, &record) {
        return (failed_entry(spec, reason, record), timing);
    }
    let Some(traj) = sol.trajectory else {
        return (
            failed_entry(spec, "the solution cannot be evaluated".into(), record),
            timing,
        );
    };
    if let Some(reason) = non_finite(&traj) {
        return (failed_entry(spec, reason, record), timing);
    }
    let intervals = match summarize_intervals(arm, &traj) {
        Ok(s) => s,
        Err(e) => {
            return (
                failed_entry(spec, format!("interval summary failed: {e}"), record),
                timing,
            );
        }
    };
    let entry = Entry {
        name: spec.name.clone(),
        problem: spec.problem.clone(),
        problem_hash: spec.hash,
        status: EntryStatus::Solved,
        solve: record,
        trajectory: Some(traj),
        intervals,
    };
    (entry, timing)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sqp::SolveStatus as S;

    fn record(status: &S, defect: f64, kkt: f64, objective: f64) -> SolveRecord {
        SolveRecord {
            status: status_words(status, 7),
            sqp_iterations: 3,
            qp_iterations: 30,
            objective,
            max_defect: defect,
            kkt_residual: kkt,
        }
    }

    #[test]
    fn every_status_but_converged_is_a_failure_with_its_words() {
        let eval = sqp::EvalError::NonFinite("the dynamics");
        let cases: Vec<(S, &str)> = vec![
            (S::MaxIterations, "iteration limit (7) reached"),
            (S::MaxTime, STATUS_TIME_LIMIT),
            (S::LineSearchFailed, "line search failed"),
            (S::QpFailed, "QP subproblem failed"),
            (S::LocallyInfeasible, "locally infeasible"),
            (S::ConvexificationFailed, "Hessian convexification failed"),
            (S::EvaluationFailed(eval), "evaluation failed"),
        ];
        for (st, words) in cases {
            // even with perfect residuals
            let reason = failure_reason(&st, &record(&st, 0.0, 0.0, 1.0)).expect("a failure");
            assert!(reason.starts_with(words), "{st:?}: {reason}");
            assert!(reason.contains("after 3 SQP iterations"), "{reason}");
        }
        assert_eq!(
            failure_reason(&S::Converged, &record(&S::Converged, 1e-10, 1e-8, 2.0)),
            None
        );
    }

    #[test]
    fn nan_and_infinity_never_pass_as_solved() {
        let c = S::Converged;
        for (d, k, j) in [
            (f64::NAN, 0.0, 1.0),
            (0.0, f64::NAN, 1.0),
            (0.0, 0.0, f64::NAN),
            (f64::INFINITY, 0.0, 1.0),
            (0.0, 0.0, f64::NEG_INFINITY),
        ] {
            let reason = failure_reason(&c, &record(&c, d, k, j));
            assert!(
                reason.is_some_and(|r| r.starts_with("converged, but")),
                "{d} {k} {j}"
            );
        }
        let mut t = Trajectory {
            t: vec![0.0, 0.5, 1.0],
            x: vec![[0.0; 3]; 3],
            xd: vec![[0.0; 3]; 3],
            xdd: vec![[0.0; 3]; 3],
            tau: vec![[0.0; 3]; 3],
        };
        assert_eq!(non_finite(&t), None);
        t.tau[2][1] = f64::NAN;
        t.xd[1][0] = f64::INFINITY;
        assert_eq!(
            non_finite(&t).as_deref(),
            Some("the solution has a value that is not finite at node 1")
        );
        t.t[0] = f64::NAN;
        assert!(non_finite(&t).unwrap().ends_with("node 0"));
    }
}
