//! Bad input to every `ocp-bake` subcommand that bake_input.rs leaves out: flags clap refuses
//! (exit 2 with clap's message), library files damaged in each way the format detects, merge
//! and check against mismatched specs, `robot` poses and lists. Each checks message and code.
mod bake_util;
use bake_util::*;
use library::format::HEADER_LEN;
use std::path::{Path, PathBuf};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Exit 2 from clap: an `error:` line, and every needle in its message (which lists missing
/// arguments on the lines after it).
fn clap_error(args: &[&str], needles: &[&str]) {
    let (so, se) = run_ok(args, 2);
    assert!(so.is_empty(), "{so}");
    assert!(
        se.lines().any(|l| l.starts_with("error: ")),
        "{args:?}: no clap error in\n{se}"
    );
    assert!(!se.contains("panicked"), "{se}");
    for n in needles {
        assert!(se.contains(n), "{args:?}: `{n}` not in\n{se}");
    }
}

struct Libs {
    _d: tempfile::TempDir,
    dir: PathBuf,
    spec: PathBuf,
    a: PathBuf,
    b: PathBuf,
}

/// The 4-entry test spec baked in two shards (a: entries 0..2, b: 2..4).
fn libs() -> Libs {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().to_path_buf();
    let spec = write(&dir, "s.toml", &small_spec(""));
    let (a, b) = (dir.join("a.lib"), dir.join("b.lib"));
    bake(&spec, &a, &["--shard", "0/2"]);
    bake(&spec, &b, &["--shard", "1/2"]);
    Libs {
        _d: d,
        dir,
        spec,
        a,
        b,
    }
}

/// Damaged copies of `lib` in `dir`, one per fault the format detects, with the words of
/// each message.
fn damaged(lib: &Path, dir: &Path) -> Vec<(PathBuf, &'static str)> {
    let good = std::fs::read(lib).unwrap();
    let mut out = Vec::new();
    let mut put = |name: &str, bytes: Vec<u8>, words: &'static str| {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        out.push((p, words));
    };
    put("empty.lib", vec![], "not a trajectory library");
    put(
        "text.lib",
        b"robot = \"planar3.toml\"\n".to_vec(),
        "not a trajectory library",
    );
    put("magic.lib", good[..5].to_vec(), "truncated (5 of 84 bytes)");
    put("header.lib", good[..HEADER_LEN + 10].to_vec(), "truncated");
    put("half.lib", good[..good.len() / 2].to_vec(), "truncated");
    let mut t = good.clone();
    t.extend_from_slice(b"junk");
    put("trailing.lib", t, "4 unexpected trailing bytes");
    let mut c = good.clone();
    let i = good.len() - 100;
    c[i] ^= 1;
    put("flipped.lib", c, "checksum mismatch");
    let mut x = good.clone();
    x[HEADER_LEN + 3] ^= 1;
    put("index.lib", x, "checksum mismatch in its index");
    let mut v = good.clone();
    v[8..12].copy_from_slice(&7u32.to_le_bytes());
    put("newer.lib", v, "format version 7 is newer");
    let mut o = good.clone();
    o[8..12].copy_from_slice(&1u32.to_le_bytes());
    put("old.lib", o, "format version 1 is no longer read");
    // an index that passes its checksum but is not one (a writer bug or tampering)
    let fp: [u8; 32] = good[12..44].try_into().unwrap();
    put(
        "garbage.lib",
        library::format::frame(&fp, &[0xfd; 40], &[]),
        "index does not decode",
    );
    out
}

#[test]
fn every_kind_of_damaged_library_is_refused_by_info_check_merge_and_resume() {
    let t = libs();
    for (p, words) in damaged(&t.a, &t.dir) {
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        let needles = [name.as_str(), words];
        assert_input_error(&["info", s(&p)], &needles);
        assert_input_error(&["info", s(&p), "--json"], &needles);
        assert_input_error(&["check", s(&p), "--config", s(&t.spec)], &needles);
        let m = t.dir.join("m.lib");
        assert_input_error(&["merge", s(&t.b), s(&p), "-o", s(&m)], &needles);
        assert!(!m.exists());
        // --resume over a damaged --out: refused, and the file is left as it was
        let before = std::fs::read(&p).unwrap();
        let line = assert_input_error(&["--config", s(&t.spec), "--out", s(&p), "--resume"], &needles);
        assert!(line.contains("--resume: "), "{line}");
        assert_eq!(std::fs::read(&p).unwrap(), before);
    }
    // a folder and a missing file
    for (p, words) in [
        (t.dir.clone(), "cannot read the library"),
        (t.dir.join("none.lib"), "No such file"),
    ] {
        assert_input_error(&["info", s(&p)], &[words]);
        assert_input_error(&["check", s(&p), "--config", s(&t.spec)], &[words]);
        assert_input_error(&["merge", s(&p), "-o", s(&t.dir.join("m.lib"))], &[words]);
    }
}

