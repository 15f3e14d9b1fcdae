//! Joint-space bake specs: parsing, one-line errors naming the key, grid expansion, hashing,
//! and the dispatch on the robot file.

use bake::joint::{JointSpec, check_joint_structure, joint_problem_hash};
use bake::{AnySpec, BakeError};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn panda() -> String {
    root().join("robots/panda.toml").display().to_string()
}

const START: &str =
    "[0.0, -0.7853981633974483, 0.0, -2.356194490192345, 0.0, 1.5707963267948966, 0.7853981633974483]";
const END: &str = "[1.0, -0.35, 0.0, -2.2, 0.0, 1.9, 0.7853981633974483]";
const END_QD: &str = "[1.2, 0.6, 0.0, 0.6, 0.0, 0.0, 0.0]";

fn spec_text(body: &str) -> String {
    format!(
        "robot = {:?}\n[defaults]\ntf = 0.8\nstart_q = {START}\nend_q = {END}\nend_qd = {END_QD}\n{body}",
        panda()
    )
}

fn parse(text: &str) -> Result<JointSpec, BakeError> {
    JointSpec::from_toml(text, Path::new("/tmp/spec.toml"))
}

fn error(body: &str) -> String {
    match parse(&spec_text(body)) {
        Ok(_) => panic!("accepted:\n{body}"),
        Err(e) => {
            let m = e.to_string();
            assert!(!m.contains('\n'), "not one line: {m}");
            m
        }
    }
}

#[test]
fn the_reference_spec_parses_into_one_entry_of_seven_joints() {
    let spec = JointSpec::from_file(&root().join("configs/panda-reach.toml")).unwrap();
    assert_eq!(spec.chain.dof(), 7);
    assert_eq!(spec.entries.len(), 1);
    let e = &spec.entries[0];
    assert_eq!(e.name, "panda-reach");
    assert_eq!(e.problem.tf, 0.8);
    assert_eq!(e.problem.intervals, 40);
    assert_eq!(e.problem.start.qd, vec![0.0; 7], "start at rest by default");
    assert_eq!(e.problem.end.qd, vec![1.2, 0.6, 0.0, 0.6, 0.0, 0.0, 0.0]);
    assert!(e.target.is_none() && e.unresolved.is_none());
    assert_eq!(
        e.problem,
        collocation::JointProblem::panda_reach(),
        "the spec is docs' reference"
    );
    let ur5 = JointSpec::from_file(&root().join("configs/ur5-reach.toml")).unwrap();
    assert_eq!(ur5.entries[0].problem, collocation::JointProblem::ur5_reach());
}

#[test]
fn any_spec_tells_chain_specs_from_planar3_specs() {
    assert!(matches!(
        AnySpec::from_file(&root().join("configs/panda-reach.toml")).unwrap(),
        AnySpec::Joint(_)
    ));
    assert!(matches!(
        AnySpec::from_file(&root().join("configs/ur5-reach.toml")).unwrap(),
        AnySpec::Joint(_)
    ));
    assert!(matches!(
        AnySpec::from_file(&root().join("configs/paper.toml")).unwrap(),
        AnySpec::Task(_)
    ));
}

#[test]
fn errors_are_one_line_naming_the_key() {
    let cases: &[(&str, &str)] = &[
        ("[[problem]]\nname = \"a\"\nend_qq = [1.0]\n", "end_qq"),
        (
            "[[problem]]\nname = \"a\"\nstart_q = [0.0, 0.0]\n",
            "problem[0].start_q`: has 2 values, the robot 7 joints",
        ),
        (
            "[[problem]]\nname = \"a\"\nend_q = [3.5, -0.35, 0.0, -2.2, 0.0, 1.9, 0.78]\n",
            "problem[0].end_q`: joint 1 (panda_joint1) at 3.5 is outside its limits",
        ),
        (
            "[[problem]]\nname = \"a\"\nend_qd = [9.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n",
            "problem[0].end_qd`: joint 1 (panda_joint1) velocity 9 exceeds its limit 2.175",
        ),
        (
            "[[problem]]\nname = \"a\"\ntf = -1.0\n",
            "problem[0].tf`: motion time tf = -1 must be a finite number > 0",
        ),
        (
            "[[grid]]\nname = \"g\"\nend_velocity_scale = [-1.0]\n",
            "grid[0].end_velocity_scale`: -1 is negative",
        ),
        (
            "[[grid]]\nname = \"g\"\ntf = []\n",
            "grid[0].tf`: the list is empty",
        ),
        (
            "[[problem]]\nname = \"a\"\nintervals = 1\n",
            "problem[0].intervals`: intervals N = 1",
        ),
        (
            "[solver]\nmax_iter = 0\n[[problem]]\nname = \"a\"\n",
            "solver.max_iter",
        ),
        (
            "[[problem]]\nname = \"a\"\n[[problem]]\nname = \"a\"\n",
            "is already used on line",
        ),
        ("", "the spec defines no entry"),
    ];
    for (body, want) in cases {
        let m = error(body);
        assert!(m.contains(want), "{body:?}: {m}");
        assert!(m.starts_with("/tmp/spec.toml"), "{m}");
    }
}

