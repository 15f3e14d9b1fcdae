//! `deform --simulate` and `--plot` on the paper-deform query: the closed-loop simulator never
//! exceeds the sound bound, and the figure holds the paper's series and is not blank.
mod deform_util;
mod png_util;
use deform_util::*;

#[test]
fn simulation_never_exceeds_the_sound_bound_json() {
    let (out, _) = run_on_library(&[GOAL, "--time", "1.0", "--simulate", "--json"], 0);
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    let s = &doc["simulation"];
    assert!(s["violations"].as_array().unwrap().is_empty());
    // the standard set plus one worst-torque model per joint and grid interval
    let n = doc["intervals"].as_array().unwrap().len() as u64;
    assert!(s["models"].as_u64().unwrap() >= 3 * n + 40, "{}", s["models"]);
    let ints = s["intervals"].as_array().unwrap();
    assert_eq!(ints.len() as u64, n);
    for (si, ir) in ints.iter().zip(doc["intervals"].as_array().unwrap()) {
        for i in 0..3 {
            let (sim, bound) = (
                si["simulated"][i].as_f64().unwrap(),
                si["bound"][i].as_f64().unwrap(),
            );
            assert_eq!(bound, ir["tau_sound"][i].as_f64().unwrap());
            assert!(sim > 0.0 && sim <= bound, "{si}");
            assert!((si["ratio"][i].as_f64().unwrap() - sim / bound).abs() < 1e-12);
        }
    }
    for r in s["max_ratio"].as_array().unwrap() {
        let ratio = r["ratio"].as_f64().unwrap();
        // sound and not absurdly loose
        assert!(ratio > 0.5 && ratio <= 1.0, "{r}");
    }
}

#[test]
fn simulation_without_disturbance() {
    let (out, _) = run_on_library(&[GOAL, "--disturbance", "0", "--simulate", "--json"], 0);
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    let s = &doc["simulation"];
    assert_eq!(s["models"], 1);
    assert!(s["note"].as_str().unwrap().contains("d_bar = 0"));
    assert!(s["violations"].as_array().unwrap().is_empty());
    // no disturbance: no tracking error beyond rounding
    assert!(
        s["max_error"]
            .as_array()
            .unwrap()
            .iter()
            .all(|v| v.as_f64().unwrap() < 1e-9)
    );
}

#[test]
fn simulation_text_and_plot_have_the_series_of_fig_4() {
    let dir = test_dir("plot");
    let svg = dir.join("fig4.svg");
    // the text report of --simulate, drawn into the plot as well
    let (out, _) = run_on_library(
        &[
            GOAL,
            "--time",
            "1.0",
            "--disturbance",
            "0.01",
            "--simulate",
            "--plot",
            svg.to_str().unwrap(),
        ],
        0,
    );
    assert!(out.contains("plot written to"), "{out}");
    assert!(out.contains("simulation: "), "{out}");
    assert!(out.contains("violations: 0 "), "{out}");
    assert!(!out.contains("VIOLATION"), "{out}");
    for j in 1..=3 {
        assert!(
            out.contains(&format!("joint {j}: largest simulated/bound 0.")),
            "{out}"
        );
    }
    let binding = out
        .lines()
        .find(|l| l.starts_with("binding joint"))
        .expect("binding line");
    println!("{binding}");
    assert!(last_line(&out).starts_with("verdict: FEASIBLE"));

    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.len() > 20_000, "a trivial SVG ({} bytes)", text.len());
    assert!(text.starts_with("<svg"), "{}", &text[..100]);
    for label in [
        // issue 14 item 8: the paper scalar on its own log panel, tau_max drawn there too, and
        // the joint positions with the workspace's edges
        "paper scalar bound (34) (right panel)",
        "paper scalar (34), log axis",
        "tau_max,1 = 35.000 N m (both panels)",
        "joint positions of the deformed motion",
        "q2 = 0 and pi",
        "sound bound tau_1,bound",
        "sound bound tau_2,bound",
        "sound bound tau_3,bound",
        "tau_max,1 = 35.000 N m",
        "tau_max,3 = 1.500 N m",
        "optimal nodes (N = ",
        "deformation knots (K = 16)",
        "simulated max |tau_2|",
        "joint 3: sound torque bound per grid interval",
        "FEASIBLE",
    ] {
        assert!(text.contains(label), "`{label}` missing from the SVG");
    }
    // without --simulate there is no simulated series
    let plain = dir.join("fig5.svg");
    run_on_library(
        &[GOAL, "--disturbance", "0", "--plot", plain.to_str().unwrap()],
        0,
    );
    let plain_text = std::fs::read_to_string(&plain).unwrap();
    assert!(plain_text.contains("sound bound tau_1,bound"));
    assert!(!plain_text.contains("simulated max"));

    let png = dir.join("fig4.png");
    png_util::render_png(&svg, &png);
    // the sound bound's blue (30, 90, 200) must be drawn, and a real share of the image inked
    let ink = png_util::ink(&png, [30, 90, 200]);
    println!("{ink:?}");
    assert!(
        ink.inked * 50 > ink.pixels,
        "the PNG is (nearly) blank: {} of {} pixels not white",
        ink.inked,
        ink.pixels
    );
    assert!(
        ink.near > 500,
        "the sound-bound series is missing from the PNG ({} blue pixels)",
        ink.near
    );
    // the paper scalar's red on its own panel, and q2(t)
    let red = png_util::ink(&png, [200, 40, 40]);
    let q2 = png_util::ink(&png, [0, 120, 160]);
    assert!(red.near > 500 && q2.near > 300, "{red:?} {q2:?}");
    // log ticks as powers of ten, not 10000000.0 (which ran into the axis label)
    assert!(text.lines().any(|l| l.trim() == "1e5"), "log ticks");
    assert!(!text.contains("0000000.0"), "long log ticks");
}
