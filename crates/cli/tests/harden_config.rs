//! Config files through every binary that reads them: an unknown key anywhere (spec, nested
//! tables, robot file) is refused with file, line and key; a wrong type or a duplicate key
//! quotes the line; always one line, exit 2, nothing written.
mod bake_util;
use bake_util::*;
use std::path::{Path, PathBuf};

fn robot() -> String {
    robot_file().display().to_string().replace('\\', "/")
}

const PROBLEM: &str = "[[problem]]\nname = \"a\"\ntf = 1.0\nstart = { position = [0.0, 0.30, 0.785] }\nend = { position = [-0.18, 0.46, 0.785] }\n";

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Bakes `text` as bad.toml and expects one error line with every needle, and no library.
fn spec_error(dir: &Path, text: &str, needles: &[&str]) {
    let spec = write(dir, "bad.toml", text);
    let out = dir.join("o.lib");
    assert_input_error(&["--config", s(&spec), "--out", s(&out)], needles);
    assert!(!out.exists());
}

#[test]
fn unknown_keys_in_every_table_of_a_spec_name_file_line_and_key() {
    let d = tempfile::tempdir().unwrap();
    let h = format!("robot = \"{}\"\n", robot());
    let grid = "[[grid]]\nname = \"g\"\ntf = [1.0]\nstart = { position = [0.0, 0.30, 0.785] }\nend = { position = [-0.18, 0.46, 0.785] }\n";
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            format!("{h}robots = 1\n{PROBLEM}"),
            vec!["bad.toml:2:", "unknown field `robots`"],
        ),
        (
            format!("{h}[solvr]\nmax_iter = 3\n{PROBLEM}"),
            vec!["bad.toml:2:", "`solvr`"],
        ),
        (
            format!(
                "{h}[defaults]\nstart = {{ position = [0.0, 0.30, 0.785], velocty = [0, 0, 0] }}\n{PROBLEM}"
            ),
            vec!["bad.toml:3:", "unknown field `velocty`"],
        ),
        (
            format!("{h}{PROBLEM}end_dz = 1\n"),
            vec!["bad.toml:7:", "unknown field `end_dz`"],
        ),
        (
            format!("{h}[[problem]]\nname = \"a\"\nend = {{ positon = [0, 0.5, 0] }}\n"),
            vec!["bad.toml:4:", "unknown field `positon`"],
        ),
        (
            format!("{h}{grid}end_dz = [1]\n"),
            vec!["bad.toml:7:", "unknown field `end_dz`"],
        ),
        (
            format!("{h}{grid}[grid.extra]\nx = 1\n"),
            vec!["bad.toml:7:", "unknown field `extra`"],
        ),
        (
            format!("{h}[solver]\nmax_iters = 3\n{PROBLEM}"),
            vec!["bad.toml:3:", "`max_iters`"],
        ),
    ];
    for (text, needles) in cases {
        spec_error(d.path(), &text, &needles);
    }
}

#[test]
fn wrong_types_and_duplicates_quote_the_line() {
    let d = tempfile::tempdir().unwrap();
    let h = format!("robot = \"{}\"\n", robot());
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            format!("{h}[[problem]]\nname = \"a\"\ntf = \"1\"\n"),
            vec!["bad.toml:4:", "expected f64", "(in `tf = \"1\"`)"],
        ),
        (
            format!("{h}[[problem]]\nname = \"a\"\nintervals = 2.5\n"),
            vec!["bad.toml:4:", "(in `intervals = 2.5`)"],
        ),
        (
            format!("{h}[solver]\nmax_iter = \"x\"\n"),
            vec!["bad.toml:3:", "(in `max_iter = \"x\"`)"],
        ),
        (
            format!("{h}[[grid]]\nname = \"g\"\nend_dx = 0.1\n"),
            vec!["bad.toml:4:", "expected a sequence", "(in `end_dx = 0.1`)"],
        ),
        (
            format!("{h}[[problem]]\nname = \"a\"\ntf = 1\ntf = 2\n"),
            vec!["bad.toml:5:", "duplicate key", "(in `tf = 2`)"],
        ),
        (
            format!("{h}[[problem]]\nname = \"a\"\nstart = {{ position = [0.0, 0.785] }}\n"),
            vec![
                "bad.toml:4:",
                "`position` takes 3 numbers (x, y, phi), got 2",
                "start = {",
            ],
        ),
        (
            "[[problem]]\nname = \"a\"\n".to_string(),
            vec!["bad.toml:1:", "missing field `robot`"],
        ),
        (
            format!("{h}[[problem]]\nname = \"a\"\ncost = \"fast\"\n"),
            vec!["bad.toml:4:", "`fast`"],
        ),
        (format!("{h}[[problem]\n"), vec!["bad.toml:2:"]),
        (format!("{h}\n"), vec!["bad.toml: the spec defines no entry"]),
    ];
    for (text, needles) in cases {
        spec_error(d.path(), &text, &needles);
    }
    // a spec that is not UTF-8, or missing
    let bin = d.path().join("bin.toml");
    std::fs::write(&bin, [0xff, 0xfe, 0x00]).unwrap();
    let out = d.path().join("o.lib");
    assert_input_error(
        &["--config", s(&bin), "--out", s(&out)],
        &["bin.toml: cannot read the spec", "check the path"],
    );
    assert_input_error(
        &["--config", s(&d.path().join("none.toml")), "--out", s(&out)],
        &["none.toml: cannot read the spec", "No such file"],
    );
}