#[test]
fn an_end_given_twice_in_one_table_is_refused() {
    let text = format!(
        "robot = {:?}\n[[problem]]\nname = \"a\"\ntf = 1.0\nstart_q = {START}\nend_q = {END}\nend_pose = [0.5, 0.0, 0.5, 3.14, 0.0, 0.0]\n",
        panda()
    );
    let m = parse(&text).unwrap_err().to_string();
    assert!(m.contains("the end is given twice"), "{m}");
    let text = format!(
        "robot = {:?}\n[[problem]]\nname = \"a\"\ntf = 1.0\nstart_q = {START}\nend_q = {END}\nend_twist = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n",
        panda()
    );
    let m = parse(&text).unwrap_err().to_string();
    assert!(
        m.contains("problem[0].end_twist`: a tip twist needs the end as a tip pose"),
        "{m}"
    );
    let text = format!(
        "robot = {:?}\n[[problem]]\nname = \"a\"\ntf = 1.0\nstart_q = {START}\n",
        panda()
    );
    let m = parse(&text).unwrap_err().to_string();
    assert!(m.contains("problem[0].end_q`: missing"), "{m}");
}

#[test]
fn a_missing_robot_file_names_the_robot_key() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.toml");
    std::fs::write(&p, "robot = \"nowhere.toml\"\n[[problem]]\nname = \"a\"\n").unwrap();
    // not a chain file, so the planar3 reader reports it, naming the key
    let m = AnySpec::from_file(&p).unwrap_err().to_string();
    assert!(m.contains("`robot`") && !m.contains('\n'), "{m}");
}

#[test]
fn a_grid_expands_in_order_with_the_centre_end_scaled() {
    let spec = parse(&spec_text(
        "[[grid]]\nname = \"g\"\ntf = [0.8, 1.0]\ncost = [\"effort-above-gravity\", \"effort\"]\nend_velocity_scale = [0.5, 1.0]\n",
    ))
    .unwrap();
    let names: Vec<&str> = spec.entries.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "g/tf=0.8/effort-above-gravity/vs=0.5",
            "g/tf=0.8/effort-above-gravity/vs=1",
            "g/tf=0.8/effort/vs=0.5",
            "g/tf=0.8/effort/vs=1",
            "g/tf=1/effort-above-gravity/vs=0.5",
            "g/tf=1/effort-above-gravity/vs=1",
            "g/tf=1/effort/vs=0.5",
            "g/tf=1/effort/vs=1",
        ]
    );
    let half = &spec.entries[0].problem;
    assert_eq!(half.end.qd, vec![0.6, 0.3, 0.0, 0.3, 0.0, 0.0, 0.0]);
    assert_eq!(half.end.q, spec.entries[1].problem.end.q);
    // no offset from a joint-space centre: no IK, the centre's joints exactly
    assert!(
        spec.entries
            .iter()
            .all(|e| e.target.is_none() && e.unresolved.is_none())
    );
    let mut hashes: Vec<[u8; 32]> = spec.entries.iter().map(|e| e.hash).collect();
    hashes.sort();
    hashes.dedup();
    assert_eq!(hashes.len(), 8, "every entry its own hash");
}

#[test]
fn the_hash_covers_the_robot_problem_target_and_settings_but_not_the_time_limit() {
    let mut spec = parse(&spec_text("[[problem]]\nname = \"a\"\n")).unwrap();
    let e = spec.entries[0].clone();
    let h0 = e.hash;
    assert_eq!(
        h0,
        joint_problem_hash(&e.problem, None, &spec.fingerprint, &spec.solver)
    );
    let mut p = e.problem.clone();
    p.end.qd[0] = f64::from_bits(p.end.qd[0].to_bits() + 1);
    assert_ne!(h0, joint_problem_hash(&p, None, &spec.fingerprint, &spec.solver));
    assert_ne!(h0, joint_problem_hash(&e.problem, None, &[0; 32], &spec.solver));
    let mut s = spec.solver.clone();
    s.max_time = Some(std::time::Duration::from_secs(3));
    spec.set_solver(s.clone());
    assert_eq!(spec.entries[0].hash, h0, "max_time is not part of the hash");
    s.max_iter += 1;
    spec.set_solver(s);
    assert_ne!(spec.entries[0].hash, h0, "max_iter is");
}

#[test]
fn check_structure_refuses_another_robot_joint_list_or_entry_list() {
    let spec = parse(&spec_text("[[problem]]\nname = \"a\"\n")).unwrap();
    let e = &spec.entries[0];
    let lib = library::JointLibrary {
        robot_name: "panda".into(),
        robot_fingerprint: spec.fingerprint,
        joint_names: spec.chain.joint_names(),
        entries: vec![library::JointEntry {
            name: e.name.clone(),
            problem: e.problem.clone(),
            problem_hash: e.hash,
            status: library::EntryStatus::Failed { reason: "x".into() },
            solve: library::SolveRecord {
                status: "x".into(),
                sqp_iterations: 0,
                qp_iterations: 0,
                objective: f64::NAN,
                max_defect: f64::NAN,
                kkt_residual: f64::NAN,
            },
            trajectory: None,
        }],
        robot: None,
    };
    assert_eq!(check_joint_structure(&lib, &spec), None);
    let mut other = lib.clone();
    other.robot_fingerprint = [1; 32];
    assert!(
        check_joint_structure(&other, &spec)
            .unwrap()
            .contains("other parameters")
    );
    let mut other = lib.clone();
    other.joint_names.pop();
    assert!(check_joint_structure(&other, &spec).unwrap().contains("joints"));
    let mut other = lib.clone();
    other.entries[0].problem_hash = [9; 32];
    assert!(check_joint_structure(&other, &spec).unwrap().contains("differs"));
    let mut other = lib;
    other.entries.clear();
    assert!(
        check_joint_structure(&other, &spec)
            .unwrap()
            .contains("0 entries")
    );
}
