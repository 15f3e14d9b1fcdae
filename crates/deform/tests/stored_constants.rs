//! Constants stored in a library come back exactly through the file, a session uses them,
//! and malformed or foreign-version ones are recomputed rather than trusted.
use deform::constants::{ANALYSIS_VERSION, DEFAULT_TOLERANCE, compute, is_current, stored_or_computed};
use library::{Library, LibraryFile, format};

fn arm() -> robot::Planar3 {
    let p = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/planar3.toml");
    robot::Planar3::from_spec(&robot::RobotSpec::from_file(std::path::Path::new(p)).unwrap())
}

fn library_with(arm: &robot::Planar3, constants: Option<deform::WorkspaceConstants>) -> Library {
    Library {
        robot_name: arm.name.clone(),
        robot_fingerprint: arm.fingerprint(),
        entries: Vec::new(),
        constants,
        robot: None,
    }
}

#[test]
fn stored_constants_round_trip_and_a_session_uses_them() {
    let arm = arm();
    let computed = compute(&arm, DEFAULT_TOLERANCE);
    assert_eq!(computed.version, ANALYSIS_VERSION);
    assert!(is_current(&computed));
    let bytes = format::to_bytes(&library_with(&arm, Some(computed.clone())));
    let back = format::from_bytes(&bytes, "mem")
        .unwrap()
        .constants
        .expect("stored");
    assert_eq!(back, computed);

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("k.lib");
    // stored values that no analysis would give: the session must take them, not recompute
    let mut marked = computed.clone();
    marked.s_max *= 2.0;
    library::write(&path, &library_with(&arm, Some(marked.clone()))).unwrap();
    let session = deform::Session::new(arm.clone(), LibraryFile::open(&path).unwrap());
    assert_eq!(**session.constants(), marked);
}

#[test]
fn malformed_or_foreign_version_constants_are_recomputed() {
    let arm = arm();
    let good = compute(&arm, DEFAULT_TOLERANCE);
    let mut foreign = good.clone();
    foreign.version += 1;
    foreign.s_max *= 2.0;
    assert!(!is_current(&foreign));
    assert_eq!(stored_or_computed(Some(&foreign), &arm), good);
    let mut zero = good.clone();
    zero.m_inv_table[3][1] = 0.0;
    assert!(!is_current(&zero));
    assert_eq!(stored_or_computed(Some(&zero), &arm), good);
    assert_eq!(stored_or_computed(None, &arm), good);
    // what the file cannot hold as bounds reads as absent
    let mut nan = good.clone();
    nan.c_bar = f64::NAN;
    let bytes = format::to_bytes(&library_with(&arm, Some(nan)));
    assert_eq!(format::from_bytes(&bytes, "mem").unwrap().constants, None);
    let mut short = good;
    short.m_inv_table.pop();
    let bytes = format::to_bytes(&library_with(&arm, Some(short)));
    assert_eq!(format::from_bytes(&bytes, "mem").unwrap().constants, None);
}
