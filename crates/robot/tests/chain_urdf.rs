//! Loading robot files: the shipped ones build the expected chains; every malformed file is
//! refused with one line naming the file, the element and the problem.

mod chain_util;

use chain_util::{load, robots_dir};
use robot::chain::{Chain, ChainError, JointKind};
use std::path::Path;

const ARM: &str = r#"<robot name="arm">
  <link name="base"/>
  <link name="a"><inertial><origin xyz="0.1 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="b"><inertial><origin xyz="0.1 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0.2 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="2"/></joint>
  <joint name="t" type="fixed"><parent link="b"/><child link="tip"/><origin xyz="0.2 0 0"/></joint>
</robot>"#;

const OVERLAY: &str = r#"name = "arm"
urdf = "arm.urdf"
base = "base"
tip = "tip"
gravity = [0.0, 0.0, -9.81]
friction_smoothing = 0.1
[gains]
kp = [100.0, 100.0]
kv = [20.0, 20.0]
"#;

/// Writes the URDF and overlay into a temporary folder and loads them.
fn try_load(urdf: &str, overlay: &str) -> (Result<Chain, ChainError>, tempfile::TempDir) {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(dir.path().join("arm.urdf"), urdf).unwrap();
    std::fs::write(dir.path().join("arm.toml"), overlay).unwrap();
    (Chain::from_file(&dir.path().join("arm.toml")), dir)
}

/// Asserts a refusal on one line that names `file`, and each of `words`.
fn refused(urdf: &str, overlay: &str, file: &str, words: &[&str]) {
    let (res, dir) = try_load(urdf, overlay);
    let msg = res.expect_err("must be refused").to_string();
    assert!(!msg.contains('\n'), "one line: {msg}");
    assert!(
        msg.starts_with(&dir.path().join(file).display().to_string()),
        "names {file}: {msg}"
    );
    for w in words {
        assert!(msg.contains(w), "`{w}` in: {msg}");
    }
}

#[test]
fn the_shipped_robots_load_with_their_joints_and_limits() {
    let panda = load("panda").model;
    assert_eq!(panda.nq(), 7, "fingers locked");
    assert!(panda.joints.iter().all(|j| j.kind == JointKind::Revolute));
    assert_eq!(panda.joints[3].q_min, -3.0718);
    assert_eq!(panda.joints[3].q_max, -0.0698);
    assert_eq!(panda.joints[0].tau_max, 87.0);
    assert_eq!(panda.joints[6].v_max, 2.61);
    assert_eq!(
        panda.joints[0].viscous, 0.10,
        "the overlay overrides the URDF's damping"
    );
    assert_eq!((panda.joints[3].armature, panda.joints[4].armature), (0.25, 0.10));
    assert_eq!(panda.joints[6].coulomb, 0.2);
    assert_eq!(panda.tip_link, "panda_hand");
    // The hand (0.73 kg) and both fingers (0.015 kg each) are merged into link 7's body.
    assert!((panda.joints[6].inertia.m - (0.735522 + 0.73 + 0.03)).abs() < 1e-12);
    let ur5 = load("ur5").model;
    assert_eq!(ur5.nq(), 6);
    assert_eq!(ur5.joints[3].tau_max, 28.0);
    assert_eq!(
        ur5.joints[0].coulomb, 0.5,
        "the overlay's, not the URDF's <dynamics friction>"
    );
    assert_eq!((ur5.joints[2].armature, ur5.joints[3].armature), (0.20, 0.05));
    assert_eq!(ur5.tip_link, "tool0");
}

#[test]
fn a_well_formed_file_loads() {
    let (res, _dir) = try_load(ARM, OVERLAY);
    let f = res.expect("loads");
    assert_eq!(f.model.nq(), 2);
    assert_eq!(f.model.joints[1].axis, [0.0, 1.0, 0.0]);
}

