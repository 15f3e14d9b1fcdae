//! The ROS `trajectory_msgs/JointTrajectory` YAML that `--emit` writes, read by a YAML parser
//! and compared with the JSON samples of the same motion: both `--emit` modes' tests use it.
#![allow(dead_code)]

use yaml_rust2::{Yaml, YamlLoader};

/// Parses `text` and checks that its `points` are `samples` (the JSON's rows) number for number:
/// positions, velocities, accelerations and effort from the JSON keys `keys` (q, qdot, qddot
/// and tau as the mode names them) and `time_from_start` as sec/nanosec of `t`. Returns the
/// document for the caller's own checks.
pub fn parse_and_match(text: &str, samples: &[serde_json::Value], keys: [&str; 4]) -> Yaml {
    let y = YamlLoader::load_from_str(text).unwrap().remove(0);
    let points = y["points"].as_vec().unwrap();
    assert_eq!(points.len(), samples.len());
    let ros = ["positions", "velocities", "accelerations", "effort"];
    for (p, s) in points.iter().zip(samples) {
        for (key, field) in keys.iter().zip(ros) {
            let a: Vec<f64> = p[field]
                .as_vec()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            let b: Vec<f64> = s[*key]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            assert_eq!(a, b, "{field}");
        }
        let ns = p["time_from_start"]["sec"].as_i64().unwrap() * 1_000_000_000
            + p["time_from_start"]["nanosec"].as_i64().unwrap();
        assert_eq!(ns, (s["t"].as_f64().unwrap() * 1e9).round() as i64);
    }
    y
}
