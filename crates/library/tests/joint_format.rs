//! The joint-space library file read from disk (issue 15 item 4): the header is read first,
//! so a damaged or forged file is refused with the same error as when its bytes are decoded
//! whole, and a huge file behind the magic bytes is refused from its size without being read.
//! One test function: it counts the bytes this process reads (/proc/self/io), which other
//! tests running in parallel threads would disturb.

use library::format::joint as jf;
use std::io::Write;
use std::path::{Path, PathBuf};

fn shipped() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../trajectories/panda.lib")
}

/// Bytes this process has read through read(2) and friends so far (`rchar`).
fn bytes_read() -> u64 {
    let io = std::fs::read_to_string("/proc/self/io").expect("/proc/self/io (Linux)");
    io.lines()
        .find_map(|l| l.strip_prefix("rchar: "))
        .and_then(|v| v.trim().parse().ok())
        .expect("an rchar line")
}

#[test]
fn the_header_is_read_first_and_damage_is_named_as_when_decoded_whole() {
    let bytes = std::fs::read(shipped()).unwrap();
    let lib = jf::from_bytes(&bytes, "x").unwrap();
    assert!(!lib.entries.is_empty());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("lib");
    let same = |variant: &[u8]| {
        std::fs::write(&path, variant).unwrap();
        let p = path.display().to_string();
        let from_disk = jf::read(&path)
            .map(|l| l.entries.len())
            .map_err(|e| e.to_string());
        let whole = jf::from_bytes(variant, &p)
            .map(|l| l.entries.len())
            .map_err(|e| e.to_string());
        assert_eq!(from_disk, whole, "{} bytes", variant.len());
        from_disk
    };
    assert_eq!(same(&bytes), Ok(lib.entries.len()));
    for cut in [0, 7, 8, 20, 51, 52, 53, bytes.len() / 2, bytes.len() - 1] {
        let e = same(&bytes[..cut]).unwrap_err();
        assert!(
            e.contains("truncated") || e.contains("not a trajectory library"),
            "{cut}: {e}"
        );
    }
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(same(&longer).unwrap_err().contains("1 unexpected trailing bytes"));
    let mut huge_len = bytes.clone();
    huge_len[12..20].copy_from_slice(&u64::MAX.to_le_bytes());
    assert!(same(&huge_len).unwrap_err().contains("truncated"));

    // A sparse 4 GiB file that starts like this library: refused from its size (it declares a
    // body of the library's length), reading little more than the header.
    let big = dir.path().join("big");
    let mut f = std::fs::File::create(&big).unwrap();
    f.write_all(&bytes[..52]).unwrap();
    f.set_len(4 << 30).unwrap();
    drop(f);
    let before = bytes_read();
    let e = jf::read(&big).unwrap_err().to_string();
    let read = bytes_read() - before;
    assert!(e.contains("unexpected trailing bytes"), "{e}");
    assert!(read < 64 * 1024, "read {read} bytes of a 4 GiB file to refuse it");
    // and one declaring a body beyond the limit
    let mut head = bytes[..52].to_vec();
    head[12..20].copy_from_slice(&(3u64 << 30).to_le_bytes());
    let mut f = std::fs::File::create(&big).unwrap();
    f.write_all(&head).unwrap();
    f.set_len((3 << 30) + 52).unwrap();
    drop(f);
    let before = bytes_read();
    let e = jf::read(&big).unwrap_err().to_string();
    assert!(e.contains("truncated"), "{e}");
    assert!(bytes_read() - before < 64 * 1024);
}
