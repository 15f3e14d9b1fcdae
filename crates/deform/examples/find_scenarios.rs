//! Searches the goals of `configs/scenarios.toml`: goals around the library's entries whose
//! check fails and that exactly one fallback rescues (gains, segments, another trajectory,
//! retiming), and one that nothing rescues.
//!
//!   cargo run --release -p deform --example find_scenarios [-- SAMPLES]
//!
//! Deterministic: families of goals through docs/method.md §4's `paper-deform` end (its end velocity
//! scaled, its end rotation rate raised) for d_bar = 0.01, 0.1, 0.2, then seeded random goals
//! around that end. Every goal runs the full plan with retiming allowed (`run_fallbacks`); a
//! candidate is kept for its class only when it is robust (the deciding margins clear zero by
//! the amounts below, so that the verdicts do not hang on the last digits of a solve), and the
//! one nearest to `paper-deform`'s end (by the selection metric) is printed as TOML.
#![allow(clippy::needless_range_loop)]

#[path = "../tests/fixture/mod.rs"]
mod fixture;

use deform::{
    EntryMetric, FallbackOutcome, FallbackPlan, FallbackStep, Goal, Settings, StepStatus, nearest_entry,
    run_fallbacks,
};
use rand::{Rng, SeedableRng};

const DEFORM_END: [f64; 6] = [-0.23, 0.56, 0.64, -0.53, 0.66, 0.03];

/// A goal and what the plan made of it.
struct Candidate {
    end: [f64; 6],
    d_bar: f64,
    t_h: f64,
    chosen: usize,
    out: FallbackOutcome,
    distance: f64,
}

/// The class of an outcome if it is robust, else `None`.
fn class(out: &FallbackOutcome) -> Option<&'static str> {
    let base = out.base.relative_margin;
    let acc = out.accepted.as_ref().map(|a| a.relative_margin);
    // every step before the rescuing one must fail clearly
    let earlier_fail = |upto: FallbackStep, by: f64| {
        out.steps.iter().take_while(|s| s.step != upto).all(|s| {
            s.status == StepStatus::Skipped || s.best.as_ref().is_none_or(|b| b.relative_margin <= -by)
        })
    };
    match out.rescued_by {
        None if out.base.feasible => (base >= 0.05).then_some("base"),
        None => {
            let clear = out
                .steps
                .iter()
                .all(|s| s.best.as_ref().is_none_or(|b| b.relative_margin <= -0.02));
            // the worst case for time: nothing pruned, every step ran to its cap
            let pruned = out.steps.iter().any(|s| s.status == StepStatus::Skipped);
            clear.then_some(if pruned { "none-pruned" } else { "none" })
        }
        Some(FallbackStep::Gains) => (base <= -0.002 && acc? >= 0.002).then_some("gains"),
        Some(FallbackStep::Segments) => {
            (earlier_fail(FallbackStep::Segments, 0.005) && acc? >= 0.005).then_some("segments")
        }
        Some(FallbackStep::OtherTrajectory) => {
            (earlier_fail(FallbackStep::OtherTrajectory, 0.01) && acc? >= 0.01).then_some("other-trajectory")
        }
        Some(FallbackStep::Retime) => {
            let s = out.accepted.as_ref()?.stretch;
            (earlier_fail(FallbackStep::Retime, 0.005) && s >= 1.05).then_some("retime")
        }
    }
}

