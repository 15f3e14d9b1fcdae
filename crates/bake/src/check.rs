//! Re-solve entries of a library against its spec and report drift past the tolerances.
//! This is how CI guards the committed libraries against changes of the solver, the model or
//! the spec that were not followed by a re-bake.

use crate::BakeError;
use crate::batch::{BatchEnd, Cancel, FirstPass, Progress, run_pool, solve_with};
use crate::solve::{Outcome, TOL_DEFECT, solve_warm, summarize_intervals, within};
use crate::spec::{BakeSpec, SpecEntry};
use library::{Entry, EntryStatus, Library};
use std::sync::Arc;

/// Largest relative objective change: |J_new - J_lib| <= this * |J_lib|.
pub const TOL_OBJECTIVE_REL: f64 = 1e-6;
/// Largest torque change at any node, as a fraction of that joint's tau_max.
pub const TOL_TORQUE_REL: f64 = 1e-5;
/// Largest change of a node's position or velocity (m, rad, m/s, rad/s).
pub const TOL_STATE: f64 = 1e-5;
/// Largest distance of the stored boundary states from the spec's (docs/method.md §3's solved tolerance
/// plus rounding).
pub const TOL_BOUNDARY: f64 = 10.0 * TOL_DEFECT;
/// Largest relative change of a stored interval summary against one recomputed from the
/// stored trajectory.
pub const TOL_SUMMARY_REL: f64 = 1e-9;
/// `check --optimality`: a stored objective may exceed the best one found from every start
/// by at most this, relative to |best| (the tolerance of the IPOPT comparison).
pub const TOL_OPTIMALITY_REL: f64 = 1e-6;

fn max_abs_diff(a: &[[f64; 3]], b: &[[f64; 3]], scale: [f64; 3]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(u, v)| (0..3).map(move |i| (u[i] - v[i]).abs() / scale[i]))
        .fold(0.0, f64::max)
}

/// The drifts of a re-solved entry against the stored one, as messages (empty: no drift).
fn compare(stored: &Entry, fresh: &Entry, spec: &SpecEntry, tau_max: [f64; 3]) -> (Vec<String>, String) {
    let mut bad = Vec::new();
    let solved = |e: &Entry| e.status == EntryStatus::Solved;
    if solved(stored) != solved(fresh) {
        let words = |e: &Entry| match &e.status {
            EntryStatus::Solved => "solved".to_string(),
            EntryStatus::Failed { reason } => format!("failed ({reason})"),
        };
        bad.push(format!("stored {}, re-solved {}", words(stored), words(fresh)));
        return (bad, String::new());
    }
    let (Some(a), Some(b)) = (&stored.trajectory, &fresh.trajectory) else {
        return (bad, "failed as stored".into());
    };
    let (ja, jb) = (stored.solve.objective, fresh.solve.objective);
    let dj = (jb - ja).abs() / ja.abs().max(f64::MIN_POSITIVE);
    if !within(dj, TOL_OBJECTIVE_REL) {
        bad.push(format!(
            "objective {ja} -> {jb} (relative change {dj:.2e} > {TOL_OBJECTIVE_REL:.0e})"
        ));
    }
    if a.t.len() != b.t.len() {
        bad.push(format!("{} nodes stored, {} re-solved", a.t.len(), b.t.len()));
        return (bad, String::new());
    }
    let dtau = max_abs_diff(&a.tau, &b.tau, tau_max);
    if !within(dtau, TOL_TORQUE_REL) {
        bad.push(format!(
            "torques drift by {dtau:.2e} tau_max (> {TOL_TORQUE_REL:.0e})"
        ));
    }
    let dx = max_abs_diff(&a.x, &b.x, [1.0; 3]).max(max_abs_diff(&a.xd, &b.xd, [1.0; 3]));
    if !within(dx, TOL_STATE) {
        bad.push(format!("node states drift by {dx:.2e} (> {TOL_STATE:.0e})"));
    }
    let n = a.t.len() - 1;
    let node = |j: usize| {
        [
            a.x[j][0], a.x[j][1], a.x[j][2], a.xd[j][0], a.xd[j][1], a.xd[j][2],
        ]
    };
    let db = node(0)
        .iter()
        .zip(&spec.problem.start)
        .chain(node(n).iter().zip(&spec.problem.end))
        .map(|(u, v)| (u - v).abs())
        .fold(0.0, f64::max);
    if !within(db, TOL_BOUNDARY) {
        bad.push(format!(
            "stored boundary states are {db:.2e} from the spec's (> {TOL_BOUNDARY:.0e})"
        ));
    }
    let (wa, wb) = (
        stored.optimality.winning_start().map(|s| s.start),
        fresh.optimality.winning_start().map(|s| s.start),
    );
    if wa != wb {
        let words = |w: Option<library::Start>| w.map_or("no start".to_string(), |s| format!("start {s}"));
        bad.push(format!("stored from {}, re-solved from {}", words(wa), words(wb)));
    }
    if stored.optimality.second_order != fresh.optimality.second_order {
        bad.push(format!(
            "second-order check {} stored, {} re-solved",
            stored.optimality.second_order.name(),
            fresh.optimality.second_order.name()
        ));
    }
    let detail =
        format!("objective rel {dj:.1e}, torque {dtau:.1e} tau_max, states {dx:.1e}, boundary {db:.1e}");
    (bad, detail)
}

