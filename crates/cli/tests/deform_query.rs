//! `deform` on docs/method.md §4's paper-deform query: the text report, the JSON document, entry
//! selection, the help text.
mod deform_util;
use deform_util::*;

/// The table rows of a text report: lines that start with an interval index.
fn table_rows(out: &str) -> Vec<Vec<String>> {
    out.lines()
        .map(|l| l.split_whitespace().map(str::to_string).collect::<Vec<_>>())
        .filter(|w| w.len() >= 12 && w[0].parse::<usize>().is_ok() && w[1].parse::<f64>().is_ok())
        .collect()
}

#[test]
fn paper_deform_is_feasible_with_per_joint_bounds_on_every_interval() {
    for d_bar in ["0.01", "0"] {
        let (out, err) = run_on_library(&[GOAL, "--time", "1.0", "--disturbance", d_bar], 0);
        assert!(err.is_empty(), "{err}");
        // header: entry, its problem, the deformation size, the grid
        assert!(out.contains("entry #"), "{out}");
        if baked_fixture() {
            assert!(
                out.contains("entry #0 `paper` (nearest to the query; distance 0.1341 m"),
                "{out}"
            );
        }
        assert!(out.contains("problem: tf"), "{out}");
        assert!(out.contains("end delta"), "{out}");
        let grid = out
            .lines()
            .find(|l| l.starts_with("grid: "))
            .expect("a grid line");
        let n_intervals: usize = grid.split_whitespace().nth(1).unwrap().parse().unwrap();
        assert!(grid.contains("K = 16"), "{grid}");
        // one row per interval, every bound finite and below its limit
        let rows = table_rows(&out);
        assert_eq!(rows.len(), n_intervals, "{out}");
        let tau_max = [35.0, 15.0, 1.5];
        for (n, r) in rows.iter().enumerate() {
            assert_eq!(r[0], n.to_string());
            let paper: f64 = r[7].parse().unwrap();
            let sound: Vec<f64> = (8..11).map(|k| r[k].parse().unwrap()).collect();
            for i in 0..3 {
                assert!(
                    sound[i].is_finite() && sound[i] > 0.0 && sound[i] < tau_max[i],
                    "{r:?}"
                );
                // the paper's scalar is far looser than the sound bound
                assert!(paper > sound[i], "{r:?}");
            }
        }
        let verdict = last_line(&out);
        assert!(
            verdict.starts_with("verdict: FEASIBLE (sound per-joint bound); binding joint"),
            "{verdict}"
        );
        assert!(verdict.contains("margin"), "{verdict}");
        println!("d_bar {d_bar}:\n{}\n...\n{verdict}", rows[0].join(" "));
    }
}

#[test]
fn json_document_has_the_report_and_every_interval() {
    let (out, _) = run_on_library(&[GOAL, "--time", "1.0", "--json"], 0);
    let doc: serde_json::Value = serde_json::from_str(&out).expect("one JSON document");
    for key in [
        "schema_version",
        "robot",
        "library",
        "entry",
        "query",
        "deformation",
        "grid",
        "verdict",
        "feasible",
        "decided_by",
        "sound",
        "paper",
        "kinematic_ok",
        "motion_time",
        "segments",
        "tracking",
        "intervals",
        "evaluations",
        "verdict_line",
        "exit_code",
    ] {
        assert!(doc.get(key).is_some(), "missing `{key}`");
    }
    // one verdict shape in every document: an object with its kind (issue 14 item 6)
    assert_eq!(doc["verdict"], serde_json::json!({"kind": "feasible"}));
    assert_eq!(doc["schema_version"], query::SCHEMA_VERSION);
    assert_eq!(
        doc["joint_names"],
        serde_json::json!(["joint 1", "joint 2", "joint 3"])
    );
    assert_eq!(doc["feasible"], true);
    assert_eq!(doc["exit_code"], 0);
    assert_eq!(doc["segments"], 16);
    assert_eq!(doc["query"]["d_bar"], 0.01);
    assert_eq!(
        doc["query"]["gains"]["kp"],
        serde_json::json!([1369.0, 1089.0, 841.0])
    );
    let intervals = doc["intervals"].as_array().unwrap();
    assert_eq!(intervals.len() as u64, doc["grid"]["intervals"].as_u64().unwrap());
    // the grid covers [0, t_h] without gaps
    assert_eq!(intervals[0]["t0"], 0.0);
    assert_eq!(intervals.last().unwrap()["t1"], 1.0);
    for w in intervals.windows(2) {
        assert_eq!(w[0]["t1"], w[1]["t0"]);
    }
    for ir in intervals {
        let sound = ir["tau_sound"].as_array().unwrap();
        assert_eq!(sound.len(), 3);
        assert!(sound.iter().all(|v| v.as_f64().is_some_and(|x| x > 0.0)));
        assert!(ir["tau_paper"].as_f64().unwrap() > 0.0);
    }
    let b = &doc["sound"]["binding"];
    assert!(b["relative_margin"].as_f64().unwrap() > 0.0);
    assert_eq!(
        doc["grid"]["optimal_nodes"],
        doc["entry"]["problem"]["intervals"].as_u64().unwrap() + 1
    );
    assert!(
        doc["verdict_line"]
            .as_str()
            .unwrap()
            .starts_with("verdict: FEASIBLE")
    );
}

