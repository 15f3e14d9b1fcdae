//! One entry: pose the collocation NLP, run the SQP, and turn the outcome into a library entry
//! (solved or failed with its reason) plus the wall times that are printed, never stored.
//!
//! The multi-start (issue 18): [`solve_entry`] solves from docs/method.md §3's guess;
//! [`solve_warm`] from a neighbour's solution ([`warm_guess`]: time-scaled and shifted onto the
//! entry's boundary states); [`best_of`] keeps the lowest objective among the starts that are
//! solved and not saddles, ties (within [`TIE_REL`]) to the earlier start, and records every
//! start in the entry's [`Optimality`].

use crate::batch::{BakedEntry, Finished};
use crate::spec::{SolverConfig, SpecEntry};
use library::{
    Entry, EntryStatus, IntervalSummary, OcpProblem, Optimality, SecondOrder, SolveRecord, Start,
    StartRecord, Trajectory,
};
use robot::Planar3;
use sqp::{Nlp, SecondOrderVerdict};
use std::time::{Duration, Instant};

/// docs/method.md §3: every defect and boundary residual at most this (max norm) for "solved".
pub const TOL_DEFECT: f64 = 1e-8;
/// docs/method.md §3: KKT stationarity residual at most this, relative to max(1, |grad J|_inf).
pub const TOL_KKT: f64 = 1e-6;

/// Objectives of two starts within this relative difference count as equal: the earlier
/// start (in the spec's fixed order) is kept. Far below the 1e-6 that `check --optimality`
/// and the IPOPT comparison tolerate, and far above the rounding of one solve.
pub const TIE_REL: f64 = 1e-9;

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

