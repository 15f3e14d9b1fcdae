//! Re-solve entries of a joint-space library against its spec and report drift, with the
//! task-space check's tolerances ([`crate::check`]): objective, torques per tau_max, node
//! states, boundary states against the spec's.

use super::batch::solve_all_joint;
use super::spec::{JointSpec, JointSpecEntry};
use crate::BakeError;
use crate::batch::{BatchEnd, Cancel, Progress};
use crate::check::{EntryCheck, TOL_BOUNDARY, TOL_OBJECTIVE_REL, TOL_STATE, TOL_TORQUE_REL};
use crate::solve::within;
use library::{EntryStatus, JointEntry, JointLibrary};

fn max_abs_diff(a: &[f64], b: &[f64], scale: &[f64]) -> f64 {
    let n = scale.len();
    a.iter()
        .zip(b)
        .enumerate()
        .map(|(k, (u, v))| (u - v).abs() / scale[k % n])
        .fold(0.0, f64::max)
}

/// The drifts of a re-solved entry against the stored one (empty: none) and the measured
/// changes.
fn compare(
    stored: &JointEntry,
    fresh: &JointEntry,
    spec: &JointSpecEntry,
    tau_max: &[f64],
) -> (Vec<String>, String) {
    let mut bad = Vec::new();
    let solved = |e: &JointEntry| e.status == EntryStatus::Solved;
    if solved(stored) != solved(fresh) {
        let words = |e: &JointEntry| match &e.status {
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
    if a.t.len() != b.t.len() || a.dof != b.dof {
        bad.push(format!(
            "{} nodes of {} joints stored, {} of {} re-solved",
            a.t.len(),
            a.dof,
            b.t.len(),
            b.dof
        ));
        return (bad, String::new());
    }
    let dtau = max_abs_diff(&a.tau, &b.tau, tau_max);
    if !within(dtau, TOL_TORQUE_REL) {
        bad.push(format!(
            "torques drift by {dtau:.2e} tau_max (> {TOL_TORQUE_REL:.0e})"
        ));
    }
    let ones = vec![1.0; a.dof];
    let dx = max_abs_diff(&a.q, &b.q, &ones).max(max_abs_diff(&a.qd, &b.qd, &ones));
    if !within(dx, TOL_STATE) {
        bad.push(format!("node states drift by {dx:.2e} (> {TOL_STATE:.0e})"));
    }
    let last = a.nodes() - 1;
    let p = &spec.problem;
    let pairs = [
        (a.q_at(0), &p.start.q),
        (a.qd_at(0), &p.start.qd),
        (a.q_at(last), &p.end.q),
        (a.qd_at(last), &p.end.qd),
    ];
    let db = pairs
        .iter()
        .flat_map(|(u, v)| u.iter().zip(v.iter()).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max);
    if !within(db, TOL_BOUNDARY) {
        bad.push(format!(
            "stored boundary states are {db:.2e} from the spec's (> {TOL_BOUNDARY:.0e})"
        ));
    }
    let detail =
        format!("objective rel {dj:.1e}, torque {dtau:.1e} tau_max, states {dx:.1e}, boundary {db:.1e}");
    (bad, detail)
}

/// Why `lib` is not a bake of `spec` (another robot or joints; other entries, order, problems
/// or solver settings), or `None` when its structure matches.
pub fn check_joint_structure(lib: &JointLibrary, spec: &JointSpec) -> Option<String> {
    if lib.robot_fingerprint != spec.fingerprint {
        return Some(format!(
            "baked for robot `{}` with other parameters than {} (`{}`); re-bake it",
            lib.robot_name,
            spec.robot_path.display(),
            spec.chain.model.name
        ));
    }
    if lib.joint_names != spec.chain.joint_names() {
        return Some(format!(
            "its joints ({}) are not the robot's ({}); re-bake it",
            lib.joint_names.join(", "),
            spec.chain.joint_names().join(", ")
        ));
    }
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

/// Re-solves the entries `picks` of a library whose structure [`check_joint_structure`]
/// accepted and compares each with the stored one. `None` when `cancel` stopped it.
pub fn check_joint_entries(
    lib: &JointLibrary,
    spec: &JointSpec,
    picks: &[usize],
    jobs: usize,
    cancel: &Cancel,
    progress: &mut dyn Progress,
) -> Result<Option<Vec<EntryCheck>>, BakeError> {
    let todo: Vec<&JointSpecEntry> = picks.iter().map(|&i| &spec.entries[i]).collect();
    let outcomes = match solve_all_joint(spec, &todo, jobs, cancel, false, progress, |_, _, _| {})? {
        BatchEnd::Done(o) => o,
        BatchEnd::Stopped(_) => return Ok(None),
    };
    let tau_max: Vec<f64> = spec.chain.model.joints.iter().map(|j| j.tau_max).collect();
    Ok(Some(
        picks
            .iter()
            .zip(&outcomes)
            .map(|(&i, o)| {
                let stored = &lib.entries[i];
                let (drift, detail) = compare(stored, &o.entry, &spec.entries[i], &tau_max);
                EntryCheck {
                    name: stored.name.clone(),
                    drift,
                    detail,
                }
            })
            .collect(),
    ))
}
