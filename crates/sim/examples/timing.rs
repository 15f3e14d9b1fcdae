//! Wall time of a 1 s closed-loop simulation at the default 0.5 ms step (2000 RK4 steps).
//!
//! Run with `cargo run --release -p sim --example timing`; prints the best of 50 runs.

use robot::{Planar3, RobotSpec};
use sim::{DEFAULT_STEP, DisturbanceModel, Gains, JointPolynomial, simulate};
use std::path::Path;

fn main() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/planar3.toml");
    let arm = Planar3::from_spec(&RobotSpec::from_file(&path).expect("robot file"));
    let r = JointPolynomial::quintic([0.2, 1.3, -0.6], [0.9, 0.7, 0.3], 1.0);
    let mut best = f64::INFINITY;
    for _ in 0..50 {
        let mut d = DisturbanceModel::Constant([0.01; 3]);
        let start = std::time::Instant::now();
        let rec = simulate(&arm, &r, &Gains::PAPER, &mut d, DEFAULT_STEP).expect("simulation");
        best = best.min(start.elapsed().as_secs_f64());
        std::hint::black_box(rec);
    }
    println!(
        "1 s at {} ms: best of 50 = {:.3} ms",
        DEFAULT_STEP * 1e3,
        best * 1e3
    );
}
