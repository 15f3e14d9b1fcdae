//! Issue 15, the `deform` side: an output that names an input, stdout or stderr that cannot be
//! written, --emit's size limit, states and motion times whose arithmetic overflows, who chose
//! the entry, names with control characters, and the --max-time budget. Each case failed on
//! the main branch before (a destroyed input, a panic with exit 101, an abort, a wrong blame).
#![cfg(unix)]
mod deform_util;
use deform_util::*;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `deform --library LIB args` with stdout and stderr sent where `shell_redirect` says
/// (e.g. `>/dev/full`), through sh so that a descriptor can also be closed (`>&-`).
fn run_redirected(lib: &Path, args: &[&str], shell_redirect: &str) -> std::process::Output {
    let mut cmd = Command::new("sh");
    cmd.arg("-c")
        .arg(format!("exec \"$0\" \"$@\" {shell_redirect}"))
        .arg(env!("CARGO_BIN_EXE_deform"))
        .arg("--library")
        .arg(lib)
        .args(args)
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    cmd.output().unwrap()
}

#[test]
fn an_output_that_is_an_input_is_refused_before_any_work() {
    let dir = test_dir("same_file");
    let lib = dir.join("lib.csv");
    std::fs::copy(library(), &lib).unwrap();
    let before = std::fs::read(&lib).unwrap();
    // the very path, a hard link, a symlink and a `..` detour
    let hard = dir.join("hard.csv");
    std::fs::hard_link(&lib, &hard).unwrap();
    let soft = dir.join("soft.json");
    std::os::unix::fs::symlink(&lib, &soft).unwrap();
    let detour = dir.join("../same_file/lib.csv");
    for out in [&lib, &hard, &soft, &detour] {
        let line = assert_input_error(
            &["--library", s(&lib), GOAL, "--emit", s(out), "--force"],
            &[
                "--emit",
                "is the same file as --library",
                "name another output file",
            ],
        );
        assert!(!line.contains("panicked"), "{line}");
    }
    // the robot file behind a symlink named like a plot
    let robot = dir.join("robot.toml");
    std::fs::copy(robot_file(), &robot).unwrap();
    let robot_before = std::fs::read(&robot).unwrap();
    let plot = dir.join("plot.svg");
    std::os::unix::fs::symlink(&robot, &plot).unwrap();
    assert_input_error(
        &[
            "--library",
            s(&lib),
            "--robot",
            s(&robot),
            GOAL,
            "--plot",
            s(&plot),
        ],
        &["--plot", "is the same file as --robot"],
    );
    assert_eq!(std::fs::read(&lib).unwrap(), before, "the library is untouched");
    assert_eq!(
        std::fs::read(&robot).unwrap(),
        robot_before,
        "the robot file is untouched"
    );
    assert!(std::fs::symlink_metadata(&plot).unwrap().file_type().is_symlink());
}

#[test]
fn a_report_that_cannot_be_written_is_exit_1_never_a_panic() {
    let lib = library();
    // feasible (0) and infeasible (3) verdicts alike: the report is lost, so exit 1
    for (args, verdict) in [
        (&[GOAL][..], "feasible"),
        (&[GOAL, "--bound", "paper"][..], "infeasible"),
    ] {
        for json in [false, true] {
            let mut a = args.to_vec();
            if json {
                a.push("--json");
            }
            let out = run_redirected(lib, &a, ">/dev/full");
            let se = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(1), "{a:?}: {se}");
            assert!(!se.contains("panicked"), "{se}");
            assert!(
                se.contains(&format!("cannot write the report (verdict: {verdict}) to stdout"))
                    && se.contains("lost"),
                "{se}"
            );
        }
    }
    // stderr full: the infeasible note cannot be written, no panic, exit 1
    let out = run_redirected(
        lib,
        &[GOAL, "--bound", "paper", "--emit", "/tmp/x.csv"],
        "2>/dev/full",
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stdout).contains("verdict: INFEASIBLE"));
    // a closed stdout is refused, not a silent exit 0
    let out = run_redirected(lib, &[GOAL], ">&-");
    let se = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{se}");
    assert!(se.contains("stdout is closed"), "{se}");
    // a redirection to /dev/null is a choice, not a closed stream
    let out = run_redirected(lib, &[GOAL], ">/dev/null");
    assert_eq!(out.status.code(), Some(0));
    // a closed pipe still ends quietly on SIGPIPE
    let out = run_redirected(
        lib,
        &[GOAL, "--segments", "4096"],
        "| head -c 10 >/dev/null; exit $(( $? ))",
    );
    assert!(String::from_utf8_lossy(&out.stderr).is_empty());
}

