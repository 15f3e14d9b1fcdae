//! Issue 14 item 4: every file `deform --emit` writes on planar3 states the conditions of the
//! guarantee (schema version, fingerprints, entry, joint names, the gains as checked, d_bar, K,
//! split settings, verdict, margins), a `--force`d infeasible CSV says so, and the ROS
//! `trajectory_msgs/JointTrajectory` YAML reads back through a YAML parser to the JSON's numbers.

mod ros_yaml;

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `deform` from the repository with `args`; exit code, stdout, stderr.
fn deform_on(args: &[&str]) -> (Option<i32>, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_deform"))
        .current_dir(root())
        .args(["--robot", "configs/planar3.toml"])
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// `deform` on the shipped one-entry library `paper.lib`; exit code, stderr.
fn deform(args: &[&str]) -> (Option<i32>, String) {
    let (code, _, err) = deform_on(&[&["--library", "trajectories/paper.lib"], args].concat());
    (code, err)
}

const GOAL: &str = "--goal=-0.23,0.56,0.64,-0.53,0.66,0.03";
/// configs/scenarios.toml's `shipped-segments` query on the shipped library: infeasible as asked,
/// rescued after the gains step moved kp (4x) and the segments step K (to 256).
const RESCUED: [&str; 7] = [
    "--library",
    "trajectories/planar3.lib",
    "--goal=-0.291,0.444,-1.442,0.226,-0.86,-2.989",
    "--time",
    "0.5",
    "--disturbance",
    "0.2",
];

fn comments(text: &str) -> std::collections::HashMap<String, serde_json::Value> {
    text.lines()
        .filter_map(|l| l.strip_prefix("# "))
        .filter_map(|l| l.split_once(": "))
        .map(|(k, v)| (k.to_string(), serde_json::from_str(v).unwrap()))
        .collect()
}

#[test]
fn the_metadata_states_the_gains_and_k_a_fallback_chose() {
    let dir = tempfile::tempdir().unwrap();
    let (json, csv) = (dir.path().join("m.json"), dir.path().join("m.csv"));
    for p in [&json, &csv] {
        let (code, _, err) = deform_on(&[&RESCUED[..], &["-o", p.to_str().unwrap()]].concat());
        assert_eq!(code, Some(0), "{err}");
    }
    // what the report says was checked
    let (code, report, _) = deform_on(&[&RESCUED[..], &["--json"]].concat());
    assert_eq!(code, Some(0));
    let report: serde_json::Value = serde_json::from_str(&report).unwrap();
    let checked = &report["query"];
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(doc["schema_version"], 2);
    assert_eq!(doc["robot"], "planar3");
    assert_eq!(doc["robot_fingerprint"].as_str().unwrap().len(), 64);
    let bytes = std::fs::read(root().join("trajectories/planar3.lib")).unwrap();
    assert_eq!(doc["library_blake3"], blake3::hash(&bytes).to_hex().to_string());
    assert_eq!(doc["entry"], report["entry"]["name"]);
    assert_eq!(doc["entry_index"], report["entry"]["index"]);
    assert_eq!(doc["joint_names"], serde_json::json!(["q1", "q2", "q3"]));
    // the gains and K as checked: the fallbacks', not the flags'
    assert_eq!(doc["gains"]["kp"], checked["gains"]["kp"]);
    assert_eq!(doc["gains"]["kv"], checked["gains"]["kv"]);
    assert_eq!(
        doc["gains_requested"]["kp"],
        serde_json::json!([1369.0, 1089.0, 841.0])
    );
    assert_ne!(
        doc["gains"]["kp"], doc["gains_requested"]["kp"],
        "the fallback changed the gains"
    );
    assert_eq!(doc["gains_changed"], true);
    assert_eq!(doc["segments"], checked["segments"]);
    assert_ne!(doc["segments"], 16, "the fallback changed K");
    assert_eq!(doc["d_bar"], 0.2);
    assert_eq!(doc["split"]["depth"], checked["split_depth"]);
    assert_eq!(doc["split"]["tolerance"], checked["split_tolerance"]);
    assert_eq!(doc["feasible"], true);
    assert_eq!(doc["forced"], false);
    // one verdict shape (issue 14 item 6): deform --json's object, and its line beside it
    assert_eq!(doc["verdict"], report["verdict"]);
    assert_eq!(doc["verdict"]["kind"], "feasible");
    assert!(
        doc["verdict_line"]
            .as_str()
            .unwrap()
            .starts_with("verdict: FEASIBLE"),
        "{}",
        doc["verdict_line"]
    );
    let margins = doc["torque_margin_per_joint"].as_array().unwrap();
    assert_eq!(margins.len(), 3);
    assert!(margins.iter().all(|m| m.as_f64().unwrap() >= 0.0), "{margins:?}");
    assert!(
        doc["notes"][0]
            .as_str()
            .unwrap()
            .contains("ends at the goal's velocity")
    );
    // the CSV says the same in its comment lines
    let text = std::fs::read_to_string(&csv).unwrap();
    let c = comments(&text);
    for key in [
        "schema_version",
        "robot_fingerprint",
        "library_blake3",
        "gains",
        "gains_changed",
        "segments",
        "split",
        "verdict",
        "verdict_line",
        "torque_margin_per_joint",
    ] {
        assert_eq!(c[key], doc[key], "{key}");
    }
    let header = text.lines().find(|l| !l.starts_with('#')).unwrap();
    assert!(header.starts_with("t,q1,q2,q3,"), "{header}");
}

#[test]
fn a_forced_infeasible_csv_says_it_is_infeasible() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("m.csv");
    let (code, _, err) = deform_on(
        &[
            &RESCUED[..],
            &["--fallbacks", "none", "--emit", csv.to_str().unwrap(), "--force"],
        ]
        .concat(),
    );
    assert_eq!(code, Some(3), "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let c = comments(&text);
    assert_eq!(c["feasible"], false);
    assert_eq!(c["forced"], true);
    assert_eq!(c["gains_changed"], false);
    assert_ne!(c["verdict"]["kind"], "feasible", "{}", c["verdict"]);
    assert!(
        c["verdict_line"].as_str().unwrap().contains("INFEASIBLE"),
        "{}",
        c["verdict_line"]
    );
    assert!(
        c["notes"][2]
            .as_str()
            .unwrap()
            .contains("with --force it does not hold")
    );
    let m = c["torque_margin_per_joint"].as_array().unwrap();
    assert!(m.iter().any(|v| v.as_f64().unwrap() < 0.0), "{m:?}");
}

#[test]
fn the_ros_yaml_reads_back_to_the_json() {
    let dir = tempfile::tempdir().unwrap();
    let (json, yaml) = (dir.path().join("m.json"), dir.path().join("m.yaml"));
    for p in [&json, &yaml] {
        let (code, err) = deform(&[
            GOAL,
            "--time",
            "1.0",
            "--out",
            p.to_str().unwrap(),
            "--rate",
            "50",
        ]);
        assert_eq!(code, Some(0), "{err}");
    }
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let samples = doc["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 51);
    let text = std::fs::read_to_string(&yaml).unwrap();
    assert!(
        text.contains("# the motion ends at the goal's velocity"),
        "{text}"
    );
    let y = &ros_yaml::parse_and_match(&text, samples, ["q", "qdot", "qddot", "tau"]);
    let names: Vec<&str> = y["joint_names"]
        .as_vec()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(names, ["q1", "q2", "q3"]);
    let m = &y["metadata"];
    assert_eq!(m["robot_fingerprint"].as_str(), doc["robot_fingerprint"].as_str());
    assert_eq!(m["entry"].as_str(), Some("paper"));
    assert_eq!(m["segments"].as_i64(), Some(16));
    assert_eq!(m["feasible"].as_bool(), Some(true));
}
