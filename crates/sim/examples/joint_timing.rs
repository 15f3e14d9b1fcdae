//! Wall time of one 0.8 s closed-loop simulation of the Panda and the UR5 at the default
//! 0.5 ms step (1600 RK4 steps: 4 x (RNEA + friction + ABA) and one CRBA per step), under a
//! constant disturbance. `cargo run --release -p sim --example joint_timing`; best of 20.

use sim::DEFAULT_STEP;
use sim::joint_space::{ChainPlant, JointDisturbanceModel, JointQuintic, simulate_joint};
use std::path::Path;

fn main() {
    for name in ["panda", "ur5"] {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../robots/{name}.toml"));
        let ch = robot::Chain::from_file(&p).expect("robot file");
        let n = ch.dof();
        let q0: Vec<f64> = ch
            .model
            .joints
            .iter()
            .map(|j| 0.5 * (j.q_min + j.q_max) - 0.2)
            .collect();
        let q1: Vec<f64> = q0.iter().map(|q| q + 0.4).collect();
        let r = JointQuintic::rest_to_rest(&q0, &q1, 0.8);
        let mut plant = ChainPlant::new(&ch.model);
        let mut best = f64::INFINITY;
        for _ in 0..20 {
            let mut d = JointDisturbanceModel::Constant(vec![1.0; n]);
            let start = std::time::Instant::now();
            let rec = simulate_joint(&mut plant, &r, &ch.gains, &mut d, DEFAULT_STEP).expect("simulation");
            best = best.min(start.elapsed().as_secs_f64());
            std::hint::black_box(rec);
        }
        println!(
            "{name}: 0.8 s at {} ms: best of 20 = {:.3} ms",
            DEFAULT_STEP * 1e3,
            best * 1e3
        );
    }
}