/// Compares the stored interval summaries with ones recomputed from the stored trajectory.
fn check_summaries(arm: &robot::Planar3, stored: &Entry) -> Option<String> {
    let t = stored.trajectory.as_ref()?;
    let fresh = match summarize_intervals(arm, t) {
        Ok(s) => s,
        Err(e) => return Some(format!("interval summaries cannot be recomputed: {e}")),
    };
    if fresh.len() != stored.intervals.len() {
        return Some(format!(
            "{} interval summaries stored, {} recomputed",
            stored.intervals.len(),
            fresh.len()
        ));
    }
    let flat = |s: &library::IntervalSummary| [s.xd_sup, s.xdd_sup, s.q_lo, s.q_hi].concat();
    let worst = stored
        .intervals
        .iter()
        .zip(&fresh)
        .flat_map(|(a, b)| flat(a).into_iter().zip(flat(b)).collect::<Vec<_>>())
        .map(|(u, v)| (u - v).abs() / u.abs().max(1.0))
        .fold(0.0, f64::max);
    (!within(worst, TOL_SUMMARY_REL))
        .then(|| format!("interval summaries drift by {worst:.2e} (> {TOL_SUMMARY_REL:.0e})"))
}

/// Why `lib` is not a bake of `spec` at all (another robot; other entries, order, problems
/// or solver settings), or `None` when its structure matches.
pub fn check_structure(lib: &Library, spec: &BakeSpec) -> Option<String> {
    if lib.robot_fingerprint != spec.fingerprint {
        return Some(format!(
            "baked for robot `{}` with other parameters than {} (`{}`); re-bake it",
            lib.robot_name,
            spec.robot_path.display(),
            spec.arm.name
        ));
    }
    // The library must hold exactly the spec's entries, in its order.
    if lib.entries.len() != spec.entries.len() {
        return Some(format!(
            "{} entries, but {} defines {}; re-bake it",
            lib.entries.len(),
            spec.path.display(),
            spec.entries.len()
        ));
    }
    lib.entries.iter().zip(&spec.entries).find_map(|(e, s)| {
        (e.name != s.name || e.problem_hash != s.hash || e.problem != s.problem).then(|| {
            format!(
                "entry {:?} differs from the spec's entry {:?} at the same position (name, problem or solver settings); re-bake it",
                e.name, s.name
            )
        })
    })
}

/// The verdict on one re-solved entry.
#[derive(Debug, Clone, PartialEq)]
pub struct EntryCheck {
    /// Entry name.
    pub name: String,
    /// What drifted past its tolerance (empty: nothing).
    pub drift: Vec<String>,
    /// The measured changes, for the report of an entry that passed.
    pub detail: String,
}

/// Re-solves the entries `picks` (indices into a library whose structure
/// [`check_structure`] accepted) and compares each with the stored one and its interval
/// summaries with ones recomputed from the stored trajectory. `None` when `cancel` stopped it
/// (at once: there is nothing to keep).
pub fn check_entries(
    lib: &Library,
    spec: &BakeSpec,
    picks: &[usize],
    jobs: usize,
    cancel: &Cancel,
    progress: &mut dyn Progress,
) -> Result<Option<Vec<EntryCheck>>, BakeError> {
    let todo: Vec<&SpecEntry> = picks.iter().map(|&i| &spec.entries[i]).collect();
    let first = Arc::new(FirstPass::new(spec));
    let outcomes = match solve_with(&first, &todo, jobs, cancel, false, progress, |_, _, _| {})? {
        BatchEnd::Done(o) => o,
        BatchEnd::Stopped(_) => return Ok(None),
    };
    Ok(Some(
        picks
            .iter()
            .zip(&outcomes)
            .map(|(&i, o)| {
                let stored = &lib.entries[i];
                let (mut drift, detail) = compare(stored, &o.entry, &spec.entries[i], spec.arm.tau_max);
                drift.extend(check_summaries(&spec.arm, stored));
                EntryCheck {
                    name: stored.name.clone(),
                    drift,
                    detail,
                }
            })
            .collect(),
    ))
}

/// What `check --optimality` found for one entry.
#[derive(Debug, Clone, PartialEq)]
pub struct OptimalityCheck {
    /// Entry name.
    pub name: String,
    /// The stored objective (NaN for a failed entry).
    pub stored: f64,
    /// The lowest objective of a solved start (NaN when none solved).
    pub best: f64,
    /// Which start reached it: the bake's (`spec`, `tf-`, ...) or a neighbour's stored
    /// solution (`stored tf-`, ...).
    pub best_start: String,
    /// Starts solved, of those tried.
    pub solved: usize,
    /// Starts tried.
    pub tried: usize,
    /// Why it fails: the stored entry is worse than the best by more than
    /// [`TOL_OPTIMALITY_REL`], or failed where a start solved (empty: it passes).
    pub failure: Option<String>,
}