#[test]
fn merge_and_check_refuse_libraries_that_do_not_match_the_spec() {
    let t = libs();
    let m = t.dir.join("m.lib");
    // an entry the spec does not have (another spec, same robot)
    let other = write(
        &t.dir,
        "o.toml",
        &small_spec("").replace("name = \"t\"", "name = \"u\""),
    );
    let u = t.dir.join("u.lib");
    bake(&other, &u, &["--shard", "0/4"]);
    assert_input_error(
        &[
            "merge",
            s(&t.a),
            s(&t.b),
            s(&u),
            "-o",
            s(&m),
            "--config",
            s(&t.spec),
        ],
        &[
            "u.lib",
            "\"u/tf=0.9/effort-above-gravity/dx=+0\" is not in",
            "s.toml",
        ],
    );
    // the spec's name with another problem (another solver limit changes the hash)
    let changed = write(&t.dir, "c.toml", &small_spec("[solver]\nmax_iter = 77\n"));
    assert_input_error(
        &["merge", s(&t.a), s(&t.b), "-o", s(&m), "--config", s(&changed)],
        &["a.lib", "solves another problem than", "c.toml"],
    );
    assert!(!m.exists());
    // check: another robot is drift (exit 3), not bad input
    let mut foreign = library::read(&t.a).unwrap();
    foreign.robot_name = "other-arm".into();
    foreign.robot_fingerprint[0] ^= 1;
    let f = t.dir.join("foreign.lib");
    library::write(&f, &foreign).unwrap();
    let (_, se) = run_ok(&["check", s(&f), "--config", s(&t.spec)], 3);
    assert!(
        se.contains("check failed") && se.contains("baked for robot `other-arm`"),
        "{se}"
    );
    // --resume over a library of another robot is bad input, and leaves it alone
    let line = assert_input_error(
        &["--config", s(&t.spec), "--out", s(&f), "--resume"],
        &["--resume: ", "baked for robot `other-arm`"],
    );
    assert!(line.contains("foreign.lib"), "{line}");
    // a shard of 2 entries checked against the 4-entry spec
    let (_, se) = run_ok(&["check", s(&t.a), "--config", s(&t.spec)], 3);
    assert!(se.contains("2 entries, but") && se.contains("defines 4"), "{se}");
}

#[test]
fn flags_clap_refuses_exit_2_with_its_message() {
    let t = libs();
    let (spec, a) = (s(&t.spec), s(&t.a));
    let out = t.dir.join("o.lib");
    let o = s(&out);
    // no argument at all: the help with the subcommands (tests/cli_conventions.rs)
    clap_error(&["--config", spec], &["--out <LIB>"]);
    clap_error(&["--out", o], &["--config <SPEC>"]);
    clap_error(
        &["--config", spec, "--out", o, "--jobs", "0"],
        &["--jobs", "0 is not in 1..=65535"],
    );
    clap_error(
        &["--config", spec, "--out", o, "--jobs", "two"],
        &["--jobs", "invalid digit"],
    );
    clap_error(
        &["--config", spec, "--out", o, "--shard", "x"],
        &["--shard", "`x` is not I/N"],
    );
    clap_error(
        &["--config", spec, "--out", o, "--shard", "0/0"],
        &["need 0 <= I < N"],
    );
    clap_error(
        &["--config", spec, "--out", o, "--shard", "a/2"],
        &["`a` in `a/2` is not a shard index"],
    );
    clap_error(
        &["--config", spec, "--out", o, "--shard", "1/b"],
        &["`b` in `1/b` is not a shard count"],
    );
    clap_error(
        &["--config", spec, "--out", o, "--frobnicate"],
        &["unexpected argument '--frobnicate'"],
    );
    clap_error(
        &["infos", a],
        &[
            "unrecognized subcommand 'infos'",
            "similar subcommand exists: 'info'",
        ],
    );
    clap_error(&["info"], &["<LIB>"]);
    clap_error(&["info", a, "--yaml"], &["unexpected argument '--yaml'"]);
    clap_error(&["merge", a], &["--out <LIB>"]);
    clap_error(&["merge", "-o", o], &["<LIB>"]);
    clap_error(&["check", a], &["--config <SPEC>"]);
    clap_error(
        &["check", a, "--config", spec, "--sample", "0"],
        &["--sample", "0 is not in 1.."],
    );
    clap_error(
        &["check", a, "--config", spec, "--jobs", "0"],
        &["--jobs", "0 is not in 1..=65535"],
    );
    clap_error(
        &["check", a, "--config", spec, "--max-iter", "0"],
        &["--max-iter", "0 is not in"],
    );
    clap_error(
        &["robot", "--q", "0,1,0", "--x", "0,0.5,0"],
        &["cannot be used with"],
    );
    // a subcommand's flags are not the bake's
    clap_error(&["info", a, "--out", o], &["unexpected argument '--out'"]);
    assert!(!out.exists());
    // an empty path
    clap_error(
        &["--config", spec, "--out", ""],
        &["a value is required for '--out <LIB>'"],
    );
    clap_error(
        &["merge", a, "-o", ""],
        &["a value is required for '--out <LIB>'"],
    );
    clap_error(
        &["--config", "", "--out", o],
        &["a value is required for '--config <SPEC>'"],
    );
}

#[test]
fn robot_poses_and_number_lists() {
    let r = robot_file();
    let r = s(&r);
    let cases: &[(&[&str], &[&str])] = &[
        (&["--q", "0,1"], &["--q takes 3 comma-separated numbers, got 2"]),
        (&["--q", "0,1,2,3"], &["--q takes 3", "got 4"]),
        (&["--q", "0,nan,0"], &["--q", "number 2", "finite"]),
        (&["--q", "0,x,0"], &["--q", "`x` (number 2) is not a number"]),
        (&["--x", "0,0.5"], &["--x takes 3", "got 2"]),
        (&["--x", "inf,0.5,0"], &["--x", "number 1", "finite"]),
        (
            &["--x", "2,2,0"],
            &["--x 2,2,0", "pick a pose inside the workspace"],
        ),
        (&["--x", "0.799,0,0"], &["--x 0.799,0,0", "outside the workspace"]),
    ];
    for (extra, needles) in cases {
        let args = [&["robot", "--robot", r][..], extra].concat();
        assert_input_error(&args, needles);
        let json = [&args[..], &["--json"]].concat();
        assert_input_error(&json, needles);
    }
    // negative numbers are values, not flags
    run_ok(&["robot", "--robot", r, "--q", "-0.5,1,-0.2"], 0);
}