#[test]
fn entry_by_name_or_index_and_the_paper_bound() {
    let (out, _) = run_on_library(&[GOAL, "--entry", "0", "--json"], 0);
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["entry"]["index"], 0);
    assert_eq!(doc["entry"]["selected_by"], "flag");
    let name = doc["entry"]["name"].as_str().unwrap().to_string();
    let (out, _) = run_on_library(&[GOAL, "--entry", &name], 0);
    assert!(
        out.contains(&format!("entry #0 `{name}` (chosen by --entry")),
        "{out}"
    );
    if baked_fixture() {
        let (out, _) = run_on_library(&[GOAL, "--entry", "paper-right", "--json"], 0);
        let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(doc["entry"]["index"], 1);
        // the nearest entry is nearer than the other one
        let (near, _) = run_on_library(&[GOAL, "--json"], 0);
        let near: serde_json::Value = serde_json::from_str(&near).unwrap();
        assert_eq!(near["entry"]["name"], "paper");
        assert!(near["entry"]["distance"].as_f64() < doc["entry"]["distance"].as_f64());
    }
    // the paper's scalar (34) is about 1e6 N m here: by it the motion is infeasible (exit 3)
    let (out, _) = run_on_library(&[GOAL, "--bound", "paper"], 3);
    let v = last_line(&out);
    assert!(
        v.starts_with("verdict: INFEASIBLE (paper scalar bound (34)): torque limit exceeded by joint 3"),
        "{v}"
    );
}

#[test]
fn an_infeasible_query_exits_3_and_names_the_binding_joint() {
    // a quarter of the motion time: accelerations 16 times larger, the undisturbed torque
    // itself above joint 3's limit
    let (out, _) = run_on_library(&[GOAL, "--time", "0.25"], 3);
    let v = last_line(&out);
    assert!(
        v.starts_with("verdict: INFEASIBLE in fact: the undisturbed torque of joint"),
        "{v}"
    );
    assert!(v.contains("above tau_max") && v.contains("of tau_max"), "{v}");
    let (out, err) = run_on_library(&[GOAL, "--time", "0.25", "--json"], 3);
    assert!(
        !err.contains("hint:"),
        "no hint for a motion infeasible in fact: {err}"
    );
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(
        doc["verdict"]["kind"] == "torque_limit" && doc["verdict"]["joint"].is_u64(),
        "{}",
        doc["verdict"]
    );
    let p = &doc["refinement"]["in_fact"];
    let (torque, limit) = (p["torque"].as_f64().unwrap(), p["tau_max"].as_f64().unwrap());
    assert!(torque.abs() > limit, "{p}");
    assert_eq!(doc["exit_code"], 3);
}

#[test]
fn help_teaches_every_flag_exit_codes_and_the_example() {
    let (out, _) = run_code(&["--help"], 0);
    for needle in [
        "--library",
        "--goal",
        "--start",
        "--time",
        "--segments",
        "--kp",
        "--kv",
        "--disturbance",
        "--bound",
        "--robot",
        "--entry",
        "--json",
        "--emit",
        "--rate",
        "--force",
        "--simulate",
        "--plot",
        "--refine-budget",
        "[default: 16]",
        "[default: 1369,1089,841]",
        "[default: 74,66,58]",
        "[default: 0.01]",
        "[default: sound]",
        "[default: the robot the library carries]",
        "(N m, >= 0)",
        "(1/s^2, each > 0)",
        "Exit codes:",
        "0  feasible",
        "1  internal error",
        "2  bad input",
        "3  infeasible",
        "--goal=-0.23,0.56,0.64,-0.53,0.66,0.03 --time 1.0 --disturbance 0.01",
    ] {
        assert!(out.contains(needle), "`{needle}` missing from --help:\n{out}");
    }
}

#[test]
fn a_motion_that_leaves_the_workspace_is_infeasible_not_an_error() {
    // the end pose is inside the workspace (q2 = 0.2), but the end velocity points at the base,
    // so just before the end the motion comes from beyond the arm's reach
    let goal = "--goal=-0.3,0.7286,1.5708,0.3,-0.63,0";
    let (out, err) = run_on_library(&[goal, "--simulate"], 3);
    assert!(!err.contains("panicked"), "{err}");
    let v = last_line(&out);
    assert!(
        v.starts_with("verdict: INFEASIBLE: q2 leaves the workspace"),
        "{v}"
    );
    assert!(
        out.contains("simulation skipped: the motion is not proven inside the workspace"),
        "{out}"
    );
    let (out, _) = run_on_library(&[goal, "--json", "--simulate"], 3);
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["verdict"]["kind"], "workspace");
    assert_eq!(doc["verdict"]["certain"], true);
    assert_eq!(doc["kinematic_ok"], false);
    assert!(doc["simulation"]["skipped"].is_string());
}

