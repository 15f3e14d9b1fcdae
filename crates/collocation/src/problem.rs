//! The optimal control problem of docs/method.md §3 (the paper's (3)), as plain data.
//!
//! These are the only problem and cost types of the workspace: the bake spec parses into them
//! and the library stores them (serde derives; the library's encoding is its own business).

use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_4;

/// A task-space boundary state (x, y, phi, xdot, ydot, phidot).
pub type BoundaryState = [f64; 6];

/// Default number of collocation intervals (docs/method.md §3).
pub const DEFAULT_INTERVALS: usize = 40;

/// Bounds of a free final time, as factors of the initial tf: tf in [0.2 tf0, 5 tf0].
pub const FREE_TF_FACTORS: (f64, f64) = (0.2, 5.0);

/// Which running cost L the OCP minimises (docs/method.md §3).
///
/// Serialised by its config spelling ([`CostKind::name`]), e.g. `cost = "effort"` in a bake spec.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CostKind {
    /// L = |tau - G(IK(x))|^2: the effort beyond holding the arm against gravity (the default).
    #[default]
    EffortAboveGravity,
    /// L = |tau|^2.
    Effort,
}

impl CostKind {
    /// The config spelling (bake specs, entry names, `ocp-bake info`).
    pub fn name(self) -> &'static str {
        match self {
            CostKind::EffortAboveGravity => "effort-above-gravity",
            CostKind::Effort => "effort",
        }
    }
}

/// The optimal control problem (3) of the paper with docs/method.md §3's data: boundary states, motion
/// time, running cost, grid size and an optional free final time. A library entry stores the
/// problem it solves as this type.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OcpProblem {
    /// Start state at t = 0 (the equality h(x(0)) = 0 of (3)).
    pub start: BoundaryState,
    /// End state at t = tf.
    pub end: BoundaryState,
    /// Motion time tf (s); with `time_weight` the initial value of the free tf.
    pub tf: f64,
    /// Running cost L.
    pub cost: CostKind,
    /// Number of collocation intervals N (uniform grid, h = tf / N).
    pub intervals: usize,
    /// Free final time with cost J + w tf when `Some(w)`; fixed tf when `None`.
    pub time_weight: Option<f64>,
}

impl OcpProblem {
    /// docs/method.md §3's nominal problem `paper`: tf = 1 s, start (0, 0.30, pi/4) at rest, end
    /// (-0.18, 0.46, pi/4) moving at (-0.40, 0.40, 0.08), effort above gravity, N = 40.
    pub fn paper() -> Self {
        OcpProblem {
            start: [0.0, 0.30, FRAC_PI_4, 0.0, 0.0, 0.0],
            end: [-0.18, 0.46, FRAC_PI_4, -0.40, 0.40, 0.08],
            tf: 1.0,
            cost: CostKind::EffortAboveGravity,
            intervals: DEFAULT_INTERVALS,
            time_weight: None,
        }
    }

    /// The same problem on another grid.
    #[must_use]
    pub fn with_intervals(mut self, n: usize) -> Self {
        self.intervals = n;
        self
    }
}

/// Why a problem cannot be posed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProblemError {
    /// N must be at least 1.
    #[error("the grid needs at least one interval, got {0}")]
    NoIntervals(usize),
    /// tf must be finite and positive.
    #[error("motion time tf = {0} must be finite and positive")]
    BadTime(f64),
    /// A boundary state has a NaN or an infinity.
    #[error("the {0} state is not finite")]
    NonFiniteState(&'static str),
    /// The time weight must be finite (and >= 0 to make sense as a cost).
    #[error("time weight w = {0} must be finite and >= 0")]
    BadTimeWeight(f64),
    /// A joint-space boundary state has the wrong number of joints.
    #[error("the {which} state has {found} joints, the robot {dof}; give q and qdot for every joint")]
    WrongDof {
        /// "start" or "end".
        which: &'static str,
        /// Joints given.
        found: usize,
        /// The robot's joints.
        dof: usize,
    },
    /// The joint-space NLP is compiled for chains of 1 to `max` joints.
    #[error("the robot has {dof} joints; the joint-space optimiser handles 1 to {max}")]
    UnsupportedDof {
        /// The robot's joints.
        dof: usize,
        /// The largest supported number.
        max: usize,
    },
    /// A joint-space boundary state violates a limit of the robot (no trajectory can meet it).
    #[error("the {which} state of joint {joint}: {what}; move it inside the robot's limits")]
    OutsideLimits {
        /// "start" or "end".
        which: &'static str,
        /// The joint's name.
        joint: String,
        /// The value and the limit.
        what: String,
    },
}

impl OcpProblem {
    /// Checks the data before an NLP is built on it.
    pub fn validate(&self) -> Result<(), ProblemError> {
        if self.intervals == 0 {
            return Err(ProblemError::NoIntervals(self.intervals));
        }
        if !(self.tf.is_finite() && self.tf > 0.0) {
            return Err(ProblemError::BadTime(self.tf));
        }
        if !self.start.iter().all(|v| v.is_finite()) {
            return Err(ProblemError::NonFiniteState("start"));
        }
        if !self.end.iter().all(|v| v.is_finite()) {
            return Err(ProblemError::NonFiniteState("end"));
        }
        if let Some(w) = self.time_weight
            && !(w.is_finite() && w >= 0.0)
        {
            return Err(ProblemError::BadTimeWeight(w));
        }
        Ok(())
    }
}
