//! Outputs that cannot be written: a full disk (a real one: a small tmpfs, where the tests may
//! mount one; skipped otherwise), a read-only file system, /proc, a closed stdout. Every case
//! fails with one clear line before any work is lost, and leaves no partial file.
#![cfg(unix)]
mod bake_util;
use bake_util::*;
use library::Library;
use std::io::Write;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A tmpfs mounted on a fresh folder (tests run as root; where mounting is not allowed the
/// test that needs it is skipped), unmounted on drop.
struct Tmpfs {
    _dir: tempfile::TempDir,
    path: PathBuf,
}

impl Tmpfs {
    fn mount(options: &str) -> Option<Tmpfs> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("mnt");
        std::fs::create_dir(&path).unwrap();
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", options, "tmpfs"])
            .arg(&path)
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !ok {
            eprintln!("skipped: cannot mount a tmpfs here (needs root and mount permission)");
            return None;
        }
        Some(Tmpfs { _dir: dir, path })
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&self.path).status();
    }
}

/// Fills the file system of `dir` to the last byte with `dir/filler`.
fn fill(dir: &Path) {
    let mut f = std::fs::File::create(dir.join("filler")).unwrap();
    let chunk = vec![0x55u8; 4096];
    while f.write_all(&chunk).is_ok() {}
    let _ = f.write_all(&chunk[..1]);
    let _ = f.sync_all();
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into())
        .collect();
    v.sort();
    v
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// 8 entries at N = 10.
fn eight_entries() -> String {
    small_spec("").replace(
        "end_dx = [0.0, 0.02]\n",
        "end_dx = [0.0, 0.02]\nend_dy = [0.0, 0.02]\n",
    )
}

fn small_library(name_len: usize) -> Library {
    Library {
        robot_name: "r".repeat(name_len),
        robot_fingerprint: [9; 32],
        entries: vec![],
        constants: None,
        robot: None,
    }
}

#[test]
fn library_write_on_a_full_disk_fails_cleanly_and_keeps_the_old_file() {
    let Some(fs) = Tmpfs::mount("size=256k") else {
        return;
    };
    let p = fs.path.join("x.lib");
    let old = small_library(10);
    library::write(&p, &old).unwrap();
    // larger than the whole file system: ENOSPC while writing the temporary file
    let e = library::write(&p, &small_library(400_000)).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, library::LibraryError::Write { .. }), "{msg}");
    assert!(
        msg.contains("No space left on device") && msg.contains("has space"),
        "{msg}"
    );
    assert!(
        msg.starts_with(&format!("{}: cannot write the library", p.display())),
        "{msg}"
    );
    assert_eq!(library::read(&p).unwrap(), old, "the old library survives");
    assert_eq!(names(&fs.path), ["x.lib"], "no temporary file is left");
    // a disk full to the last byte: even a small library fails the same way
    fill(&fs.path);
    let e = library::write(&p, &small_library(5000)).unwrap_err();
    assert!(e.to_string().contains("No space left on device"), "{e}");
    assert_eq!(library::read(&p).unwrap(), old);
    assert_eq!(names(&fs.path), ["filler", "x.lib"]);
}

#[test]
fn a_bake_that_cannot_fit_fails_before_solving() {
    let Some(fs) = Tmpfs::mount("size=1m") else {
        return;
    };
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &eight_entries());
    fill(&fs.path);
    let out = fs.path.join("o.lib");
    let (_, se) = run_ok(&["--config", s(&spec), "--out", s(&out)], 2);
    let line = error_lines(&se).join("\n");
    assert!(
        line.contains("--out ")
            && line.contains("has 0 B free, but this bake needs about")
            && line.contains("free some space"),
        "{se}"
    );
    assert!(!se.contains("bake ["), "nothing solved:\n{se}");
    assert_eq!(names(&fs.path), ["filler"]);
}

