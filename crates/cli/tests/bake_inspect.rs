//! `ocp-bake info` and `ocp-bake check`, and --strict.
mod bake_util;
use bake_util::*;

#[test]
fn info_json_lists_the_entries() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &small_spec(""));
    let out = d.path().join("o.lib");
    bake(&spec, &out, &[]);
    let (so, _) = run_ok(&["info", out.to_str().unwrap(), "--json"], 0);
    let doc: serde_json::Value = serde_json::from_str(&so).unwrap();
    assert_eq!(doc["robot"], "planar3");
    assert_eq!(doc["format_version"], library::format::FORMAT_VERSION);
    let entries = doc["entries"].as_array().unwrap();
    assert_eq!(entries.len(), 4);
    assert_eq!(entries[0]["name"], "t/tf=0.9/effort-above-gravity/dx=+0");
    assert_eq!(entries[2]["problem"]["tf"], 1.0);
    assert_eq!(entries[1]["problem"]["cost"], "effort-above-gravity");
    assert_eq!(entries[0]["problem"]["intervals"], 10);
    for e in entries {
        assert!(e["status"] == "solved" || e["status"] == "failed");
        assert!(e["objective"].is_number() || e["status"] == "failed");
    }
    // every entry of the 2 x 2 grid has two axis neighbours and one diagonal, so four
    // first-round starts, then one second-round start per axis neighbour whose first round
    // was won by a warm start; which won is named
    let mut warm = 0;
    for e in entries.iter().filter(|e| e["status"] == "solved") {
        let o = &e["optimality"];
        assert_eq!(o["second_order"], "local-minimum", "{o}");
        let starts = o["starts"].as_array().unwrap();
        let kinds: Vec<&str> = starts
            .iter()
            .map(|s| s["start"]["kind"].as_str().unwrap())
            .collect();
        let mut first = kinds[..4].to_vec();
        first.sort_unstable();
        assert_eq!(first, ["diagonal", "neighbour", "neighbour", "spec"], "{o}");
        assert_eq!(kinds[0], "spec", "{o}");
        assert!(
            kinds[4..].iter().all(|k| *k == "refined") && kinds.len() <= 6,
            "{o}"
        );
        assert_eq!(starts[0]["name"], "spec");
        assert_eq!(starts[0]["sqp_iterations"], o["sqp_iterations_spec_start"]);
        assert_eq!(o["warm_starts"].as_u64().unwrap() as usize, starts.len() - 1);
        warm += starts.len() - 1;
        let won = o["winner"].as_str().unwrap();
        assert!(
            starts.iter().any(|s| s["name"] == won && s["solved"] == true),
            "{o}"
        );
    }
    assert_eq!(
        doc["second_order"]["local_minimum"].as_u64().unwrap() as usize,
        entries.iter().filter(|e| e["status"] == "solved").count()
    );
    assert_eq!(doc["multistart"]["spec_start_solves"], 4);
    assert_eq!(
        doc["multistart"]["warm_start_solves"].as_u64().unwrap() as usize,
        warm
    );
    // and the table form names every entry, its second-order verdict and the starts
    let (so, _) = run_ok(&["info", out.to_str().unwrap()], 0);
    assert!(
        so.contains("robot planar3") && so.contains("t/tf=1/effort-above-gravity/dx=+0.02"),
        "{so}"
    );
    assert!(
        so.contains("second-order check: 4 local minima, 0 inconclusive, 0 saddles"),
        "{so}"
    );
    assert!(
        so.contains("multi-start: ") && so.contains("local-minimum"),
        "{so}"
    );
}

#[test]
fn check_optimality_passes_on_a_fresh_bake_and_fails_on_a_worse_entry() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &small_spec(""));
    let out = d.path().join("o.lib");
    bake(&spec, &out, &[]);
    let (spec_s, out_s) = (spec.to_str().unwrap(), out.to_str().unwrap());
    let (so, _) = run_ok(&["check", out_s, "--config", spec_s, "--optimality"], 0);
    assert!(so.contains("optimality check passed: 4 of 4"), "{so}");
    assert_eq!(so.matches("ok     ").count(), 4, "{so}");
    // a stored objective 1e-4 above what its starts reach: a worse local optimum
    let mut lib = library::read(&out).unwrap();
    lib.entries[1].solve.objective *= 1.0 + 1e-4;
    let bad = d.path().join("worse.lib");
    library::write(&bad, &lib).unwrap();
    let (so, se) = run_ok(
        &["check", bad.to_str().unwrap(), "--config", spec_s, "--optimality"],
        3,
    );
    assert!(
        so.contains(&format!("WORSE  {}", lib.entries[1].name)) && so.contains("relative (> 1e-6)"),
        "{so}"
    );
    assert_eq!(so.matches("WORSE").count(), 1, "{so}");
    assert!(
        se.contains("1 of 4 re-solved entries are worse than the best start found"),
        "{se}"
    );
}

