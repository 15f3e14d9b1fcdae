//! The closed-loop simulation of docs/method.md §2 for any arm, the number of joints n a
//! runtime value (issue 12 §4): computed torque + PD on the measured state,
//! tau = M(q)(qddot_d + kv edot + kp e) + C qdot + G + F, the plant
//! qddot = FD(q, qdot, tau + tau_d), RK4 with step <= 0.5 ms, under the disturbance set of
//! [`crate::disturbance`] generalised to n joints.
//!
//! The robot is a [`Plant`]: [`ChainPlant`] (RNEA with friction for the command, ABA for the
//! plant) for a `robot::Chain`, [`Planar3Plant`] (the closed form) for planar3. On planar3 the
//! n-joint path reproduces [`crate::simulate()`]'s records bit for bit (tests/joint_space.rs);
//! the `[f64; 3]` API stays for the task-space pipeline that is built on it.

// Index loops mirror the per-joint subscripts of the math (and of crate::disturbance).
#![allow(clippy::needless_range_loop)]

mod disturbance;
mod plant;
mod reference;
mod simulate;

pub use disturbance::{
    JointDisturbance, JointDisturbanceModel, JointDisturbanceSet, JointNamedDisturbance, JointRandomBangBang,
    JointSimSetup, JointStepState, JointWorstCase,
};
pub use plant::{ChainPlant, Planar3Plant, Plant};
pub use reference::{Fixed3, JointQuintic, JointReference};
#[doc(hidden)]
pub use simulate::simulate_joint_with_max;
pub use simulate::{
    JOINT_MAX_STEP, JointRecord, PLANAR3_MAX_STEP, joint_interval_extremes, joint_interval_maxima,
    joint_torque_between_steps, simulate_joint,
};