/// Writes the shipped robot file with `from` replaced by `to` (once) to `dir/name`.
fn robot_variant(dir: &Path, name: &str, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(robot_file()).unwrap();
    assert!(text.contains(from), "{from}");
    write(dir, name, &text.replacen(from, to, 1))
}

#[test]
fn a_bad_robot_file_is_refused_by_every_command_that_reads_it() {
    let d = tempfile::tempdir().unwrap();
    let cases = [
        (
            "mass = 2.0\n",
            "mass = 2.0\nmas = 3\n",
            vec![": line 10: ", "unknown field `mas`"],
        ),
        (
            "q2_min = 0.15\n",
            "q2_min = 0.15\nq3_min = 0\n",
            vec![": line 39: ", "unknown field `q3_min`"],
        ),
        (
            "name = \"planar3\"\n",
            "name = \"planar3\"\ncolour = \"red\"\n",
            vec![": line 4: ", "unknown field `colour`"],
        ),
        (
            "mass = 2.0\n",
            "mass = \"heavy\"\n",
            vec![": line 9: ", "(in `mass = \"heavy\"`)"],
        ),
        (
            "tau_max = 1.5\n",
            "tau_max = -1.5\n",
            vec!["`link[2].tau_max` = -1.5", "> 0"],
        ),
        ("gravity = 9.81 ", "", vec!["missing field `gravity`"]),
    ];
    for (i, (from, to, needles)) in cases.iter().enumerate() {
        let name = format!("r{i}.toml");
        let r = robot_variant(d.path(), &name, from, to);
        let mut all: Vec<&str> = needles.clone();
        all.push(&name);
        // ocp-bake robot
        assert_input_error(&["robot", "--robot", s(&r)], &all);
        // a spec naming it: the spec's line and key `robot` come first
        let spec = write(d.path(), "s.toml", &format!("robot = \"{name}\"\n{PROBLEM}"));
        let out = d.path().join("o.lib");
        let line = assert_input_error(&["--config", s(&spec), "--out", s(&out)], &all);
        assert!(line.contains("s.toml:1: `robot`: "), "{line}");
        assert!(!out.exists());
        // check and merge read the spec (and so the robot) before any library
        assert_input_error(&["check", "x.lib", "--config", s(&spec)], &all);
        assert_input_error(&["merge", "x.lib", "-o", s(&out), "--config", s(&spec)], &all);
        // deform
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_deform"))
            .args([
                "--robot",
                s(&r),
                "--library",
                "x.lib",
                "--goal=-0.23,0.56,0.64,-0.53,0.66,0.03",
            ])
            .output()
            .unwrap();
        let se = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{se}");
        let errs: Vec<&str> = se.lines().filter(|l| l.starts_with("deform: error:")).collect();
        assert_eq!(errs.len(), 1, "{se}");
        for n in &all {
            assert!(errs[0].contains(n), "deform: `{n}` not in {}", errs[0]);
        }
    }
    // missing and unreadable robot files
    let missing = d.path().join("none.toml");
    assert_input_error(
        &["robot", "--robot", s(&missing)],
        &["none.toml", "cannot read the file"],
    );
    assert_input_error(&["robot", "--robot", s(d.path())], &["cannot read the file"]);
}
