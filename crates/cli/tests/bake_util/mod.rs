//! Shared fixtures of the `ocp-bake` tests: a small batch spec, running the built binary.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The shipped robot file.
pub fn robot_file() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/planar3.toml")
}

/// A 4-entry batch (N = 10, two motion times, two end positions), small enough to bake in
/// about a second.
pub fn small_spec(extra: &str) -> String {
    format!(
        r#"robot = "{}"

[defaults]
tf = 1.0
intervals = 10
start = {{ position = [0.0, 0.30, 0.7853981633974483] }}
{extra}
[[grid]]
name = "t"
end = {{ position = [-0.18, 0.46, 0.7853981633974483], velocity = [-0.40, 0.40, 0.08] }}
tf = [0.9, 1.0]
end_dx = [0.0, 0.02]
"#,
        robot_file().display().to_string().replace('\\', "/")
    )
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Runs the built `ocp-bake` with `args`.
pub fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ocp-bake"))
        .args(args)
        .output()
        .expect("ocp-bake runs")
}

/// Runs `ocp-bake` and asserts exit code `code`, returning (stdout, stderr).
pub fn run_ok(args: &[&str], code: i32) -> (String, String) {
    let out = run(args);
    let (so, se) = (
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    );
    assert_eq!(
        out.status.code(),
        Some(code),
        "ocp-bake {args:?}\nstdout:\n{so}\nstderr:\n{se}"
    );
    (so, se)
}

/// Bakes `spec` into `out` with extra flags, expecting a library: exit 0, or 3 when every
/// entry failed to converge (what these tests check does not depend on the solver's success).
pub fn bake(spec: &Path, out: &Path, extra: &[&str]) -> (String, String) {
    let mut args = vec!["--config", spec.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = run(&args);
    let (so, se) = (
        String::from_utf8_lossy(&o.stdout).to_string(),
        String::from_utf8_lossy(&o.stderr).to_string(),
    );
    let code = o.status.code();
    assert!(
        code == Some(0) || (code == Some(3) && so.contains(" 0 solved")),
        "ocp-bake {args:?}: exit {code:?}\nstdout:\n{so}\nstderr:\n{se}"
    );
    assert!(out.exists(), "{so}{se}");
    (so, se)
}

/// The `ocp-bake: error: ...` lines of a stderr (a failed command prints exactly one).
pub fn error_lines(stderr: &str) -> Vec<&str> {
    stderr
        .lines()
        .filter(|l| l.starts_with("ocp-bake: error:"))
        .collect()
}

/// Asserts a bad-input failure: exit 2, one error line containing every needle, no panic.
pub fn assert_input_error(args: &[&str], needles: &[&str]) -> String {
    let (_, se) = run_ok(args, 2);
    assert!(!se.contains("panicked"), "{se}");
    let lines = error_lines(&se);
    assert_eq!(lines.len(), 1, "one error line expected:\n{se}");
    for n in needles {
        assert!(lines[0].contains(n), "`{n}` not in `{}`", lines[0]);
    }
    lines[0].to_string()
}
