//! Why a query or a precomputation cannot be answered.
//!
//! An error means "no verdict": the input is malformed or asks for something that has no
//! meaning (a goal pose the arm cannot reach, a negative motion time). A deformed motion that
//! leaves the workspace *between* its boundary poses, or needs too much torque, is not an
//! error: it is an infeasible [`crate::Verdict`].

use robot::IkError;

/// Which boundary of the motion an error refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Boundary {
    /// The start state (t = 0).
    Start,
    /// The end state (t = t_h).
    End,
}

impl std::fmt::Display for Boundary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Boundary::Start => "start",
            Boundary::End => "end",
        })
    }
}

/// Errors of the online stage (retargeting, checking) and of its offline precomputation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeformError {
    /// A boundary state has a NaN or infinite component.
    #[error("the {which} state {state:?} has a component that is not a finite number")]
    GoalNotFinite {
        /// Which boundary.
        which: Boundary,
        /// The state as given (x, y, phi, xdot, ydot, phidot).
        state: [f64; 6],
    },
    /// A boundary pose cannot be reached, or needs an elbow angle outside the workspace
    /// (inverse kinematics of the pose, docs/method.md §1).
    #[error("the {which} pose ({:.4} m, {:.4} m, {:.4} rad) is not in the workspace: {source}", pose[0], pose[1], pose[2])]
    GoalOutsideWorkspace {
        /// Which boundary.
        which: Boundary,
        /// The pose (x, y, phi).
        pose: [f64; 3],
        /// What inverse kinematics said.
        source: IkError,
    },
    /// The motion time t_h is not a positive finite number.
    #[error("the motion time t_h = {0} s must be a finite number > 0")]
    InvalidMotionTime(f64),
    /// The library entry has no usable trajectory.
    #[error("the entry `{name}` has no trajectory to deform: {reason}")]
    FailedEntry {
        /// Entry name.
        name: String,
        /// Its failure reason.
        reason: String,
    },
    /// The stored trajectory is malformed.
    #[error("the stored trajectory is malformed: {0}")]
    BadTrajectory(String),
    /// The per-interval summaries do not match the trajectory.
    #[error(
        "the stored trajectory has {intervals} intervals but {summaries} interval summaries; run summarize_intervals on it"
    )]
    SummaryMismatch {
        /// Intervals of the trajectory.
        intervals: usize,
        /// Summaries given.
        summaries: usize,
    },
    /// A setting is out of its range.
    #[error("setting `{name}` = {value}: {problem}")]
    BadSetting {
        /// Setting name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is expected.
        problem: &'static str,
    },
    /// The offline summary could not enclose q on an interval of the stored trajectory.
    #[error("interval {interval} of the stored trajectory leaves the reachable set: {source}")]
    StoredUnreachable {
        /// Interval index.
        interval: usize,
        /// What inverse kinematics said.
        source: IkError,
    },
    /// A joint-space boundary state has not the robot's number of joints.
    #[error("the {which} joint state has {q} positions and {qd} velocities; the robot has {dof} joints")]
    JointStateSize {
        /// Which boundary.
        which: Boundary,
        /// Positions given.
        q: usize,
        /// Velocities given.
        qd: usize,
        /// Joints of the robot.
        dof: usize,
    },
    /// A joint-space boundary state has a NaN or infinite component.
    #[error("the {which} joint state of joint `{joint}` is not a finite number")]
    JointStateNotFinite {
        /// Which boundary.
        which: Boundary,
        /// Joint name.
        joint: String,
    },
    /// A joint-space boundary state is outside the robot's position or velocity limits.
    #[error("the {which} {quantity} {value} of joint `{joint}` is outside its limits [{lo}, {hi}]")]
    JointStateOutsideLimits {
        /// Which boundary.
        which: Boundary,
        /// Joint name.
        joint: String,
        /// "position" or "velocity".
        quantity: &'static str,
        /// The value given.
        value: f64,
        /// Lower limit.
        lo: f64,
        /// Upper limit.
        hi: f64,
    },
}
