//! The online stage of the paper: retarget a stored optimal trajectory to new boundary states
//! by Laplacian Trajectory Editing (§IV) and check, in microseconds and soundly, that the
//! deformed motion is executable within the torque limits under a bounded disturbance (§V).
//!
//! * [`summarize_intervals`] — offline precomputation per optimal interval (sups of
//!   |xdot_o|, |xddot_o| and an enclosure of q), stored in the library.
//! * [`StoredTrajectory`] — a library trajectory prepared for deformation.
//! * [`retarget`] / [`Deformed`] — time scaling to t_h and the LTE closed form, translation +
//!   Bernstein cubic (8); [`Deformed::sample`] in task space, [`JointSampler`] in joint
//!   space ((9), (12)).
//! * [`superimposed_grid`] — the grid of Fig. 3.
//! * [`WorkspaceConstants`] — sound global constants (14), (15), (35), cached per robot.
//! * [`Checker`] — one query: deformation, bounds (16)-(21), tracking error (22)-(33),
//!   torque (34)/(36) per interval, and the [`Verdict`] in a serialisable [`Report`].
//! * [`nearest_entry`] — which entry to deform.
//!
//! Where the paper is wrong the crate follows SPEC §5: the 1/Delta factors of (18)-(20), the
//! L1 (not H2) norm for amplitude bounds of the tracking error, (33) with kv |edot|, and
//! per-joint torque bounds. The verdict uses the sound per-joint interval bound by default;
//! the paper's scalar is always computed alongside.

#![warn(missing_docs)]
// Index loops mirror the subscripts of the formulas they implement.
#![allow(clippy::needless_range_loop)]
// `!(a <= b)` is deliberate: it is true for NaN, so a NaN never passes a check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod check;
pub mod closed;
pub mod constants;
pub mod error;
pub mod grid;
pub mod ik;
pub mod joint;
pub mod lte;
pub mod poly;
pub mod select;
pub mod stored;
pub mod tracking;

pub use check::{
    Binding, BoundKind, Checker, Evaluator, IntervalReport, KindVerdict, Report, Settings, TrackingReport,
    Verdict,
};
pub use constants::{SampledConstants, WorkspaceConstants, inverse3};
pub use error::{Boundary, DeformError};
pub use grid::{GridInterval, SuperimposedGrid, superimposed_grid};
pub use ik::task_box_ik;
pub use joint::JointSampler;
pub use lte::{Deformed, Goal, retarget};
pub use poly::{Cubic, CubicI, bernstein_hull};
pub use select::{EntryMetric, nearest_entry, nearest_entry_with};
pub use stored::{StoredTrajectory, summarize_intervals};
pub use tracking::{ErrorGains, Gains, impulse_l1, paper_error_bounds, tracking_bounds};

/// The shipped robot, for unit tests.
#[cfg(test)]
pub(crate) fn test_arm() -> robot::Planar3 {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/planar3.toml");
    robot::Planar3::from_spec(&robot::RobotSpec::from_file(&path).expect("shipped robot file loads"))
}
