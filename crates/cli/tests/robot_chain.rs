//! `ocp-bake robot --robot robots/NAME.toml`: a URDF chain's table and JSON, computed by
//! robot::chain, and the refusals (wrong --q length, limits, --x, bad files) with exit 2.

mod bake_util;

use bake_util::{robot_file, run, run_ok, write};
use robot::chain::{self, Chain, Data};
use serde_json::Value;
use std::path::PathBuf;

fn robots(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(name)
        .display()
        .to_string()
}

const PANDA_Q: &str = "0.1,-0.3,0.2,-2.2,0.1,2.0,0.8";

fn nums(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn panda_prints_its_joints_limits_and_matrices_at_q() {
    let (so, se) = run_ok(&["robot", "--robot", &robots("panda.toml"), "--q", PANDA_Q], 0);
    assert!(se.is_empty(), "{se}");
    assert!(so.contains("7 joints from panda_link0 to panda_hand"), "{so}");
    let j4 = so
        .lines()
        .find(|l| l.starts_with("panda_joint4"))
        .expect("joint 4 row");
    assert!(
        j4.contains("-3.0718") && j4.contains("-0.0698") && j4.contains("87.0000"),
        "{j4}"
    );
    assert!(so.contains("sigma_min(J) = "), "{so}");
    let m_at = so.lines().position(|l| l == "M(q)").expect("M block");
    assert_eq!(
        so.lines()
            .skip(m_at + 1)
            .take_while(|l| l.starts_with(' '))
            .count(),
        7
    );
}

#[test]
fn panda_json_equals_the_library_at_q() {
    let (so, _) = run_ok(
        &[
            "robot",
            "--robot",
            &robots("panda.toml"),
            "--q",
            PANDA_Q,
            "--json",
        ],
        0,
    );
    let doc: Value = serde_json::from_str(&so).expect("one JSON document");
    let file = Chain::from_file(&PathBuf::from(robots("panda.toml"))).unwrap();
    let m = &file.model;
    let q: Vec<f64> = PANDA_Q.split(',').map(|v| v.parse().unwrap()).collect();
    let mut d = Data::<f64>::new(m);
    chain::gravity(m, &mut d, &q);
    assert_eq!(nums(&doc["gravity_torque"]), d.tau);
    chain::crba(m, &mut d, &q);
    let mm: Vec<f64> = doc["mass_matrix"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(nums)
        .collect();
    assert_eq!(mm, d.m);
    chain::jacobian(m, &mut d, &q);
    let jac = nalgebra::DMatrix::from_fn(6, 7, |r, c| d.j[c][r]);
    let rows = doc["jacobian"].as_array().unwrap();
    assert_eq!(rows.len(), 6);
    assert_eq!(rows[2].as_array().unwrap().len(), 7);
    assert_eq!(doc["sigma_min"].as_f64().unwrap(), jac.singular_values().min());
    assert_eq!(nums(&doc["tip_translation"]), d.tip_pose.translation);
    assert_eq!(doc["joints"].as_array().unwrap().len(), 7);
    assert_eq!(doc["joints"][0]["type"], "revolute");
    assert_eq!(doc["gains"]["kp"].as_array().unwrap().len(), 7);
}

#[test]
fn planar3_as_urdf_prints_the_closed_forms_numbers() {
    let q = "0.3,1.2,-0.4";
    let (chain_out, _) = run_ok(
        &["robot", "--robot", &robots("planar3.toml"), "--q", q, "--json"],
        0,
    );
    let planar3 = robot_file().display().to_string();
    let (closed_out, _) = run_ok(&["robot", "--robot", &planar3, "--q", q, "--json"], 0);
    let (a, b): (Value, Value) = (
        serde_json::from_str(&chain_out).unwrap(),
        serde_json::from_str(&closed_out).unwrap(),
    );
    // both kinds carry the layout's version and say which kind they are (issue 14 item 6)
    assert_eq!(
        (&a["schema_version"], &b["schema_version"]),
        (&Value::from(1), &Value::from(1))
    );
    assert_eq!(
        (a["kind"].as_str(), b["kind"].as_str()),
        (Some("chain"), Some("planar3"))
    );
    let close = |x: &[f64], y: &[f64]| {
        x.iter()
            .zip(y)
            .all(|(u, v)| (u - v).abs() <= 1e-12 * (1.0 + v.abs()))
    };
    let x: Vec<f64> = a["mass_matrix"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(nums)
        .collect();
    let y: Vec<f64> = b["mass_matrix"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(nums)
        .collect();
    assert!(close(&x, &y), "M: {x:?} vs {y:?}");
    assert!(close(&nums(&a["gravity_torque"]), &nums(&b["gravity_torque"])));
    for key in ["sigma_min", "sigma_max"] {
        assert!(
            close(&[a[key].as_f64().unwrap()], &[b[key].as_f64().unwrap()]),
            "{key}"
        );
    }
    assert!(close(&nums(&a["tip_translation"])[..2], &nums(&b["x"])[..2]));
}

/// Asserts exit 2, nothing on stdout, and one stderr line containing each of `words`.
fn refused(args: &[&str], words: &[&str]) {
    let out = run(args);
    let (so, se) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert_eq!(out.status.code(), Some(2), "{args:?}: {se}");
    assert!(so.is_empty(), "no partial output: {so}");
    assert_eq!(se.lines().count(), 1, "one line: {se}");
    for w in words {
        assert!(se.contains(w), "`{w}` in {se}");
    }
}

#[test]
fn wrong_q_limits_x_and_bad_files_exit_2_on_one_line() {
    let panda = robots("panda.toml");
    refused(
        &["robot", "--robot", &panda, "--q", "0,1,2"],
        &["--q takes 7", "got 3"],
    );
    refused(
        &["robot", "--robot", &panda, "--q", "0,0,0,-1,0,1,x"],
        &["--q", "`x`"],
    );
    refused(
        &["robot", "--robot", &panda, "--q", "0,0,0,0,0,1,0"],
        &["panda_joint4 = 0", "outside its limits"],
    );
    refused(
        &["robot", "--robot", &panda, "--x", "0.3,0,0.5"],
        &["--x", "no closed-form inverse kinematics"],
    );
    let d = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(&panda).unwrap();
    let bad = write(d.path(), "bad.toml", &format!("{text}\nwheels = 4\n"));
    refused(
        &["robot", "--robot", bad.to_str().unwrap()],
        &["bad.toml", "unknown field `wheels`"],
    );
    let moved = write(d.path(), "moved.toml", &text);
    refused(
        &["robot", "--robot", moved.to_str().unwrap()],
        &["panda.urdf", "cannot read"],
    );
    let tip = write(
        d.path(),
        "tip.toml",
        &text
            .replace(
                "urdf = \"panda_description/urdf/panda.urdf\"",
                &format!("urdf = \"{}\"", robots("panda_description/urdf/panda.urdf")),
            )
            .replace("tip = \"panda_hand\"", "tip = \"gripper\""),
    );
    refused(
        &["robot", "--robot", tip.to_str().unwrap()],
        &["tip.toml", "key tip", "\"gripper\""],
    );
}
