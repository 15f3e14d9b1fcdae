//! The trajectory library: the entries the offline stage bakes and the online stage deforms.
//!
//! [`types`] holds the data; [`format`] is the one file format (header, checksum, bincode),
//! kept in one module so that a format change stays small.

pub mod format;
pub mod types;

pub use format::{LibraryError, read, read_for_robot, write};
pub use types::*;

use serde::{Deserialize, Serialize};

/// A trajectory library: the robot it was baked for and its entries, in batch order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Library {
    /// Robot name.
    pub robot_name: String,
    /// [`robot_fingerprint`] of the robot the entries were baked for.
    pub robot_fingerprint: [u8; 32],
    /// The entries.
    pub entries: Vec<Entry>,
}

/// A fingerprint of every parameter of the robot model (BLAKE3 over their bit patterns),
/// so that a library baked for other parameters is refused.
pub fn robot_fingerprint(arm: &robot::Planar3) -> [u8; 32] {
    let mut h = blake3::Hasher::new();
    h.update(b"planar3-v1");
    h.update(arm.name.as_bytes());
    let groups = [
        arm.length,
        arm.mass,
        arm.com,
        arm.inertia,
        arm.viscous,
        arm.coulomb,
        arm.armature,
        arm.tau_max,
    ];
    for g in groups {
        for v in g {
            h.update(&v.to_le_bytes());
        }
    }
    for v in [arm.friction_smoothing, arm.gravity, arm.q2_min, arm.q2_max] {
        h.update(&v.to_le_bytes());
    }
    *h.finalize().as_bytes()
}