#[test]
fn malformed_files_are_refused_on_one_line() {
    let with = |from: &str, to: &str| OVERLAY.replace(from, to);
    refused(
        ARM,
        &format!("{OVERLAY}colour = 3\n"),
        "arm.toml",
        &["unknown field `colour`"],
    );
    refused(
        ARM,
        &with("tip = \"tip\"", "tip = \"nope\""),
        "arm.toml",
        &["key tip", "\"nope\"", "not in"],
    );
    refused(
        ARM,
        &with("base = \"base\"", "base = \"nope\""),
        "arm.toml",
        &["key base"],
    );
    refused(
        ARM,
        &with("base = \"base\"\ntip = \"tip\"", "base = \"b\"\ntip = \"a\""),
        "arm.toml",
        &["not below the base"],
    );
    refused(
        ARM,
        &with("kp = [100.0, 100.0]", "kp = [100.0]"),
        "arm.toml",
        &["gains.kp", "1 values", "2 joints"],
    );
    refused(
        ARM,
        &format!("{OVERLAY}[locked]\nj9 = 0.0\n"),
        "arm.toml",
        &["joint \"j9\"", "no such joint"],
    );
    refused(
        ARM,
        &format!("{OVERLAY}[locked]\nj2 = 3.0\n"),
        "arm.toml",
        &["locked.j2", "outside"],
    );
    refused(
        ARM,
        &format!("{OVERLAY}[joint.j1]\narmature = -1.0\n"),
        "arm.toml",
        &["joint \"j1\"", "armature"],
    );
    refused(
        ARM,
        &format!("{OVERLAY}[joint.j1]\nstiffness = 1.0\n"),
        "arm.toml",
        &["unknown field `stiffness`"],
    );
    refused(
        ARM,
        &with("friction_smoothing = 0.1", "friction_smoothing = 0.0"),
        "arm.toml",
        &["friction_smoothing"],
    );

    let loop_urdf = ARM.replace(
        "</robot>",
        r#"<joint name="back" type="fixed"><parent link="base"/><child link="b"/></joint></robot>"#,
    );
    refused(&loop_urdf, OVERLAY, "arm.urdf", &["link \"b\"", "closed loop"]);
    let missing = ARM.replace(r#"<child link="tip"/>"#, r#"<child link="tool"/>"#);
    refused(
        &missing,
        OVERLAY,
        "arm.urdf",
        &["joint \"t\"", "\"tool\"", "not defined"],
    );
    let non_psd = ARM.replacen(r#"ixx="0.01""#, r#"ixx="-0.01""#, 1);
    refused(
        &non_psd,
        OVERLAY,
        "arm.urdf",
        &["link \"a\"", "positive semidefinite"],
    );
    let negative_mass = ARM.replacen(r#"<mass value="1"/>"#, r#"<mass value="-1"/>"#, 1);
    refused(&negative_mass, OVERLAY, "arm.urdf", &["link \"a\"", "mass"]);
    let massless = ARM
        .replace(r#"<mass value="1"/>"#, r#"<mass value="0"/>"#)
        .replace(
            r#"ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01""#,
            r#"ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0""#,
        );
    refused(
        &massless,
        OVERLAY,
        "arm.urdf",
        &["joint \"j1\"", "not positive definite"],
    );
    let floating = ARM.replace(r#"name="j2" type="revolute""#, r#"name="j2" type="floating""#);
    refused(&floating, OVERLAY, "arm.urdf", &["joint \"j2\"", "not supported"]);
    let branch = ARM.replace("</robot>", r#"<link name="c"/><joint name="side" type="revolute"><parent link="a"/><child link="c"/><axis xyz="1 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint></robot>"#);
    refused(
        &branch,
        OVERLAY,
        "arm.urdf",
        &["joint \"side\"", "branches off", "[locked]"],
    );
    refused("<robot", OVERLAY, "arm.urdf", &["not a readable URDF"]);
}

#[test]
fn a_missing_file_is_named() {
    let err = Chain::from_file(Path::new("no/such.toml")).expect_err("refused");
    assert!(err.to_string().starts_with("no/such.toml: cannot read"), "{err}");
    let dir = robots_dir();
    assert!(
        dir.join("panda_description/LICENSE").exists()
            && dir.join("ur_description/LICENSE-example-robot-data").exists()
    );
}