/// A plain-effort retarget from the soundness campaign (seed 1) that the default split depth
/// calls infeasible: the enclosure is loose where the motion changes fast. The verdict says so
/// on stderr, and --split-depth 4 proves it feasible (a closed-loop simulation of the same
/// query, at depth 4, stays below the bound: `--simulate` exits 0).
#[test]
fn the_refinement_proves_a_small_margin_and_says_when_its_budget_decided() {
    // issue 13's example on the `paper` entry alone: simulated worst 1.448 N m of 1.5 on joint 3
    let lib = root().join("trajectories/paper.lib");
    let lib = lib.to_str().unwrap();
    let q = [
        "--library",
        lib,
        "--goal=-0.26,0.62,0.55276,-0.608,0.816,0.0",
        "--time",
        "1.0",
        "--fallbacks",
        "none",
    ];
    let with = |extra: &[&'static str], code: i32| {
        let args: Vec<&str> = q.iter().copied().chain(extra.iter().copied()).collect();
        run_code(&args, code)
    };
    // the default proves it
    let (out, err) = with(&[], 0);
    assert!(last_line(&out).starts_with("verdict: FEASIBLE"), "{out}");
    assert!(out.contains("refinement budget 512 evaluations"), "{out}");
    assert!(!err.contains("hint:"), "{err}");
    let (doc, _) = with(&["--json"], 0);
    let doc: serde_json::Value = serde_json::from_str(&doc).unwrap();
    assert_eq!(doc["query"]["refine_budget"], 512);
    let spent = doc["refinement"]["evaluations"].as_u64().unwrap();
    assert!(spent > 0 && spent <= 512, "{}", doc["refinement"]);
    // without refinement the enclosure decides: undecided, no hint (the user switched it off)
    let (out, err) = with(&["--refine-budget", "0"], 3);
    let v = last_line(&out);
    assert!(
        v.starts_with("verdict: INFEASIBLE (undecided within budget"),
        "{v}"
    );
    assert!(v.contains("refinement is off"), "{v}");
    assert!(!err.contains("hint:"), "{err}");
    // a budget too small: undecided within budget, and close to the limit: the hint
    let (out, err) = with(&["--refine-budget", "2"], 3);
    let v = last_line(&out);
    assert!(
        v.contains("undecided within budget") && v.contains("budget of 2"),
        "{v}"
    );
    assert!(
        err.contains("hint:") && err.contains("--refine-budget 16"),
        "{err}"
    );
    // but not where the bound is far above the limit
    let (_, err) = with(&["--refine-budget", "1"], 3);
    assert!(!err.contains("hint:"), "{err}");
    // and the proof holds in closed loop
    let (out, _) = with(&["--simulate"], 0);
    assert!(out.contains("violations: 0 "), "{out}");
}

/// `--summary` (issue 14 item 7): the header line, the verdict line of the full report, one
/// margin line per joint that agrees with the JSON document's sound bounds; not with --json.
#[test]
fn summary_prints_the_header_the_verdict_and_one_margin_line_per_joint() {
    let (out, err) = run_on_library(&[GOAL, "--time", "1.0", "--summary"], 0);
    assert!(err.is_empty(), "{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 5, "{out}");
    assert!(
        lines[0].starts_with("robot: planar3 (")
            && lines[0].contains(", library: ")
            && lines[0].contains(", entry: "),
        "{out}"
    );
    let (json, _) = run_on_library(&[GOAL, "--time", "1.0", "--json"], 0);
    let doc: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(lines[1], doc["verdict_line"].as_str().unwrap());
    assert!(
        lines[0].contains(&format!("(#{}, nearest", doc["entry"]["index"])),
        "{out}"
    );
    for j in 0..3 {
        let line = lines[2 + j];
        assert!(line.starts_with(&format!("joint {}  margin ", j + 1)), "{line}");
        // the smallest relative margin of the joint over the intervals, as the JSON has it
        let tau_max = doc["robot"]["tau_max"][j].as_f64().unwrap();
        let worst = doc["intervals"]
            .as_array()
            .unwrap()
            .iter()
            .map(|iv| iv["tau_sound"][j].as_f64().unwrap())
            .fold(0.0f64, f64::max);
        let want = format!("{:.1} %", 100.0 * (tau_max - worst) / tau_max);
        assert!(line.contains(&want), "{line} vs {want}");
    }
    let out = run(&[GOAL, "--summary", "--json"]);
    assert_eq!(out.status.code(), Some(2));
}
