//! A one-shot `deform` reads the library's index and only the entry it deforms: a damaged
//! payload of another entry does not stop it (and is reported by every full read: `ocp-bake
//! info`, `check`, the fallbacks), while a damaged payload of the chosen entry is reported by
//! name when the query uses it.
mod deform_util;
use deform_util::*;
use std::path::{Path, PathBuf};
use std::process::Command;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A copy of the test library in `dir`.
fn copy_library(dir: &Path) -> PathBuf {
    let p = dir.join("lib.lib");
    std::fs::copy(library(), &p).unwrap();
    p
}

/// Flips one byte in the middle of entry `i`'s payload.
fn damage_entry(lib: &Path, i: usize) {
    let (first, len) = library::LibraryFile::open(lib).unwrap().payload_range(i).unwrap();
    let mut b = std::fs::read(lib).unwrap();
    b[(first + len / 2) as usize] ^= 0x10;
    std::fs::write(lib, b).unwrap();
}

/// The query's JSON document.
fn query_json(lib: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["--library", s(lib), GOAL, "--json"];
    args.extend_from_slice(extra);
    let (so, _) = run_code(&args, 0);
    serde_json::from_str(&so).unwrap()
}

fn ocp_bake(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_ocp-bake"))
        .current_dir(root())
        .args(args)
        .output()
        .expect("ocp-bake runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn a_damaged_entry_the_query_does_not_use_does_not_stop_it_but_every_full_read_reports_it() {
    let dir = test_dir("lazy-unused");
    let lib = copy_library(&dir);
    let before = query_json(&lib, &[]);
    let chosen = before["entry"]["index"].as_u64().unwrap() as usize;
    let n = library::LibraryFile::open(&lib).unwrap().len();
    assert!(n >= 2, "the test library has {n} entries");
    let other = if chosen == 0 { n - 1 } else { 0 };
    let other_name = library::LibraryFile::open(&lib)
        .unwrap()
        .outline(other)
        .unwrap()
        .name
        .clone();
    damage_entry(&lib, other);

    // the one-shot query: same entry, same verdict, same bounds
    let after = query_json(&lib, &[]);
    for key in ["entry", "verdict", "intervals"] {
        assert_eq!(before[key], after[key], "{key}");
    }
    assert_eq!(after["library"]["entries"], n);

    // a full read names the damaged entry
    let words = format!("entry {other} `{other_name}` is corrupt (checksum mismatch)");
    let e = library::read(&lib).unwrap_err();
    assert!(e.to_string().contains(&words), "{e}");
    for args in [
        vec!["info", s(&lib)],
        vec!["info", s(&lib), "--json"],
        vec!["check", s(&lib), "--config", "configs/library.toml"],
    ] {
        let (code, se) = ocp_bake(&args);
        assert_eq!(code, Some(2), "{args:?}: {se}");
        assert!(se.contains(&words) && se.contains("lib.lib"), "{args:?}: {se}");
        assert_eq!(se.lines().count(), 1, "{se}");
    }

    // asking for the damaged entry by index reports it when it is read
    let idx = other.to_string();
    assert_input_error(&["--library", s(&lib), GOAL, "--entry", &idx], &[&words]);
}

#[test]
fn a_damaged_chosen_entry_is_reported_by_name_when_the_query_uses_it() {
    let dir = test_dir("lazy-chosen");
    let lib = copy_library(&dir);
    let chosen = query_json(&lib, &[])["entry"]["index"].as_u64().unwrap() as usize;
    let name = library::LibraryFile::open(&lib)
        .unwrap()
        .outline(chosen)
        .unwrap()
        .name
        .clone();
    damage_entry(&lib, chosen);
    let line = assert_input_error(
        &["--library", s(&lib), GOAL],
        &[
            "lib.lib",
            &format!("entry {chosen} `{name}` is corrupt (checksum mismatch)"),
            "re-bake the library",
        ],
    );
    assert!(!line.contains("panicked"));
}

#[test]
fn the_fallbacks_read_every_entry_and_report_a_damaged_one() {
    let dir = test_dir("lazy-fallbacks");
    let lib = copy_library(&dir);
    // a motion asked far too fast fails its check (without fallbacks: infeasible, exit 3)
    let fast = ["--library", s(&lib), GOAL, "--time", "0.3"];
    let no_fallbacks = [&fast[..], &["--fallbacks", "none", "--json"]].concat();
    let (so, _) = run_code(&no_fallbacks, 3);
    let doc: serde_json::Value = serde_json::from_str(&so).unwrap();
    let chosen = doc["entry"]["index"].as_u64().unwrap() as usize;
    // with them, they run (and may rescue it)
    let with = [&fast[..], &["--json"]].concat();
    let out = run(&with);
    assert!(matches!(out.status.code(), Some(0 | 3)), "{out:?}");
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(doc.get("fallback").is_some(), "the fallbacks ran");

    let n = library::LibraryFile::open(&lib).unwrap().len();
    let other = if chosen == 0 { n - 1 } else { 0 };
    damage_entry(&lib, other);
    // the query alone needs only its own entry: infeasible, as before
    let (so, _) = run_code(&no_fallbacks, 3);
    let again: serde_json::Value = serde_json::from_str(&so).unwrap();
    assert_eq!(again["entry"]["index"], chosen);
    // the fallbacks read the whole library first, and stop at the damaged entry
    assert_input_error(
        &fast,
        &[&format!("entry {other} `"), "is corrupt (checksum mismatch)"],
    );
}
