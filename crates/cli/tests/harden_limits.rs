//! Per-entry solver limits: `--max-time` (wall clock, off by default, outside the problem
//! hash) and `--max-iter` (overrides `[solver] max_iter`, part of the hash). A limit reached
//! is that entry's stored failure with its reason; the batch goes on.
mod bake_util;
use bake_util::*;
use library::{EntryStatus, Library};
use std::path::Path;
use std::time::Instant;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn reasons(lib: &Library) -> Vec<String> {
    lib.entries
        .iter()
        .map(|e| match &e.status {
            EntryStatus::Failed { reason } => reason.clone(),
            EntryStatus::Solved => "solved".into(),
        })
        .collect()
}

#[test]
fn max_time_fails_each_entry_with_its_reason_and_resume_solves_them_again() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &small_spec(""));
    let out = d.path().join("o.lib");
    let t0 = Instant::now();
    // 1 ms per entry: no entry gets past its first iterations
    let (so, _) = run_ok(
        &["--config", s(&spec), "--out", s(&out), "--max-time", "0.001"],
        3,
    );
    assert!(so.contains("4 failed"), "{so}");
    let lib = library::read(&out).unwrap();
    for (e, r) in lib.entries.iter().zip(reasons(&lib)) {
        assert!(r.starts_with("time limit reached after "), "{}: {r}", e.name);
        assert_eq!(e.solve.status, "time limit reached");
        assert!(e.trajectory.is_none() && e.intervals.is_empty());
    }
    // the problem hash is the one of a bake without the limit
    let free = d.path().join("free.lib");
    bake(&spec, &free, &[]);
    let free_lib = library::read(&free).unwrap();
    for (a, b) in lib.entries.iter().zip(&free_lib.entries) {
        assert_eq!(a.problem_hash, b.problem_hash, "{}", a.name);
    }
    // time-limited failures are not results: --resume solves them again, to the same bytes
    let (so, _) = bake(&spec, &out, &["--resume"]);
    assert!(so.contains("reused 0 entries"), "{so}");
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&free).unwrap());
    // a generous limit changes nothing
    let roomy = d.path().join("roomy.lib");
    bake(&spec, &roomy, &["--max-time", "600"]);
    assert_eq!(std::fs::read(&roomy).unwrap(), std::fs::read(&free).unwrap());
    assert!(t0.elapsed().as_secs() < 60);
}

#[test]
fn max_iter_overrides_the_spec_and_enters_the_problem_hash() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &small_spec("[solver]\nmax_iter = 150\n"));
    let out = d.path().join("o.lib");
    let (so, _) = run_ok(&["--config", s(&spec), "--out", s(&out), "--max-iter", "1"], 3);
    assert!(so.contains("4 failed"), "{so}");
    let lib = library::read(&out).unwrap();
    for r in reasons(&lib) {
        assert!(
            r.starts_with("iteration limit (1) reached after 1 SQP iterations"),
            "{r}"
        );
    }
    // resuming with the spec's own limit: other hashes, nothing reused
    let (so, _) = bake(&spec, &out, &["--resume"]);
    assert!(so.contains("reused 0 entries"), "{so}");
    // check needs the limit the library was baked with
    let one = d.path().join("one.lib");
    run_ok(&["--config", s(&spec), "--out", s(&one), "--max-iter", "1"], 3);
    let (so, se) = run_ok(&["check", s(&one), "--config", s(&spec)], 3);
    assert!(se.contains("solver settings"), "{so}{se}");
    let (so, _) = run_ok(&["check", s(&one), "--config", s(&spec), "--max-iter", "1"], 0);
    assert!(so.contains("check passed: 4 of 4"), "{so}");
}

#[test]
fn bad_limit_flags_are_refused_before_any_work() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &small_spec(""));
    let out = d.path().join("o.lib");
    let base = ["--config", s(&spec), "--out", s(&out)];
    let cases: &[(&[&str], &[&str])] = &[
        (&["--max-time", "0"], &["--max-time", "must be > 0"]),
        (&["--max-time", "-5"], &["--max-time", "must be > 0"]),
        (
            &["--max-time", "nan"],
            &["--max-time", "not a finite number of seconds"],
        ),
        (
            &["--max-time", "inf"],
            &["--max-time", "not a finite number of seconds"],
        ),
        (
            &["--max-time", "1e300"],
            &["--max-time", "not a finite number of seconds"],
        ),
        (
            &["--max-time", "soon"],
            &["--max-time", "`soon` is not a number of seconds"],
        ),
        (&["--max-iter", "0"], &["--max-iter", "0 is not in 1..=100000"]),
        (&["--max-iter", "100001"], &["--max-iter", "not in 1..=100000"]),
        (&["--max-iter", "many"], &["--max-iter", "invalid digit"]),
        (&["--max-iter", "-3"], &["--max-iter", "-3 is not in 1..=100000"]),
        (
            &["--checkpoint-every", "-1"],
            &["--checkpoint-every", "must be >= 0"],
        ),
        (
            &["--checkpoint-every", "x"],
            &["--checkpoint-every", "not a number of seconds"],
        ),
    ];
    for (extra, needles) in cases {
        let args = [&base[..], extra].concat();
        let (_, se) = run_ok(&args, 2);
        for n in *needles {
            assert!(se.contains(n), "{extra:?}: `{n}` not in\n{se}");
        }
        assert!(!se.contains("panicked") && !se.contains("bake ["), "{se}");
    }
    // check takes the same limits
    let (_, se) = run_ok(&["check", s(&out), "--config", s(&spec), "--max-time", "0"], 2);
    assert!(se.contains("must be > 0"), "{se}");
    assert!(!out.exists());
}
