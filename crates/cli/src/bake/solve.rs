//! One entry: pose the collocation NLP, run the SQP, and turn the outcome into a library entry
//! (solved or failed with its reason) plus the wall times that are printed, never stored.

use super::spec::{SolverConfig, SpecEntry};
use library::{Entry, EntryStatus, IntervalSummary, Problem, SolveRecord, Trajectory};
use robot::Planar3;
use sqp::Nlp;
use std::time::{Duration, Instant};

/// SPEC §3: every defect and boundary residual at most this (max norm) for "solved".
pub const TOL_DEFECT: f64 = 1e-8;
/// SPEC §3: KKT stationarity residual at most this, relative to max(1, |grad J|_inf).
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

/// One solved (or failed) entry and its timing.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The library entry.
    pub entry: Entry,
    /// Wall times.
    pub timing: Timing,
}

impl Outcome {
    /// Whether the entry was solved.
    pub fn solved(&self) -> bool {
        self.entry.status == EntryStatus::Solved
    }
}

fn to_ocp(p: &Problem) -> collocation::OcpProblem {
    collocation::OcpProblem {
        start: p.start,
        end: p.end,
        tf: p.tf,
        cost: match p.cost {
            library::CostKind::EffortAboveGravity => collocation::CostKind::EffortAboveGravity,
            library::CostKind::Effort => collocation::CostKind::Effort,
        },
        intervals: p.intervals,
        time_weight: p.time_weight,
    }
}

/// The status of a solve, in words (stored in the library, so no wall time in it).
fn status_words(s: &sqp::SolveStatus, max_iter: usize) -> String {
    use sqp::SolveStatus as S;
    match s {
        S::Converged => "converged".into(),
        S::MaxIterations => format!("iteration limit ({max_iter}) reached"),
        S::MaxTime => "time limit reached".into(),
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
    let nlp = match collocation::Collocation::new(arm.clone(), to_ocp(&spec.problem)) {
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
    // SPEC's relative KKT measure: the solver reports it absolute.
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
    let reason = if !st.status.is_converged() {
        Some(format!(
            "{} after {} SQP iterations (max defect {:.2e}, KKT {:.2e})",
            record.status, record.sqp_iterations, defect, kkt
        ))
    } else if !within(defect, TOL_DEFECT) {
        Some(format!(
            "converged, but the max defect {defect:.2e} exceeds {TOL_DEFECT:.0e}"
        ))
    } else if !within(kkt, TOL_KKT) {
        Some(format!(
            "converged, but the relative KKT residual {kkt:.2e} exceeds {TOL_KKT:.0e}"
        ))
    } else {
        None
    };
    if let Some(reason) = reason {
        return (failed_entry(spec, reason, record), timing);
    }
    let Some(t) = sol.trajectory else {
        return (
            failed_entry(spec, "the solution cannot be evaluated".into(), record),
            timing,
        );
    };
    let traj = Trajectory {
        t: t.t,
        x: t.x,
        xd: t.xd,
        xdd: t.xdd,
        tau: t.tau,
    };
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