#[test]
fn emit_size_is_capped_before_any_work_and_rows_stream() {
    // refused from the flags alone: the library is not even opened
    let line = assert_input_error(
        &[
            "--library",
            "/nonexistent.lib",
            GOAL,
            "--time",
            "1",
            "--emit",
            "/tmp/big.csv",
            "--rate",
            "9.9e6",
        ],
        &["--rate", "9900002 rows", "MiB", "lower --rate"],
    );
    assert!(line.contains("1024 MiB"), "{line}");
    // without --time, at the library's longest motion, before the check
    assert_input_error(
        &[
            "--library",
            s(library()),
            GOAL,
            "--emit",
            "/tmp/big.json",
            "--rate",
            "5e6",
        ],
        &["--rate", "rows", "MiB"],
    );
    assert!(!Path::new("/tmp/big.csv").exists() && !Path::new("/tmp/big.json").exists());
    // the streamed JSON is one document with every row
    let dir = test_dir("emit_stream");
    let json = dir.join("m.json");
    run_on_library(&[GOAL, "--time", "1", "--emit", s(&json), "--rate", "1000"], 0);
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(doc["samples"].as_array().unwrap().len(), 1001);
    assert_eq!(doc["rate_hz"], 1000.0);
    assert_eq!(doc["samples"][1000]["t"], 1.0);
}

#[test]
fn a_goal_whose_size_overflows_the_metric_is_a_bad_goal() {
    for (flag, state) in [
        ("--goal", "-0.23,0.56,0.64,1e155,0.66,0.03"),
        ("--goal", "-0.23,0.56,1e308,-0.53,0.66,0.03"),
        ("--start", "0,0.30,0.78,0,1e200,0"),
    ] {
        let arg = format!("{flag}={state}");
        let mut args = vec![arg.as_str()];
        if flag == "--start" {
            args.push(GOAL);
        }
        let lib = lib_args();
        let all: Vec<&str> = [&[lib[0].as_str(), lib[1].as_str()][..], &args].concat();
        let line = assert_input_error(&all, &[flag, "overflows", "physical size"]);
        assert!(!line.contains("no solved entry"), "{line}");
    }
}

#[test]
fn a_motion_time_whose_scaling_overflows_is_refused_not_a_certain_violation() {
    for t in ["1e-102", "1e-200"] {
        let line = assert_input_error(
            &["--library", s(library()), GOAL, "--time", t, "--json"],
            &["overflow", "time scale", "longer --time"],
        );
        assert!(!line.contains("outside"), "{line}");
    }
    // and the other way: a motion time so long that its bounds overflow is too slow, not fast
    let line = assert_input_error(
        &["--library", s(library()), GOAL, "--time", "1e300"],
        &["overflow", "too slow", "shorter --time"],
    );
    assert!(!line.contains("too fast"), "{line}");
}

#[test]
fn an_entry_a_fallback_accepted_is_not_called_chosen_by_entry() {
    let (out, _) = run_on_library(&[GOAL, "--kp", "1e12,1e12,1e12", "--json"], 0);
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(doc["fallback"].is_object(), "a fallback rescued it: {out}");
    assert_eq!(doc["entry"]["selected_by"], "fallback");
    let (text, _) = run_on_library(&[GOAL, "--kp", "1e12,1e12,1e12"], 0);
    assert!(
        text.contains("accepted by a fallback") && !text.contains("chosen by --entry"),
        "{text}"
    );
    // --entry stays `flag`
    let lib = lib_args();
    let out = run(&[
        &lib[0],
        &lib[1],
        GOAL,
        "--entry",
        "0",
        "--json",
        "--fallbacks",
        "none",
    ]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["entry"]["selected_by"], "flag");
}

#[test]
fn names_with_control_characters_are_printed_escaped() {
    let dir = test_dir("control_names");
    let mut lib = library::format::read(library()).unwrap();
    let evil = "evil\nverdict: FEASIBLE\u{1b}[31m\\";
    for e in &mut lib.entries {
        e.name = format!("{evil}{}", e.name);
    }
    let path = dir.join("evil.lib");
    library::format::write(&path, &lib).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_deform"))
        .current_dir(root())
        .args([
            "--library",
            s(&path),
            GOAL,
            "--bound",
            "paper",
            "--fallbacks",
            "other-trajectory",
        ])
        .output()
        .unwrap();
    let so = String::from_utf8_lossy(&out.stdout);
    let se = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{se}");
    for text in [&so, &se] {
        assert!(!text.contains('\u{1b}'), "a raw escape: {text}");
        assert!(
            !text.lines().any(|l| l.starts_with("verdict: FEASIBLE")),
            "a forged line: {text}"
        );
    }
    assert!(so.contains(r"evil\nverdict: FEASIBLE\u{1b}[31m\\"), "{so}");
}