/// Why a converged point is no solution when the second-order check shows a saddle (a
/// direction of negative curvature in the null space of the active constraints), else `None`.
/// An inconclusive check is no refusal: the point is a KKT point that is not shown to be a
/// saddle, and `ocp-bake info` shows the verdict.
pub fn saddle_reason(check: Option<&sqp::SecondOrderCheck>) -> Option<String> {
    let c = check?;
    (c.verdict == SecondOrderVerdict::Saddle).then(|| {
        format!(
            "converged to a saddle point, not a minimum (second-order check: curvature {:.2e} h_max along a direction the active constraints allow)",
            c.curvature_rel
        )
    })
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

/// The stored form of the solver's second-order verdict.
pub fn second_order_of(check: Option<&sqp::SecondOrderCheck>) -> SecondOrder {
    match check.map(|c| c.verdict) {
        None => SecondOrder::NotChecked,
        Some(SecondOrderVerdict::LocalMinimum) => SecondOrder::LocalMinimum,
        Some(SecondOrderVerdict::Saddle) => SecondOrder::Saddle,
        Some(SecondOrderVerdict::Inconclusive) => SecondOrder::Inconclusive,
    }
}

/// The optimality record of one solve from `start`.
fn single_start(
    start: Start,
    status: &EntryStatus,
    record: &SolveRecord,
    second_order: SecondOrder,
) -> Optimality {
    let solved = *status == EntryStatus::Solved;
    Optimality {
        second_order,
        starts: vec![StartRecord {
            start,
            solved,
            objective: record.objective,
            sqp_iterations: record.sqp_iterations,
            second_order,
        }],
        winner: solved.then_some(0),
    }
}

fn failed_from(spec: &SpecEntry, reason: String, solve: SolveRecord, start: Start, so: SecondOrder) -> Entry {
    let status = EntryStatus::Failed { reason };
    let optimality = single_start(start, &status, &solve, so);
    Entry {
        name: spec.name.clone(),
        problem: spec.problem.clone(),
        problem_hash: spec.hash,
        status,
        solve,
        trajectory: None,
        intervals: Vec::new(),
        optimality,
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

/// Where one solve of the multi-start begins.
#[derive(Debug, Clone, Copy)]
pub enum Guess<'a> {
    /// docs/method.md §3's initial guess.
    Spec,
    /// Another entry's solution (a grid neighbour's), with its problem, adapted by
    /// [`warm_guess`]; `start` is what the entry records.
    Warm {
        /// The recorded start.
        start: Start,
        /// The neighbour's problem.
        problem: &'a OcpProblem,
        /// Its solution.
        trajectory: &'a Trajectory,
    },
}

/// A start for `nlp` from another problem's solution (same N): node positions kept, node
/// velocities scaled by tf_from / tf (the same path in the normalised time s = t / tf),
/// torques kept, then the states shifted by the linear blend (1 - s) (start - start') +
/// s (end - end') so that the guess meets this problem's boundary states; a free tf starts at
/// the problem's tf. `None` when the node counts differ.
pub fn warm_guess(nlp: &collocation::Collocation, from: &OcpProblem, traj: &Trajectory) -> Option<Vec<f64>> {
    use collocation::Collocation as C;
    let p = nlp.problem();
    let n = p.intervals;
    if traj.t.len() != n + 1 || traj.x.len() != n + 1 || traj.xd.len() != n + 1 || traj.tau.len() != n + 1 {
        return None;
    }
    let tf_from = traj.t[n];
    let scale = if tf_from.is_finite() && tf_from > 0.0 {
        tf_from / p.tf
    } else {
        from.tf / p.tf
    };
    let state = |j: usize| -> [f64; 6] {
        let (x, v) = (traj.x[j], traj.xd[j]);
        [x[0], x[1], x[2], v[0] * scale, v[1] * scale, v[2] * scale]
    };
    let (s0, s1) = (state(0), state(n));
    let mut z = nlp.initial_guess();
    for j in 0..=n {
        let s = j as f64 / n as f64;
        let sj = state(j);
        for i in 0..6 {
            z[C::var(j, i)] = sj[i] + (1.0 - s) * (p.start[i] - s0[i]) + s * (p.end[i] - s1[i]);
        }
        for i in 0..3 {
            z[C::var(j, 6 + i)] = traj.tau[j][i];
        }
    }
    z.iter().all(|v| v.is_finite()).then_some(z)
}

/// Solves one spec entry on `arm` from docs/method.md §3's guess. Never panics on solver
/// trouble: a panic inside the solver becomes a failed entry with its message, so that one
/// bad entry never stops a batch.
pub fn solve_entry(arm: &Planar3, spec: &SpecEntry, solver: &SolverConfig) -> Outcome {
    solve_guess(arm, spec, solver, Guess::Spec)
}

/// Solves one spec entry from a neighbour's solution `trajectory` of `problem` (see
/// [`warm_guess`]), recording `start`; like [`solve_entry`] otherwise.
pub fn solve_warm(
    arm: &Planar3,
    spec: &SpecEntry,
    solver: &SolverConfig,
    start: Start,
    problem: &OcpProblem,
    trajectory: &Trajectory,
) -> Outcome {
    solve_guess(
        arm,
        spec,
        solver,
        Guess::Warm {
            start,
            problem,
            trajectory,
        },
    )
}

/// The multi-start's choice: among `first` (the solve from docs/method.md §3's guess, or in the
/// second round the first round's result) and the `warm` solves (in the spec's order of the
/// neighbours), the solved one with the lowest
/// objective, a later start replacing the best only when lower by more than [`TIE_REL`]
/// (relative); every start is recorded in the entry's [`Optimality`]. When none is solved,
/// `first`'s failure is stored. Timings add up.
pub fn best_of(first: Outcome, warm: Vec<Outcome>) -> Outcome {
    let mut all = Vec::with_capacity(1 + warm.len());
    all.push(first);
    all.extend(warm);
    let starts: Vec<StartRecord> = all
        .iter()
        .flat_map(|o| o.entry.optimality.starts.iter().cloned())
        .collect();
    let objectives: Vec<Option<f64>> = all
        .iter()
        .map(|o| o.solved().then_some(o.entry.solve.objective))
        .collect();
    let best = lowest_objective(&objectives);
    let mut timing = Timing::default();
    for o in &all {
        timing.wall += o.timing.wall;
        timing.derivatives += o.timing.derivatives;
        timing.qp += o.timing.qp;
        timing.line_search += o.timing.line_search;
    }
    let pick = best.unwrap_or(0);
    // `first` may itself be a multi-start (the second round's): the winner's index in `starts`
    // is past the starts of the outcomes before it, at that outcome's own winner.
    let offset: usize = all[..pick].iter().map(|o| o.entry.optimality.starts.len()).sum();
    let inner = all[pick].entry.optimality.winner.unwrap_or(0) as usize;
    let mut entry = all.swap_remove(pick).entry;
    entry.optimality = Optimality {
        second_order: entry.optimality.second_order,
        starts,
        winner: best.map(|_| (offset + inner) as u32),
    };
    Outcome { entry, timing }
}

/// The multi-start's rule: the index of the lowest objective among the candidates (`None`:
/// not a candidate, i.e. not solved or a saddle), a later one replacing the best only when
/// lower by more than [`TIE_REL`] relative (of max(|J_best|, 1)); `None` when there is no
/// candidate. Deterministic for a fixed order of the starts.
pub fn lowest_objective(objectives: &[Option<f64>]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (k, j) in objectives.iter().enumerate() {
        let Some(j) = *j else { continue };
        if !j.is_finite() {
            continue;
        }
        match best {
            Some((_, jb)) if j >= jb - TIE_REL * jb.abs().max(1.0) => {}
            _ => best = Some((k, j)),
        }
    }
    best.map(|(k, _)| k)
}

/// Why a finished solve is not stored as solved: [`failure_reason`] (status, residuals,
/// objective), then [`saddle_reason`] (the second-order check found a saddle). `None`: solved.
pub fn solve_failure(
    status: &sqp::SolveStatus,
    record: &SolveRecord,
    second_order: Option<&sqp::SecondOrderCheck>,
) -> Option<String> {
    failure_reason(status, record).or_else(|| saddle_reason(second_order))
}

fn solve_guess(arm: &Planar3, spec: &SpecEntry, solver: &SolverConfig, guess: Guess<'_>) -> Outcome {
    let t0 = Instant::now();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        solve_inner(arm, spec, solver, guess)
    }));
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
                failed_from(
                    spec,
                    reason,
                    empty_record("panicked"),
                    start_of(&guess),
                    SecondOrder::NotChecked,
                ),
                Timing::default(),
            )
        }
    };
    timing.wall = t0.elapsed();
    Outcome { entry, timing }
}

