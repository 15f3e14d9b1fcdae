//! Deformation and sound bounds in joint space, for any serial chain ([`robot::Chain`]):
//! the paper's §IV-§V with the state (q, qdot) instead of the task-space pose (issue 12 §3).
//!
//! * [`JointStored`] — a [`library::JointEntry`] prepared for deformation: the piecewise
//!   cubic Hermite q_o through (q_j, qdot_j) per joint.
//! * [`joint_retarget`] / [`JointDeformed`] — q_d(t) = q_o(t tf / t_h) + D(t), D per joint
//!   the cubic meeting the boundary deltas ((8) per joint); [`JointDeformed::sample`] is the
//!   function every bound encloses.
//! * [`JointChecker`] — the bounds on every interval of the superimposed grid and the
//!   [`JointVerdict`] in a serialisable [`JointReport`].
//!
//! # The bounds and why each is sound
//!
//! | quantity | bound |
//! |---|---|
//! | q_d, qdot_d, qddot_d | per interval, the Bernstein hull of the deformed cubic and the exact ranges of its quadratic and linear derivatives (1/Delta built in), in rigorous ball/interval arithmetic |
//! | position, velocity limits | proven on those boxes, bisected in time; a sampled point outside decides "in fact" |
//! | e, edot, u | the L1 impulse-response bound: W_i = d_bar sup rowsum_i \|M^-1\| over the q boxes inflated by the error itself (a fixed point), with \|M^-1\| bounded by interval CRBA and a preconditioned Neumann bound (module `minv`), never sampled |
//! | commanded torque | interval RNEA with friction over (Q + E, Qdot + Edot, Qddot + U), intersected with its centred form (module `mvf`: time and error directions), bisected in time where it exceeds a limit, within a budget |
//!
//! Every box encloses the f64-defined reference of [`JointDeformed`] for every real time
//! of its interval; every robot algorithm is evaluated in outward-rounded intervals, so
//! by the inclusion property its result contains the exact value for every point of the
//! input boxes. The tracking boxes contain every e(t), edot(t), u(t) that a disturbance
//! |tau_d,i| <= d_bar can cause from e(0) = edot(0) = 0 (docs/method.md §5), so for every
//! such disturbance the commanded torque stays inside the reported enclosure.

mod check;
mod lte;
mod minv;
mod mvf;
mod stored;

pub use check::{
    JOINT_REFINE_BUDGET, JointBinding, JointChecker, JointIntervalReport, JointReport, JointSettings,
    JointTracking, JointVerdict, LIMIT_DEPTH, LimitKind,
};
pub use lte::{JointDeformed, JointGoal, joint_retarget};
pub use mvf::Dual2;
pub use stored::JointStored;
