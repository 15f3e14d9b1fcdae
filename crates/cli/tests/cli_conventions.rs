//! Issue 14 item 7, CLI conventions: `-h` of both tools prints the tool's own about text (it
//! printed the cli crate's description), and a bare `ocp-bake` lists its subcommands.

use std::process::Command;

fn run(bin: &str, args: &[&str]) -> (Option<i32>, String, String) {
    let o = Command::new(bin).args(args).output().unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn short_help_is_the_tools_own_about_text() {
    for (bin, about) in [
        (env!("CARGO_BIN_EXE_ocp-bake"), "Bake optimal trajectories"),
        (env!("CARGO_BIN_EXE_deform"), "Deform a stored optimal trajectory"),
    ] {
        for flag in ["-h", "--help"] {
            let (code, out, _) = run(bin, &[flag]);
            assert_eq!(code, Some(0));
            assert!(out.starts_with(about), "{bin} {flag}: {out}");
            assert!(!out.contains("The two binaries"), "{bin} {flag}: {out}");
        }
    }
}

#[test]
fn bare_ocp_bake_lists_its_subcommands() {
    let (code, out, err) = run(env!("CARGO_BIN_EXE_ocp-bake"), &[]);
    // clap prints the help on stderr and exits 2, like any usage error
    assert_eq!(code, Some(2), "{out}{err}");
    let text = format!("{out}{err}");
    for sub in ["robot", "merge", "info", "check", "plot"] {
        assert!(text.contains(&format!("  {sub} ")), "{sub}: {text}");
    }
    assert!(text.contains("--config"), "{text}");
}

/// Numbers a user gave are printed with sensible precision: a huge `--time` or `--d-bar` on a
/// joint-space library printed 300-digit times and a 301-digit d_bar in the table.
#[test]
fn huge_numbers_are_printed_in_scientific_form() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for extra in [["--time", "1e300"], ["--d-bar", "1e300"]] {
        let o = Command::new(env!("CARGO_BIN_EXE_deform"))
            .args([
                "--library",
                "trajectories/panda.lib",
                "--robot",
                "robots/panda.toml",
            ])
            .args(extra)
            .current_dir(&root)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(3), "{text}");
        assert!(
            text.contains("e300") || text.contains("e299"),
            "{extra:?}: {text}"
        );
        for line in text.lines() {
            assert!(
                line.len() < 240,
                "{extra:?}: a {}-character line: {line}",
                line.len()
            );
        }
    }
}

/// The same in the task-space mode's errors: an unreachable 1e300 goal and a 1e300 --rate were
/// printed with all their digits (a 550-character line, a 1 072-character line).
#[test]
fn huge_numbers_in_errors_are_printed_in_scientific_form() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for args in [
        &["--goal=1e300,0.56,0.64,-0.53,0.66,0.03"][..],
        &[
            "--goal=-0.23,0.56,0.64,-0.53,0.66,0.03",
            "--emit",
            "/tmp/never-written.csv",
            "--rate",
            "1e300",
        ][..],
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_deform"))
            .args(["--library", "trajectories/planar3.lib"])
            .args(args)
            .current_dir(&root)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains("e300") && err.lines().all(|l| l.len() < 300),
            "{args:?}: {err}"
        );
    }
}
