//! The planar 3R robot of docs/method.md §1 (its description file, forward and inverse kinematics,
//! Jacobians and rigid-body dynamics in closed form) and [`chain`], a general serial chain
//! read from URDF with Featherstone's algorithms on [`spatial`] vectors.
//!
//! Every formula is written once, generic over [`Scalar`]: `f64` for values, `num-dual`
//! numbers for exact derivatives, [`Interval`] for sound enclosures over boxes of states.

pub mod chain;
pub mod config;
mod fingerprint;
pub mod gains;
pub mod interval;
pub mod model;
pub mod scalar;
pub mod spatial;

pub use chain::Chain;
pub use config::{ConfigError, RobotSpec};
pub use gains::Gains;
pub use interval::Interval;
pub use model::{DOF, IkError, Mat3, Planar3, Vec3, mat_vec, solve3};
pub use scalar::Scalar;
