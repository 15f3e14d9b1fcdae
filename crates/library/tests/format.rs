//! The file format: round trip, and every kind of corruption rejected with its own error.
use library::format::{self, HEADER_LEN};
use library::*;
use std::path::PathBuf;

fn arm() -> robot::Planar3 {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/planar3.toml");
    robot::Planar3::from_spec(&robot::RobotSpec::from_file(&p).unwrap())
}

/// An optimality record with every kind of start and verdict, so the round trip covers them.
fn sample_optimality() -> Optimality {
    let start = |start, solved, objective, so| StartRecord {
        start,
        solved,
        objective,
        sqp_iterations: 17,
        second_order: so,
    };
    Optimality {
        second_order: SecondOrder::LocalMinimum,
        starts: vec![
            start(Start::Spec, true, 3.5, SecondOrder::LocalMinimum),
            start(
                Start::Neighbour {
                    axis: GridAxis::Tf,
                    step: -1,
                },
                false,
                3.75,
                SecondOrder::Saddle,
            ),
            start(
                Start::Neighbour {
                    axis: GridAxis::Vs,
                    step: 1,
                },
                true,
                3.25,
                SecondOrder::Inconclusive,
            ),
            start(
                Start::Diagonal {
                    axes: [GridAxis::Tf, GridAxis::Dy],
                    steps: [1, -1],
                },
                true,
                3.3,
                SecondOrder::LocalMinimum,
            ),
            start(
                Start::Refined {
                    axis: GridAxis::Dx,
                    step: -1,
                },
                true,
                3.4,
                SecondOrder::LocalMinimum,
            ),
        ],
        winner: Some(2),
    }
}

fn sample_library() -> Library {
    let arm = arm();
    let traj = Trajectory {
        t: vec![0.0, 0.5, 1.0],
        x: vec![[0.0, 0.3, 0.7]; 3],
        xd: vec![[0.1, -0.2, 0.3]; 3],
        xdd: vec![[1.0, 2.0, 3.0]; 3],
        tau: vec![[4.0, 5.0, 0.5]; 3],
    };
    let summary = IntervalSummary {
        xd_sup: [1.0; 3],
        xdd_sup: [2.0; 3],
        q_lo: [-1.0; 3],
        q_hi: [1.0; 3],
    };
    let entry = |name: &str, ok: bool| Entry {
        name: name.into(),
        problem: OcpProblem {
            start: [0.0, 0.3, 0.785, 0.0, 0.0, 0.0],
            end: [-0.18, 0.46, 0.785, -0.4, 0.4, 0.08],
            tf: 1.0,
            cost: CostKind::EffortAboveGravity,
            intervals: 2,
            time_weight: None,
        },
        problem_hash: [7; 32],
        status: if ok {
            EntryStatus::Solved
        } else {
            EntryStatus::Failed {
                reason: "max iterations".into(),
            }
        },
        solve: SolveRecord {
            status: "converged".into(),
            sqp_iterations: 12,
            qp_iterations: 140,
            objective: 3.25,
            max_defect: 1e-10,
            kkt_residual: 1e-8,
        },
        trajectory: ok.then(|| traj.clone()),
        intervals: if ok { vec![summary.clone(); 2] } else { vec![] },
        optimality: if ok {
            sample_optimality()
        } else {
            Optimality::default()
        },
    };
    Library {
        robot_name: arm.name.clone(),
        robot_fingerprint: arm.fingerprint(),
        entries: vec![entry("a", true), entry("b", false)],
        constants: Some(sample_constants()),
        robot: None,
    }
}

/// Constants with a distinct value in every field, so that a field swapped by the file
/// layout shows.
fn sample_constants() -> WorkspaceConstants {
    let mut k = 0.0;
    let mut next = || {
        k += 1.0;
        k
    };
    let mut row = || [next(), next(), next()];
    WorkspaceConstants {
        version: 1,
        s_max: 0.5,
        jdot_rate: 0.75,
        m_bar: 1.5,
        m_bar_row: row(),
        m_inv_bar: 2.5,
        m_inv_row: row(),
        c_bar: 3.5,
        c_bar_row: row(),
        g_bar: 4.5,
        g_bar_row: row(),
        v_b: 5.5,
        k_b: 6.5,
        sampled: SampledConstants {
            s_max: 7.5,
            m_bar_row: row(),
            m_inv_row: row(),
            c_bar_row: row(),
        },
        box_evaluations: 1234,
        m_inv_table: (0..M_INV_CELLS * M_INV_CELLS)
            .map(|i| [1.0 + i as f64; 3])
            .collect(),
    }
}

