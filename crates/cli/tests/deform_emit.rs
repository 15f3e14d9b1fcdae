//! `deform --emit`: the deformed motion as a joint trajectory (CSV or JSON), written only when
//! feasible unless --force.
mod deform_util;
use deform_util::*;
use std::f64::consts::FRAC_PI_4;

/// The shipped robot.
fn arm() -> robot::Planar3 {
    robot::Planar3::from_spec(&robot::RobotSpec::from_file(&robot_file()).unwrap())
}

/// Parses a CSV file into its header and rows of numbers.
fn read_csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    // the metadata comment lines first (issue 14 item 4)
    let mut lines = text.lines().skip_while(|l| l.starts_with('#'));
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn csv_has_rate_times_t_h_plus_one_rows_starting_at_the_start_ik() {
    let dir = test_dir("csv");
    let path = dir.join("motion.csv");
    let (out, _) = run_on_library(
        &[
            GOAL,
            START,
            "--time",
            "1.0",
            "--emit",
            path.to_str().unwrap(),
            "--rate",
            "200",
        ],
        0,
    );
    assert!(out.contains("emitted 201 rows at 200 Hz"), "{out}");
    let (header, rows) = read_csv(&path);
    assert_eq!(
        header.join(","),
        "t,q1,q2,q3,qdot1,qdot2,qdot3,qddot1,qddot2,qddot3,tau1,tau2,tau3"
    );
    assert_eq!(rows.len(), 200 + 1);
    // first row: t = 0, q = IK(start), at rest
    let q0 = arm().inverse_kinematics(&[0.0, 0.30, FRAC_PI_4]).unwrap();
    let first = &rows[0];
    assert_eq!(first[0], 0.0);
    for i in 0..3 {
        assert!((first[1 + i] - q0[i]).abs() < 1e-9, "{first:?} vs {q0:?}");
        assert!(first[4 + i].abs() < 1e-9, "start at rest: {first:?}");
    }
    // times on the rate's grid, ending at t_h; every value finite
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), 13);
        assert!((r[0] - k as f64 / 200.0).abs() < 1e-12, "row {k}: t = {}", r[0]);
        assert!(r.iter().all(|v| v.is_finite()), "row {k}: {r:?}");
    }
    assert_eq!(rows[200][0], 1.0);
    // the feed-forward torque is the inverse dynamics of the row and within the limits
    let arm = arm();
    for r in &rows {
        let tau = arm.inverse_dynamics(&[r[1], r[2], r[3]], &[r[4], r[5], r[6]], &[r[7], r[8], r[9]]);
        for i in 0..3 {
            assert!((tau[i] - r[10 + i]).abs() < 1e-9);
            assert!(r[10 + i].abs() < arm.tau_max[i]);
        }
    }
    // the last row is the goal pose
    let last = &rows[200];
    let x = arm.forward_kinematics(&[last[1], last[2], last[3]]);
    for (got, want) in x.iter().zip([-0.23, 0.56, 0.64]) {
        assert!((got - want).abs() < 1e-9, "{x:?}");
    }
    // no temporary file left behind
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn json_trajectory_and_a_rate_that_does_not_divide_t_h() {
    let dir = test_dir("json");
    let path = dir.join("motion.json");
    let (out, _) = run_on_library(
        &[
            GOAL,
            "--time",
            "1.05",
            "--emit",
            path.to_str().unwrap(),
            "--rate",
            "10",
            "--json",
        ],
        0,
    );
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["emit"]["rows"], 12);
    let traj: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let samples = traj["samples"].as_array().unwrap();
    // t = k/10 for k = 0..=10, plus the end t_h = 1.05
    assert_eq!(samples.len(), 12);
    assert_eq!(samples[10]["t"], 1.0);
    assert_eq!(samples[11]["t"], 1.05);
    assert_eq!(traj["rate_hz"], 10.0);
    assert_eq!(traj["motion_time"], 1.05);
    assert_eq!(traj["feasible"], true);
    for s in samples {
        for key in ["q", "qdot", "qddot", "tau"] {
            let v = s[key].as_array().unwrap();
            assert_eq!(v.len(), 3);
            assert!(v.iter().all(|x| x.as_f64().is_some_and(f64::is_finite)));
        }
    }
}

#[test]
fn refused_when_infeasible_unless_forced() {
    let dir = test_dir("refused");
    let path = dir.join("motion.csv");
    let (out, err) = run_on_library(&[GOAL, "--time", "0.25", "--emit", path.to_str().unwrap()], 3);
    assert!(last_line(&out).starts_with("verdict: INFEASIBLE"), "{out}");
    assert!(err.contains("not writing") && err.contains("--force"), "{err}");
    assert!(!path.exists(), "an infeasible motion must not be written");
    assert!(std::fs::read_dir(&dir).unwrap().next().is_none());
    let (_, err) = run_on_library(
        &[
            GOAL,
            "--time",
            "0.25",
            "--emit",
            path.to_str().unwrap(),
            "--rate",
            "100",
            "--force",
        ],
        3,
    );
    assert!(err.contains("warning") && err.contains("infeasible"), "{err}");
    let (_, rows) = read_csv(&path);
    assert_eq!(rows.len(), 26);
}