/// `ocp-bake check --optimality`: re-solves the entries `picks` (of a library whose structure
/// [`check_structure`] accepted) from every start there is: the bake's multi-start (docs/method.md
/// §3's guess and each grid neighbour's solution from it) and, beyond the bake, each
/// neighbour's *stored* solution. An entry fails when its stored objective exceeds the lowest
/// found by more than [`TOL_OPTIMALITY_REL`] relative: a regression to a worse local optimum.
/// `None` when `cancel` stopped it.
pub fn check_optimality(
    lib: &Library,
    spec: &BakeSpec,
    picks: &[usize],
    jobs: usize,
    cancel: &Cancel,
    progress: &mut dyn Progress,
) -> Result<Option<Vec<OptimalityCheck>>, BakeError> {
    let todo: Vec<&SpecEntry> = picks.iter().map(|&i| &spec.entries[i]).collect();
    let first = Arc::new(FirstPass::new(spec));
    let fresh = match solve_with(&first, &todo, jobs, cancel, false, progress, |_, _, _| {})? {
        BatchEnd::Done(o) => o,
        BatchEnd::Stopped(_) => return Ok(None),
    };
    // The stored neighbours' solutions: one job per (pick, neighbour) that is stored solved.
    let jobs_list: Vec<(usize, usize, library::Start)> = picks
        .iter()
        .enumerate()
        .flat_map(|(k, &i)| {
            spec.entries[i]
                .neighbours
                .iter()
                .filter(|n| lib.entries[n.index].status == EntryStatus::Solved)
                .map(move |n| (k, n.index, n.start))
        })
        .collect();
    let (arm, solver) = (spec.arm.clone(), spec.solver.clone());
    let stored: Arc<Vec<Entry>> = Arc::new(lib.entries.clone());
    let entries: Arc<Vec<SpecEntry>> = Arc::new(spec.entries.clone());
    let picks_owned: Vec<usize> = picks.to_vec();
    let warm = {
        let stored = stored.clone();
        let solve = move |&(k, from, start): &(usize, usize, library::Start)| -> Outcome {
            let e = &entries[picks_owned[k]];
            let src = &stored[from];
            let traj = src
                .trajectory
                .as_ref()
                .expect("a solved entry stores its trajectory");
            solve_warm(&arm, e, &solver, start, &src.problem, traj)
        };
        match run_pool(
            jobs_list.clone(),
            jobs,
            cancel,
            false,
            progress,
            solve,
            |_, _, _| {},
        )? {
            BatchEnd::Done(o) => o,
            BatchEnd::Stopped(_) => return Ok(None),
        }
    };
    let mut out = Vec::with_capacity(picks.len());
    for (k, &i) in picks.iter().enumerate() {
        let entry = &lib.entries[i];
        let stored_j = if entry.status == EntryStatus::Solved {
            entry.solve.objective
        } else {
            f64::NAN
        };
        let mut tried = 0;
        let mut solved = 0;
        let mut best = (f64::INFINITY, String::new());
        let mut consider = |ok: bool, j: f64, name: String| {
            tried += 1;
            if ok {
                solved += 1;
                if j < best.0 {
                    best = (j, name);
                }
            }
        };
        for s in &fresh[k].entry.optimality.starts {
            consider(s.solved, s.objective, s.start.to_string());
        }
        for ((_, _, start), o) in jobs_list.iter().zip(&warm).filter(|((kk, _, _), _)| *kk == k) {
            consider(o.solved(), o.entry.solve.objective, format!("stored {start}"));
        }
        let (best_j, best_start) = if solved > 0 {
            best
        } else {
            (f64::NAN, String::new())
        };
        let failure = if solved == 0 {
            None
        } else if stored_j.is_nan() {
            Some(format!(
                "stored as failed, but start {best_start} solves it (objective {best_j})"
            ))
        } else {
            let rel = (stored_j - best_j) / best_j.abs().max(f64::MIN_POSITIVE);
            // A neighbour's stored solution is a start the bake does not try, so a re-bake
            // reproduces such an entry: say so rather than advise one.
            let fix = if best_start.starts_with("stored") {
                "a start beyond the bake's multi-start (a neighbour's stored solution) finds the better optimum, so a re-bake keeps this entry"
            } else {
                "the bake's own starts reach lower now; re-bake it"
            };
            (rel > TOL_OPTIMALITY_REL).then(|| {
                format!(
                    "stored objective {stored_j} is worse than {best_j} from start {best_start} by {rel:.2e} relative (> {TOL_OPTIMALITY_REL:.0e}); {fix}"
                )
            })
        };
        out.push(OptimalityCheck {
            name: entry.name.clone(),
            stored: stored_j,
            best: best_j,
            best_start,
            solved,
            tried,
            failure,
        });
    }
    Ok(Some(out))
}
