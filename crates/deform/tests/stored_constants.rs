//! Constants stored in a library come back exactly, and malformed ones are refused.
use deform::WorkspaceConstants;

fn arm() -> robot::Planar3 {
    let p = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/planar3.toml");
    robot::Planar3::from_spec(&robot::RobotSpec::from_file(std::path::Path::new(p)).unwrap())
}

#[test]
fn stored_constants_round_trip_and_install_into_the_cache() {
    let arm = arm();
    let computed = WorkspaceConstants::compute(&arm, deform::constants::DEFAULT_TOLERANCE);
    let stored = computed.to_stored();
    let back = WorkspaceConstants::from_stored(&stored).expect("own format reads back");
    assert_eq!(back, computed);
    // install on a robot nobody computed yet: the cache then serves exactly these values
    let mut other = arm.clone();
    other.name = "planar3-installed".into();
    assert!(WorkspaceConstants::install(&other, &stored));
    assert_eq!(*WorkspaceConstants::cached(&other), computed);
}

#[test]
fn malformed_or_foreign_version_constants_are_refused() {
    let arm = arm();
    let good = WorkspaceConstants::cached(&arm).to_stored();
    let mut v = good.clone();
    v.version += 1;
    assert!(WorkspaceConstants::from_stored(&v).is_none());
    let mut nan = good.clone();
    nan.scalars[0] = f64::NAN;
    assert!(WorkspaceConstants::from_stored(&nan).is_none());
    let mut short = good.clone();
    short.table.pop();
    assert!(WorkspaceConstants::from_stored(&short).is_none());
    let mut zero = good;
    zero.table[3][1] = 0.0;
    assert!(WorkspaceConstants::from_stored(&zero).is_none());
    let mut other = arm.clone();
    other.name = "planar3-refused".into();
    assert!(!WorkspaceConstants::install(&other, &nan));
}