#[test]
fn a_disk_that_fills_during_a_bake_keeps_the_checkpoint_and_resume_finishes() {
    let Some(fs) = Tmpfs::mount("size=1m") else {
        return;
    };
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &eight_entries());
    let fresh = d.path().join("fresh.lib");
    bake(&spec, &fresh, &["--jobs", "2"]);
    let out = fs.path.join("o.lib");
    let ck = fs.path.join("o.lib.partial");
    let mut child = Command::new(env!("CARGO_BIN_EXE_ocp-bake"))
        .args(["--config", s(&spec), "--out", s(&out), "--jobs", "1"])
        .args(["--checkpoint-every", "0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // fill the disk once the first checkpoint is there
    let t0 = Instant::now();
    while library::read(&ck).is_err() {
        assert!(t0.elapsed() < Duration::from_secs(120), "no checkpoint");
        assert!(
            child.try_wait().unwrap().is_none(),
            "the bake ended before the disk filled"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    fill(&fs.path);
    let o = child.wait_with_output().unwrap();
    let se = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{se}");
    assert_eq!(se.matches("ocp-bake: warning: ").count(), 1, "one warning:\n{se}");
    assert!(se.contains("the bake goes on"), "{se}");
    let line = error_lines(&se).join("\n");
    assert!(
        line.contains("o.lib: cannot write the library (No space left on device"),
        "{line}"
    );
    let saved = library::read(&ck).expect("the checkpoint survives").entries.len();
    assert!((1..8).contains(&saved), "{saved}");
    assert!(
        line.contains(&format!(
            "could not be updated either; it holds {saved} of the 8 entries"
        )),
        "{line}"
    );
    assert!(!out.exists());
    assert_eq!(
        names(&fs.path),
        ["filler", "o.lib.partial"],
        "no temporary file is left"
    );
    // room again: --resume solves only the entries the checkpoint lacks
    std::fs::remove_file(fs.path.join("filler")).unwrap();
    let (so, _) = bake(&spec, &out, &["--resume", "--jobs", "2"]);
    assert!(
        so.contains(&format!("{saved} reused, {} solved now", 8 - saved)),
        "{so}"
    );
    assert!(std::fs::read(&out).unwrap() == std::fs::read(&fresh).unwrap());
    assert_eq!(names(&fs.path), ["o.lib"]);
}

#[test]
fn read_only_and_proc_outputs_are_refused_before_any_work() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &small_spec(""));
    let lib = d.path().join("a.lib");
    bake(&spec, &lib, &["--shard", "0/4"]);
    // /proc refuses new files even to root
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["--config", s(&spec), "--out", "/proc/o.lib"],
            "folder /proc is not writable",
        ),
        (
            vec!["--config", s(&spec), "--out", "/proc/version/o.lib"],
            "/proc/version is not a folder",
        ),
        (
            vec!["merge", s(&lib), "-o", "/proc/m.lib"],
            "folder /proc is not writable",
        ),
    ];
    for (args, needle) in &cases {
        let (_, se) = run_ok(args, 2);
        assert!(se.contains(needle) && !se.contains("bake ["), "{args:?}: {se}");
    }
    // a read-only file system (as root, permissions alone would not stop a write)
    let Some(ro) = Tmpfs::mount("ro,size=64k") else {
        return;
    };
    let out = ro.path.join("o.lib");
    let (_, se) = run_ok(&["--config", s(&spec), "--out", s(&out)], 2);
    assert!(se.contains("is not writable (Read-only file system"), "{se}");
    let (_, se) = run_ok(&["merge", s(&lib), "-o", s(&out)], 2);
    assert!(se.contains("is not writable (Read-only file system"), "{se}");
    assert!(names(&ro.path).is_empty());
}

#[test]
fn a_closed_stdout_ends_quietly_instead_of_panicking() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(d.path(), "s.toml", &small_spec(""));
    let lib = d.path().join("a.lib");
    bake(&spec, &lib, &["--shard", "0/4"]);
    for args in [vec!["info", s(&lib)], vec!["robot", "--robot", s(&robot_file())]] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_ocp-bake"))
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // close the reading end before the program prints
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let se = String::from_utf8_lossy(&o.stderr);
        assert!(!se.contains("panicked"), "{args:?}: {se}");
        // killed by SIGPIPE, as `cmd | head` expects (or done before the pipe closed)
        assert!(
            o.status.signal() == Some(libc::SIGPIPE) || o.status.success(),
            "{args:?}: {:?}",
            o.status
        );
    }
}
