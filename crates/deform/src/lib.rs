//! The online stage of the paper: retarget a stored optimal trajectory to new boundary states
//! by Laplacian Trajectory Editing (§IV) and check, fast and soundly, that the deformed motion
//! is executable within the torque limits under a bounded disturbance (§V).
//!
//! * [`Session`] — the entry point of a program: a robot, its open library and its
//!   workspace constants; [`Session::answer`] takes a [`Request`] (goal, entry, settings,
//!   fallbacks) and returns the [`Answer`] (the deformed motion as checked, its [`Report`],
//!   what the fallbacks did).
//! * [`summarize_intervals`] — offline precomputation per optimal interval (sups of
//!   |xdot_o|, |xddot_o| and an enclosure of q), stored in the library.
//! * [`StoredTrajectory`] — a library trajectory prepared for deformation.
//! * [`retarget`] / [`Deformed`] — time scaling to t_h and the LTE closed form, translation +
//!   Bernstein cubic (8); [`Deformed::sample`] in task space, [`JointSampler`] in joint
//!   space ((9), (12)).
//! * [`superimposed_grid`] — the grid of Fig. 3.
//! * [`WorkspaceConstants`] — sound global constants (14), (15), (35) of a robot, computed by
//!   [`constants::compute`] (at bake time; the library stores them) and owned by whoever
//!   checks: a [`Session`] or a [`Checker`].
//! * [`Checker`] — one query: deformation, bounds (16)-(21), tracking error (22)-(33),
//!   torque (34)/(36) per interval, and the [`Verdict`] in a serialisable [`Report`];
//!   [`Checker::prove`] answers only "certified feasible?" and stops at the first failure
//!   it finds (the fallbacks' failed attempts).
//! * [`nearest_entry`] / [`rank_entries`] — which entry to deform.
//! * [`run_fallbacks`] — when the check fails: gain tuning (37), more segments, another
//!   stored trajectory, then (only when allowed) retiming; the [`FallbackOutcome`] says what
//!   passed with which parameters, or that the motion must not be started.
//!
//! Without a library file, a checker on a stored trajectory (allocation-free once the
//! report's buffer has grown):
//!
//! ```
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! # let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
//! let arm = robot::Planar3::from_spec(&robot::RobotSpec::from_file(&root.join("configs/planar3.toml"))?);
//! let lib = library::read(&root.join("trajectories/paper.lib"))?;
//! let constants = std::sync::Arc::new(lib.constants.clone().expect("baked with its constants"));
//! let checker = deform::Checker::new(&arm, deform::Settings::default(), constants)?;
//! let stored = deform::StoredTrajectory::from_entry(&lib.entries[0])?; // once per entry
//! let goal = deform::Goal::to_end([-0.23, 0.56, 0.64, -0.53, 0.66, 0.03]).with_motion_time(1.0);
//! let mut report = deform::Report::default();
//! checker.check_into(&stored, &goal, &mut report)?;
//! assert!(report.kinematic_ok && !report.intervals.is_empty());
//! # Ok(())
//! # }
//! ```
//!
//! # Bounds and why each is sound
//!
//! | quantity | paper-style | sound, used for the verdict |
//! |---|---|---|
//! | xdot_d, xddot_d | (20) with 1/Delta: stored sup + max Bernstein coefficient of delta', delta'' | exact sup of the quadratic / linear sum on the interval, enclosed in rigorous arithmetic |
//! | qdot_d, qddot_d | (21): s_max, j_max from the workspace analysis | interval IK of the task box, J^-1 and (12) over the q box |
//! | workspace | — | interval IK proves q2 in [q2_min, q2_max] on the whole interval (bisection), never sampled |
//! | e, edot | (32) H2 norms (invalid for amplitudes, docs/method.md §5; reported) | L1 norms of the impulse responses (Young's inequality), closed form for every damping |
//! | u = kv edot + kp e | kv \|edot\| + kp \|e\| | L1 norm of (kv s + kp)/(s^2 + kv s + kp): 1 + 2/e^2 for critical damping |
//! | tau | (34) scalar, and per joint with row constants | per joint, one interval evaluation of the commanded torque over (Q + E, Qdot + Edot, Qddot + U), bisected where loose, intersected with its mean-value form (module `mvf`) and refined where it decides the verdict ([`Refinement`]) |
//!
//! The global constants are suprema by interval branch-and-bound (or exact closed forms), the
//! online enclosures are interval/ball evaluations of the exact reference [`retarget`]
//! defines (the LTE closed form), and the tests check all of them against independent truth:
//! a discrete LTE solve, dense sampling, 10^5 random configurations, numerically integrated
//! impulse responses, and the closed-loop simulator of the `sim` crate with its standard
//! disturbance set (zero violations).
//!
//! Where the paper is wrong the crate follows docs/method.md §5: the 1/Delta factors of (18)-(20), the
//! L1 (not H2) norm for amplitude bounds of the tracking error, (33) with kv |edot|, and
//! per-joint torque bounds. The verdict uses the sound per-joint interval bound by default;
//! the paper's scalar is always computed alongside (on this robot it is about five orders of
//! magnitude above the simulated torque).
//!
//! # Cost
//!
//! A query is dominated by the interval evaluations (IK, J^-1, dynamics) on the ~50 intervals
//! of the superimposed grid (K = 16, N = 40), plus bisections: [`Settings::split_depth`]
//! trades speed for tightness ([`Report::evaluations`] counts them).

