//! `ocp-bake` on a serial chain: bake, resume, info, check and one-line errors on a small
//! joint-space spec (planar3's URDF chain, N = 10), and IK failures as failed entries.
mod bake_util;
use bake_util::*;
use library::format::joint as jformat;
use std::path::{Path, PathBuf};

fn chain_file(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(name)
        .display()
        .to_string()
        .replace('\\', "/")
}

/// 4 entries on planar3's chain: two tf, two end speeds, N = 10.
fn chain_spec(extra: &str) -> String {
    format!(
        r#"robot = "{}"

[defaults]
intervals = 10
start_q = [0.3, 1.0, 0.5]
end_q = [0.6, 1.3, 0.2]
end_qd = [0.4, 0.2, -0.2]
{extra}
[[grid]]
name = "c"
tf = [0.9, 1.0]
end_velocity_scale = [0.5, 1.0]
"#,
        chain_file("planar3.toml")
    )
}

fn bake_to(spec: &Path, out: &Path, extra: &[&str], code: i32) -> (String, String) {
    let mut args = vec!["--config", spec.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    run_ok(&args, code)
}

#[test]
fn a_chain_bake_round_trips_and_info_lists_joints_and_entries() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &chain_spec(""));
    let (a, b) = (d.path().join("a.lib"), d.path().join("b.lib"));
    let (so, se) = bake_to(&spec, &a, &["--jobs", "1"], 0);
    assert!(se.contains("robot planar3 (3 joints: q1, q2, q3)"), "{se}");
    assert!(so.contains("4 entries: 4 solved, 0 failed"), "{so}");
    bake_to(&spec, &b, &["--jobs", "2"], 0);
    assert_eq!(
        std::fs::read(&a).unwrap(),
        std::fs::read(&b).unwrap(),
        "byte-identical whatever --jobs"
    );
    let lib = jformat::read(&a).unwrap();
    assert_eq!(lib.joint_names, ["q1", "q2", "q3"]);
    let names: Vec<&str> = lib.entries.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "c/tf=0.9/effort-above-gravity/vs=0.5",
            "c/tf=0.9/effort-above-gravity/vs=1",
            "c/tf=1/effort-above-gravity/vs=0.5",
            "c/tf=1/effort-above-gravity/vs=1",
        ]
    );
    for e in &lib.entries {
        assert!(e.is_usable(3), "{}", e.name);
        let t = e.trajectory.as_ref().unwrap();
        assert_eq!(t.nodes(), 11);
        // the stored ends are the spec's
        assert!(
            t.q_at(0)
                .iter()
                .zip([0.3, 1.0, 0.5])
                .all(|(x, y)| (x - y).abs() < 1e-7)
        );
        assert!(
            t.q_at(10)
                .iter()
                .zip([0.6, 1.3, 0.2])
                .all(|(x, y)| (x - y).abs() < 1e-7)
        );
    }
    let (so, _) = run_ok(&["info", a.to_str().unwrap()], 0);
    assert!(so.contains("3 joints: q1, q2, q3"), "{so}");
    assert!(so.contains("4 entries: 4 solved, 0 failed"), "{so}");
    assert!(so.contains("c/tf=1/effort-above-gravity/vs=0.5"), "{so}");
    let (so, _) = run_ok(&["info", a.to_str().unwrap(), "--json"], 0);
    let doc: serde_json::Value = serde_json::from_str(&so).unwrap();
    assert_eq!(doc["kind"], "joint");
    assert_eq!(doc["robot"], "planar3");
    assert_eq!(doc["joints"], serde_json::json!(["q1", "q2", "q3"]));
    assert_eq!(doc["solved"], 4);
    let e0 = &doc["entries"][0];
    assert_eq!(e0["status"], "solved");
    assert_eq!(e0["objective"], lib.entries[0].solve.objective);
    assert_eq!(e0["sqp_iterations"], lib.entries[0].solve.sqp_iterations);
    assert_eq!(e0["problem"]["end"]["qd"], serde_json::json!([0.2, 0.1, -0.1]));
}

#[test]
fn resume_reuses_entries_by_hash_and_equals_a_fresh_bake() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &chain_spec(""));
    let (part, fresh) = (d.path().join("part.lib"), d.path().join("fresh.lib"));
    bake_to(&spec, &part, &["--shard", "0/2"], 0);
    assert_eq!(jformat::read(&part).unwrap().entries.len(), 2);
    let (so, se) = bake_to(&spec, &part, &["--resume"], 0);
    assert!(so.contains("reused 2 entries"), "{so}");
    assert!(se.contains("solving 2 on"), "{se}");
    bake_to(&spec, &fresh, &[], 0);
    assert_eq!(std::fs::read(&part).unwrap(), std::fs::read(&fresh).unwrap());
    // another iteration limit is another computation: nothing is reused
    let (so, _) = bake_to(&spec, &part, &["--resume", "--max-iter", "150"], 0);
    assert!(so.contains("reused 0 entries"), "{so}");
}

