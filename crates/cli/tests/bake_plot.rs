//! `ocp-bake plot`: an entry's path with the arm and its torques, as SVG that renders to a PNG
//! that is not blank and shows the series; and one-line errors for what cannot be drawn.
mod bake_util;
mod png_util;
use bake_util::*;
use std::path::PathBuf;

fn shipped(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../trajectories")
        .join(name)
        .display()
        .to_string()
}

#[test]
fn plot_of_the_paper_entry_has_the_path_the_arm_and_the_torques() {
    let d = tempfile::tempdir().unwrap();
    let svg = d.path().join("paper.svg");
    let lib = shipped("paper.lib");
    let robot = robot_file();
    let (so, _) = run_ok(
        &[
            "plot",
            &lib,
            "--entry",
            "paper",
            "-o",
            svg.to_str().unwrap(),
            "--robot",
            robot.to_str().unwrap(),
            "--snapshots",
            "5",
        ],
        0,
    );
    assert!(so.contains("plot of entry 0 `paper` written to"), "{so}");
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg"), "{}", &text[..100]);
    for label in [
        "path of the tip and the arm at several instants",
        "path of the tip (position Hermite)",
        "arm at t = 0.000 s",
        "arm at t = 0.500 s",
        "arm at t = 1.000 s",
        "joint 1: torque",
        "joint 3: torque",
        "node torques u_j of the NLP",
        "inverse dynamics of the position Hermite",
        // the limit is always on the scale (issue 14 item 8), the peak's share in the caption
        "+-tau_max,1 = 35.000 N m",
        "+-tau_max,3 = 1.500 N m",
        "% of tau_max",
        "joint positions (IK of the path)",
        "q2 = 0, pi: workspace edges",
        "entry 0 `paper`: tf = 1.000 s, N = 40, effort-above-gravity",
    ] {
        assert!(text.contains(label), "`{label}` missing from the SVG");
    }
    let png = d.path().join("paper.png");
    png_util::render_png(&svg, &png);
    let blue = png_util::ink(&png, [30, 90, 200]);
    let red = png_util::ink(&png, [200, 40, 40]);
    let grey = png_util::ink(&png, [105, 105, 105]);
    println!("blue {blue:?}, red {red:?}, mid-grey {grey:?}");
    assert!(
        blue.inked * 30 > blue.pixels,
        "the PNG is (nearly) blank: {blue:?}"
    );
    // the path and the three Hermite torque curves (blue), the node torques (red), the arm
    // at its middle instant (grey, 105 = 190 - 170/2)
    assert!(blue.near > 1500, "{blue:?}");
    assert!(red.near > 500, "{red:?}");
    assert!(grey.near > 300, "{grey:?}");
    // q2(t) in the position panel
    let q2 = png_util::ink(&png, [0, 120, 160]);
    assert!(q2.near > 300, "{q2:?}");
    assert!(!text.contains("off the scale"), "no limit hidden off the scale");
    assert!(
        !text.lines().any(|l| l.trim() == "-0" || l.trim() == "-0.0"),
        "a -0 tick"
    );
}

#[test]
fn plot_refuses_what_it_cannot_draw() {
    let d = tempfile::tempdir().unwrap();
    let lib = shipped("paper.lib");
    let robot = robot_file();
    let r = robot.to_str().unwrap();
    let svg = d.path().join("x.svg");
    let s = svg.to_str().unwrap();
    assert_input_error(
        &["plot", &lib, "--entry", "nope", "-o", s, "--robot", r],
        &["--entry nope", "ocp-bake info"],
    );
    assert_input_error(
        &["plot", &lib, "--entry", "7", "-o", s, "--robot", r],
        &["--entry 7", "1 entries"],
    );
    let png = d.path().join("x.png");
    assert_input_error(
        &[
            "plot",
            &lib,
            "--entry",
            "0",
            "-o",
            png.to_str().unwrap(),
            "--robot",
            r,
        ],
        &["x.png", ".svg"],
    );
    let missing = d.path().join("missing.lib");
    assert_input_error(
        &[
            "plot",
            missing.to_str().unwrap(),
            "--entry",
            "0",
            "-o",
            s,
            "--robot",
            r,
        ],
        &["missing.lib"],
    );
    // an entry that failed to solve (one SQP iteration cannot converge)
    let spec = write(d.path(), "s.toml", &small_spec(""));
    let failed = d.path().join("failed.lib");
    run_ok(
        &[
            "--config",
            spec.to_str().unwrap(),
            "--out",
            failed.to_str().unwrap(),
            "--max-iter",
            "1",
        ],
        3,
    );
    assert_input_error(
        &[
            "plot",
            failed.to_str().unwrap(),
            "--entry",
            "0",
            "-o",
            s,
            "--robot",
            r,
        ],
        &["--entry 0", "failed to solve", "pick a solved entry"],
    );
    assert!(!svg.exists(), "nothing is written on a refusal");
}

/// `ocp-bake plot` on a joint-space library (issue 12): a row per joint with its position,
/// velocity and torque between the robot file's limits, each caption naming the joint.
#[test]
fn plot_of_a_panda_entry_has_a_row_per_joint_between_its_limits() {
    let d = tempfile::tempdir().unwrap();
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let svg = d.path().join("panda.svg");
    let (so, _) = run_ok(
        &[
            "plot",
            root.join("trajectories/panda.lib").to_str().unwrap(),
            "--entry",
            "0",
            "--robot",
            root.join("robots/panda.toml").to_str().unwrap(),
            "-o",
            svg.to_str().unwrap(),
        ],
        0,
    );
    assert!(so.contains("plot of entry 0 `around-reach/"), "{so}");
    let text = std::fs::read_to_string(&svg).unwrap();
    for j in 1..=7 {
        for what in ["q in [", "qdot: peak", "tau: peak"] {
            let label = format!("panda_joint{j}: {what}");
            assert!(text.contains(&label), "`{label}` missing");
        }
    }
    // the Panda's joint-4 limits [-3.0718, -0.0698] rad and its 87 N m torque limit's share
    assert!(text.contains("limits [-3.072, -0.070] rad"), "joint 4's limits");
    assert!(text.contains("% of its limit"));
    let png = d.path().join("panda.png");
    png_util::render_png(&svg, &png);
    let blue = png_util::ink(&png, [30, 90, 200]);
    let red = png_util::ink(&png, [200, 40, 40]);
    assert!(blue.near > 3000 && red.near > 300, "{blue:?} {red:?}");
}
