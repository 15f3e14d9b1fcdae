//! Bad input to `deform` that deform_input.rs leaves out: flags clap refuses, the remaining
//! range and format checks of each flag, unusable robot and library files, unwritable
//! outputs. Each checks the message and exit code 2, and that nothing is written.
mod deform_util;
use deform_util::*;
use std::path::Path;

/// `deform --library <test lib> <args>` must fail as bad input with all `needles`.
fn bad(args: &[&str], needles: &[&str]) -> String {
    let lib = lib_args();
    let mut all: Vec<&str> = vec![&lib[0], &lib[1]];
    all.extend_from_slice(args);
    assert_input_error(&all, needles)
}

/// Exit 2 from clap, with every needle in its message.
fn clap_error(args: &[&str], needles: &[&str]) {
    let (so, se) = run_code(args, 2);
    assert!(so.is_empty(), "{so}");
    assert!(se.lines().any(|l| l.starts_with("error: ")), "{args:?}:\n{se}");
    for n in needles {
        assert!(se.contains(n), "{args:?}: `{n}` not in\n{se}");
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn flags_clap_refuses() {
    let lib = lib_args();
    let l = [lib[0].as_str(), lib[1].as_str()];
    clap_error(&l, &["--goal <X,Y,PHI,VX,VY,OMEGA>"]);
    clap_error(
        &[l[0], l[1], GOAL, "--bound", "tight"],
        &["invalid value 'tight'", "--bound", "paper, sound"],
    );
    clap_error(&[l[0], l[1], GOAL, "--rate", "100"], &["--emit <FILE>"]);
    clap_error(&[l[0], l[1], GOAL, "--force"], &["--emit <FILE>"]);
    clap_error(
        &[l[0], l[1], GOAL, "--frobnicate"],
        &["unexpected argument '--frobnicate'"],
    );
    clap_error(&[l[0], l[1], GOAL, "--json=yes"], &["--json"]);
    clap_error(&[l[0], l[1], GOAL, "--library"], &["--library <LIB>"]);
}

#[test]
fn values_out_of_range_or_malformed() {
    bad(&[GOAL, "--segments", "65537"], &["--segments 65537", "1..=65536"]);
    bad(
        &[GOAL, "--segments", "1.5"],
        &["--segments", "not a whole number"],
    );
    bad(&[GOAL, "--time", "soon"], &["--time", "`soon` is not a number"]);
    bad(&[GOAL, "--time", "inf"], &["--time", "finite"]);
    bad(&[GOAL, "--disturbance", "x"], &["--disturbance", "not a number"]);
    bad(&[GOAL, "--kp", "1369,nan,841"], &["--kp", "number 2", "finite"]);
    bad(&[GOAL, "--kv", "a,b,c"], &["--kv", "`a`", "not a number"]);
    bad(
        &[GOAL, "--start=0,0.3,nan,0,0,0"],
        &["--start", "number 3", "finite"],
    );
    bad(&["--goal="], &["--goal takes 6", "got 1"]);
    bad(&[GOAL, "--entry", ""], &["--entry is empty"]);
    bad(&[GOAL, "--entry", "  "], &["--entry is empty"]);
    bad(&[GOAL, "--entry=-1"], &["--entry -1", "no entry has this name"]);
    let lib = lib_args();
    clap_error(
        &[&lib[0], &lib[1], GOAL, "--entry", "-1"],
        &["unexpected argument '-1'"],
    );
    bad(&[GOAL, "--fallbacks", "magic"], &["--fallbacks", "magic"]);
    bad(
        &[GOAL, "--fallbacks", "retime"],
        &["--fallbacks", "--allow-retime"],
    );
    // errors come as one line also with --json (no partial JSON on stdout)
    bad(&[GOAL, "--json", "--time", "0"], &["--time 0"]);
}

#[test]
fn emit_rates_and_unwritable_outputs() {
    let dir = test_dir("harden-outputs");
    let csv = dir.join("m.csv");
    bad(&[GOAL, "--emit", s(&csv), "--rate", "nan"], &["--rate", "finite"]);
    bad(
        &[GOAL, "--emit", s(&csv), "--rate", "-5"],
        &["--rate -5", "> 0 Hz"],
    );
    bad(
        &[GOAL, "--emit", s(&csv), "--rate", "fast"],
        &["--rate", "not a number"],
    );
    // a folder where the file should be, a file where the folder should be
    bad(&[GOAL, "--emit", s(&dir.join("x.csv/"))], &["--emit"]);
    std::fs::create_dir(dir.join("d.csv")).unwrap();
    bad(
        &[GOAL, "--emit", s(&dir.join("d.csv"))],
        &["--emit", "is a folder"],
    );
    std::fs::write(dir.join("plain"), "x").unwrap();
    bad(
        &[GOAL, "--emit", s(&dir.join("plain/m.csv"))],
        &["--emit", "is not a folder"],
    );
    bad(
        &[GOAL, "--plot", s(&dir.join("plain/p.svg"))],
        &["--plot", "is not a folder"],
    );
    bad(
        &[GOAL, "--plot", s(&dir.join("none/p.svg"))],
        &["--plot", "does not exist"],
    );
    #[cfg(unix)]
    {
        bad(
            &[GOAL, "--emit", "/proc/m.csv"],
            &["--emit", "folder /proc is not writable"],
        );
        bad(
            &[GOAL, "--plot", "/proc/p.svg"],
            &["--plot", "folder /proc is not writable"],
        );
    }
    let mut left: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into())
        .collect();
    left.sort();
    assert_eq!(left, ["d.csv", "plain"], "nothing written");
}

#[test]
fn robot_and_library_files_that_cannot_be_used() {
    let dir = test_dir("harden-files");
    let lib = lib_args();
    let missing = dir.join("none.toml");
    assert_input_error(
        &[&lib[0], &lib[1], "--robot", s(&missing), GOAL],
        &["none.toml", "cannot read the file"],
    );
    // a library path that is a folder; a truncated, a newer and an empty file
    assert_input_error(&["--library", s(&dir), GOAL], &["cannot read the library"]);
    let bytes = std::fs::read(library()).unwrap();
    let cases = [
        ("cut.lib", bytes[..bytes.len() - 1].to_vec(), "truncated"),
        ("zero.lib", Vec::new(), "not a trajectory library"),
        (
            "newer.lib",
            [&bytes[..8], &99u32.to_le_bytes()[..], &bytes[12..]].concat(),
            "format version 99 is newer",
        ),
        (
            "v1.lib",
            [&bytes[..8], &1u32.to_le_bytes()[..], &bytes[12..]].concat(),
            "format version 1 is no longer read (this build reads versions 2 to 4); re-bake it with `ocp-bake`",
        ),
        (
            "index.lib",
            {
                let mut b = bytes.clone();
                b[library::format::HEADER_LEN + 1] ^= 4;
                b
            },
            "checksum mismatch in its index",
        ),
    ];
    for (name, b, words) in cases {
        let p = dir.join(name);
        std::fs::write(&p, b).unwrap();
        assert_input_error(&["--library", s(&p), GOAL], &[name, words]);
    }
}

/// A tmpfs of `size` filled to the last byte (None where mounting is not allowed), and a guard
/// that unmounts it.
#[cfg(unix)]
fn full_tmpfs(size: &str) -> Option<(tempfile::TempDir, std::path::PathBuf)> {
    use std::io::Write;
    use std::process::{Command, Stdio};
    let d = tempfile::tempdir().unwrap();
    let mnt = d.path().join("mnt");
    std::fs::create_dir(&mnt).unwrap();
    let ok = Command::new("mount")
        .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
        .arg(&mnt)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        eprintln!("skipped: cannot mount a tmpfs here");
        return None;
    }
    let mut f = std::fs::File::create(mnt.join("filler")).unwrap();
    while f.write_all(&[0x55; 4096]).is_ok() {}
    Some((d, mnt))
}

#[cfg(unix)]
#[test]
fn outputs_on_a_full_disk_fail_with_one_line_and_leave_no_file() {
    let Some((_guard, mnt)) = full_tmpfs("64k") else {
        return;
    };
    let unmount = || {
        let _ = std::process::Command::new("umount").arg("-l").arg(&mnt).status();
    };
    let csv = mnt.join("m.csv");
    let svg = mnt.join("p.svg");
    let result = std::panic::catch_unwind(|| {
        bad(
            &[GOAL, "--emit", s(&csv), "--force"],
            &[
                "--emit",
                "m.csv: cannot write the file (No space left on device",
                "free space",
            ],
        );
        bad(
            &[GOAL, "--plot", s(&svg)],
            &["--plot", "p.svg: cannot write the file (No space left on device"],
        );
        let left: Vec<String> = std::fs::read_dir(&mnt)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into())
            .collect();
        assert_eq!(left, ["filler"], "no partial or temporary file");
    });
    unmount();
    result.unwrap();
}
