//! Issue 14 item 7: `-o`/`--out` is accepted the same way by every command that writes a file
//! (ocp-bake bake, merge, export, plot, upgrade; deform's --emit), and documented in --help;
//! `ocp-bake info` lists the entry indices `--entry INDEX` takes, in text and JSON.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn run(bin: &str, args: &[&str]) -> (Option<i32>, String, String) {
    let o = Command::new(bin).current_dir(root()).args(args).output().unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

const BAKE: &str = env!("CARGO_BIN_EXE_ocp-bake");
const DEFORM: &str = env!("CARGO_BIN_EXE_deform");

#[test]
fn every_writing_command_takes_dash_o_and_documents_it() {
    for sub in ["merge", "export", "plot", "upgrade"] {
        let (code, out, _) = run(BAKE, &[sub, "--help"]);
        assert_eq!(code, Some(0));
        assert!(out.contains("-o, --out <"), "ocp-bake {sub} --help: {out}");
    }
    let (_, out, _) = run(BAKE, &["--help"]);
    assert!(out.contains("-o, --out <LIB>"), "{out}");
    let (_, out, _) = run(DEFORM, &["--help"]);
    assert!(
        out.contains("-o, --emit <FILE>") && out.contains("[alias: --out]"),
        "{out}"
    );
}

#[test]
fn dash_o_writes_with_each_command() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    // upgrade, then merge, export, plot on its output
    let lib = p("paper.lib");
    let (code, _, err) = run(
        BAKE,
        &[
            "upgrade",
            "trajectories/paper.lib",
            "--robot",
            "configs/planar3.toml",
            "-o",
            &lib,
        ],
    );
    assert_eq!(code, Some(0), "{err}");
    let merged = p("merged.lib");
    let (code, _, err) = run(BAKE, &["merge", &lib, "-o", &merged]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(
        library::read(Path::new(&merged)).unwrap(),
        library::read(Path::new(&lib)).unwrap()
    );
    let csv = p("e.csv");
    let (code, _, err) = run(
        BAKE,
        &["export", &merged, "--entry", "0", "--format", "csv", "-o", &csv],
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(std::fs::read_to_string(&csv).unwrap().lines().count() > 41);
    let svg = p("e.svg");
    let (code, _, err) = run(BAKE, &["plot", &merged, "--entry", "paper", "-o", &svg]);
    assert_eq!(code, Some(0), "{err}");
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
    // deform: -o is --emit
    let motion = p("m.csv");
    let (code, out, err) = run(
        DEFORM,
        &[
            "--library",
            &merged,
            "--goal=-0.23,0.56,0.64,-0.53,0.66,0.03",
            "-o",
            &motion,
        ],
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("emitted") && Path::new(&motion).exists(), "{out}");
}

#[test]
fn dash_o_bakes_a_library() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper.lib");
    let (code, _, err) = run(
        BAKE,
        &[
            "--config",
            "configs/paper.toml",
            "-o",
            out.to_str().unwrap(),
            "--jobs",
            "1",
        ],
    );
    assert_eq!(code, Some(0), "{err}");
    let lib = library::read(&out).unwrap();
    assert_eq!(lib.entries.len(), 1);
    assert!(
        matches!(lib.robot, Some(library::RobotFile::Planar3 { .. })),
        "a bake carries its robot"
    );
}

#[test]
fn info_lists_the_entry_indices() {
    let (code, out, _) = run(BAKE, &["info", "trajectories/panda.lib"]);
    assert_eq!(code, Some(0));
    assert!(out.contains("0-based: what `--entry INDEX`"), "{out}");
    let names: Vec<&str> = out.lines().filter(|l| l.starts_with("50  around")).collect();
    assert_eq!(names.len(), 1, "{out}");
    let (code, out, _) = run(BAKE, &["info", "trajectories/panda.lib", "--json"]);
    assert_eq!(code, Some(0));
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["entry_index_base"], 0);
    for (i, e) in doc["entries"].as_array().unwrap().iter().enumerate() {
        assert_eq!(e["index"], i);
    }
    // the index info lists is the one deform takes
    let name = doc["entries"][50]["name"].as_str().unwrap().to_string();
    let (code, out, err) = run(DEFORM, &["--library", "trajectories/panda.lib", "--entry", "50"]);
    assert!(matches!(code, Some(0) | Some(3)), "{err}");
    assert!(out.contains(&name), "{out}");
    let (code, out, _) = run(BAKE, &["info", "trajectories/paper.lib", "--json"]);
    assert_eq!(code, Some(0));
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["entries"][0]["index"], 0);
    assert_eq!(doc["entry_index_base"], 0);
}