#![warn(missing_docs)]
// Index loops mirror the subscripts of the formulas they implement.
#![allow(clippy::needless_range_loop)]
// `!(a <= b)` is deliberate: it is true for NaN, so a NaN never passes a check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod check;
// Public for the benches' micro-benchmarks of the closed form; not part of the API.
#[doc(hidden)]
pub mod closed;
pub mod constants;
mod error;
mod fallback;
mod fast;
mod grid;
mod ik;
mod joint;
mod joint_space;
mod lte;
mod mvf;
mod paper;
mod poly;
mod select;
mod session;
mod stored;
mod tracking;

pub use check::{
    Binding, BoundKind, Checker, DEFAULT_REFINE_BUDGET, Evaluator, FirstFailure, IN_FACT_GUARD,
    IntervalReport, KindVerdict, MAX_REFINE_BUDGET, PointOver, Proof, REFINE_DEPTH, Refinement, Report,
    SCREEN_GUARD, Settings, TrackingReport, Verdict,
};
pub use constants::{SampledConstants, WorkspaceConstants};
pub use error::{Boundary, DeformError};
pub use fallback::{
    Attempt, FallbackOutcome, FallbackPlan, FallbackStep, GainPoint, GainSearch, GainTuning, Peak, PlanError,
    RetimeSearch, StepRecord, StepStatus, critically_damped, minimax_objective, pattern_search,
    run_fallbacks, tune_gains, undisturbed_peak,
};
pub use grid::{GridInterval, SuperimposedGrid, superimposed_grid};
pub use joint::JointSampler;
pub use joint_space::{
    Dual2, JOINT_REFINE_BUDGET, JointBinding, JointChecker, JointDeformed, JointGoal, JointIntervalReport,
    JointReport, JointSettings, JointStored, JointTracking, JointVerdict, LIMIT_DEPTH, LimitKind,
    joint_retarget,
};
pub use lte::{Deformed, Goal, retarget};
pub use select::{Candidate, EntryMetric, nearest_entry, nearest_entry_with, rank_entries};
pub use session::{Answer, Request, Selection, Session, SessionError};
pub use stored::{StoredTrajectory, summarize_intervals};
pub use tracking::{ErrorGains, Gains, impulse_l1};

/// The shipped robot, for unit tests.
#[cfg(test)]
pub(crate) fn test_arm() -> robot::Planar3 {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/planar3.toml");
    robot::Planar3::from_spec(&robot::RobotSpec::from_file(&path).expect("shipped robot file loads"))
}
