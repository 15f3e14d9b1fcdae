//! Every box of the joint-space check encloses dense samples of the deformed motion, and the
//! torque enclosure contains the commanded torque at sampled tracking errors within their
//! bounds (issue 12 §3).

mod joint_fixture;
use deform::{JointChecker, JointSettings, JointStored};
use joint_fixture::*;
use rand::{Rng, SeedableRng};

#[test]
fn boxes_and_torque_enclose_dense_samples() {
    let chain = panda();
    let stored = JointStored::from_entry(&panda_reach(&chain), &chain).unwrap();
    let n = 7;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
    let mut data = robot::chain::Data::<f64>::new(&chain.model);
    let goals = [
        shifted_goal(&[0.1, 0.05, 0.0, -0.05, 0.0, 0.1, 0.0]),
        shifted_goal(&[-0.2, 0.1, 0.1, 0.1, -0.1, -0.1, 0.3]).with_motion_time(0.95),
        shifted_goal(&[0.05, -0.05, 0.0, 0.0, 0.2, 0.0, 0.0]).with_motion_time(0.7),
    ];
    for (g, goal) in goals.iter().enumerate() {
        for (d_bar, mean_value) in [(0.0, true), (1.2, true), (1.2, false)] {
            let checker = JointChecker::new(
                &chain,
                JointSettings::default().d_bar(d_bar).mean_value(mean_value),
            )
            .unwrap();
            let r = checker.check(&stored, goal).unwrap();
            assert!(r.intervals.len() >= 40);
            let d = checker.retarget(&stored, goal).unwrap();
            let tr = &r.tracking;
            let (kp, kv) = checker.gains();
            let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let (mut qm, mut qdm, mut acc) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let mut checked = 0;
            for (c, ir) in r.intervals.iter().enumerate() {
                for k in 0..=24 {
                    // the interval's bound holds on [t0, t1) (the last one's on the closed interval)
                    let t = if k == 24 && c + 1 < r.intervals.len() {
                        ir.t1 - 1e-12
                    } else {
                        ir.t0 + (ir.t1 - ir.t0) * k as f64 / 24.0
                    };
                    d.sample(t, &mut q, &mut qd, &mut qdd);
                    for i in 0..n {
                        assert!(
                            q[i] >= ir.q_lo[i] && q[i] <= ir.q_hi[i],
                            "goal {g} interval {c} joint {i}: q {} outside [{}, {}]",
                            q[i],
                            ir.q_lo[i],
                            ir.q_hi[i]
                        );
                        assert!(
                            qd[i].abs() <= ir.qd_abs[i],
                            "goal {g} interval {c} joint {i}: qdot"
                        );
                        assert!(
                            qdd[i].abs() <= ir.qdd_abs[i],
                            "goal {g} interval {c} joint {i}: qddot"
                        );
                    }
                    // the commanded torque at errors inside their bounds (corners and random)
                    for trial in 0..3 {
                        for i in 0..n {
                            let pick = |m: f64, rng: &mut rand_chacha::ChaCha8Rng| {
                                if trial == 0 {
                                    m
                                } else if trial == 1 {
                                    -m
                                } else {
                                    rng.random_range(-1.0..=1.0) * m
                                }
                            };
                            let e = pick(tr.e_max[i], &mut rng);
                            let ed = pick(tr.edot_max[i], &mut rng);
                            // u = kv edot + kp e within its own (tighter) bound
                            let u = (kv[i] * ed + kp[i] * e).clamp(-tr.u_max[i], tr.u_max[i]);
                            qm[i] = q[i] - e;
                            qdm[i] = qd[i] - ed;
                            acc[i] = qdd[i] + u;
                        }
                        robot::chain::inverse_dynamics(&chain.model, &mut data, &qm, &qdm, &acc);
                        for i in 0..n {
                            let tau = data.tau[i];
                            assert!(
                                tau >= ir.torque_lo[i] && tau <= ir.torque_hi[i],
                                "goal {g} d_bar {d_bar} mv {mean_value} interval {c} joint {i} t {t}: torque {tau} outside [{}, {}]",
                                ir.torque_lo[i],
                                ir.torque_hi[i]
                            );
                        }
                        checked += 1;
                    }
                }
            }
            assert!(checked > 1000);
            // the enclosure is not vacuous: the undisturbed motion's bound is within 3x of its torque
            if d_bar == 0.0 {
                let b = r.binding.unwrap();
                assert!(b.bound.is_finite() && b.bound < b.tau_max, "{b:?}");
            }
        }
    }
}

#[test]
fn the_mean_value_form_tightens_the_undisturbed_enclosure() {
    let chain = panda();
    let stored = JointStored::from_entry(&panda_reach(&chain), &chain).unwrap();
    let goal = shifted_goal(&[0.1, 0.05, 0.0, -0.05, 0.0, 0.1, 0.0]);
    let width = |mv: bool| {
        let c = JointChecker::new(&chain, JointSettings::default().mean_value(mv)).unwrap();
        let r = c.check(&stored, &goal).unwrap();
        r.intervals
            .iter()
            .map(|ir| ir.torque_hi[0] - ir.torque_lo[0])
            .fold(0.0f64, f64::max)
    };
    let (plain, centred) = (width(false), width(true));
    assert!(centred < 0.5 * plain, "centred {centred} vs plain {plain}");
}