fn start_of(guess: &Guess<'_>) -> Start {
    match guess {
        Guess::Spec => Start::Spec,
        Guess::Warm { start, .. } => *start,
    }
}

fn solve_inner(arm: &Planar3, spec: &SpecEntry, solver: &SolverConfig, guess: Guess<'_>) -> (Entry, Timing) {
    let start = start_of(&guess);
    let not_started = |reason: String| {
        (
            failed_from(
                spec,
                reason,
                empty_record("not started"),
                start,
                SecondOrder::NotChecked,
            ),
            Timing::default(),
        )
    };
    let nlp = match collocation::Collocation::new(arm.clone(), spec.problem.clone()) {
        Ok(n) => n,
        Err(e) => return not_started(format!("invalid problem: {e}")),
    };
    let x0 = match guess {
        Guess::Spec => nlp.initial_guess(),
        Guess::Warm {
            problem, trajectory, ..
        } => match warm_guess(&nlp, problem, trajectory) {
            Some(z) => z,
            None => return not_started("the neighbour's solution does not fit this grid".into()),
        },
    };
    let solved = sqp::SqpCache::new(&nlp)
        .map_err(collocation::SolveError::from)
        .and_then(|mut cache| nlp.solve_from(&mut cache, &x0, solver.settings()));
    let sol = match solved {
        Ok(s) => s,
        Err(e) => return not_started(format!("solver refused the problem: {e}")),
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
    let so = second_order_of(st.second_order.as_ref());
    let fail =
        |reason: String, record: SolveRecord| (failed_from(spec, reason, record, start, so), timing.clone());
    if let Some(reason) = solve_failure(&st.status, &record, st.second_order.as_ref()) {
        return fail(reason, record);
    }
    let Some(traj) = sol.trajectory else {
        return fail("the solution cannot be evaluated".into(), record);
    };
    if let Some(reason) = non_finite(&traj) {
        return fail(reason, record);
    }
    let intervals = match summarize_intervals(arm, &traj) {
        Ok(s) => s,
        Err(e) => return fail(format!("interval summary failed: {e}"), record),
    };
    let optimality = single_start(start, &EntryStatus::Solved, &record, so);
    let entry = Entry {
        name: spec.name.clone(),
        problem: spec.problem.clone(),
        problem_hash: spec.hash,
        status: EntryStatus::Solved,
        solve: record,
        trajectory: Some(traj),
        intervals,
        optimality,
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
