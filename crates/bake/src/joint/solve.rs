//! One joint-space entry: pose the joint-space collocation NLP on the chain
//! (`collocation::joint::JointCollocation`, the paper's (5)-(7) in joint space), run the SQP,
//! and turn the outcome into a [`JointEntry`], solved or failed with its reason.

use super::spec::JointSpecEntry;
use crate::solve::{Outcome, TOL_DEFECT, Timing, failure_reason, status_words, within};
use crate::spec::SolverConfig;
use collocation::JointTrajectory;
use collocation::joint::JointCollocation;
use library::{EntryStatus, JointEntry, SolveRecord};
use robot::Chain;
use sqp::Nlp;
use std::time::{Duration, Instant};

/// Slack on the limit ratios of a solved entry (the NLP's bounds hold to the QP's tolerance).
pub const TOL_LIMIT_RATIO: f64 = 1e-6;

fn record_of(status: &str) -> SolveRecord {
    SolveRecord {
        status: status.into(),
        sqp_iterations: 0,
        qp_iterations: 0,
        objective: f64::NAN,
        max_defect: f64::NAN,
        kkt_residual: f64::NAN,
    }
}

fn failed(spec: &JointSpecEntry, reason: String, solve: SolveRecord) -> JointEntry {
    JointEntry {
        name: spec.name.clone(),
        problem: spec.problem.clone(),
        problem_hash: spec.hash,
        status: EntryStatus::Failed { reason },
        solve,
        trajectory: None,
    }
}

/// A reason when a node value of the trajectory is not finite or the arrays are inconsistent.
fn malformed(t: &JointTrajectory, dof: usize) -> Option<String> {
    (t.dof != dof || !t.is_well_formed())
        .then(|| format!("the solution is not {dof} joints of finite, time-ordered nodes"))
}

/// Solves one joint-space spec entry on `chain`. An entry whose end could not be computed
/// (IK) is failed with that reason without a solve; a panic inside the solver becomes a failed
/// entry with its message, so one bad entry never stops a batch.
pub fn solve_joint_entry(chain: &Chain, spec: &JointSpecEntry, solver: &SolverConfig) -> Outcome<JointEntry> {
    let t0 = Instant::now();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| solve_inner(chain, spec, solver)));
    let (entry, mut timing) = match result {
        Ok(r) => r,
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| panic.downcast_ref::<&str>().copied())
                .unwrap_or("unknown panic");
            (
                failed(
                    spec,
                    format!("internal error: the solver panicked ({msg})"),
                    record_of("panicked"),
                ),
                Timing::default(),
            )
        }
    };
    timing.wall = t0.elapsed();
    Outcome { entry, timing }
}

fn solve_inner(chain: &Chain, spec: &JointSpecEntry, solver: &SolverConfig) -> (JointEntry, Timing) {
    if let Some(reason) = &spec.unresolved {
        return (
            failed(spec, reason.clone(), record_of("not started")),
            Timing::default(),
        );
    }
    let nlp = match JointCollocation::new(chain, spec.problem.clone()) {
        Ok(n) => n,
        Err(e) => {
            return (
                failed(spec, format!("invalid problem: {e}"), record_of("not started")),
                Timing::default(),
            );
        }
    };
    let sol = match nlp.solve(solver.settings()) {
        Ok(s) => s,
        Err(e) => {
            return (
                failed(
                    spec,
                    format!("solver refused the problem: {e}"),
                    record_of("not started"),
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
    // docs/method.md §3's relative KKT measure, as for planar3: the solver reports it absolute.
    let mut g = vec![0.0; nlp.n_vars()];
    let gscale = match nlp.gradient(&sol.sqp.x, &mut g) {
        Ok(()) => g.iter().fold(1.0f64, |m, v| m.max(v.abs())),
        Err(_) => f64::NAN,
    };
    let r = &sol.residuals;
    let record = SolveRecord {
        status: status_words(&st.status, solver.max_iter),
        sqp_iterations: st.iterations as u32,
        qp_iterations: st.qp_iterations as u32,
        objective: r.objective,
        max_defect: r.max_equality(),
        kkt_residual: st.kkt_residual / gscale,
    };
    if let Some(reason) = failure_reason(&st.status, &record) {
        return (failed(spec, reason, record), timing);
    }
    if !sol.is_solved(TOL_DEFECT) {
        return (
            failed(
                spec,
                "converged to a saddle point (the second-order check refused it)".into(),
                record,
            ),
            timing,
        );
    }
    // The limits are bounds of the NLP; a stored "solved" past one would be a wrong feasible.
    let names = chain.joint_names();
    for (what, ratios) in [("torque", &r.torque_ratio), ("velocity", &r.velocity_ratio)] {
        if let Some((i, v)) = ratios
            .iter()
            .enumerate()
            .find(|(_, v)| !within(**v, 1.0 + TOL_LIMIT_RATIO))
        {
            return (
                failed(
                    spec,
                    format!(
                        "converged, but joint {} ({}) reaches {v:.6} of its {what} limit",
                        i + 1,
                        names[i]
                    ),
                    record,
                ),
                timing,
            );
        }
    }
    let Some(traj) = sol.trajectory else {
        return (
            failed(spec, "the solution cannot be evaluated".into(), record),
            timing,
        );
    };
    if let Some(reason) = malformed(&traj, chain.dof()) {
        return (failed(spec, reason, record), timing);
    }
    let entry = JointEntry {
        name: spec.name.clone(),
        problem: spec.problem.clone(),
        problem_hash: spec.hash,
        status: EntryStatus::Solved,
        solve: record,
        trajectory: Some(traj),
    };
    (entry, timing)
}
