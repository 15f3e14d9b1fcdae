//! The loader against hostile input: the fuzz corpus (fuzz/corpus/library_load) replayed, and
//! indexes and entry payloads built by hand behind valid checksums (which otherwise reject
//! them before a decoder sees them), with every allocation of the loader measured.
//!
//! No input may panic, and none may make the loader allocate more than a small multiple of
//! its own size: bincode reads length fields from the input, and a string's bytes are
//! allocated before they are read.
use library::format::{self, HEADER_LEN, frame, from_bytes, reseal, to_bytes};
use library::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::PathBuf;

/// The system allocator, recording the largest single request of the current thread (tests
/// run on several threads at once).
struct Largest;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

fn note(size: usize) {
    // try_with: the thread-local may already be gone while a thread shuts down
    let _ = LARGEST.try_with(|m| m.set(m.get().max(size)));
}

// SAFETY: forwards every call to the system allocator unchanged; `note` touches only a
// const-initialised thread-local Cell, which never allocates.
unsafe impl GlobalAlloc for Largest {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        note(l.size());
        unsafe { System.alloc(l) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        note(l.size());
        unsafe { System.alloc_zeroed(l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        note(new);
        unsafe { System.realloc(p, l, new) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static ALLOC: Largest = Largest;

/// Loads `bytes` and returns the result and the largest single allocation made meanwhile.
fn load(bytes: &[u8]) -> (Result<Library, LibraryError>, usize) {
    LARGEST.with(|m| m.set(0));
    let r = from_bytes(bytes, "hostile.lib");
    (r, LARGEST.with(|m| m.get()))
}

/// The allowance: bincode's limit tier (at most 8 times the payload, at least 64 KiB) or the
/// 1 MiB serde preallocates at most for a sequence, whichever is larger.
fn allowance(len: usize) -> usize {
    (8 * len).max(1 << 20)
}

/// bincode 2's standard varint for a length.
fn varint(v: u64) -> Vec<u8> {
    match v {
        0..=250 => vec![v as u8],
        251..=0xffff => [&[251u8][..], &(v as u16).to_le_bytes()].concat(),
        0x1_0000..=0xffff_ffff => [&[252u8][..], &(v as u32).to_le_bytes()].concat(),
        _ => [&[253u8][..], &v.to_le_bytes()].concat(),
    }
}

fn corpus() -> Vec<(String, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus/library_load");
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| {
            let p = e.unwrap().path();
            (
                p.file_name().unwrap().to_string_lossy().into(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// What the fuzz target does with one input: load it as it is and with its checksums and
/// lengths repaired ([`reseal`]; an input without a header becomes a bare index); a library
/// that loads must encode and load again to the same bytes.
fn fuzz_one(name: &str, data: &[u8]) {
    let sealed = reseal(data);
    for bytes in [data, &sealed[..]] {
        let (r, largest) = load(bytes);
        assert!(
            largest <= allowance(bytes.len()),
            "{name}: {largest} bytes allocated for a {}-byte input",
            bytes.len()
        );
        if let Ok(lib) = r {
            let again = to_bytes(&lib);
            let back = from_bytes(&again, name).expect("a re-encoded library loads");
            assert_eq!(to_bytes(&back), again, "{name}: encoding is not stable");
        }
    }
}

#[test]
fn the_corpus_loads_without_panic_or_large_allocations() {
    let files = corpus();
    assert!(files.len() >= 10, "the corpus has only {} files", files.len());
    let mut loaded = 0;
    for (name, data) in &files {
        fuzz_one(name, data);
        loaded += usize::from(from_bytes(data, name).is_ok());
    }
    // the seeds include genuine libraries, so the decoder is exercised to the end
    assert!(loaded >= 2, "only {loaded} corpus files are valid libraries");
    // and a version-1 library, refused by its version
    let v1 = &files
        .iter()
        .find(|(n, _)| n == "v1-baked-solved-and-failed")
        .unwrap()
        .1;
    assert!(matches!(
        from_bytes(v1, "v1"),
        Err(LibraryError::OldVersion { found: 1, .. })
    ));
}

#[test]
fn the_regression_input_still_claims_a_huge_string_and_allocates_little() {
    // The fuzzer's input that made bincode allocate 779 MB for a robot name under a fixed
    // 1 GiB limit: a bare payload whose first field, the robot name (first in the index as it
    // was in the version-1 payload), claims 779 636 996 bytes.
    let data = &corpus()
        .into_iter()
        .find(|(n, _)| n == "regression-oom-string-limit")
        .unwrap()
        .1;
    assert_eq!(&data[..5], &[0xfd, 0x04, 0x51, 0x78, 0x2e]);
    let (r, largest) = load(&reseal(data));
    assert!(matches!(r, Err(LibraryError::Decode { .. })), "{r:?}");
    assert!(largest <= allowance(data.len() + HEADER_LEN), "{largest}");
}

/// A valid index prefix: robot name and fingerprint.
fn prefix(fp: &[u8; 32]) -> Vec<u8> {
    [varint(7), b"planar3".to_vec(), fp.to_vec()].concat()
}

#[test]
fn hostile_length_fields_behind_a_valid_checksum_allocate_nothing_large() {
    let fp = [3u8; 32];
    // claims in the index, first of all its strings and vectors
    let mut index_cases: Vec<(&str, Vec<u8>)> = vec![
        // a robot name of 1 GiB - 64 bytes: allocated in full before the tiered limit
        ("name of 1 GiB", varint((1 << 30) - 64)),
        ("name of 2^60 bytes", varint(1 << 60)),
        ("name of u64::MAX bytes", varint(u64::MAX)),
        ("2^60 entries", [prefix(&fp), varint(1 << 60)].concat()),
        (
            "u32::MAX entries",
            [prefix(&fp), varint(u32::MAX as u64)].concat(),
        ),
    ];
    // one entry record whose name claims 2^29 bytes
    let entry_name = [prefix(&fp), varint(1), varint(1 << 29)].concat();
    index_cases.push(("entry name of 512 MiB", entry_name));
    for (what, index) in index_cases {
        let bytes = frame(&fp, &index, &[]);
        let (r, largest) = load(&bytes);
        let e = r.expect_err(what);
        assert!(matches!(e, LibraryError::Decode { .. }), "{what}: {e}");
        assert!(e.to_string().starts_with("hostile.lib: "), "{e}");
        assert!(
            largest <= allowance(bytes.len()),
            "{what}: {largest} bytes allocated for {} input bytes",
            bytes.len()
        );
    }

    // claims in an entry payload: a one-entry library with an empty trajectory
    let lib = Library {
        robot_name: "planar3".into(),
        robot_fingerprint: fp,
        entries: vec![Entry {
            name: "e".into(),
            problem: OcpProblem {
                start: [0.0; 6],
                end: [0.0; 6],
                tf: 1.0,
                cost: CostKind::Effort,
                intervals: 1,
                time_weight: None,
            },
            problem_hash: [0; 32],
            status: EntryStatus::Solved,
            solve: SolveRecord {
                status: "converged".into(),
                sqp_iterations: 1,
                qp_iterations: 1,
                objective: 0.0,
                max_defect: 0.0,
                kkt_residual: 0.0,
            },
            trajectory: Some(Trajectory {
                t: vec![],
                x: vec![],
                xd: vec![],
                xdd: vec![],
                tau: vec![],
            }),
            intervals: vec![],
            optimality: Default::default(),
        }],
        constants: None,
        robot: None,
    };
    let good = to_bytes(&lib);
    assert!(from_bytes(&good, "good").is_ok());
    // The payload is the trajectory's Some tag (1), its five empty vectors and the empty
    // summaries (0 each), the last bytes of the file; make one vector claim a huge length
    // (reseal fixes the entry's length and checksum in the index).
    let tail = [1u8, 0, 0, 0, 0, 0, 0];
    assert!(good.ends_with(&tail[..]), "layout assumption");
    let body = good.len() - tail.len();
    for (what, at, claim) in [
        ("trajectory of 2^60 nodes", 1, 1u64 << 60),
        ("trajectory of u64::MAX nodes", 1, u64::MAX),
        ("2^40 positions", 2, 1 << 40),
        ("2^60 interval summaries", 6, 1 << 60),
    ] {
        let mut b = good[..body + at].to_vec();
        b.extend_from_slice(&varint(claim));
        b.extend_from_slice(&tail[at + 1..]);
        b.extend_from_slice(&[0u8; 16]);
        let bytes = reseal(&b);
        let (r, largest) = load(&bytes);
        let e = r.expect_err(what);
        assert!(
            matches!(e, LibraryError::EntryDecode { index: 0, .. }),
            "{what}: {e}"
        );
        assert!(
            largest <= allowance(bytes.len()),
            "{what}: {largest} bytes allocated for {} input bytes",
            bytes.len()
        );
    }
}

#[test]
fn every_byte_of_a_valid_file_mutated_with_the_checksums_fixed_is_handled() {
    // A coverage-less stand-in for the fuzzer that runs in CI: every byte after the header of
    // a small genuine library (index and entry payloads) set to a few values that matter to
    // bincode (varint markers, enum tags, zero and all-ones), the checksums and lengths
    // fixed up each time.
    let data = &corpus()
        .into_iter()
        .find(|(n, _)| n == "baked-solved-and-failed")
        .expect("seed in the corpus")
        .1;
    let mut outcomes = [0usize; 2];
    for i in HEADER_LEN..data.len() {
        for v in [0u8, 1, 2, 0x7f, 0xfb, 0xfc, 0xfd, 0xff] {
            if data[i] == v {
                continue;
            }
            let mut p = data.to_vec();
            p[i] = v;
            let bytes = reseal(&p);
            let (r, largest) = load(&bytes);
            assert!(largest <= allowance(bytes.len()), "byte {i} = {v}: {largest}");
            outcomes[usize::from(r.is_ok())] += 1;
        }
    }
    // most mutations hit floats and still decode; tags and lengths do not
    assert!(outcomes[0] > 0 && outcomes[1] > 0, "{outcomes:?}");
}

#[test]
fn the_tiers_never_refuse_a_genuine_library_with_long_strings() {
    // strings are the only claims against bincode's limit: a library that is nearly all
    // string still loads at its tier
    let lib = Library {
        robot_name: "r".repeat(70_000),
        robot_fingerprint: [1; 32],
        entries: vec![],
        constants: None,
        robot: None,
    };
    let bytes = to_bytes(&lib);
    assert!(bytes.len() > 1 << 16, "crosses the first tier");
    assert_eq!(format::from_bytes(&bytes, "long").unwrap(), lib);
}
