//! The deform crate's errors as the one-line messages `deform` prints (and the bindings
//! raise), each naming the flag or file to fix.

use crate::{QueryError, shown};
use deform::{Boundary, DeformError, SessionError};
use robot::IkError;
use std::path::Path;

/// The flag a boundary refers to.
fn flag_of(which: Boundary) -> &'static str {
    match which {
        Boundary::Start => "--start",
        Boundary::End => "--goal",
    }
}

/// One line for a boundary pose inverse kinematics refuses: unreachable and outside the
/// workspace are different problems with different fixes.
pub fn pose_message(which: Boundary, pose: &[f64; 3], err: &IkError) -> String {
    let flag = flag_of(which);
    let p = format!(
        "({} m, {} m, {} rad)",
        crate::fmt_num(pose[0], 4),
        crate::fmt_num(pose[1], 4),
        crate::fmt_num(pose[2], 4)
    );
    match err {
        IkError::Unreachable {
            wrist_distance,
            min_reach,
            max_reach,
        } => format!(
            "{flag}: the {which} pose {p} is outside the reachable set: its wrist point (tip minus the last \
             link along phi) is {} m from the base but the arm reaches only \
             [{min_reach:.4}, {max_reach:.4}] m; move the position or change phi",
            crate::fmt_num(*wrist_distance, 4)
        ),
        IkError::OutsideWorkspace { q2, q2_min, q2_max } => format!(
            "{flag}: the {which} pose {p} is reachable but outside the workspace: it needs the elbow at \
             q2 = {q2:.4} rad, outside [{q2_min:.4}, {q2_max:.4}] rad; pick a pose that bends the elbow less \
             (or more)"
        ),
    }
}

/// The joint-space flag that sets a boundary.
fn joint_flag_of(which: deform::Boundary) -> &'static str {
    match which {
        deform::Boundary::Start => "--start-q",
        deform::Boundary::End => "--goal-q",
    }
}

/// Maps the deform crate's errors to one-line input errors.
pub fn deform_error(e: DeformError, entry: &str) -> QueryError {
    match e {
        DeformError::GoalOutsideWorkspace { which, pose, source } => {
            QueryError::input(pose_message(which, &pose, &source))
        }
        DeformError::GoalNotFinite { which, .. } => QueryError::input(format!(
            "{}: the {which} state has a component that is not a finite number; give finite numbers",
            flag_of(which)
        )),
        DeformError::InvalidMotionTime(t) => QueryError::input(format!(
            "--time {t}: the motion time t_h must be a finite number > 0 s (and longer than the stored \
             motion's node spacing allows); give e.g. --time 1.0"
        )),
        DeformError::FailedEntry { name, reason } => QueryError::input(format!(
            "entry `{}` has no trajectory to deform ({}); pick a solved entry (`ocp-bake info LIB` lists them)",
            shown(&name),
            shown(&reason)
        )),
        DeformError::BadSetting { name, value, problem } => {
            QueryError::input(format!("setting {name} = {value}: {problem}; fix the flag"))
        }
        DeformError::JointStateSize { which, q, qd, dof } => QueryError::input(format!(
            "{}: the {which} joint state has {q} positions and {qd} velocities; give {dof} of each (q1,...,qn,qd1,...,qdn)",
            joint_flag_of(which)
        )),
        DeformError::JointStateNotFinite { which, joint } => QueryError::input(format!(
            "{}: the {which} joint state of `{}` is not a finite number; give finite numbers",
            joint_flag_of(which),
            shown(&joint)
        )),
        DeformError::JointStateOutsideLimits {
            which,
            joint,
            quantity,
            value,
            lo,
            hi,
        } => QueryError::input(format!(
            "{}: the {which} {quantity} {} of `{}` is outside its limits [{lo}, {hi}]; pick one inside",
            joint_flag_of(which),
            crate::fmt_given(value),
            shown(&joint)
        )),
        other @ (DeformError::BadTrajectory(_)
        | DeformError::SummaryMismatch { .. }
        | DeformError::StoredUnreachable { .. }) => QueryError::input(format!(
            "library entry `{}` is malformed: {other}; re-bake the library with ocp-bake",
            shown(entry)
        )),
    }
}

/// Maps the session's errors to the lines the flags' user can act on (`library`: the
/// library's path as given).
pub fn session_error(e: SessionError, library: &Path) -> QueryError {
    match e {
        SessionError::Library(e) => QueryError::input(e.to_string()),
        SessionError::Deform { entry, source } => deform_error(source, &entry),
        SessionError::NoSolvedEntry | SessionError::NoGoalEnd => QueryError::input(format!(
            "{}: no solved entry to deform; re-bake the library",
            library.display()
        )),
        SessionError::NoSuchEntry { index, .. } => {
            QueryError::internal(format!("entry index {index} is outside the library"))
        }
        e @ (SessionError::Fallbacks(_) | SessionError::RescueNotConfirmed) => {
            QueryError::internal(e.to_string())
        }
    }
}