fn main() {
    let samples: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(6000);
    let arm = fixture::arm();
    let (source, entries) = fixture::entries(&arm);
    eprintln!("library: {source:?}, {} entries", entries.len());
    let plan = FallbackPlan::paper().allow_retime(true);
    let metric = EntryMetric::default();
    let mut best: std::collections::BTreeMap<&'static str, Candidate> = Default::default();
    let mut counts: std::collections::BTreeMap<String, usize> = Default::default();
    let mut consider = |end: [f64; 6], d_bar: f64, t_h: f64| {
        let Some(chosen) = nearest_entry(&entries, &end, None) else {
            return;
        };
        let goal = Goal::to_end(end).with_motion_time(t_h);
        let settings = Settings::default().d_bar(d_bar);
        let Ok(out) = run_fallbacks(
            &arm,
            &fixture::constants(&arm),
            &entries,
            chosen,
            &goal,
            &settings,
            &plan,
        ) else {
            return;
        };
        let key = out
            .rescued_by
            .map_or(if out.feasible { "base" } else { "none" }, |s| s.name());
        *counts.entry(key.to_string()).or_default() += 1;
        let Some(c) = class(&out) else {
            return;
        };
        // prefer goals near paper-deform's; a tenth of a metre per second of motion time
        let distance = metric.distance_squared(&end, &DEFORM_END).sqrt() + 0.1 * (t_h - 1.0).abs();
        if best.get(c).is_none_or(|b| distance < b.distance) {
            best.insert(
                c,
                Candidate {
                    end,
                    d_bar,
                    t_h,
                    chosen,
                    out,
                    distance,
                },
            );
        }
    };
    let round = |v: f64| (v * 1000.0).round() / 1000.0;
    // families through paper-deform's end
    for d_bar in [0.01, 0.1, 0.2] {
        for k in 0..=80 {
            let s = 1.0 + 4.0 * k as f64 / 80.0;
            let e = DEFORM_END;
            consider(
                [e[0], e[1], e[2], round(e[3] * s), round(e[4] * s), e[5]],
                d_bar,
                1.0,
            );
        }
        for k in 0..=80 {
            let w = 8.0 * k as f64 / 80.0;
            let e = DEFORM_END;
            consider([e[0], e[1], e[2], e[3], e[4], round(w)], d_bar, 1.0);
        }
        // the same end asked faster
        for k in 0..=75 {
            consider(DEFORM_END, d_bar, round(0.25 + 0.75 * k as f64 / 75.0));
        }
    }
    // seeded random goals around paper-deform's end
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20240611);
    for _ in 0..samples {
        let e = DEFORM_END;
        let end = [
            round(e[0] + rng.random_range(-0.35..0.35)),
            round(e[1] + rng.random_range(-0.45..0.2)),
            round(e[2] + rng.random_range(-3.0..3.0)),
            round(rng.random_range(-1.5..1.5)),
            round(rng.random_range(-1.5..1.5)),
            round(rng.random_range(-5.0..5.0)),
        ];
        if arm.inverse_kinematics(&[end[0], end[1], end[2]]).is_err() {
            continue;
        }
        let t_h = [0.5, 0.6, 0.7, 0.8, 1.0, 1.0, 1.0][rng.random_range(0..7)];
        consider(end, [0.01, 0.1, 0.2][rng.random_range(0..3)], t_h);
    }
    eprintln!("outcomes: {counts:?}");
    let library = match source {
        fixture::Source::Shipped => "shipped",
        fixture::Source::Fixture => "fixture",
    };
    for (&c, cand) in &best {
        let o = &cand.out;
        println!("# {}", o.summary());
        for s in &o.steps {
            let b = s.best.as_ref().map_or(f64::NAN, |b| b.relative_margin);
            println!(
                "#   {}: {:?}, best margin {b:.4}, {} checks",
                s.step, s.status, s.checks
            );
        }
        if let Some(p) = o.undisturbed {
            println!(
                "#   undisturbed peak {:.3} x joint {}'s limit",
                p.ratio,
                p.joint + 1
            );
        }
        println!("[[scenario]]");
        println!("name = \"{library}-{c}\"");
        println!("library = \"{library}\"");
        println!("library_entries = {}", entries.len());
        println!("goal = {:?}", cand.end);
        println!("t_h = {:?}", cand.t_h);
        println!("d_bar = {:?}", cand.d_bar);
        println!(
            "allow_retime = {}",
            matches!(c, "retime" | "none" | "none-pruned")
        );
        println!(
            "expected_verdict = \"{}\"",
            if o.feasible { "feasible" } else { "infeasible" }
        );
        println!(
            "expected_step = \"{}\"",
            match c {
                "none-pruned" => "none",
                x => x,
            }
        );
        println!("chosen_entry = \"{}\"", entries[cand.chosen].name);
        println!("base_margin = {:.4}", o.base.relative_margin.max(-1e3));
        if let Some(a) = &o.accepted {
            println!("accepted_entry = \"{}\"", a.entry_name);
            println!("accepted_segments = {}", a.segments);
            println!("accepted_kp = {:?}", a.gains.kp);
            println!("accepted_t_h = {:.6}", a.motion_time);
            println!("accepted_margin = {:.4}", a.relative_margin);
        }
        println!("checks = {}", o.checks);
        println!();
    }
}
