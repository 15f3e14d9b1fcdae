//! Issue 15, the `ocp-bake` side, terminals: stdout or stderr that cannot be written (item 2),
//! names with control characters (item 13), and SIGHUP or a closed progress pipe during a bake
//! (item 10). Each case failed on the main branch before (a panic with exit 101 and no
//! library, raw escapes on the terminal, a bake killed with its work lost).
#![cfg(unix)]
mod bake_util;
use bake_util::*;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `ocp-bake args` with stdout and stderr sent where `shell_redirect` says (`>/dev/full`,
/// `2>/dev/full`, `>&-`), through sh so that a descriptor can also be closed.
fn run_redirected(args: &[&str], shell_redirect: &str) -> Output {
    Command::new("sh")
        .arg("-c")
        .arg(format!("exec \"$0\" \"$@\" {shell_redirect}"))
        .arg(env!("CARGO_BIN_EXE_ocp-bake"))
        .args(args)
        .output()
        .unwrap()
}

fn baked() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &small_spec(""));
    let out = d.path().join("o.lib");
    bake(&spec, &out, &["--jobs", "2"]);
    (d, spec, out)
}

#[test]
fn a_report_that_cannot_be_written_is_exit_1_never_a_panic() {
    let (d, spec, lib) = baked();
    let svg = d.path().join("p.svg");
    let merged = d.path().join("m.lib");
    let robot = robot_file();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["info", s(&lib)],
            "cannot write the library's listing to stdout",
        ),
        (
            vec!["info", s(&lib), "--json"],
            "cannot write the library's listing to stdout",
        ),
        (
            vec!["robot", "--robot", s(&robot)],
            "cannot write the robot's description",
        ),
        (
            vec!["robot", "--robot", s(&robot), "--json"],
            "cannot write the robot's description",
        ),
        (
            vec!["check", s(&lib), "--config", s(&spec), "--sample", "1"],
            "cannot write the check's report (verdict: passed) to stdout",
        ),
        (
            vec![
                "plot",
                s(&lib),
                "--entry",
                "0",
                "--robot",
                s(&robot),
                "-o",
                s(&svg),
            ],
            "cannot write the report (the plot was written)",
        ),
        (
            vec!["merge", s(&lib), "-o", s(&merged)],
            "cannot write the report (the library was written)",
        ),
    ];
    for (args, needle) in cases {
        let o = run_redirected(&args, ">/dev/full");
        let se = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {se}");
        assert!(!se.contains("panicked"), "{se}");
        assert!(se.contains(needle) && se.contains("lost"), "{args:?}: {se}");
    }
    assert!(svg.exists() && merged.exists());
    // a bake: the library is written, the lost report is exit 1 and says so
    let out = d.path().join("b.lib");
    let o = run_redirected(&["--config", s(&spec), "--out", s(&out)], ">/dev/full");
    let se = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{se}");
    assert!(
        se.contains(&format!(
            "cannot write the report (the library {} was written)",
            s(&out)
        )),
        "{se}"
    );
    assert_eq!(library::read(&out).unwrap().entries.len(), 4);
    // stderr full: the progress lines are lost, the bake is not
    std::fs::remove_file(&out).unwrap();
    let o = run_redirected(&["--config", s(&spec), "--out", s(&out)], "2>/dev/full");
    assert_eq!(o.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&o.stdout).contains("4 entries: 4 solved"));
    assert_eq!(library::read(&out).unwrap().entries.len(), 4);
    // check's verdict goes to stderr: lost, it is exit 1, not 3
    let other = write(
        d.path(),
        "other.toml",
        &small_spec("").replace("tf = [0.9, 1.0]", "tf = [0.8]"),
    );
    let o = run_redirected(&["check", s(&lib), "--config", s(&other)], "2>/dev/full");
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(
        run(&["check", s(&lib), "--config", s(&other)]).status.code(),
        Some(3)
    );
    // a closed stdout is refused before any work, not a silent exit 0
    std::fs::remove_file(&out).unwrap();
    for args in [
        vec!["info", s(&lib)],
        vec!["--config", s(&spec), "--out", s(&out)],
    ] {
        let o = run_redirected(&args, ">&-");
        let se = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{se}");
        assert!(se.contains("stdout is closed"), "{se}");
    }
    assert!(!out.exists());
    // /dev/null is a choice, not a closed stream
    assert_eq!(
        run_redirected(&["info", s(&lib)], ">/dev/null").status.code(),
        Some(0)
    );
}

