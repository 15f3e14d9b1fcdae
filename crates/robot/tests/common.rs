//! Shared fixtures for the robot tests.
#![allow(dead_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot::{Planar3, RobotSpec};
use std::path::PathBuf;

/// The shipped robot file.
pub fn shipped_spec() -> RobotSpec {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/planar3.toml");
    RobotSpec::from_file(&path).expect("shipped robot file loads")
}

/// The shipped robot.
pub fn planar3() -> Planar3 {
    Planar3::from_spec(&shipped_spec())
}

/// A seeded generator, so failures reproduce.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A random configuration inside the workspace.
pub fn random_q(r: &mut ChaCha8Rng, arm: &Planar3) -> [f64; 3] {
    [
        r.random_range(-std::f64::consts::PI..std::f64::consts::PI),
        r.random_range(arm.q2_min..arm.q2_max),
        r.random_range(-std::f64::consts::PI..std::f64::consts::PI),
    ]
}

/// A random vector with components in [-s, s].
pub fn random_vec(r: &mut ChaCha8Rng, s: f64) -> [f64; 3] {
    [
        r.random_range(-s..s),
        r.random_range(-s..s),
        r.random_range(-s..s),
    ]
}

/// Wraps an angle to (-pi, pi].
pub fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let w = a - t * (a / t).round();
    if w <= -std::f64::consts::PI { w + t } else { w }
}
