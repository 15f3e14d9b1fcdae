//! `deform` on a joint-space library (issue 12 §3): the Panda, a library written here from a
//! quintic stand-in for `panda-reach`, text and JSON, the exit codes, and the refusals.

#[path = "../../deform/tests/joint_fixture/mod.rs"]
mod joint_fixture;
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
        "--d-bar",
        "1.2",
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
    assert_eq!(v["report"]["verdict"], "Feasible");
    let iv = &v["report"]["intervals"][0];
    assert_eq!(iv["torque_hi"].as_array().unwrap().len(), 7);
    assert_eq!(v["selection"]["entry"], "reach");
    // --entry by index
    let (code, out, _) = deform(&["--library", lib, "--robot", "robots/panda.toml", "--entry", "0"]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("entry: far (#0, --entry)"), "{out}");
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
        (vec!["--robot", "robots/ur5.toml"], "--library"),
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
