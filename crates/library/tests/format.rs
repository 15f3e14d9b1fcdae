//! The file format: round trip, and every kind of corruption rejected with its own error.
use library::format::{self, HEADER_LEN};
use library::*;
use std::path::PathBuf;

fn arm() -> robot::Planar3 {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/planar3.toml");
    robot::Planar3::from_spec(&robot::RobotSpec::from_file(&p).unwrap())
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
        problem: Problem {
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
    };
    Library {
        robot_name: arm.name.clone(),
        robot_fingerprint: robot_fingerprint(&arm),
        entries: vec![entry("a", true), entry("b", false)],
        constants: Some(RobotConstants {
            version: 1,
            scalars: vec![1.0, 2.0],
            table: vec![[0.5; 3]; 4],
        }),
    }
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

#[test]
fn any_flipped_payload_byte_fails_the_checksum() {
    let b = format::to_bytes(&sample_library());
    for i in (HEADER_LEN..b.len()).step_by(7) {
        let mut c = b.clone();
        c[i] ^= 0x40;
        assert!(
            matches!(format::from_bytes(&c, "f"), Err(LibraryError::Checksum { .. })),
            "byte {i}"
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
fn a_huge_length_field_does_not_allocate() {
    let mut b = format::to_bytes(&sample_library());
    b[44..52].copy_from_slice(&u64::MAX.to_le_bytes());
    assert!(matches!(
        format::from_bytes(&b, "f"),
        Err(LibraryError::Truncated { .. })
    ));
}

#[test]
fn a_library_of_another_robot_is_refused() {
    let lib = sample_library();
    let (_d, p) = tmp("x.lib");
    write(&p, &lib).unwrap();
    let mut other = arm();
    other.mass[2] = 0.6;
    let e = read_for_robot(&p, &robot_fingerprint(&other), "planar3").unwrap_err();
    assert!(matches!(e, LibraryError::ForeignRobot { .. }), "{e}");
    assert!(read_for_robot(&p, &robot_fingerprint(&arm()), "planar3").is_ok());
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