#[test]
fn check_passes_on_a_fresh_bake_and_fails_on_a_tampered_one() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &small_spec(""));
    let out = d.path().join("o.lib");
    bake(&spec, &out, &[]);
    let (spec_s, out_s) = (spec.to_str().unwrap(), out.to_str().unwrap());
    let (so, _) = run_ok(&["check", out_s, "--config", spec_s], 0);
    assert!(so.contains("check passed: 4 of 4"), "{so}");
    let (so, _) = run_ok(&["check", out_s, "--config", spec_s, "--sample", "2"], 0);
    assert!(so.contains("check passed: 2 of 4"), "{so}");

    // tamper with solved entries (the last and the first that converged)
    let lib = library::read(&out).unwrap();
    let solved: Vec<usize> = (0..4)
        .filter(|&i| lib.entries[i].status == library::EntryStatus::Solved)
        .collect();
    assert!(!solved.is_empty(), "no entry of the test spec converged");
    let (first, last) = (solved[0], *solved.last().unwrap());

    // one torque moved by 1e-3 tau_max: past the 1e-5 tau_max tolerance
    let mut t = lib.clone();
    let traj = t.entries[last].trajectory.as_mut().unwrap();
    traj.tau[5][1] += 1e-3 * 15.0;
    let bad = d.path().join("tau.lib");
    library::write(&bad, &t).unwrap();
    let (so, se) = run_ok(&["check", bad.to_str().unwrap(), "--config", spec_s], 3);
    let drift = format!("DRIFT  {}", lib.entries[last].name);
    assert!(so.contains(&drift) && so.contains("torques"), "{so}");
    assert_eq!(so.matches("DRIFT").count(), 1, "{so}");
    assert!(se.contains("check failed"), "{se}");

    // an objective moved by 1e-4 relative
    let mut o = lib.clone();
    o.entries[first].solve.objective *= 1.0 + 1e-4;
    library::write(&bad, &o).unwrap();
    let (so, _) = run_ok(&["check", bad.to_str().unwrap(), "--config", spec_s], 3);
    assert!(so.contains("objective"), "{so}");

    // a library that lacks an entry of the spec
    let mut short = lib.clone();
    short.entries.pop();
    library::write(&bad, &short).unwrap();
    run_ok(&["check", bad.to_str().unwrap(), "--config", spec_s], 3);
}

#[test]
fn strict_turns_any_failure_into_exit_3() {
    let d = tempfile::tempdir().unwrap();
    // the nominal problem, and one that asks for 4 m/s after 0.2 s: beyond the torque limits
    let spec = format!(
        r#"robot = "{}"
[defaults]
tf = 1.0
intervals = 10
start = {{ position = [0.0, 0.30, 0.7853981633974483] }}
[[problem]]
name = "easy"
end = {{ position = [-0.18, 0.46, 0.7853981633974483], velocity = [-0.40, 0.40, 0.08] }}
[[problem]]
name = "too-fast"
tf = 0.2
end = {{ position = [-0.18, 0.46, 0.7853981633974483], velocity = [-4.0, 4.0, 0.8] }}
"#,
        robot_file().display().to_string().replace('\\', "/")
    );
    let spec = write(d.path(), "s.toml", &spec);
    let out = d.path().join("o.lib");
    let args = ["--config", spec.to_str().unwrap(), "--out", out.to_str().unwrap()];
    let (so, _) = run_ok(&args, 0);
    assert!(
        so.contains("1 solved, 1 failed") && so.contains("failed: too-fast: "),
        "{so}"
    );
    let lib = library::read(&out).unwrap();
    assert!(matches!(&lib.entries[1].status, library::EntryStatus::Failed { reason } if !reason.is_empty()));
    assert_eq!(
        lib.entries[0].intervals.len(),
        10,
        "one interval summary per interval"
    );
    let strict = [&args[..], &["--strict"]].concat();
    run_ok(&strict, 3);
    assert_eq!(
        library::read(&out).unwrap(),
        lib,
        "the library is written all the same"
    );
}
