//! The sampled joint-space campaign: a dozen random retargets per arm of the hand-made
//! reference library (campaign::joint::reference_entries), at d_bar = 0 and at 0.1 x the
//! smallest torque limit (1.2 N m on the Panda, 2.8 N m on the UR5), one of them under the
//! full disturbance set: no simulated torque outside its sound enclosure, no error above its
//! tracking bound, no failure, no wrong "feasible".

use campaign::joint::{JointConfig, reference_entries, run_joint};
use std::path::Path;

fn chain(name: &str) -> robot::Chain {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../robots/{name}.toml"));
    robot::Chain::from_file(&p).expect("shipped robot file")
}

fn sampled(name: &str, d_bar: f64) {
    let ch = chain(name);
    let entries = reference_entries(&ch).expect("a reference motion for the shipped arm");
    let cfg = JointConfig {
        retargets: 12,
        seed: 3,
        d_bars: vec![0.0, d_bar],
        full_every: 12,
        ..JointConfig::default()
    };
    let r = run_joint(&ch, &entries, &cfg).expect("the campaign runs");
    eprintln!(
        "{}",
        campaign::joint::joint_markdown(&r, "hand-made reference library")
    );
    for (case, o) in &r.violations {
        eprintln!("{case:?}\n{o:?}");
    }
    assert_eq!(r.retargets, 12);
    for s in &r.summaries {
        assert_eq!(
            s.torque_violations, 0,
            "{name} d_bar {}: torque enclosure left",
            s.d_bar
        );
        assert_eq!(
            s.tracking_violations, 0,
            "{name} d_bar {}: tracking bound exceeded",
            s.d_bar
        );
        assert_eq!(s.failures, 0, "{name} d_bar {}: failures", s.d_bar);
        assert_eq!(
            s.wrong_feasible, 0,
            "{name} d_bar {}: proven feasible, not in simulation",
            s.d_bar
        );
        // a sound bound is never below the simulated peak on the binding joint
        assert!(s.ratio.min >= 1.0, "{name} d_bar {}: {:?}", s.d_bar, s.ratio);
        assert!(s.simulations >= s.retargets);
    }
    // the disturbed run did simulate the reduced set plus one full set
    assert!(r.summaries[1].simulations > 12 * 10, "{:?}", r.summaries[1]);
}

#[test]
fn panda_sampled_campaign_has_no_sound_violation() {
    sampled("panda", 1.2);
}

#[test]
fn ur5_sampled_campaign_has_no_sound_violation() {
    sampled("ur5", 2.8);
}

/// The comparison itself: a simulated torque above torque_hi or below torque_lo (beyond the
/// slack, or only with it: `strict` tells), a NaN, and an error above its bound are each
/// reported; values inside are not.
#[test]
fn violations_are_found_on_both_sides_and_for_nan() {
    use campaign::joint::{Bound, JointComparison, violations};
    let mut report = deform::JointReport::default();
    for _ in 0..2 {
        report.intervals.push(deform::JointIntervalReport {
            torque_lo: vec![-1.0, -2.0],
            torque_hi: vec![1.0, 2.0],
            ..Default::default()
        });
    }
    report.tracking.e_max = vec![0.1, 0.1];
    report.tracking.edot_max = vec![1.0, 1.0];
    let mut c = JointComparison::new(2, 2);
    c.lo = vec![vec![-0.5, -1.0], vec![-1.5, f64::NAN]];
    c.hi = vec![vec![0.95, 1.0], vec![0.0, f64::NAN]];
    c.slack = vec![vec![0.1, 0.0], vec![0.0, 0.0]];
    c.e = vec![0.05, 0.2];
    c.edot = vec![0.5, 0.5];
    let v = violations(&report, &c);
    let cells: Vec<(Bound, usize, usize, bool)> = v
        .iter()
        .map(|x| (x.bound, x.interval, x.joint, x.strict))
        .collect();
    assert_eq!(
        cells,
        vec![
            (Bound::TorqueHi, 0, 0, false), // 0.95 + 0.1 > 1: only with the slack
            (Bound::TorqueHi, 1, 1, true),  // NaN
            (Bound::TorqueLo, 1, 0, true),  // -1.5 < -1
            (Bound::TorqueLo, 1, 1, true),  // NaN
            (Bound::Error, 0, 1, true),
        ]
    );
}