#[test]
fn constants_that_cannot_be_bounds_read_as_absent() {
    let (_d, p) = tmp("k.lib");
    let mut lib = sample_library();
    lib.constants.as_mut().unwrap().m_inv_row[1] = f64::NAN;
    write(&p, &lib).unwrap();
    assert_eq!(LibraryFile::open(&p).unwrap().constants(), None);
    lib.constants.as_mut().unwrap().m_inv_row[1] = 1.0;
    lib.constants.as_mut().unwrap().m_inv_table.pop();
    write(&p, &lib).unwrap();
    assert_eq!(
        read(&p).unwrap().constants,
        None,
        "an incomplete table is another layout"
    );
}

fn tmp(name: &str) -> (tempfile::TempDir, PathBuf) {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join(name);
    (d, p)
}

#[test]
fn round_trip_through_a_file_is_exact() {
    let lib = sample_library();
    let (_d, p) = tmp("x.lib");
    write(&p, &lib).unwrap();
    let back = read(&p).unwrap();
    assert_eq!(back, lib);
    // the write left no temporary behind
    let names: Vec<_> = std::fs::read_dir(p.parent().unwrap())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn bytes_are_deterministic() {
    assert_eq!(
        format::to_bytes(&sample_library()),
        format::to_bytes(&sample_library())
    );
}

#[test]
fn wrong_magic_is_refused() {
    let mut b = format::to_bytes(&sample_library());
    b[0] = b'X';
    assert!(matches!(
        format::from_bytes(&b, "f"),
        Err(LibraryError::BadMagic { .. })
    ));
    assert!(matches!(
        format::from_bytes(b"{\"json\": 1}", "f"),
        Err(LibraryError::BadMagic { .. })
    ));
    assert!(matches!(
        format::from_bytes(b"", "f"),
        Err(LibraryError::BadMagic { .. })
    ));
}

#[test]
fn newer_version_is_refused() {
    let mut b = format::to_bytes(&sample_library());
    b[8..12].copy_from_slice(&(format::FORMAT_VERSION + 1).to_le_bytes());
    let e = format::from_bytes(&b, "lib.bin").unwrap_err();
    assert!(matches!(e, LibraryError::NewerVersion { found, .. } if found == format::FORMAT_VERSION + 1));
    assert!(e.to_string().starts_with("lib.bin: "));
}

#[test]
fn every_truncation_is_refused() {
    let b = format::to_bytes(&sample_library());
    for n in 1..b.len() {
        let e = format::from_bytes(&b[..n], "f").unwrap_err();
        assert!(matches!(e, LibraryError::Truncated { .. }), "cut at {n}: {e}");
    }
}

/// Where entry payloads start in `bytes`: after the header and the index.
fn payload_start(bytes: &[u8]) -> usize {
    HEADER_LEN + u64::from_le_bytes(bytes[44..52].try_into().unwrap()) as usize
}

#[test]
fn any_flipped_index_byte_fails_the_index_checksum() {
    let b = format::to_bytes(&sample_library());
    for i in HEADER_LEN..payload_start(&b) {
        let mut c = b.clone();
        c[i] ^= 0x40;
        assert!(
            matches!(format::from_bytes(&c, "f"), Err(LibraryError::Checksum { .. })),
            "byte {i}"
        );
    }
}

#[test]
fn any_flipped_payload_byte_fails_that_entry_s_checksum() {
    // entry "a" is solved and has a payload; "b" failed and its payload is two bytes
    let b = format::to_bytes(&sample_library());
    let start = payload_start(&b);
    for i in start..b.len() {
        let mut c = b.clone();
        c[i] ^= 0x40;
        let e = format::from_bytes(&c, "f").unwrap_err();
        let which = if i < b.len() - 2 { 0 } else { 1 };
        assert!(
            matches!(&e, LibraryError::EntryChecksum { index, .. } if *index == which),
            "byte {i}: {e}"
        );
        let name = ["a", "b"][which];
        assert_eq!(
            e.to_string(),
            format!(
                "f: entry {which} `{name}` is corrupt (checksum mismatch); re-bake the library or restore it from a copy"
            )
        );
    }
}

#[test]
fn trailing_bytes_are_refused() {
    let mut b = format::to_bytes(&sample_library());
    b.push(0);
    assert!(matches!(
        format::from_bytes(&b, "f"),
        Err(LibraryError::Trailing { .. })
    ));
}

#[test]
fn a_huge_index_length_field_does_not_allocate() {
    for claim in [u64::MAX, 1 << 40, format::MAX_PAYLOAD as u64 + 1] {
        let mut b = format::to_bytes(&sample_library());
        b[44..52].copy_from_slice(&claim.to_le_bytes());
        assert!(matches!(
            format::from_bytes(&b, "f"),
            Err(LibraryError::Truncated { .. })
        ));
        // and through a file, before the index is read
        let (_d, p) = tmp("x.lib");
        std::fs::write(&p, &b).unwrap();
        assert!(matches!(
            LibraryFile::open(&p),
            Err(LibraryError::Truncated { .. })
        ));
    }
}

#[test]
fn a_truncated_index_is_refused_by_both_readers() {
    let b = format::to_bytes(&sample_library());
    let (_d, p) = tmp("x.lib");
    for n in [HEADER_LEN, HEADER_LEN + 1, payload_start(&b) - 1] {
        std::fs::write(&p, &b[..n]).unwrap();
        let expected = payload_start(&b) as u64;
        for e in [
            format::from_bytes(&b[..n], "f").unwrap_err(),
            LibraryFile::open(&p).unwrap_err(),
        ] {
            assert!(
                matches!(e, LibraryError::Truncated { expected: x, found, .. } if x == expected && found == n as u64),
                "cut at {n}: {e}"
            );
        }
    }
}

#[test]
fn a_version_1_file_is_refused_with_the_fix() {
    let mut b = format::to_bytes(&sample_library());
    b[8..12].copy_from_slice(&1u32.to_le_bytes());
    let e = format::from_bytes(&b, "old.lib").unwrap_err();
    assert!(matches!(e, LibraryError::OldVersion { found: 1, .. }), "{e}");
    assert_eq!(
        e.to_string(),
        "old.lib: library format version 1 is no longer read (this build reads versions 2 to 4); re-bake it with `ocp-bake`"
    );
    let (_d, p) = tmp("old.lib");
    std::fs::write(&p, &b).unwrap();
    assert!(matches!(
        LibraryFile::open(&p),
        Err(LibraryError::OldVersion { found: 1, .. })
    ));
}

#[test]
fn an_open_file_reads_each_entry_on_its_own() {
    let lib = sample_library();
    let (_d, p) = tmp("x.lib");
    write(&p, &lib).unwrap();
    let f = LibraryFile::open(&p).unwrap();
    assert_eq!(f.len(), 2);
    assert_eq!(f.robot_name(), lib.robot_name);
    assert_eq!(f.robot_fingerprint(), &lib.robot_fingerprint);
    assert_eq!(f.constants(), lib.constants.as_ref());
    let outlines: Vec<EntryOutline> = f.outlines().cloned().collect();
    let expected: Vec<EntryOutline> = lib.entries.iter().map(EntryOutline::of).collect();
    assert_eq!(outlines, expected);
    assert!(f.outline(0).unwrap().is_solved() && !f.outline(1).unwrap().is_solved());
    // in any order, more than once
    for i in [1, 0, 1] {
        assert_eq!(f.entry(i).unwrap(), lib.entries[i]);
    }
    assert!(matches!(
        f.entry(2),
        Err(LibraryError::NoEntry {
            index: 2,
            count: 2,
            ..
        })
    ));
    assert_eq!(f.entries().unwrap(), lib.entries);
    assert_eq!(f.into_library().unwrap(), lib);
}

#[test]
fn a_corrupt_entry_is_found_only_when_that_entry_is_read() {
    let lib = sample_library();
    let (_d, p) = tmp("x.lib");
    write(&p, &lib).unwrap();
    let mut b = std::fs::read(&p).unwrap();
    // a byte inside entry 0's trajectory
    let (first, len) = LibraryFile::open(&p).unwrap().payload_range(0).unwrap();
    assert_eq!(first as usize, payload_start(&b));
    assert!(len > 10);
    let i = payload_start(&b) + 10;
    b[i] ^= 0x01;
    std::fs::write(&p, &b).unwrap();
    // the header and index are fine, and so is entry 1
    let f = LibraryFile::open(&p).unwrap();
    assert_eq!(f.entry(1).unwrap(), lib.entries[1]);
    let e = f.entry(0).unwrap_err();
    assert!(matches!(e, LibraryError::EntryChecksum { index: 0, .. }), "{e}");
    assert!(e.to_string().contains("entry 0 `a` is corrupt"), "{e}");
    // every full read reports it
    assert!(matches!(
        f.entries(),
        Err(LibraryError::EntryChecksum { index: 0, .. })
    ));
    assert!(matches!(
        read(&p),
        Err(LibraryError::EntryChecksum { index: 0, .. })
    ));
    assert!(matches!(
        read_for_robot(&p, &lib.robot_fingerprint, "planar3"),
        Err(LibraryError::EntryChecksum { index: 0, .. })
    ));
}

#[test]
fn an_open_file_refuses_another_robot_from_the_index() {
    let lib = sample_library();
    let (_d, p) = tmp("x.lib");
    write(&p, &lib).unwrap();
    let e = LibraryFile::open_for_robot(&p, &[9; 32], "other").unwrap_err();
    assert!(matches!(e, LibraryError::ForeignRobot { .. }), "{e}");
    assert!(LibraryFile::open_for_robot(&p, &lib.robot_fingerprint, "planar3").is_ok());
}

#[test]
fn an_open_file_reports_trailing_bytes_and_a_missing_tail() {
    let b = format::to_bytes(&sample_library());
    let (_d, p) = tmp("x.lib");
    let mut long = b.clone();
    long.extend_from_slice(b"xyz");
    std::fs::write(&p, &long).unwrap();
    assert!(matches!(
        LibraryFile::open(&p),
        Err(LibraryError::Trailing { extra: 3, .. })
    ));
    std::fs::write(&p, &b[..b.len() - 1]).unwrap();
    assert!(matches!(
        LibraryFile::open(&p),
        Err(LibraryError::Truncated { .. })
    ));
    // a folder is not readable as a library
    let e = LibraryFile::open(p.parent().unwrap()).unwrap_err();
    assert!(matches!(e, LibraryError::Read { .. }), "{e}");
}

#[test]
fn a_library_of_another_robot_is_refused() {
    let lib = sample_library();
    let (_d, p) = tmp("x.lib");
    write(&p, &lib).unwrap();
    let mut other = arm();
    other.mass[2] = 0.6;
    let e = read_for_robot(&p, &other.fingerprint(), "planar3").unwrap_err();
    assert!(matches!(e, LibraryError::ForeignRobot { .. }), "{e}");
    assert!(read_for_robot(&p, &arm().fingerprint(), "planar3").is_ok());
}

#[test]
fn a_failed_write_keeps_the_old_library_and_leaves_no_partial_file() {
    let lib = sample_library();
    let (d, p) = tmp("x.lib");
    write(&p, &lib).unwrap();
    // writing into a folder that does not exist fails cleanly
    let bad = d.path().join("no/such/dir/y.lib");
    assert!(matches!(write(&bad, &lib), Err(LibraryError::Write { .. })));
    assert_eq!(read(&p).unwrap(), lib);
    let n = std::fs::read_dir(d.path()).unwrap().count();
    assert_eq!(n, 1);
}

#[test]
fn a_missing_file_names_the_path() {
    let e = read(std::path::Path::new("/nonexistent/p.lib")).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/p.lib"));
}

/// The shipped libraries read into the typed constants and write back to the same bytes in
/// their own format version: the typed [`WorkspaceConstants`] keep the index layout of format
/// version 2 exactly, and a version-3 library (no robot) is still read as it was written.
#[test]
fn shipped_libraries_re_encode_byte_identical() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../trajectories");
    for name in ["paper.lib", "planar3.lib"] {
        let path = dir.join(name);
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let lib = format::from_bytes(&bytes, name).unwrap();
        let k = lib
            .constants
            .as_ref()
            .expect("the shipped libraries store their constants");
        assert!(k.is_well_formed() && k.m_inv_table.len() == M_INV_CELLS * M_INV_CELLS);
        let version = format::file_version(&bytes).unwrap();
        assert!(
            format::to_bytes_as(&lib, version) == bytes,
            "{name} re-encodes to other bytes"
        );
        // written in the current format, it reads back to the same library (and the robot)
        let mut with_robot = lib.clone();
        with_robot.robot = Some(library::RobotFile::Planar3 {
            file: "configs/planar3.toml".into(),
            toml: "name = \"x\"".into(),
        });
        let now = format::to_bytes(&with_robot);
        assert_eq!(format::file_version(&now), Some(format::FORMAT_VERSION));
        assert_eq!(format::from_bytes(&now, name).unwrap(), with_robot);
    }
}
