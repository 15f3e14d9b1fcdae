//! `ocp-bake` batches: byte-identical output whatever --jobs, --resume, --shard and merge.
mod bake_util;
use bake_util::*;

#[test]
fn output_is_byte_identical_across_job_counts() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &small_spec(""));
    let (a, b) = (d.path().join("a.lib"), d.path().join("b.lib"));
    bake(&spec, &a, &["--jobs", "1"]);
    bake(&spec, &b, &["--jobs", "2"]);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    // spec order, whatever finished first
    let lib = library::read(&a).unwrap();
    let names: Vec<&str> = lib.entries.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "t/tf=0.9/effort-above-gravity/dx=+0",
            "t/tf=0.9/effort-above-gravity/dx=+0.02",
            "t/tf=1/effort-above-gravity/dx=+0",
            "t/tf=1/effort-above-gravity/dx=+0.02"
        ]
    );
    // no temporary or probe file is left behind
    let mut files: Vec<String> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into())
        .collect();
    files.sort();
    assert_eq!(files, ["a.lib", "b.lib", "s.toml"]);
}

#[test]
fn resume_solves_only_the_missing_entries_and_equals_a_fresh_bake() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &small_spec(""));
    let (part, fresh) = (d.path().join("part.lib"), d.path().join("fresh.lib"));
    bake(&spec, &part, &["--shard", "0/2"]);
    assert_eq!(library::read(&part).unwrap().entries.len(), 2);
    let (so, se) = bake(&spec, &part, &["--resume", "--jobs", "2"]);
    assert!(so.contains("reused 2 entries"), "{so}");
    assert!(so.contains("2 reused, 2 solved now"), "{so}");
    assert_eq!(
        se.matches("ocp-bake: bake [").count(),
        2,
        "only two solves logged:\n{se}"
    );
    bake(&spec, &fresh, &[]);
    assert_eq!(std::fs::read(&part).unwrap(), std::fs::read(&fresh).unwrap());
    // resuming a complete library solves nothing
    let (so, _) = bake(&spec, &part, &["--resume"]);
    assert!(so.contains("reused 4 entries"), "{so}");
    assert_eq!(std::fs::read(&part).unwrap(), std::fs::read(&fresh).unwrap());
}

#[test]
fn resume_resolves_entries_whose_problem_changed() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &small_spec(""));
    let out = d.path().join("o.lib");
    bake(&spec, &out, &[]);
    // another solver setting changes every problem hash
    let spec2 = write(d.path(), "s2.toml", &small_spec("[solver]\nmax_iter = 150\n"));
    let (so, _) = bake(&spec2, &out, &["--resume"]);
    assert!(so.contains("reused 0 entries"), "{so}");
}

#[test]
fn shards_merged_equal_a_single_bake() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &small_spec(""));
    let p = |n: &str| d.path().join(n);
    let s = |n: &str| p(n).to_str().unwrap().to_string();
    bake(&spec, &p("all.lib"), &[]);
    bake(&spec, &p("s0.lib"), &["--shard", "0/2"]);
    bake(&spec, &p("s1.lib"), &["--shard", "1/2"]);
    run_ok(&["merge", &s("s0.lib"), &s("s1.lib"), "-o", &s("m.lib")], 0);
    let all = std::fs::read(p("all.lib")).unwrap();
    assert_eq!(std::fs::read(p("m.lib")).unwrap(), all);
    // with the spec, the order of the inputs does not matter
    run_ok(
        &[
            "merge",
            &s("s1.lib"),
            &s("s0.lib"),
            "-o",
            &s("m2.lib"),
            "--config",
            &s("s.toml"),
        ],
        0,
    );
    assert_eq!(std::fs::read(p("m2.lib")).unwrap(), all);

    // duplicates are refused
    let line = assert_input_error(
        &["merge", &s("s0.lib"), &s("s0.lib"), "-o", &s("dup.lib")],
        &["is also in"],
    );
    assert!(line.contains("s0.lib"), "{line}");
    assert!(!p("dup.lib").exists());
    // a missing shard is refused when the spec is given
    assert_input_error(
        &[
            "merge",
            &s("s0.lib"),
            "-o",
            &s("half.lib"),
            "--config",
            &s("s.toml"),
        ],
        &["lack 2 of the 4"],
    );
    assert!(!p("half.lib").exists());

    // a library of another robot is refused
    let mut other = library::read(&p("s1.lib")).unwrap();
    other.robot_name = "other-arm".into();
    other.robot_fingerprint[0] ^= 1;
    library::write(&p("other.lib"), &other).unwrap();
    assert_input_error(
        &["merge", &s("s0.lib"), &s("other.lib"), "-o", &s("x.lib")],
        &["other-arm", "one robot"],
    );
    assert!(!p("x.lib").exists());
}

#[test]
fn a_failed_entry_is_stored_with_its_reason_and_every_failure_exits_3() {
    let d = tempfile::tempdir().unwrap();
    // one SQP iteration cannot converge: every entry fails
    let spec = write(d.path(), "s.toml", &small_spec("[solver]\nmax_iter = 1\n"));
    let out = d.path().join("o.lib");
    let (so, _) = run_ok(
        &["--config", spec.to_str().unwrap(), "--out", out.to_str().unwrap()],
        3,
    );
    assert!(so.contains("4 failed"), "{so}");
    let lib = library::read(&out).unwrap();
    assert_eq!(lib.entries.len(), 4);
    for e in &lib.entries {
        match &e.status {
            library::EntryStatus::Failed { reason } => {
                assert!(reason.contains("iteration limit (1)"), "{reason}")
            }
            s => panic!("{}: {s:?}", e.name),
        }
        assert!(e.trajectory.is_none() && e.intervals.is_empty());
    }
}
