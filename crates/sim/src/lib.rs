//! Closed-loop simulation of docs/method.md §2, the independent truth for the torque bounds.
//!
//! The robot tracks a desired joint trajectory ([`Reference`]) under computed torque with an
//! outer PD loop ([`Gains`]); the plant is the same rigid-body model plus a bounded
//! disturbance torque ([`Disturbance`], [`DisturbanceSet::standard`]). [`simulate()`]
//! integrates it with fixed-step RK4 (step <= 1 ms), holding the disturbance constant over
//! each step so that |tau_d,i(t)| <= d_bar holds at every instant, and records the commanded
//! torque at every step point. [`max_abs_torque_per_interval`] turns a record into the
//! per-interval maxima a bound checker compares against. [`joint_space`] is the same loop for
//! any arm with n joints (a `robot::Chain`, or planar3 behind the same [`joint_space::Plant`]
//! trait).

pub mod compare;
pub mod controller;
pub mod disturbance;
pub mod joint_space;
pub mod reference;
pub mod simulate;

pub use compare::{IntervalMaxima, Row, exceedances};
pub use controller::{ErrorDynamics, Gains, commanded_torque, feedback};
pub use disturbance::{
    At, Disturbance, DisturbanceModel, DisturbanceSet, NamedDisturbance, RandomBangBang, SignFeedback,
    Signal, SimSetup, StepState, Target, WorstCase,
};
pub use reference::{FnReference, JointPolynomial, Reference};
pub use simulate::{
    DEFAULT_STEP, MAX_STEP, Record, SimError, interpolation_slack, interval_maxima,
    max_abs_torque_per_interval, simulate, torque_between_steps,
};