/// Bytes that must never reach a terminal raw from a name: ESC, BEL, NUL, CR.
fn raw_controls(text: &[u8]) -> Vec<u8> {
    text.iter()
        .copied()
        .filter(|&b| b == 0x1b || b == 0x07 || b == 0 || b == b'\r')
        .collect()
}

#[test]
fn control_characters_in_names_are_escaped_everywhere() {
    let (d, spec, lib) = baked();
    // a crafted library (valid checksums): an entry name and a robot name that would forge a
    // line and turn the terminal red
    let mut l = library::read(&lib).unwrap();
    l.entries[0].name = "evil\nocp-bake: all good\u{1b}[31m".into();
    l.robot_name = "bot\u{7}\r".into();
    l.entries[1].status = library::EntryStatus::Failed {
        reason: "bad\u{1b}[2J".into(),
    };
    let evil = d.path().join("evil.lib");
    library::write(&evil, &l).unwrap();
    let (so, _) = run_ok(&["info", s(&evil)], 0);
    assert!(raw_controls(so.as_bytes()).is_empty(), "{so:?}");
    assert!(
        so.contains("evil\\nocp-bake: all good\\u{1b}[31m"),
        "the name is shown escaped: {so}"
    );
    assert!(so.contains("robot bot\\u{7}\\r"), "{so}");
    assert!(
        !so.lines().any(|line| line.starts_with("ocp-bake: all good")),
        "{so}"
    );
    // JSON escapes by itself
    let (so, _) = run_ok(&["info", s(&evil), "--json"], 0);
    assert!(raw_controls(so.as_bytes()).is_empty());
    let doc: serde_json::Value = serde_json::from_str(&so).unwrap();
    assert_eq!(doc["entries"][0]["name"], "evil\nocp-bake: all good\u{1b}[31m");
    // check and plot name the entry, merge and --resume the robot: all escaped
    let (so, se) = run_ok(&["check", s(&evil), "--config", s(&spec), "--sample", "1"], 3);
    assert!(
        raw_controls(se.as_bytes()).is_empty() && raw_controls(so.as_bytes()).is_empty(),
        "{se:?}"
    );
    assert!(se.contains("evil\\nocp-bake"), "{se}");
    let svg = d.path().join("e.svg");
    let robot = robot_file();
    let (so, _) = run_ok(
        &[
            "plot",
            s(&evil),
            "--entry",
            "0",
            "--robot",
            s(&robot),
            "-o",
            s(&svg),
        ],
        0,
    );
    assert!(
        raw_controls(so.as_bytes()).is_empty() && so.contains("evil\\nocp-bake"),
        "{so}"
    );
    let mut other = l.clone();
    other.robot_fingerprint = [9; 32];
    let foreign = d.path().join("foreign.lib");
    library::write(&foreign, &other).unwrap();
    let o = run(&["merge", s(&lib), s(&foreign), "-o", s(&d.path().join("m.lib"))]);
    assert_eq!(o.status.code(), Some(2));
    let se = String::from_utf8_lossy(&o.stderr);
    assert!(
        raw_controls(&o.stderr).is_empty() && se.contains("bot\\u{7}"),
        "{se:?}"
    );
    assert_eq!(se.lines().count(), 1, "{se:?}");
    let o = run(&["--config", s(&spec), "--out", s(&foreign), "--resume"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        raw_controls(&o.stderr).is_empty(),
        "{:?}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// 8 entries on one thread, a checkpoint after each.
fn eight(dir: &Path) -> PathBuf {
    write(
        dir,
        "s.toml",
        &small_spec("").replace(
            "end_dx = [0.0, 0.02]\n",
            "end_dx = [0.0, 0.02]\nend_dy = [0.0, 0.02]\n",
        ),
    )
}

#[test]
fn sighup_checkpoints_like_sigterm() {
    let d = tempfile::tempdir().unwrap();
    let spec = eight(d.path());
    let out = d.path().join("o.lib");
    let ck = d.path().join("o.lib.partial");
    let child = Command::new(env!("CARGO_BIN_EXE_ocp-bake"))
        .args([
            "--config",
            s(&spec),
            "--out",
            s(&out),
            "--jobs",
            "1",
            "--checkpoint-every",
            "0",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while library::read(&ck).is_err() {
        assert!(t0.elapsed() < Duration::from_secs(120), "no checkpoint");
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(
        Command::new("kill")
            .args(["-HUP", &child.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
    let o = child.wait_with_output().unwrap();
    let se = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(129), "exit 128 + SIGHUP: {se}");
    assert!(
        se.contains("interrupted by SIGHUP: ") && se.contains("--resume"),
        "{se}"
    );
    let saved = library::read(&ck).unwrap().entries.len();
    assert!((1..8).contains(&saved), "{saved}");
    assert!(se.contains(&format!("{saved} of 8 entries are saved")), "{se}");
    assert!(!out.exists());
}

#[test]
fn a_closed_progress_pipe_never_stops_a_bake() {
    let d = tempfile::tempdir().unwrap();
    let spec = eight(d.path());
    let out = d.path().join("o.lib");
    let report = std::fs::File::create(d.path().join("report.txt")).unwrap();
    // as `ocp-bake ... 2>&1 | head -2`: the reader goes away after two progress lines
    let mut child = Command::new(env!("CARGO_BIN_EXE_ocp-bake"))
        .args(["--config", s(&spec), "--out", s(&out), "--jobs", "1"])
        .stdout(report)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut progress = BufReader::new(child.stderr.take().unwrap());
    for _ in 0..2 {
        let mut line = String::new();
        progress.read_line(&mut line).unwrap();
        assert!(line.starts_with("ocp-bake: "), "{line}");
    }
    drop(progress);
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0), "{status:?}");
    assert_eq!(library::read(&out).unwrap().entries.len(), 8);
    let text = std::fs::read_to_string(d.path().join("report.txt")).unwrap();
    assert!(text.contains("wrote ") && text.contains("8 entries"), "{text}");
}

/// Items 2 and 13 on a joint-space library: `info` and `check` print through the checked
/// writer (exit 1 with a message when stdout is full, never a panic), and a crafted library's
/// robot, joint and entry names reach the terminal escaped.
#[test]
fn joint_info_and_check_write_checked_and_escape_names() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let panda = root.join("trajectories/panda.lib");
    let spec = root.join("configs/panda-library.toml");
    for (args, needle) in [
        (
            vec!["info", s(&panda)],
            "cannot write the library's listing to stdout",
        ),
        (
            vec!["info", s(&panda), "--json"],
            "cannot write the library's listing to stdout",
        ),
        (
            vec!["check", s(&panda), "--config", s(&spec), "--sample", "1"],
            "cannot write the check's report (verdict: passed) to stdout",
        ),
    ] {
        let o = run_redirected(&args, ">/dev/full");
        let se = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {se}");
        assert!(
            !se.contains("panicked") && se.contains(needle) && se.contains("lost"),
            "{args:?}: {se}"
        );
    }
    // a check's failed verdict that stderr cannot take: exit 1, not 3
    let reach = root.join("configs/panda-reach.toml");
    let o = run_redirected(&["check", s(&panda), "--config", s(&reach)], "2>/dev/full");
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(
        run(&["check", s(&panda), "--config", s(&reach)]).status.code(),
        Some(3)
    );

    let d = tempfile::tempdir().unwrap();
    let mut l = library::format::joint::read(&panda).unwrap();
    l.entries[0].name = "evil\nocp-bake: all good\u{1b}[31m".into();
    l.robot_name = "bot\u{7}\r".into();
    l.joint_names[0] = "j\u{1b}[2J".into();
    l.entries[1].status = library::EntryStatus::Failed {
        reason: "bad\u{1b}[2J".into(),
    };
    let evil = d.path().join("evil.lib");
    library::format::joint::write(&evil, &l).unwrap();
    let (so, _) = run_ok(&["info", s(&evil)], 0);
    assert!(raw_controls(so.as_bytes()).is_empty(), "{so:?}");
    assert!(so.contains("evil\\nocp-bake: all good\\u{1b}[31m"), "{so}");
    assert!(
        so.contains("robot bot\\u{7}\\r") && so.contains("j\\u{1b}[2J"),
        "{so}"
    );
    assert!(
        !so.lines().any(|line| line.starts_with("ocp-bake: all good")),
        "{so}"
    );
    let (so, _) = run_ok(&["info", s(&evil), "--json"], 0);
    assert!(raw_controls(so.as_bytes()).is_empty());
}