#[test]
fn check_passes_on_a_fresh_bake_and_finds_drift() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &chain_spec(""));
    let lib_path = d.path().join("a.lib");
    bake_to(&spec, &lib_path, &[], 0);
    let (lp, sp) = (lib_path.to_str().unwrap(), spec.to_str().unwrap());
    let (so, _) = run_ok(&["check", lp, "--config", sp, "--sample", "2"], 0);
    assert!(so.contains("check passed: 2 of 4 entries"), "{so}");
    // spread_sample(4, 2) re-solves entries 1 and 3; move a torque of entry 3 by 1e-3 tau_max
    let mut lib = jformat::read(&lib_path).unwrap();
    lib.entries[3].trajectory.as_mut().unwrap().tau[4] += 1.5e-3;
    let bad = d.path().join("bad.lib");
    jformat::write(&bad, &lib).unwrap();
    let (so, se) = run_ok(
        &["check", bad.to_str().unwrap(), "--config", sp, "--sample", "2"],
        3,
    );
    assert!(
        so.contains("DRIFT  c/tf=1/effort-above-gravity/vs=1: torques drift"),
        "{so}"
    );
    assert!(se.contains("1 of 2 re-solved entries drifted"), "{se}");
    // another spec: the structure check refuses it before any solve
    let other = write(
        d.path(),
        "o.toml",
        &chain_spec("tf = 2.0\n").replace("tf = [0.9, 1.0]", "tf = [0.9]"),
    );
    let (_, se) = run_ok(&["check", lp, "--config", other.to_str().unwrap()], 3);
    assert!(se.contains("4 entries, but"), "{se}");
    // a planar3 spec on a joint library, and a joint spec on a planar3 library: exit 2
    let planar = write(d.path(), "p.toml", &small_spec(""));
    let (_, se) = run_ok(&["check", lp, "--config", planar.to_str().unwrap()], 2);
    assert!(
        se.contains("a joint-space library, but") && se.lines().count() == 1,
        "{se}"
    );
    let planar_lib = d.path().join("p.lib");
    bake(&planar, &planar_lib, &[]);
    let (_, se) = run_ok(&["check", planar_lib.to_str().unwrap(), "--config", sp], 2);
    assert!(
        se.contains("not a joint-space library") && se.lines().count() == 1,
        "{se}"
    );
}

#[test]
fn spec_errors_are_one_line_naming_the_key_and_write_nothing() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("x.lib");
    for (extra, want) in [
        (
            "start_qd = [0.0, 0.0]\n",
            "`defaults.start_qd`: has 2 values, the robot 3 joints",
        ),
        ("ik_sed = [0.0, 0.0, 0.0]\n", "unknown field `ik_sed`"),
        ("time_weight = 0.5\n", "unknown field `time_weight`"),
    ] {
        let spec = write(d.path(), "s.toml", &chain_spec(extra));
        let (_, se) = bake_to(&spec, &out, &[], 2);
        assert!(se.contains(want), "{extra}: {se}");
        assert_eq!(se.lines().count(), 1, "{se}");
        assert!(!out.exists());
    }
}

#[test]
fn shards_merge_back_into_the_single_bake() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &chain_spec(""));
    let (s0, s1, all, fresh) = (
        d.path().join("s0.lib"),
        d.path().join("s1.lib"),
        d.path().join("all.lib"),
        d.path().join("fresh.lib"),
    );
    bake_to(&spec, &s0, &["--shard", "0/2"], 0);
    bake_to(&spec, &s1, &["--shard", "1/2"], 0);
    bake_to(&spec, &fresh, &[], 0);
    let (so, _) = run_ok(
        &[
            "merge",
            s1.to_str().unwrap(),
            s0.to_str().unwrap(),
            "-o",
            all.to_str().unwrap(),
            "--config",
            spec.to_str().unwrap(),
        ],
        0,
    );
    assert!(so.contains("(4 entries)"), "{so}");
    assert_eq!(std::fs::read(&all).unwrap(), std::fs::read(&fresh).unwrap());
    let (_, se) = run_ok(
        &[
            "merge",
            s0.to_str().unwrap(),
            "-o",
            all.to_str().unwrap(),
            "--config",
            spec.to_str().unwrap(),
        ],
        2,
    );
    assert!(se.contains("the inputs lack 2 of the 4 entries"), "{se}");
}

#[test]
fn an_ik_failure_is_a_failed_entry_and_the_bake_goes_on() {
    let d = tempfile::tempdir().unwrap();
    let text = chain_spec("").replace(
        "[[grid]]",
        "[[problem]]\nname = \"far\"\ntf = 1.0\nend_pose = [5.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n\n[[grid]]",
    );
    let spec = write(d.path(), "s.toml", &text);
    let out = d.path().join("a.lib");
    let (so, _) = bake_to(&spec, &out, &[], 0);
    assert!(so.contains("5 entries: 4 solved, 1 failed"), "{so}");
    assert!(
        so.contains("failed: far: IK failed for the end pose at (5.0000, 0.0000, 0.0000): IK did not reach"),
        "{so}"
    );
    // --strict turns it into exit 3; the library is written all the same
    std::fs::remove_file(&out).unwrap();
    bake_to(&spec, &out, &["--strict"], 3);
    let lib = jformat::read(&out).unwrap();
    assert!(
        matches!(&lib.entries[0].status, library::EntryStatus::Failed { reason } if reason.contains("IK"))
    );
    let (so, _) = run_ok(&["info", out.to_str().unwrap()], 0);
    assert!(so.contains("reason: IK failed"), "{so}");
    // plot needs the chain's robot file, and refuses a failed entry by name
    let svg = d.path().join("x.svg");
    let plot = |robot: &str| {
        run_ok(
            &[
                "plot",
                out.to_str().unwrap(),
                "--entry",
                "0",
                "--robot",
                robot,
                "-o",
                svg.to_str().unwrap(),
            ],
            2,
        )
        .1
    };
    let se = plot(robot_file().to_str().unwrap());
    assert!(
        se.contains("a joint-space library needs the chain's robot file"),
        "{se}"
    );
    let se = plot(&chain_file("planar3.toml"));
    assert!(se.contains("cannot be drawn: it failed to solve"), "{se}");
    assert!(!svg.exists());
}
