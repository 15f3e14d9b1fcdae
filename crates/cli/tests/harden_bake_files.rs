//! Issue 15, the `ocp-bake` side, files: an output that is the same file as an input (items
//! 1), inputs that are no regular file and `info` reading the header first (item 4), and a
//! second writer of the same output (item 12). Each case failed on the main branch before
//! (a destroyed spec, robot or library with exit 0; a tool blocked forever on a FIFO; `info`
//! reading a whole file to say "not a library"; two bakes on one checkpoint).
#![cfg(unix)]
mod bake_util;
use bake_util::*;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A folder with a robot file, a 4-entry spec naming it by a relative path, and (when `lib`)
/// a library baked from it.
fn setup(lib: bool) -> (tempfile::TempDir, PathBuf, PathBuf, PathBuf) {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().to_path_buf();
    std::fs::copy(robot_file(), dir.join("robot.toml")).unwrap();
    let text = small_spec("").replace(
        &format!("robot = \"{}\"", robot_file().display()),
        "robot = \"robot.toml\"",
    );
    assert!(text.starts_with("robot = \"robot.toml\""), "{text}");
    let spec = write(&dir, "s.toml", &text);
    let out = dir.join("o.lib");
    if lib {
        bake(&spec, &out, &["--jobs", "2"]);
    }
    (d, dir, spec, out)
}

/// Runs `ocp-bake args`, killing it after 60 s (a tool blocked on a FIFO would hang the test).
fn run_bounded(args: &[&str]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ocp-bake"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > Duration::from_secs(60) {
            child.kill().unwrap();
            panic!("ocp-bake {args:?} still runs after 60 s (blocked?)");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.wait_with_output().unwrap()
}

fn one_error(out: &Output, needles: &[&str]) -> String {
    let se = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{se}");
    assert!(!se.contains("panicked"), "{se}");
    let lines = error_lines(&se);
    assert_eq!(lines.len(), 1, "{se}");
    for n in needles {
        assert!(lines[0].contains(n), "`{n}` not in `{}`", lines[0]);
    }
    lines[0].to_string()
}

#[test]
fn an_output_that_is_an_input_is_refused_before_any_work() {
    let (_d, dir, spec, out) = setup(true);
    let spec_before = std::fs::read(&spec).unwrap();
    let robot = dir.join("robot.toml");
    let robot_before = std::fs::read(&robot).unwrap();
    let lib_before = std::fs::read(&out).unwrap();
    // --out: the spec by its path, a hard link, a symlink, a `..` detour; the robot file
    let hard = dir.join("hard.lib");
    std::fs::hard_link(&spec, &hard).unwrap();
    let soft = dir.join("soft.lib");
    std::os::unix::fs::symlink(&spec, &soft).unwrap();
    let detour = dir.join(format!(
        "../{}/s.toml",
        dir.file_name().unwrap().to_str().unwrap()
    ));
    for o in [&spec, &hard, &soft, &detour] {
        let line = one_error(
            &run_bounded(&["--config", s(&spec), "--out", s(o)]),
            &[
                "--out",
                "is the same file as --config",
                "name another output file",
            ],
        );
        assert!(!line.contains("entries"), "{line}");
    }
    one_error(
        &run_bounded(&["--config", s(&spec), "--out", s(&robot)]),
        &["--out", "is the same file as the spec's robot file"],
    );
    // the checkpoint beside --out would replace the spec
    let named = dir.join("k.lib.partial");
    std::fs::copy(&spec, &named).unwrap();
    let k = dir.join("k.lib");
    one_error(
        &run_bounded(&["--config", s(&named), "--out", s(&k)]),
        &["--out's checkpoint", "is the same file as --config"],
    );
    // plot -o: the library (named .svg) and the robot file
    let svg_lib = dir.join("lib.svg");
    std::fs::copy(&out, &svg_lib).unwrap();
    one_error(
        &run_bounded(&["plot", s(&svg_lib), "--entry", "0", "-o", s(&svg_lib)]),
        &["-o", "is the same file as LIB"],
    );
    let robot_svg = dir.join("robot.svg");
    std::os::unix::fs::symlink(&robot, &robot_svg).unwrap();
    one_error(
        &run_bounded(&[
            "plot",
            s(&out),
            "--entry",
            "0",
            "--robot",
            s(&robot),
            "-o",
            s(&robot_svg),
        ]),
        &["-o", "is the same file as --robot"],
    );
    // merge: the output is one of the inputs, or the spec
    one_error(
        &run_bounded(&["merge", s(&out), "-o", s(&out)]),
        &["-o", "is the same file as LIB"],
    );
    one_error(
        &run_bounded(&["merge", s(&out), "-o", s(&spec), "--config", s(&spec)]),
        &["-o", "is the same file as --config"],
    );
    assert_eq!(
        std::fs::read(&spec).unwrap(),
        spec_before,
        "the spec is untouched"
    );
    assert_eq!(
        std::fs::read(&robot).unwrap(),
        robot_before,
        "the robot is untouched"
    );
    assert_eq!(
        std::fs::read(&out).unwrap(),
        lib_before,
        "the library is untouched"
    );
    assert_eq!(std::fs::read(&svg_lib).unwrap(), lib_before);
    assert!(!k.exists() && !dir.join("k.lib.partial.partial").exists());
}

