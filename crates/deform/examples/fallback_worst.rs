//! One run of the fallbacks' worst case (the `shipped-none` scenario of
//! `configs/scenarios.toml` with retiming allowed: every step tried, none passes) and one
//! plain query (docs/method.md §4's `paper-deform`), for instruction counts:
//!
//! ```sh
//! cargo build --release -p deform --example fallback_worst
//! valgrind --tool=callgrind --toggle-collect='*run_fallbacks*' target/release/examples/fallback_worst
//! valgrind --tool=callgrind --toggle-collect='*check_into*' target/release/examples/fallback_worst
//! ```
//!
//! (`benches/fallback.rs` times the same run.) On the shipped library when it exists, else on
//! the CLI tests' two entries and their `fixture-none` scenario.

#[path = "../tests/fixture/mod.rs"]
mod fixture;

use deform::{FallbackPlan, Goal, Report, Settings, StoredTrajectory, nearest_entry, run_fallbacks};
use std::hint::black_box;

fn main() {
    let arm = fixture::arm();
    let (source, entries) = fixture::entries(&arm);
    let name = match source {
        fixture::Source::Shipped => "shipped-none",
        fixture::Source::Fixture => "fixture-none",
    };
    let text = std::fs::read_to_string(fixture::root().join("configs/scenarios.toml")).unwrap();
    let v: toml::Table = toml::from_str(&text).unwrap();
    let s = v["scenario"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"].as_str() == Some(name))
        .unwrap();
    let end: Vec<f64> = s["goal"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_float().unwrap())
        .collect();
    let end: [f64; 6] = end.try_into().unwrap();
    let goal = Goal::to_end(end).with_motion_time(s["t_h"].as_float().unwrap());
    let settings = Settings::default().d_bar(s["d_bar"].as_float().unwrap());
    let chosen = nearest_entry(&entries, &end, None).unwrap();
    let plan = FallbackPlan::paper().allow_retime(true);
    // the constants cache is filled before the counted calls
    let checker = fixture::checker(&arm, Settings::default()).unwrap();
    let out = black_box(
        run_fallbacks(
            &arm,
            &fixture::constants(&arm),
            &entries,
            chosen,
            &goal,
            &settings,
            &plan,
        )
        .unwrap(),
    );
    println!("{name}: {} checks; {}", out.checks, out.summary());
    // the plain query
    let paper = Goal::to_end([-0.23, 0.56, 0.64, -0.53, 0.66, 0.03]).with_motion_time(1.0);
    let q = nearest_entry(&entries, &[-0.23, 0.56, 0.64, -0.53, 0.66, 0.03], None).unwrap();
    let stored = StoredTrajectory::from_entry(&entries[q]).unwrap();
    let mut report = Report::default();
    checker
        .check_into(black_box(&stored), &paper, &mut report)
        .unwrap();
    println!(
        "paper-deform: {:?}, {} evaluations",
        report.verdict, report.evaluations
    );
}
