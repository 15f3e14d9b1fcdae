//! `deform` on a joint-space library (issue 12 §3): the Panda, a library written here from a
//! quintic stand-in for `panda-reach`, text and JSON, the exit codes, and the refusals.

#[path = "../../deform/tests/joint_fixture/mod.rs"]
mod joint_fixture;
mod ros_yaml;
use joint_fixture::*;
use std::path::PathBuf;
use std::process::Command;

fn library(dir: &std::path::Path) -> PathBuf {
    let chain = panda();
    let mut far = quintic_entry(
        &chain,
        &reach_start(),
        &[0.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.785],
        &[0.0; 7],
        0.8,
        40,
    );
    far.name = "far".into();
    let mut near = panda_reach(&chain);
    near.name = "reach".into();
    let lib = library::JointLibrary {
        robot_name: chain.model.name.clone(),
        robot_fingerprint: chain.fingerprint(),
        joint_names: chain.joint_names(),
        entries: vec![far, near],
        robot: None,
    };
    let path = dir.join("panda.lib");
    library::format::joint::write(&path, &lib).unwrap();
    path
}

fn deform(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_deform"))
        .current_dir(root())
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const GOAL: &str = "1.1,-0.3,0,-2.25,0,2.0,0.785,1.2,0.6,0,0.6,0,0,0";

#[test]
fn a_panda_query_prints_one_row_per_joint_and_the_verdict() {
    let dir = tempfile::tempdir().unwrap();
    let lib = library(dir.path());
    let lib = lib.to_str().unwrap();
    let (code, out, err) = deform(&[
        "--library",
        lib,
        "--robot",
        "robots/panda.toml",
        "--goal-q",
        GOAL,
        // joint 1 peaks near its speed limit: at 1.2 N m the robot's own speed (within the
        // tracking bound) is not proven below it, so a small disturbance here
        "--d-bar",
        "0.2",
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(out.contains("entry: reach (#1, nearest end state"), "{out}");
    for j in 1..=7 {
        assert!(out.contains(&format!("panda_joint{j} ")), "{out}");
    }
    assert!(
        out.trim_end()
            .lines()
            .last()
            .unwrap()
            .starts_with("verdict: FEASIBLE"),
        "{out}"
    );
    // JSON: the report with joint names, per-interval enclosures
    let (code, out, _) = deform(&[
        "--library",
        lib,
        "--robot",
        "robots/panda.toml",
        "--goal-q",
        GOAL,
        "--json",
    ]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["mode"], "joint");
    assert_eq!(v["report"]["joint_names"][6], "panda_joint7");
    assert_eq!(v["report"]["verdict"], serde_json::json!({"kind": "feasible"}));
    assert_eq!(v["schema_version"], query::joint::JOINT_SCHEMA_VERSION);
    assert_eq!(v["joint_names"], v["report"]["joint_names"]);
    let iv = &v["report"]["intervals"][0];
    assert_eq!(iv["torque_hi"].as_array().unwrap().len(), 7);
    assert_eq!(v["selection"]["entry"], "reach");
    // --entry by index
    let (code, out, _) = deform(&["--library", lib, "--robot", "robots/panda.toml", "--entry", "0"]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("entry: far (#0, --entry)"), "{out}");
}

#[test]
fn simulate_replays_the_query_in_closed_loop_and_finds_no_violation() {
    let dir = tempfile::tempdir().unwrap();
    let lib = library(dir.path());
    let lib = lib.to_str().unwrap();
    // d_bar = 0: one undisturbed run, whose torque must lie within every interval's bound
    let (code, out, err) = deform(&[
        "--library",
        lib,
        "--robot",
        "robots/panda.toml",
        "--goal-q",
        GOAL,
        "--d-bar",
        "0",
        "--simulate",
        "--json",
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let sim = &v["simulation"];
    assert_eq!(sim["violations"].as_array().unwrap().len(), 0, "{sim}");
    assert_eq!(sim["comparison"]["simulations"], 1);
    let peak = sim["comparison"]["peak_torque"].as_array().unwrap();
    assert_eq!(peak.len(), 7);
    assert!(peak[1].as_f64().unwrap() > 1.0, "joint 2 holds the arm: {peak:?}");
    let (code, out, _) = deform(&[
        "--library",
        lib,
        "--robot",
        "robots/panda.toml",
        "--goal-q",
        GOAL,
        "--d-bar",
        "0",
        "--simulate",
    ]);
    assert_eq!(code, 0, "{out}");
    assert!(
        out.contains("simulated: 1 closed-loop run(s)") && out.contains("violations: 0"),
        "{out}"
    );
}

#[test]
fn an_infeasible_motion_exits_3_and_bad_input_exits_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let lib = library(dir.path());
    let lib = lib.to_str().unwrap();
    let (code, out, _) = deform(&[
        "--library",
        lib,
        "--robot",
        "robots/panda.toml",
        "--entry",
        "reach",
        "--time",
        "0.35",
    ]);
    assert_eq!(code, 3, "{out}");
    assert!(out.contains("INFEASIBLE in fact"), "{out}");
    let refused = [
        (vec!["--robot", "configs/planar3.toml"], "not a planar3 file"),
        (vec!["--robot", "robots/ur5.toml"], "was baked for"),
        (
            vec!["--robot", "robots/panda.toml", "--goal-q", "1,2,3"],
            "takes 14 comma-separated numbers",
        ),
        (
            vec![
                "--robot",
                "robots/panda.toml",
                "--goal-q",
                "1.1,-0.3,0,0.5,0,2.0,0.785,0,0,0,0,0,0,0",
            ],
            "outside its limits",
        ),
        (vec!["--robot", "robots/panda.toml", "--time", "-1"], "--time"),
        (vec!["--robot", "robots/panda.toml", "--entry", "nope"], "--entry"),
        (vec!["--robot", "robots/panda.toml", "--d-bar", "nan"], "--d-bar"),
    ];
    for (extra, needle) in refused {
        let mut args = vec!["--library", lib];
        args.extend(extra.iter());
        let (code, out, err) = deform(&args);
        assert_eq!(code, 2, "{extra:?}: {err}");
        assert!(out.is_empty(), "{extra:?}: wrote {out}");
        assert_eq!(err.lines().count(), 1, "{extra:?}: {err}");
        assert!(err.contains(needle), "{extra:?}: {err}");
    }
}

#[test]
fn a_goal_pose_is_turned_into_a_joint_goal_by_ik_and_an_unreachable_one_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let lib = library(dir.path());
    let lib = lib.to_str().unwrap();
    let chain = panda();
    let mut data = robot::chain::Data::<f64>::new(&chain.model);
    let q: Vec<f64> = reach_end()
        .iter()
        .zip([0.05, 0.03, 0.0, -0.04, 0.02, 0.05, 0.0])
        .map(|(a, b)| a + b)
        .collect();
    robot::chain::forward_kinematics(&chain.model, &mut data, &q);
    let p = data.tip_pose;
    let m = nalgebra::Matrix3::from_fn(|r, c| p.rotation[r][c]);
    let (roll, pitch, yaw) = nalgebra::Rotation3::from_matrix_unchecked(m).euler_angles();
    let pose = format!(
        "{},{},{},{roll},{pitch},{yaw}",
        p.translation[0], p.translation[1], p.translation[2]
    );
    // the tip twist of the stored end velocity there
    robot::chain::jacobian(&chain.model, &mut data, &q);
    let tw: Vec<f64> = (0..6)
        .map(|r| (0..7).map(|j| data.j[j][r] * reach_end_velocity()[j]).sum())
        .collect();
    let twist = tw.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(",");
    let (code, out, err) = deform(&[
        "--library",
        lib,
        "--robot",
        "robots/panda.toml",
        "--goal-pose",
        &pose,
        "--goal-twist",
        &twist,
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    // a verdict either way (the minimum-norm joint velocity is not the stored one)
    assert!(code == 0 || code == 3, "{err}");
    assert!(v["verdict_line"].as_str().unwrap().starts_with("verdict: "));
    assert_eq!(v["selection"]["selected_by"], "nearest end tip pose");
    let qg: Vec<f64> = v["goal"]["end"]["q"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    robot::chain::forward_kinematics(&chain.model, &mut data, &qg);
    for k in 0..3 {
        assert!((data.tip_pose.translation[k] - p.translation[k]).abs() < 1e-8);
    }
    // the joint velocity moves the tip at the twist
    let qdg: Vec<f64> = v["goal"]["end"]["qd"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    robot::chain::jacobian(&chain.model, &mut data, &qg);
    for (r, want) in tw.iter().enumerate() {
        let v: f64 = (0..7).map(|j| data.j[j][r] * qdg[j]).sum();
        assert!((v - want).abs() < 1e-8, "twist component {r}: {v} vs {want}");
    }
    let (code, out, err) = deform(&[
        "--library",
        lib,
        "--robot",
        "robots/panda.toml",
        "--goal-pose",
        "3,0,0.5,0,0,0",
    ]);
    assert_eq!(code, 2, "{out}");
    assert_eq!(err.lines().count(), 1);
    assert!(
        err.contains("--goal-pose") && err.contains("IK did not reach"),
        "{err}"
    );
}

/// `--plot` on a joint-space library (issue 12): a row per joint with the torque enclosure,
/// the position box and the |qdot| bound between the robot file's limits; refusals first.
#[test]
fn plot_draws_a_row_per_joint_and_refuses_bad_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let lib = library(dir.path());
    let lib = lib.to_str().unwrap();
    let base = ["--library", lib, "--robot", "robots/panda.toml", "--goal-q", GOAL];
    let with = |extra: &[&str]| deform(&[&base[..], extra].concat());
    let (code, _, err) = with(&["--plot", lib]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("ending in .svg"), "{err}");
    let same = dir.path().join("panda.svg");
    std::fs::copy(lib, &same).unwrap();
    let (code, _, err) = deform(&[
        "--library",
        same.to_str().unwrap(),
        "--robot",
        "robots/panda.toml",
        "--plot",
        same.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is the same file as --library"), "{err}");
    let svg = dir.path().join("fig.svg");
    let (code, out, err) = with(&["--plot", svg.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    let text = std::fs::read_to_string(&svg).unwrap();
    for j in 1..=7 {
        for what in ["torque bound, peak", "position box, limits", "|qdot| bound, peak"] {
            let label = format!("panda_joint{j}: {what}");
            assert!(text.contains(&label), "`{label}` missing");
        }
    }
    assert!(text.contains("FEASIBLE"), "the verdict in the title");
}

/// `--emit` on a joint-space library (issues 12, 14): CSV, JSON and ROS JointTrajectory YAML
/// with the guarantee's conditions; the YAML read back by a YAML parser equals the JSON's
/// samples; an unproven motion is written only with --force, and then says so.
#[test]
fn emit_writes_csv_json_and_ros_yaml_with_the_guarantees_conditions() {
    let dir = tempfile::tempdir().unwrap();
    let lib = library(dir.path());
    let lib = lib.to_str().unwrap();
    let base = ["--library", lib, "--robot", "robots/panda.toml", "--goal-q", GOAL];
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let (json_p, yaml_p, csv_p) = (path("m.json"), path("m.yaml"), path("m.csv"));
    for p in [&json_p, &yaml_p, &csv_p] {
        let (code, _, err) = deform(&[&base[..], &["--emit", p, "--rate", "50"]].concat());
        assert_eq!(code, 0, "{err}");
    }
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json_p).unwrap()).unwrap();
    let meta = &doc["metadata"];
    assert_eq!(meta["schema_version"], 2);
    assert_eq!(meta["verdict"]["kind"], "feasible");
    assert!(
        meta["verdict_line"]
            .as_str()
            .unwrap()
            .starts_with("verdict: FEASIBLE")
    );
    assert_eq!(meta["robot"], "panda");
    assert_eq!(meta["feasible"], true);
    assert_eq!(meta["forced"], false);
    assert_eq!(meta["joint_names"][6], "panda_joint7");
    assert_eq!(meta["gains"]["kp"].as_array().unwrap().len(), 7);
    assert_eq!(meta["library_blake3"].as_str().unwrap().len(), 64);
    assert!(meta["notes"][0].as_str().unwrap().contains("goal's velocity"));
    let samples = doc["samples"].as_array().unwrap();
    assert_eq!(meta["rows"].as_u64().unwrap() as usize, samples.len());
    // the YAML: ROS's JointTrajectory shape, the same numbers as the JSON
    let text = std::fs::read_to_string(&yaml_p).unwrap();
    let y = &ros_yaml::parse_and_match(&text, samples, ["q", "qd", "qdd", "tau"]);
    assert_eq!(y["joint_names"][0].as_str(), Some("panda_joint1"));
    assert_eq!(
        y["metadata"]["robot_fingerprint"].as_str(),
        meta["robot_fingerprint"].as_str()
    );
    // the CSV: the metadata as comments, a header with the joint names, a row per sample
    let csv = std::fs::read_to_string(&csv_p).unwrap();
    assert!(
        csv.contains("# schema_version: 2") && csv.contains("# verdict: {\"kind\":"),
        "{csv}"
    );
    let rows: Vec<&str> = csv.lines().filter(|l| !l.starts_with('#')).collect();
    assert!(rows[0].starts_with("t,q_panda_joint1,") && rows[0].ends_with(",tau_panda_joint7"));
    assert_eq!(rows.len() - 1, samples.len());
    // not proven feasible: nothing written unless --force, and then the file says so
    let unproven = [&base[..], &["--d-bar", "1e3"]].concat();
    let bad = path("bad.json");
    let (code, _, err) = deform(&[&unproven[..], &["--emit", &bad]].concat());
    assert_eq!(code, 3);
    assert!(
        err.contains("not writing") && !std::path::Path::new(&bad).exists(),
        "{err}"
    );
    let (code, _, err) = deform(&[&unproven[..], &["--emit", &bad, "--force"]].concat());
    assert_eq!(code, 3, "{err}");
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&bad).unwrap()).unwrap();
    assert_eq!(
        (&doc["metadata"]["feasible"], &doc["metadata"]["forced"]),
        (&false.into(), &true.into())
    );
    // refusals
    let (code, _, err) = deform(&[&base[..], &["--emit", &path("m.txt")]].concat());
    assert_eq!(code, 2);
    assert!(err.contains(".csv, .json or .yaml"), "{err}");
    let (code, _, err) = deform(&[&base[..], &["--emit", lib]].concat());
    assert_eq!(code, 2);
    assert!(
        err.contains("ending in .csv") || err.contains("same file"),
        "{err}"
    );
}

/// `--summary` (issue 14 item 7) on a joint library: the header line, the verdict line, one
/// named margin line per joint, the margins those of the JSON document.
#[test]
fn summary_prints_the_header_the_verdict_and_one_named_margin_line_per_joint() {
    let dir = tempfile::tempdir().unwrap();
    let lib = library(dir.path());
    let lib = lib.to_str().unwrap();
    let args = [
        "--library",
        lib,
        "--robot",
        "robots/panda.toml",
        "--goal-q",
        GOAL,
        "--time",
        "0.8",
    ];
    let (code, out, err) = deform(&[&args[..], &["--summary"]].concat());
    assert_eq!(code, 0, "{out}\n{err}");
    let (_, json, _) = deform(&[&args[..], &["--json"]].concat());
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 2 + 7, "{out}");
    assert!(
        lines[0].starts_with("robot: panda (7 joints), library: ")
            && lines[0].contains("entry: reach (#1, nearest end state"),
        "{out}"
    );
    assert_eq!(lines[1], v["verdict_line"].as_str().unwrap());
    for j in 0..7 {
        let name = v["joint_names"][j].as_str().unwrap();
        let rel = v["report"]["binding_per_joint"][j]["relative_margin"]
            .as_f64()
            .unwrap();
        let line = lines[2 + j];
        assert!(line.starts_with(&format!("{name}  margin ")), "{line}");
        assert!(line.contains(&format!("{:.1} %", 100.0 * rel)), "{line} vs {rel}");
    }
    let (code, _, err) = deform(&[&args[..], &["--summary", "--json"]].concat());
    assert_eq!(code, 2, "{err}");
}
