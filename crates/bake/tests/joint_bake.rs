//! Joint-space bakes through the library API on planar3's URDF chain (small, N = 10): round
//! trip, check, resume by hash, IK failures as failed entries, and grid ends through the IK.

use bake::joint::{JointBake, JointSpec, check_joint_entries};
use bake::{BakeEnd, Cancel, NoProgress};
use library::EntryStatus;
use library::format::joint as jformat;
use robot::chain::Data;
use std::path::{Path, PathBuf};

fn planar3_chain() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots/planar3.toml")
        .display()
        .to_string()
        .replace('\\', "/")
}

fn spec(body: &str) -> JointSpec {
    let text = format!(
        "robot = {:?}\n[defaults]\nintervals = 10\ntf = 1.0\nstart_q = [0.3, 1.0, 0.5]\nend_q = [0.6, 1.3, 0.2]\nend_qd = [0.4, 0.2, -0.2]\n{body}",
        planar3_chain()
    );
    JointSpec::from_toml(&text, Path::new("/tmp/joint.toml")).unwrap()
}

fn out(dir: &tempfile::TempDir, name: &str) -> PathBuf {
    dir.path().join(name)
}

#[test]
fn a_bake_round_trips_and_its_check_finds_no_drift() {
    let s = spec("[[grid]]\nname = \"g\"\ntf = [0.9, 1.0]\n");
    let d = tempfile::tempdir().unwrap();
    let path = out(&d, "a.lib");
    let report = JointBake::new(&s, &path).jobs(2).run().unwrap();
    assert_eq!(report.outcomes.len(), 2);
    let lib = jformat::read(&path).unwrap();
    assert_eq!(lib, report.library);
    assert_eq!(lib.joint_names, ["q1", "q2", "q3"]);
    for e in &lib.entries {
        assert_eq!(e.status, EntryStatus::Solved, "{}", e.name);
        assert!(e.solve.objective.is_finite() && e.solve.objective > 0.0);
        assert!(e.solve.max_defect <= 1e-8, "{}", e.solve.max_defect);
    }
    let checks = check_joint_entries(&lib, &s, &[0, 1], 1, &Cancel::new(), &mut NoProgress)
        .unwrap()
        .unwrap();
    assert!(checks.iter().all(|c| c.drift.is_empty()), "{checks:?}");
    assert!(!bake::checkpoint::path_for(&path).exists(), "checkpoint removed");
}

#[test]
fn resume_reuses_what_the_output_holds() {
    let s = spec("[[grid]]\nname = \"g\"\ntf = [0.9, 1.0]\nend_velocity_scale = [0.5, 1.0]\n");
    let d = tempfile::tempdir().unwrap();
    let path = out(&d, "a.lib");
    JointBake::new(&s, &path)
        .shard(Some(bake::Shard { index: 1, count: 2 }))
        .run()
        .unwrap();
    let plan = JointBake::new(&s, &path).resume(true).plan().unwrap();
    assert_eq!((plan.reused(), plan.to_solve()), (2, 2));
    let BakeEnd::Done(report) = plan.run(&Cancel::new(), &mut NoProgress).unwrap() else {
        panic!("not stopped")
    };
    assert_eq!(report.reused, 2);
    assert_eq!(report.outcomes.len(), 2);
    let fresh = out(&d, "fresh.lib");
    JointBake::new(&s, &fresh).run().unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), std::fs::read(&fresh).unwrap());
}

#[test]
fn a_cancelled_bake_keeps_its_work_in_the_checkpoint_and_leaves_no_output() {
    let s = spec("[[grid]]\nname = \"g\"\ntf = [0.9, 1.0]\n");
    let d = tempfile::tempdir().unwrap();
    let path = out(&d, "a.lib");
    let cancel = Cancel::new();
    cancel.request();
    cancel.request();
    let end = JointBake::new(&s, &path)
        .jobs(1)
        .plan()
        .unwrap()
        .run(&cancel, &mut NoProgress)
        .unwrap();
    assert!(matches!(end, BakeEnd::Stopped(_)));
    assert!(!path.exists(), "the output is written only complete");
}

#[test]
fn an_unreachable_end_pose_is_a_failed_entry_with_its_reason() {
    // planar3's links sum to about 1 m: 5 m is out of reach
    let s = spec(
        "[[problem]]\nname = \"far\"\nend_pose = [5.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n[[problem]]\nname = \"near\"\n",
    );
    let far = &s.entries[0];
    let reason = far.unresolved.as_deref().expect("IK fails when the spec is read");
    assert!(
        reason.starts_with("IK failed for the end pose at (5.0000, 0.0000, 0.0000)"),
        "{reason}"
    );
    assert!(far.target.is_some());
    let d = tempfile::tempdir().unwrap();
    let report = JointBake::new(&s, out(&d, "a.lib")).jobs(1).run().unwrap();
    let lib = &report.library;
    match &lib.entries[0].status {
        EntryStatus::Failed { reason: r } => assert_eq!(r, reason),
        s => panic!("{s:?}"),
    }
    assert!(lib.entries[0].trajectory.is_none());
    assert_eq!(lib.entries[1].status, EntryStatus::Solved, "the batch goes on");
}

/// The tip pose (position, rotation) and twist of a joint state.
fn tip(s: &JointSpec, q: &[f64], qd: &[f64]) -> ([f64; 3], [[f64; 3]; 3], [f64; 6]) {
    let model = &s.chain.model;
    let mut data = Data::<f64>::new(model);
    robot::chain::forward_kinematics(model, &mut data, q);
    robot::chain::jacobian(model, &mut data, q);
    let twist = std::array::from_fn(|r| data.j.iter().zip(qd).map(|(c, v)| c[r] * v).sum());
    (data.tip_pose.translation, data.tip_pose.rotation, twist)
}

#[test]
fn grid_offsets_move_the_tip_and_keep_its_orientation_and_twist() {
    let s = spec("[[grid]]\nname = \"g\"\nend_dx = [0.0, 0.03]\nend_dy = [-0.02]\n");
    assert_eq!(s.entries.len(), 2);
    let centre = spec("[[problem]]\nname = \"c\"\n");
    let c = &centre.entries[0].problem.end;
    let (p0, r0, t0) = tip(&s, &c.q, &c.qd);
    for (e, dx) in s.entries.iter().zip([0.0, 0.03]) {
        assert!(e.unresolved.is_none(), "{:?}", e.unresolved);
        let end = &e.problem.end;
        let (p, r, t) = tip(&s, &end.q, &end.qd);
        assert!(
            (p[0] - (p0[0] + dx)).abs() < 1e-9 && (p[1] - (p0[1] - 0.02)).abs() < 1e-9,
            "{p:?}"
        );
        for i in 0..3 {
            for k in 0..3 {
                assert!((r[i][k] - r0[i][k]).abs() < 1e-9);
            }
        }
        for k in 0..6 {
            assert!((t[k] - t0[k]).abs() < 1e-9, "twist {t:?} vs {t0:?}");
        }
        for (j, (q, v)) in s.chain.model.joints.iter().zip(end.q.iter().zip(&end.qd)) {
            assert!(j.q_min <= *q && *q <= j.q_max && v.abs() <= j.v_max);
        }
    }
    // the names spell the offsets
    assert_eq!(s.entries[1].name, "g/tf=1/effort-above-gravity/dx=+0.03/dy=-0.02");
}
