//! Issue 14 item 6: every JSON output carries a `schema_version`; a `verdict` is an object
//! with its `kind` in every document; joints are named in `joint_names` and indexed 0-based
//! into it, the names the text output prints. On the shipped libraries (both kinds).
#![cfg(unix)]

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn run(bin: &str, args: &[&str]) -> (i32, String) {
    let o = Command::new(bin).args(args).current_dir(root()).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.code().is_some_and(|c| c == 0 || c == 3),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    (o.status.code().unwrap(), out)
}

fn json(bin: &str, args: &[&str]) -> Value {
    let (_, out) = run(bin, args);
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{args:?}: {e}: {out}"))
}

const BAKE: &str = env!("CARGO_BIN_EXE_ocp-bake");
const DEFORM: &str = env!("CARGO_BIN_EXE_deform");
const PANDA: [&str; 4] = [
    "--library",
    "trajectories/panda.lib",
    "--robot",
    "robots/panda.toml",
];
const PLANAR3_GOAL: &str = "--goal=-0.23,0.56,0.64,-0.53,0.66,0.03";

#[test]
fn every_json_output_has_a_schema_version() {
    for doc in [
        json(BAKE, &["info", "trajectories/planar3.lib", "--json"]),
        json(BAKE, &["info", "trajectories/panda.lib", "--json"]),
        json(BAKE, &["robot", "--robot", "robots/panda.toml", "--json"]),
        json(
            BAKE,
            &[
                "export",
                "trajectories/ur5.lib",
                "--entry",
                "0",
                "--format",
                "json",
            ],
        ),
        json(DEFORM, &[PLANAR3_GOAL, "--time", "1.0", "--json"]),
        json(DEFORM, &[&PANDA[..], &["--json"]].concat()),
    ] {
        assert!(
            doc["schema_version"].as_u64().is_some_and(|v| v >= 1),
            "{doc:.200}"
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let emitted = dir.path().join("m.json");
    run(
        DEFORM,
        &[&PANDA[..], &["--emit", emitted.to_str().unwrap()]].concat(),
    );
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(&emitted).unwrap()).unwrap();
    assert_eq!(doc["metadata"]["schema_version"], 2);
}

/// The verdict of both deform documents (and of the emitted metadata) is an object with a
/// `kind`, the same kind names where the concept is the same; the `joint` it names is a
/// 0-based index into `joint_names`, whose name the verdict line and the text print.
#[test]
fn verdicts_are_objects_with_a_kind_and_joints_are_indexed_into_joint_names() {
    // planar3: too fast, a torque limit on a named joint
    let p = json(
        DEFORM,
        &[PLANAR3_GOAL, "--time", "0.3", "--fallbacks", "none", "--json"],
    );
    assert_eq!(p["verdict"]["kind"], "torque_limit", "{}", p["verdict"]);
    let j = p["verdict"]["joint"].as_u64().unwrap() as usize;
    let name = p["joint_names"][j].as_str().unwrap();
    assert_eq!(name, format!("joint {}", j + 1));
    assert!(
        p["verdict_line"].as_str().unwrap().contains(name),
        "{}",
        p["verdict_line"]
    );
    assert_eq!(
        json(DEFORM, &[PLANAR3_GOAL, "--time", "1.0", "--json"])["verdict"],
        serde_json::json!({"kind": "feasible"})
    );
    // joint space: feasible, and a torque limit of the same kind name on a named joint
    let f = json(DEFORM, &[&PANDA[..], &["--json"]].concat());
    assert_eq!(f["report"]["verdict"], serde_json::json!({"kind": "feasible"}));
    assert_eq!(f["joint_names"], f["report"]["joint_names"]);
    let goal = "1.0,-0.35,0,-2.2,0,1.9,0.785,1.2,0.6,0,0.6,0,0,0";
    let args = [
        &PANDA[..],
        &["--goal-q", goal, "--time", "0.5", "--d-bar", "0", "--json"],
    ]
    .concat();
    let (code, out) = run(DEFORM, &args);
    let v: Value = serde_json::from_str(&out).unwrap();
    let verdict = &v["report"]["verdict"];
    assert_eq!(code, 3, "{verdict}");
    let kind = verdict["kind"].as_str().unwrap();
    assert!(kind == "torque_limit" || kind == "joint_limit", "{verdict}");
    let j = verdict["joint"].as_u64().unwrap() as usize;
    let name = v["joint_names"][j].as_str().unwrap();
    assert!(
        v["verdict_line"].as_str().unwrap().contains(name),
        "{}: {name}",
        v["verdict_line"]
    );
    if kind == "joint_limit" {
        assert!(["position", "velocity"].contains(&verdict["limit"].as_str().unwrap()));
    }
    let text_args: Vec<&str> = args.iter().copied().filter(|a| *a != "--json").collect();
    let (_, text) = run(DEFORM, &text_args);
    assert!(text.lines().last().unwrap().contains(name), "{text}");
}
