//! Bad input to `ocp-bake`: one line naming file, line and key; exit 2; no panic; no file.
mod bake_util;
use bake_util::*;
use std::path::Path;

fn robot() -> String {
    robot_file().display().to_string().replace('\\', "/")
}

fn problem(body: &str) -> String {
    format!("robot = \"{}\"\n[[problem]]\nname = \"a\"\n{body}", robot())
}

const OK_BODY: &str =
    "tf = 1.0\nstart = { position = [0.0, 0.30, 0.785] }\nend = { position = [-0.18, 0.46, 0.785] }\n";

fn expect_error(dir: &Path, spec_text: &str, needles: &[&str]) {
    let spec = write(dir, "bad.toml", spec_text);
    let out = dir.join("o.lib");
    assert_input_error(
        &["--config", spec.to_str().unwrap(), "--out", out.to_str().unwrap()],
        needles,
    );
    assert!(!out.exists(), "no library may be written");
}

#[test]
fn unknown_key_names_line_and_key() {
    let d = tempfile::tempdir().unwrap();
    expect_error(
        d.path(),
        &problem(&format!("{OK_BODY}tff = 2\n")),
        &["bad.toml:7:", "unknown field `tff`"],
    );
    expect_error(
        d.path(),
        &format!("robot = \"{}\"\n[defaults]\nintervalz = 3\n", robot()),
        &["bad.toml:3:", "`intervalz`"],
    );
    expect_error(
        d.path(),
        &format!("{}\n[solver]\nmax_iter = 10\ntol = 1\n", problem(OK_BODY)),
        &[":10:", "`tol`"],
    );
    expect_error(
        d.path(),
        &problem(&format!("{OK_BODY}cost = \"fast\"\n")),
        &[":7:", "fast"],
    );
    expect_error(d.path(), "robot = [\n", &["bad.toml:"]);
}

#[test]
fn unreachable_and_outside_workspace_poses_have_distinct_messages() {
    let d = tempfile::tempdir().unwrap();
    let far =
        "tf = 1.0\nstart = { position = [0.0, 0.30, 0.785] }\nend = { position = [-0.98, 0.46, 0.785] }\n";
    expect_error(
        d.path(),
        &problem(far),
        &["bad.toml:6:", "problem[0].end.position", "unreachable"],
    );
    // fully stretched: reachable, but q2 = 0 is outside the workspace
    let straight =
        "tf = 1.0\nstart = { position = [0.799, 0.0, 0.0] }\nend = { position = [-0.18, 0.46, 0.785] }\n";
    expect_error(
        d.path(),
        &problem(straight),
        &[
            "bad.toml:5:",
            "problem[0].start.position",
            "outside the workspace",
        ],
    );
    // a grid whose offsets leave the reach
    let grid = format!(
        "robot = \"{}\"\n[defaults]\ntf = 1\nstart = {{ position = [0.0, 0.30, 0.785] }}\n[[grid]]\nname = \"g\"\nend = {{ position = [-0.18, 0.46, 0.785] }}\nend_dx = [0.0, -0.6]\n",
        robot()
    );
    expect_error(
        d.path(),
        &grid,
        &["bad.toml:7:", "grid[0].end", "dx=-0.6", "unreachable"],
    );
}

#[test]
fn bad_numbers_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let body = |tf: &str| {
        format!(
            "tf = {tf}\nstart = {{ position = [0.0, 0.30, 0.785] }}\nend = {{ position = [-0.18, 0.46, 0.785] }}\n"
        )
    };
    expect_error(
        d.path(),
        &problem(&body("0.0")),
        &["bad.toml:4:", "problem[0].tf", "> 0"],
    );
    expect_error(d.path(), &problem(&body("-1")), &["problem[0].tf", "> 0"]);
    expect_error(d.path(), &problem(&body("nan")), &["problem[0].tf", "finite"]);
    expect_error(
        d.path(),
        &problem(&format!("{OK_BODY}intervals = 1\n")),
        &[":7:", "intervals", "[2,"],
    );
    let vel = "tf = 1\nstart = { position = [0.0, 0.30, 0.785], velocity = [0, inf, 0] }\nend = { position = [-0.18, 0.46, 0.785] }\n";
    expect_error(d.path(), &problem(vel), &[":5:", "start.velocity", "finite"]);
    expect_error(
        d.path(),
        &problem("tf = 1\nstart = { position = [0.0, 0.30, 0.785] }\n"),
        &["problem[0].end", "missing"],
    );
    let dup = format!("{}[[problem]]\nname = \"a\"\n{OK_BODY}", problem(OK_BODY));
    expect_error(d.path(), &dup, &[":8:", "already used"]);
}

#[test]
fn an_unwritable_output_fails_before_solving() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &problem(OK_BODY));
    let s = spec.to_str().unwrap();
    let missing = d.path().join("nope/o.lib");
    assert_input_error(
        &["--config", s, "--out", missing.to_str().unwrap()],
        &["does not exist"],
    );
    // a file where the folder should be
    let file = write(d.path(), "plain", "x");
    let under = file.join("o.lib");
    assert_input_error(
        &["--config", s, "--out", under.to_str().unwrap()],
        &["is not a folder"],
    );
    assert_input_error(
        &["--config", s, "--out", d.path().to_str().unwrap()],
        &["is a folder"],
    );
    // a read-only folder (only meaningful when not running as root, which ignores permissions)
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let ro = d.path().join("ro");
        std::fs::create_dir(&ro).unwrap();
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
        if std::fs::File::create(ro.join("probe")).is_err() {
            let (_, se) = run_ok(&["--config", s, "--out", ro.join("o.lib").to_str().unwrap()], 2);
            assert!(se.contains("not writable") && !se.contains("bake ["), "{se}");
        }
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    let mut files: Vec<String> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into())
        .collect();
    files.sort();
    assert!(files.iter().all(|f| !f.ends_with(".lib")), "{files:?}");
}

#[test]
fn bad_flags_and_library_files() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &problem(OK_BODY));
    let s = spec.to_str().unwrap();
    let o = d.path().join("o.lib");
    let o = o.to_str().unwrap();
    let (_, se) = run_ok(&["--config", s, "--out", o, "--shard", "2/2"], 2);
    assert!(se.contains("0 <= I < N"), "{se}");
    run_ok(&["--config", s, "--out", o, "--jobs", "0"], 2);
    run_ok(&["--config", s], 2);
    let junk = write(d.path(), "junk.lib", "not a library");
    assert_input_error(&["info", junk.to_str().unwrap()], &["not a trajectory library"]);
    assert_input_error(
        &["check", junk.to_str().unwrap(), "--config", s],
        &["not a trajectory library"],
    );
    assert_input_error(
        &["--config", s, "--out", junk.to_str().unwrap(), "--resume"],
        &["--resume", "not a trajectory library"],
    );
    assert_eq!(std::fs::read(&junk).unwrap(), b"not a library");
}
