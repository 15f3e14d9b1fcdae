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
