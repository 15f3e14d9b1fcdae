//! Interrupted bakes: SIGTERM, SIGINT twice and SIGKILL in the middle of a batch never corrupt
//! a library or touch the old --out; the checkpoint `<out>.partial` keeps the finished entries
//! and `--resume` solves only the others, to the same bytes as a fresh bake.
#![cfg(unix)]
mod bake_util;
use bake_util::*;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// 8 entries at N = 10 (two motion times, two x and two y offsets of the end): a few seconds.
fn eight_entries() -> String {
    small_spec("").replace(
        "end_dx = [0.0, 0.02]\n",
        "end_dx = [0.0, 0.02]\nend_dy = [0.0, 0.02]\n",
    )
}

/// The spec of an "old" library at the same --out: one entry no other spec has.
fn old_spec() -> String {
    small_spec("").replace("tf = [0.9, 1.0]\nend_dx = [0.0, 0.02]\n", "tf = [0.8]\n")
}

fn start(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_ocp-bake"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("ocp-bake starts")
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(ok.success());
}

/// Entries in the checkpoint, once it loads with at least `n` (None: the bake ended first).
fn wait_for_checkpoint(ck: &Path, n: usize, child: &mut Child) -> Option<usize> {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(120) {
        if let Ok(lib) = library::read(ck)
            && lib.entries.len() >= n
        {
            return Some(lib.entries.len());
        }
        if child.try_wait().unwrap().is_some() {
            return None;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    panic!("no checkpoint with {n} entries after 120 s");
}

fn finish(child: Child) -> (Option<i32>, String, String) {
    let o = child.wait_with_output().unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

/// Files in `dir` apart from `keep` (temporary files, probes, partial libraries).
fn strays(dir: &Path, keep: &[&str]) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect()
}

struct Setup {
    _dir: tempfile::TempDir,
    dir: PathBuf,
    spec: PathBuf,
    out: PathBuf,
    ck: PathBuf,
    old: Vec<u8>,
}

/// A spec, an old library at --out (baked from another spec) and the checkpoint path.
fn setup() -> Setup {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().to_path_buf();
    let spec = write(&dir, "s.toml", &eight_entries());
    let old_spec = write(&dir, "old.toml", &old_spec());
    let out = dir.join("o.lib");
    bake(&old_spec, &out, &[]);
    let old = std::fs::read(&out).unwrap();
    let ck = dir.join("o.lib.partial");
    Setup {
        _dir: d,
        dir,
        spec,
        out,
        ck,
        old,
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `--resume` after an interruption: reuses exactly the checkpoint's entries, solves the rest,
/// equals `fresh` byte for byte and removes the checkpoint.
fn resume_and_compare(t: &Setup, saved: usize, fresh: &[u8]) {
    // --prune: the old library at --out holds an entry of another spec, which this drops
    let (so, se) = bake(&t.spec, &t.out, &["--resume", "--prune", "--jobs", "2"]);
    assert!(
        so.contains(&format!(
            "reused {saved} entries from {} and {}",
            s(&t.out),
            s(&t.ck)
        )),
        "{so}"
    );
    assert!(
        so.contains(&format!("{saved} reused, {} solved now", 8 - saved)),
        "{so}"
    );
    assert_eq!(se.matches("ocp-bake: bake [").count(), 8 - saved, "{se}");
    assert!(
        std::fs::read(&t.out).unwrap() == fresh,
        "resumed library differs from a fresh bake"
    );
    assert!(!t.ck.exists(), "the checkpoint is removed once --out is written");
    assert_eq!(
        strays(&t.dir, &["s.toml", "old.toml", "o.lib"]),
        Vec::<String>::new()
    );
}

fn fresh_bake(t: &Setup) -> Vec<u8> {
    let fresh = t.dir.join("fresh.lib");
    bake(&t.spec, &fresh, &["--jobs", "2"]);
    let b = std::fs::read(&fresh).unwrap();
    std::fs::remove_file(&fresh).unwrap();
    b
}

#[test]
fn sigterm_keeps_the_finished_entries_and_resume_completes_the_job() {
    let t = setup();
    let fresh = fresh_bake(&t);
    let mut child = start(&[
        "--config",
        s(&t.spec),
        "--out",
        s(&t.out),
        "--jobs",
        "1",
        "--checkpoint-every",
        "0",
    ]);
    let first = wait_for_checkpoint(&t.ck, 1, &mut child).expect("interrupted before the end");
    signal(&child, "-TERM");
    let (code, so, se) = finish(child);
    assert_eq!(code, Some(143), "exit 128 + SIGTERM\n{so}\n{se}");
    // the entry in flight (if the worker had taken the next one) was finished into it
    let drained = se.contains("SIGTERM: finishing the 1 entries in flight");
    let line = se
        .lines()
        .find(|l| l.starts_with("ocp-bake: error: interrupted by SIGTERM: "))
        .unwrap_or_else(|| panic!("{se}"));
    assert!(
        line.contains("o.lib was not touched") && line.contains("--resume"),
        "{line}"
    );
    assert!(!se.contains("panicked"), "{se}");
    // the old library is untouched, the checkpoint loads
    assert!(std::fs::read(&t.out).unwrap() == t.old, "--out was changed");
    let ck = library::read(&t.ck).expect("the checkpoint loads");
    let saved = ck.entries.len();
    assert!(
        saved >= first + usize::from(drained) && saved < 8,
        "{first} then {saved} entries"
    );
    assert!(
        line.contains(&format!("{saved} of 8 entries are saved in ")),
        "{line}"
    );
    // the checkpoint holds the first entries of the spec, in spec order
    let names: Vec<&str> = ck.entries.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names[0], "t/tf=0.9/effort-above-gravity/dx=+0/dy=+0");
    assert_eq!(
        strays(&t.dir, &["s.toml", "old.toml", "o.lib", "o.lib.partial"]),
        Vec::<String>::new()
    );
    resume_and_compare(&t, saved, &fresh);
}

#[test]
fn a_second_sigint_stops_at_once_and_sigkill_never_leaves_a_corrupt_library() {
    let t = setup();
    let fresh = fresh_bake(&t);
    // SIGINT twice: no waiting for the entry in flight
    let mut child = start(&[
        "--config",
        s(&t.spec),
        "--out",
        s(&t.out),
        "--jobs",
        "1",
        "--checkpoint-every",
        "0",
    ]);
    wait_for_checkpoint(&t.ck, 1, &mut child).expect("interrupted before the end");
    signal(&child, "-INT");
    std::thread::sleep(Duration::from_millis(20));
    signal(&child, "-INT");
    let (code, _, se) = finish(child);
    assert_eq!(code, Some(130), "exit 128 + SIGINT\n{se}");
    assert!(se.contains("interrupted by SIGINT: "), "{se}");
    assert!(std::fs::read(&t.out).unwrap() == t.old);
    let after_int = library::read(&t.ck).expect("the checkpoint loads").entries.len();

    // SIGKILL: no handler runs. Resume (which rewrites the checkpoint after every entry) and
    // kill it at several moments; whatever is on disk must load.
    let mut saved = after_int;
    let mut kills = 0;
    for delay_ms in [0u64, 3, 40] {
        let mut child = start(&[
            "--config",
            s(&t.spec),
            "--out",
            s(&t.out),
            "--jobs",
            "2",
            "--resume",
            "--prune",
            "--checkpoint-every",
            "0",
        ]);
        if wait_for_checkpoint(&t.ck, saved + 1, &mut child).is_none() {
            break; // the bake finished first: nothing left to interrupt
        }
        std::thread::sleep(Duration::from_millis(delay_ms));
        child.kill().unwrap();
        kills += 1;
        let (code, _, _) = finish(child);
        assert_eq!(code, None, "killed by a signal");
        assert!(
            std::fs::read(&t.out).unwrap() == t.old,
            "--out changed by a killed bake"
        );
        saved = library::read(&t.ck)
            .expect("checkpoint loads after SIGKILL")
            .entries
            .len();
        // a killed write may leave its hidden temporary file, never a library under a real name;
        // a killed bake leaves its lock file too, which the kernel has unlocked
        for f in strays(&t.dir, &["s.toml", "old.toml", "o.lib", "o.lib.partial"]) {
            assert!(
                (f.starts_with(".o.lib.partial.") && f.ends_with(".tmp")) || f == ".o.lib.lock",
                "{f}"
            );
            std::fs::remove_file(t.dir.join(f)).unwrap();
        }
    }
    assert!(kills >= 1, "no bake was killed mid-batch");
    if saved < 8 {
        resume_and_compare(&t, saved, &fresh);
    }
}

#[test]
fn a_fresh_bake_ignores_a_checkpoint_and_resume_refuses_a_damaged_one() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &small_spec(""));
    let out = d.path().join("o.lib");
    let ck = d.path().join("o.lib.partial");
    // a checkpoint of a 4-entry bake at its first entry
    bake(&spec, &out, &["--shard", "0/4"]);
    std::fs::rename(&out, &ck).unwrap();
    let (so, se) = bake(&spec, &out, &[]);
    assert!(
        se.contains("o.lib.partial holds entries of an interrupted bake"),
        "{se}"
    );
    assert!(so.contains("0 reused, 4 solved now"), "{so}");
    assert!(!ck.exists(), "replaced, then removed with the complete --out");
    // a damaged checkpoint: --resume refuses it by name, writes nothing
    std::fs::write(&ck, b"LTELIB\r\n\x01").unwrap();
    let before = std::fs::read(&out).unwrap();
    assert_input_error(
        &["--config", s(&spec), "--out", s(&out), "--resume"],
        &["--resume: checkpoint", "o.lib.partial", "truncated", "delete it"],
    );
    assert_eq!(std::fs::read(&out).unwrap(), before);
}

#[test]
fn an_interrupted_check_stops_at_once_and_writes_nothing() {
    use std::io::BufRead;
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &eight_entries());
    let lib = d.path().join("o.lib");
    bake(&spec, &lib, &["--jobs", "2"]);
    let before = std::fs::read(&lib).unwrap();
    let mut child = start(&["check", s(&lib), "--config", s(&spec), "--jobs", "1"]);
    let mut err = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut seen = String::new();
    // wait for the first re-solved entry, then stop it
    loop {
        let mut line = String::new();
        assert!(
            err.read_line(&mut line).unwrap() > 0,
            "check ended early:\n{seen}"
        );
        seen.push_str(&line);
        if line.starts_with("ocp-bake: check [1/8]") {
            break;
        }
    }
    signal(&child, "-TERM");
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
    let code = child.wait().unwrap().code();
    assert_eq!(code, Some(143), "{seen}{rest}");
    assert!(
        rest.contains("ocp-bake: error: check of ")
            && rest.contains("interrupted by SIGTERM; nothing was written"),
        "{rest}"
    );
    // no waiting for the entry in flight: at most the one finishing meanwhile is logged
    assert!(rest.matches("ocp-bake: check [").count() <= 1, "{rest}");
    assert_eq!(std::fs::read(&lib).unwrap(), before);
    assert_eq!(strays(d.path(), &["s.toml", "o.lib"]), Vec::<String>::new());
}
