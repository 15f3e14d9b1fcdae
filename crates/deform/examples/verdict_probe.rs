//! Where the sound bound overestimates: the issue-13 example goal on `trajectories/paper.lib`
//! at several split settings, against the densely sampled undisturbed torque.
//! `cargo run --release -p deform --example verdict_probe` (docs/BENCHMARKS.md, "Verdict power")
#[path = "../tests/fixture/mod.rs"]
mod fixture;

use deform::{Goal, JointSampler, Settings, StoredTrajectory};

fn main() {
    let arm = fixture::arm();
    let lib = library::read_for_robot(
        &fixture::root().join("trajectories/paper.lib"),
        &arm.fingerprint(),
        &arm.name,
    )
    .unwrap();
    let stored = StoredTrajectory::from_entry(&lib.entries[0]).unwrap();
    let end = [-0.26, 0.62, 0.55276, -0.608, 0.816, 0.0];
    let goal = Goal::to_end(end).with_motion_time(1.0);
    for d_bar in [0.01, 0.0, 0.1] {
        for (k, depth, tol, budget, mv) in [
            (16, 2, 0.05, 0, false),
            (16, 2, 0.05, 0, true),
            (16, 2, 0.05, 512, false),
            (16, 2, 0.05, 512, true),
            (16, 2, 0.02, 512, true),
            (16, 4, 0.05, 0, false),
            (16, 8, 0.05, 0, false),
            (16, 8, 0.05, 0, true),
            (16, 8, 0.001, 0, false),
            (1024, 2, 0.05, 512, true),
        ] {
            let c = fixture::checker(
                &arm,
                Settings::default()
                    .d_bar(d_bar)
                    .segments(k)
                    .split(depth, tol)
                    .refine_budget(budget)
                    .mean_value(mv),
            )
            .unwrap();
            let r = c.check(&stored, &goal).unwrap();
            // median of 21 runs (the machine is shared: the median, not the best, is reported)
            let mut times: Vec<f64> = (0..21)
                .map(|_| {
                    let t0 = std::time::Instant::now();
                    std::hint::black_box(c.check(&stored, &goal).unwrap());
                    t0.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            times.sort_by(f64::total_cmp);
            let dt = times[10];
            println!(
                "d_bar {d_bar} K {k} depth {depth} tol {tol} budget {budget} mv {mv}: max_bound {:?} evals {} feasible {} {:?} {dt:.3} ms (median of 21)",
                r.sound.max_bound, r.evaluations, r.feasible, r.refinement
            );
        }
    }
    let c = fixture::checker(&arm, Settings::default()).unwrap();
    let d = c.retarget(&stored, &goal).unwrap();
    let js = JointSampler::new(&arm, &d);
    let mut peak = [0.0f64; 3];
    let n = 200_000;
    for i in 0..=n {
        let t = d.motion_time() * i as f64 / n as f64;
        let (q, qd, qdd) = js.sample(t);
        let tau = arm.inverse_dynamics(&q, &qd, &qdd);
        for j in 0..3 {
            peak[j] = peak[j].max(tau[j].abs());
        }
    }
    println!("undisturbed dense peak {peak:?}");
}