#[test]
fn inputs_that_are_no_regular_file_are_refused_without_blocking() {
    let (_d, dir, spec, out) = setup(true);
    let fifo = dir.join("pipe.lib");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let fifo_toml = dir.join("pipe.toml");
    assert!(Command::new("mkfifo").arg(&fifo_toml).status().unwrap().success());
    let o2 = dir.join("o2.lib");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["info", s(&fifo)],
            "is a FIFO (named pipe), not a regular file",
        ),
        (
            vec!["info", "/dev/zero"],
            "is a character device, not a regular file",
        ),
        (vec!["info", "/dev/zero", "--json"], "is a character device"),
        (vec!["check", s(&fifo), "--config", s(&spec)], "is a FIFO"),
        (vec!["check", s(&out), "--config", s(&fifo_toml)], "is a FIFO"),
        (vec!["merge", s(&out), s(&fifo), "-o", s(&o2)], "is a FIFO"),
        (
            vec!["plot", s(&fifo), "--entry", "0", "-o", "/tmp/x.svg"],
            "is a FIFO",
        ),
        (
            vec![
                "plot",
                s(&out),
                "--entry",
                "0",
                "--robot",
                s(&fifo_toml),
                "-o",
                "/tmp/x.svg",
            ],
            "is a FIFO",
        ),
        (vec!["--config", s(&fifo_toml), "--out", s(&o2)], "is a FIFO"),
        (
            vec!["--config", "/dev/zero", "--out", s(&o2)],
            "is a character device",
        ),
        (vec!["robot", "--robot", s(&fifo_toml)], "is a FIFO"),
    ];
    for (args, needle) in cases {
        let o = run_bounded(&args);
        one_error(&o, &[needle]);
    }
    // the spec's robot file
    let fifo_robot = write(
        &dir,
        "fr.toml",
        &std::fs::read_to_string(&spec)
            .unwrap()
            .replace("robot = \"robot.toml\"", "robot = \"pipe.toml\""),
    );
    one_error(
        &run_bounded(&["--config", s(&fifo_robot), "--out", s(&o2)]),
        &["pipe.toml", "is a FIFO"],
    );
    // and the other tool: deform's --library
    let mut child: Child = Command::new(env!("CARGO_BIN_EXE_deform"))
        .args(["--library", s(&fifo), "--goal=-0.23,0.56,0.64,-0.53,0.66,0.03"])
        .current_dir(robot_file().parent().unwrap().parent().unwrap())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > Duration::from_secs(60) {
            child.kill().unwrap();
            panic!("deform blocked on a FIFO");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let o = child.wait_with_output().unwrap();
    let se = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{se}");
    assert!(se.contains("is a FIFO"), "{se}");
    assert!(!o2.exists());
}

#[test]
fn info_reads_the_header_first() {
    let d = tempfile::tempdir().unwrap();
    // a 4 GiB file that is no library (sparse: no disk is used), read under a 1 GiB address
    // space limit: reading it whole, as before, fails; the header says "no library" at once
    let big = d.path().join("big.lib");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(4 << 30).unwrap();
    drop(f);
    let out = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 1048576 && exec \"$0\" info \"$1\"")
        .arg(env!("CARGO_BIN_EXE_ocp-bake"))
        .arg(&big)
        .output()
        .unwrap();
    let se = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{se}");
    assert!(
        se.contains("big.lib") && se.contains("not a trajectory library"),
        "{se}"
    );
    assert!(!se.contains("memory"), "{se}");
}

/// Waits until `lock` holds a process id (the bake took its lock) and the bake's checkpoint
/// `ck` exists (it solves: its signal handler is in place).
fn wait_for_lock(lock: &Path, ck: &Path, child: &mut Child) {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(60) {
        if std::fs::read_to_string(lock).is_ok_and(|t| t.trim().parse::<u32>().is_ok()) && ck.exists() {
            return;
        }
        assert!(child.try_wait().unwrap().is_none(), "the bake ended early");
        std::thread::sleep(Duration::from_millis(5));
    }
    panic!("no lock file {}", lock.display());
}

#[test]
fn a_second_writer_of_one_output_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().to_path_buf();
    // 16 entries on one thread: seconds, time enough to try a second bake
    let spec = write(
        &dir,
        "s.toml",
        &small_spec("").replace(
            "end_dx = [0.0, 0.02]\n",
            "end_dx = [0.0, 0.02]\nend_dy = [0.0, 0.01, 0.02, 0.03]\n",
        ),
    );
    let out = dir.join("o.lib");
    let lock = dir.join(".o.lib.lock");
    for stop in ["-TERM", "-KILL"] {
        let mut first = Command::new(env!("CARGO_BIN_EXE_ocp-bake"))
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
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        wait_for_lock(&lock, &dir.join("o.lib.partial"), &mut first);
        let pid = first.id().to_string();
        for args in [
            vec!["--config", s(&spec), "--out", s(&out)],
            vec!["--config", s(&spec), "--out", s(&out), "--resume"],
            vec!["merge", s(&spec), "-o", s(&out)],
        ] {
            let line = one_error(
                &run_bounded(&args),
                &["is writing this file and its checkpoint", "wait for it", "o.lib"],
            );
            assert!(line.contains(&format!("process {pid}")), "{line}");
        }
        assert!(
            Command::new("kill")
                .args([stop, &pid])
                .status()
                .unwrap()
                .success()
        );
        let o = first.wait_with_output().unwrap();
        if stop == "-TERM" {
            assert_eq!(o.status.code(), Some(143));
            assert!(!lock.exists(), "the lock file is removed with the lock");
        }
    }
    // killed or stopped, the lock is free again: a bake of the same output runs
    bake(&spec, &out, &["--resume", "--jobs", "2"]);
    assert_eq!(library::read(&out).unwrap().entries.len(), 16);
    assert!(!lock.exists());
}
