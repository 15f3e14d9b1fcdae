//! Issue 14 item 2: a library carries the robot it was baked for, so `--library` alone works
//! from any working directory; an explicit `--robot` is checked against it and a mismatch
//! names the parameter; older libraries (no robot) still load; `ocp-bake upgrade` attaches the
//! robot without re-solving and refuses another robot.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn run_in(bin: &str, dir: &Path, args: &[&str]) -> (Option<i32>, String, String) {
    let o: Output = Command::new(bin).current_dir(dir).args(args).output().unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

const BAKE: &str = env!("CARGO_BIN_EXE_ocp-bake");
const DEFORM: &str = env!("CARGO_BIN_EXE_deform");
const GOAL: &str = "--goal=-0.23,0.56,0.64,-0.53,0.66,0.03";

/// `lib` (under trajectories/) upgraded with `robot` into `dir`, through the CLI.
fn upgraded(dir: &Path, lib: &str, robot: &str) -> PathBuf {
    let out = dir.join(lib);
    let r = root();
    let (code, stdout, err) = run_in(
        BAKE,
        &r,
        &[
            "upgrade",
            &format!("trajectories/{lib}"),
            "--robot",
            robot,
            "-o",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(code, Some(0), "{stdout}{err}");
    assert!(stdout.contains("carrying robot file"), "{stdout}");
    out
}

#[test]
fn the_quick_start_runs_from_another_directory_with_the_library_alone() {
    let dir = tempfile::tempdir().unwrap();
    let lib = upgraded(dir.path(), "planar3.lib", "configs/planar3.toml");
    let elsewhere = tempfile::tempdir().unwrap();
    let (code, out, err) = run_in(
        DEFORM,
        elsewhere.path(),
        &[
            "--library",
            lib.to_str().unwrap(),
            GOAL,
            "--time",
            "1.0",
            "--disturbance",
            "0.01",
        ],
    );
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(out.contains("carried by the library"), "{out}");
    assert!(out.lines().last().unwrap().contains("FEASIBLE"), "{out}");
    // the same answer as with the robot file given from the repository
    let (code2, out2, _) = run_in(
        DEFORM,
        &root(),
        &[
            "--library",
            lib.to_str().unwrap(),
            "--robot",
            "configs/planar3.toml",
            GOAL,
            "--time",
            "1.0",
            "--disturbance",
            "0.01",
        ],
    );
    assert_eq!(code2, Some(0));
    assert_eq!(out.lines().last(), out2.lines().last());
    // and the joint-space mode: a Panda library, nothing but --library
    let panda = upgraded(dir.path(), "panda.lib", "robots/panda.toml");
    let (code, out, err) = run_in(DEFORM, elsewhere.path(), &["--library", panda.to_str().unwrap()]);
    assert!(matches!(code, Some(0) | Some(3)), "{out}{err}");
    assert!(out.contains("robot: panda (7 joints)"), "{out}");
    // ocp-bake plot needs the robot too
    let svg = elsewhere.path().join("e.svg");
    for l in [&lib, &panda] {
        let (code, out, err) = run_in(
            BAKE,
            elsewhere.path(),
            &[
                "plot",
                l.to_str().unwrap(),
                "--entry",
                "0",
                "-o",
                svg.to_str().unwrap(),
            ],
        );
        assert_eq!(code, Some(0), "{out}{err}");
    }
}

#[test]
fn a_mismatching_robot_file_is_named_by_the_parameter_that_differs() {
    let dir = tempfile::tempdir().unwrap();
    let lib = upgraded(dir.path(), "paper.lib", "configs/planar3.toml");
    let text = std::fs::read_to_string(root().join("configs/planar3.toml")).unwrap();
    let other = dir.path().join("heavier.toml");
    std::fs::write(&other, text.replacen("mass = 1.5", "mass = 1.6", 1)).unwrap();
    let (code, out, err) = run_in(
        DEFORM,
        dir.path(),
        &[
            "--library",
            lib.to_str().unwrap(),
            "--robot",
            other.to_str().unwrap(),
            GOAL,
        ],
    );
    assert_eq!(code, Some(2), "{out}{err}");
    assert!(out.is_empty());
    assert!(
        err.contains("differs from the robot") && err.contains("in link 2 mass: 1.6 vs 1.5"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    // the joint mode names a joint's parameter
    let panda = upgraded(dir.path(), "panda.lib", "robots/panda.toml");
    let overlay = std::fs::read_to_string(root().join("robots/panda.toml")).unwrap();
    // beside the library, its URDF named by an absolute path
    let urdf = root().join("robots/panda_description/urdf/panda.urdf");
    let moved = dir.path().join("panda.toml");
    let changed = overlay.replace("kv = [60.0, 60.0", "kv = [61.0, 60.0").replace(
        "\"panda_description/urdf/panda.urdf\"",
        &format!("{:?}", urdf.to_str().unwrap()),
    );
    std::fs::write(&moved, changed).unwrap();
    let (code, out, err) = run_in(
        DEFORM,
        dir.path(),
        &[
            "--library",
            panda.to_str().unwrap(),
            "--robot",
            moved.to_str().unwrap(),
        ],
    );
    assert_eq!(code, Some(2), "{out}{err}");
    assert!(err.contains("in gains.kv[0]: 61 vs 60"), "{err}");
}

/// trajectories/paper.lib as a library of format version 3 (no robot), in `dir`.
fn old_paper(dir: &Path) -> PathBuf {
    let mut lib = library::read(&root().join("trajectories/paper.lib")).unwrap();
    lib.robot = None;
    let path = dir.join("old-paper.lib");
    std::fs::write(&path, library::format::to_bytes_as(&lib, 3)).unwrap();
    path
}

#[test]
fn an_older_library_still_loads_with_a_robot_file_and_says_what_to_do_without() {
    let r = root();
    let dir = tempfile::tempdir().unwrap();
    let old = old_paper(dir.path());
    let (code, out, err) = run_in(DEFORM, &r, &["--library", old.to_str().unwrap(), GOAL]);
    assert!(matches!(code, Some(0) | Some(3)), "{out}{err}");
    assert!(out.contains("robot planar3 (configs/planar3.toml)"), "{out}");
    let elsewhere = tempfile::tempdir().unwrap();
    let (code, _, err) = run_in(
        DEFORM,
        elsewhere.path(),
        &["--library", old.to_str().unwrap(), GOAL],
    );
    assert_eq!(code, Some(2));
    assert!(
        err.contains("carries no robot") && err.contains("pass --robot FILE"),
        "{err}"
    );
    assert!(err.contains("ocp-bake upgrade"), "{err}");
    let robot = r.join("configs/planar3.toml");
    let (code, out, err) = run_in(
        DEFORM,
        elsewhere.path(),
        &[
            "--library",
            old.to_str().unwrap(),
            "--robot",
            robot.to_str().unwrap(),
            GOAL,
        ],
    );
    assert!(matches!(code, Some(0) | Some(3)), "{out}{err}");
}

#[test]
fn upgrade_keeps_every_entry_and_refuses_another_robot() {
    let dir = tempfile::tempdir().unwrap();
    let r = root();
    let old = old_paper(dir.path());
    let old_arg = old.to_str().unwrap();
    let lib = dir.path().join("new.lib");
    let (code, _, err) = run_in(
        BAKE,
        &r,
        &[
            "upgrade",
            old_arg,
            "--robot",
            "configs/planar3.toml",
            "-o",
            lib.to_str().unwrap(),
        ],
    );
    assert_eq!(code, Some(0), "{err}");
    let before = library::read(&old).unwrap();
    let after = library::read(&lib).unwrap();
    assert_eq!(
        after.entries, before.entries,
        "entries, problem hashes and numbers unchanged"
    );
    assert_eq!(after.robot_fingerprint, before.robot_fingerprint);
    assert!(matches!(&after.robot, Some(library::RobotFile::Planar3 { .. })));
    assert_eq!(
        library::file_version(&std::fs::read(&lib).unwrap()),
        Some(library::format::FORMAT_VERSION)
    );
    // upgrading again in place keeps the bytes
    let first = std::fs::read(&lib).unwrap();
    let (code, _, err) = run_in(
        BAKE,
        &r,
        &[
            "upgrade",
            lib.to_str().unwrap(),
            "--robot",
            "configs/planar3.toml",
            "-o",
            lib.to_str().unwrap(),
        ],
    );
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(std::fs::read(&lib).unwrap(), first);
    // another robot is refused, nothing written
    let text = std::fs::read_to_string(r.join("configs/planar3.toml")).unwrap();
    let other = dir.path().join("other.toml");
    std::fs::write(&other, text.replacen("tau_max = 15.0", "tau_max = 16.0", 1)).unwrap();
    let out = dir.path().join("x.lib");
    let (code, _, err) = run_in(
        BAKE,
        &r,
        &[
            "upgrade",
            old_arg,
            "--robot",
            other.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(code, Some(2));
    assert!(
        err.contains("is not the robot") && err.contains("fingerprint"),
        "{err}"
    );
    assert!(!out.exists());
    // against a library that carries its robot, the parameter is named
    let (code, _, err) = run_in(
        BAKE,
        &r,
        &[
            "upgrade",
            lib.to_str().unwrap(),
            "--robot",
            other.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(code, Some(2));
    assert!(err.contains("link 2 tau_max: 16 vs 15"), "{err}");
    // a joint library with a planar3 robot file
    let (code, _, err) = run_in(
        BAKE,
        &r,
        &[
            "upgrade",
            "trajectories/panda.lib",
            "--robot",
            "robots/ur5.toml",
            "-o",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(!out.exists());
}