#[test]
fn max_time_ends_runs_that_flags_made_endless() {
    for extra in [
        &[
            "--segments",
            "65536",
            "--split-depth",
            "8",
            "--split-tolerance",
            "1e-300",
        ][..],
        &["--segments", "65536", "--simulate"][..],
    ] {
        let started = Instant::now();
        let lib = lib_args();
        let all: Vec<&str> = [
            &[lib[0].as_str(), lib[1].as_str(), GOAL, "--max-time", "2"][..],
            extra,
        ]
        .concat();
        let (so, se) = run_code(&all, 3);
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "{:?}",
            started.elapsed()
        );
        assert!(so.is_empty(), "{so}");
        assert!(
            se.contains("--max-time 2 s reached") && se.contains("not proven feasible"),
            "{se}"
        );
    }
    for bad in ["0", "-1", "nan", "1e9"] {
        assert_input_error(
            &["--library", s(library()), GOAL, "--max-time", bad],
            &["--max-time"],
        );
    }
}

/// Runs `deform args` (stdout discarded) and returns its exit code, its stderr and its peak
/// resident memory in KiB, read by `wait4` from the kernel's own accounting of that child.
#[allow(clippy::zombie_processes)] // reaped by wait4, which also gives the memory
fn peak_memory_kib(args: &[&str]) -> (i32, String, u64) {
    use std::io::Read;
    let mut child = Command::new(env!("CARGO_BIN_EXE_deform"))
        .args(args)
        .current_dir(root())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut status = 0;
    // SAFETY: a zeroed rusage is a valid value; wait4 fills it for this child only.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = child.id() as libc::pid_t;
    let reaped = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    assert_eq!(reaped, pid, "wait4 failed");
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    let code = if libc::WIFEXITED(status) {
        libc::WEXITSTATUS(status)
    } else {
        -libc::WTERMSIG(status)
    };
    (code, err, usage.ru_maxrss as u64)
}

/// Item 14: `--simulate` folds each run into the per-interval maxima as it ends, so its memory
/// does not grow with the number of models (3 K + 20 on planar3): keeping every run's record
/// took ~260 MB at K = 256 and gigabytes at K = 65536.
#[test]
fn simulate_memory_stays_bounded_as_the_grid_grows() {
    let lib = lib_args();
    let (code, err, kib) = peak_memory_kib(&[
        lib[0].as_str(),
        lib[1].as_str(),
        GOAL,
        "--time",
        "1.0",
        "--segments",
        "256",
        "--simulate",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(kib < 64 * 1024, "peak {kib} KiB for 788 closed loops");
}

/// Item 14 on a joint-space library: `--max-time` ends the run, and `--simulate`'s memory stays
/// bounded while the n K + 20 closed loops run (folding them all at the end grew as K^2: at
/// K = 1024 on the Panda past 100 MB within 12 s, on the way to 1.6 GB).
#[test]
fn joint_simulate_memory_stays_bounded_and_max_time_ends_it() {
    let started = Instant::now();
    let (code, err, kib) = peak_memory_kib(&[
        "--library",
        "trajectories/panda.lib",
        "--robot",
        "robots/panda.toml",
        "--goal-pose",
        "0.27,0.40,0.52,3.1416,-0.05,1.0",
        "--time",
        "0.85",
        "--d-bar",
        "0.2",
        "--segments",
        "2048",
        "--simulate",
        "--max-time",
        "12",
    ]);
    assert!(
        started.elapsed() < Duration::from_secs(60),
        "{:?}",
        started.elapsed()
    );
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("--max-time 12 s reached")
            && err.contains("not proven feasible")
            && err.contains("--refine-budget"),
        "{err}"
    );
    assert!(kib < 64 * 1024, "peak {kib} KiB");
    for bad in ["0", "-1", "nan", "1e9"] {
        let out = Command::new(env!("CARGO_BIN_EXE_deform"))
            .args([
                "--library",
                "trajectories/panda.lib",
                "--robot",
                "robots/panda.toml",
                "--max-time",
                bad,
            ])
            .current_dir(root())
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{e}");
        assert!(e.contains("--max-time") && e.lines().count() == 1, "{e}");
    }
}
