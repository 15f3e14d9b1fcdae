//! Shared fixtures for the chain tests: the shipped robot files and seeded random states.
#![allow(dead_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot::chain::{Chain, Model};
use std::path::PathBuf;

/// The shipped robot names.
pub const ROBOTS: [&str; 3] = ["planar3", "panda", "ur5"];

/// The repository's `robots/` folder.
pub fn robots_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots")
}

/// A shipped robot file, loaded.
pub fn load(name: &str) -> Chain {
    let path = robots_dir().join(format!("{name}.toml"));
    Chain::from_file(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A shipped chain.
pub fn model(name: &str) -> Model {
    load(name).model
}

/// A seeded generator, so failures reproduce.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A random state (q within the limits, clamped to [-pi, pi]; |qdot| <= 3; |qddot| <= 5).
pub fn random_state(r: &mut ChaCha8Rng, m: &Model) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let pi = std::f64::consts::PI;
    let q = m
        .joints
        .iter()
        .map(|j| r.random_range(j.q_min.max(-pi)..=j.q_max.min(pi)))
        .collect();
    let qd = m.joints.iter().map(|_| r.random_range(-3.0..3.0)).collect();
    let qdd = m.joints.iter().map(|_| r.random_range(-5.0..5.0)).collect();
    (q, qd, qdd)
}

/// The criterion of the comparisons with outside values (Pinocchio, the closed form):
/// `|a - b| <= tol * scale` with `scale` the largest magnitude in the quantity compared (a
/// vector or a matrix), so an entry that is small next to its neighbours is held to the
/// quantity's precision, not its own.
pub fn assert_close(what: &str, a: &[f64], b: &[f64], tol: f64) {
    assert_within(what, a, b, tol, 0.0);
}

/// [`assert_close`] with the scale at least 1: for quantities that can vanish as a whole (a
/// derivative, a Jacobian column at a singularity), where a relative test means nothing.
pub fn assert_near(what: &str, a: &[f64], b: &[f64], tol: f64) {
    assert_within(what, a, b, tol, 1.0);
}

fn assert_within(what: &str, a: &[f64], b: &[f64], tol: f64, floor: f64) {
    assert_eq!(a.len(), b.len(), "{what}: lengths differ");
    let scale = b.iter().fold(floor, |s, v| s.max(v.abs()));
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= tol * scale,
            "{what}[{i}]: {x:e} vs {y:e} (diff {:e}, allowed {:e})",
            (x - y).abs(),
            tol * scale
        );
    }
}
