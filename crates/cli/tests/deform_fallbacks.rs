//! The fallback scenarios of `configs/scenarios.toml` (found by search with the tool itself)
//! through the `deform` binary: each ends with its expected verdict, exit code and step.
use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn num_list(v: &toml::Value) -> String {
    v.as_array()
        .expect("a list of numbers")
        .iter()
        .map(|x| {
            x.as_float()
                .or_else(|| x.as_integer().map(|i| i as f64))
                .expect("a number")
                .to_string()
        })
        .collect::<Vec<_>>()
        .join(",")
}

#[test]
fn every_shipped_scenario_ends_with_its_verdict_and_step() {
    let text = std::fs::read_to_string(root().join("configs/scenarios.toml")).unwrap();
    let doc: toml::Value = toml::from_str(&text).unwrap();
    let scenarios = doc["scenario"].as_array().unwrap();
    let shipped: Vec<_> = scenarios
        .iter()
        .filter(|s| s["library"].as_str() == Some("shipped"))
        .collect();
    // one of each: base, gains, segments, other-trajectory, retime, and nothing
    for step in ["base", "gains", "segments", "other-trajectory", "retime", "none"] {
        assert!(
            shipped.iter().any(|s| s["expected_step"].as_str() == Some(step)),
            "no `{step}` scenario"
        );
    }
    for s in shipped {
        let name = s["name"].as_str().unwrap();
        let mut args = vec![
            "--library".to_string(),
            root().join("trajectories/planar3.lib").display().to_string(),
            "--robot".to_string(),
            root().join("configs/planar3.toml").display().to_string(),
            format!("--goal={}", num_list(&s["goal"])),
            format!("--time={}", s["t_h"].as_float().unwrap()),
            format!("--disturbance={}", s["d_bar"].as_float().unwrap()),
        ];
        if let Some(st) = s.get("start") {
            args.push(format!("--start={}", num_list(st)));
        }
        if s["allow_retime"].as_bool().unwrap() {
            args.push("--allow-retime".into());
        }
        let out = Command::new(env!("CARGO_BIN_EXE_deform"))
            .args(&args)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        let feasible = s["expected_verdict"].as_str() == Some("feasible");
        assert_eq!(
            out.status.code(),
            Some(if feasible { 0 } else { 3 }),
            "{name}: {stdout}"
        );
        let step = s["expected_step"].as_str().unwrap();
        let want = match step {
            "base" => "FEASIBLE".to_string(),
            "none" => "the motion must not be started".to_string(),
            other => format!("fallback: rescued by {other}"),
        };
        assert!(stdout.contains(&want), "{name}: expected `{want}` in\n{stdout}");
        if step == "base" {
            assert!(!stdout.contains("fallback:"), "{name}: no fallback should run");
        }
    }
}
