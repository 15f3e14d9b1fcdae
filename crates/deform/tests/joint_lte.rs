//! Joint-space LTE (issue 12 §3): the deformed motion meets the boundary states exactly,
//! `sample` is consistent with its own derivatives, and the defaults keep the stored motion.

mod joint_fixture;
use collocation::JointState;
use deform::{DeformError, JointGoal, JointStored, joint_retarget};
use joint_fixture::*;

fn sample(d: &deform::JointDeformed<'_>, t: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = d.dof();
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    d.sample(t, &mut q, &mut qd, &mut qdd);
    (q, qd, qdd)
}

#[test]
fn meets_both_boundary_states_exactly() {
    let chain = panda();
    let stored = JointStored::from_entry(&panda_reach(&chain), &chain).unwrap();
    let start = JointState {
        q: vec![0.05, -0.8, 0.02, -2.3, 0.01, 1.6, 0.8],
        qd: vec![0.1, 0.0, -0.05, 0.0, 0.0, 0.2, 0.0],
    };
    let end = JointState {
        q: vec![1.1, -0.3, 0.05, -2.1, 0.02, 1.95, 0.7],
        qd: vec![1.0, 0.7, 0.1, 0.5, 0.0, -0.1, 0.3],
    };
    for t_h in [0.8, 0.6, 1.1] {
        let goal = JointGoal::to_end(end.clone())
            .with_start(start.clone())
            .with_motion_time(t_h);
        let d = joint_retarget(&stored, &goal).unwrap();
        assert_eq!(d.motion_time(), t_h);
        let (q0, v0, _) = sample(&d, 0.0);
        let (q1, v1, _) = sample(&d, t_h);
        for i in 0..7 {
            assert!(
                (q0[i] - start.q[i]).abs() < 1e-12,
                "t_h {t_h} joint {i}: q(0) {} vs {}",
                q0[i],
                start.q[i]
            );
            assert!((v0[i] - start.qd[i]).abs() < 1e-11, "qdot(0) joint {i}");
            assert!(
                (q1[i] - end.q[i]).abs() < 1e-12,
                "q(t_h) joint {i}: {} vs {}",
                q1[i],
                end.q[i]
            );
            assert!(
                (v1[i] - end.qd[i]).abs() < 1e-11,
                "qdot(t_h) joint {i}: {} vs {}",
                v1[i],
                end.qd[i]
            );
        }
    }
}

#[test]
fn sample_matches_finite_differences() {
    let chain = panda();
    let stored = JointStored::from_entry(&panda_reach(&chain), &chain).unwrap();
    let goal = shifted_goal(&[0.1, -0.05, 0.03, 0.05, 0.0, -0.1, 0.2]).with_motion_time(0.7);
    let d = joint_retarget(&stored, &goal).unwrap();
    let h = 1e-6;
    // interior points away from the scaled nodes (every 0.7/40 s), where the acceleration jumps
    for k in 0..37 {
        let t = 0.7 * (k as f64 + 0.37) / 40.0;
        let (q, qd, qdd) = sample(&d, t);
        let (qm, vm, _) = sample(&d, t - h);
        let (qp, vp, _) = sample(&d, t + h);
        for i in 0..7 {
            let fd_v = (qp[i] - qm[i]) / (2.0 * h);
            let fd_a = (vp[i] - vm[i]) / (2.0 * h);
            assert!(
                (fd_v - qd[i]).abs() < 1e-6 * (1.0 + qd[i].abs()),
                "t {t} joint {i}: qdot {} vs fd {fd_v}",
                qd[i]
            );
            assert!(
                (fd_a - qdd[i]).abs() < 1e-4 * (1.0 + qdd[i].abs()),
                "t {t} joint {i}: qddot {} vs fd {fd_a}",
                qdd[i]
            );
        }
        assert!(q.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn no_goal_keeps_the_stored_motion_and_scales_time() {
    let chain = panda();
    let entry = panda_reach(&chain);
    let stored = JointStored::from_entry(&entry, &chain).unwrap();
    let d = joint_retarget(&stored, &JointGoal::default()).unwrap();
    assert!(d.deviation().iter().all(|c| c.0.iter().all(|v| *v == 0.0)));
    let traj = entry.trajectory.as_ref().unwrap();
    for j in 0..traj.nodes() {
        let (q, qd, _) = sample(&d, traj.t[j]);
        for i in 0..7 {
            assert!((q[i] - traj.q_at(j)[i]).abs() < 1e-12 && (qd[i] - traj.qd_at(j)[i]).abs() < 1e-10);
        }
    }
    // t_h = 2 tf: q_d(t) = q_o(t / 2), velocities halved, accelerations quartered
    let d2 = joint_retarget(&stored, &JointGoal::default().with_motion_time(1.6)).unwrap();
    let n = 7;
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for k in 0..50 {
        let t = 1.6 * (k as f64 + 0.5) / 50.0;
        let (a, av, aa) = sample(&d2, t);
        stored.sample(t / 2.0, &mut q, &mut qd, &mut qdd);
        for i in 0..n {
            assert!((a[i] - q[i]).abs() < 1e-12);
            assert!((av[i] - 0.5 * qd[i]).abs() < 1e-12);
            assert!((aa[i] - 0.25 * qdd[i]).abs() < 1e-10);
        }
    }
}

#[test]
fn refuses_bad_goals_with_their_reason() {
    let chain = panda();
    let stored = JointStored::from_entry(&panda_reach(&chain), &chain).unwrap();
    let mut q = reach_end();
    q[3] = 0.5; // panda_joint4 must stay below -0.0698
    let e = joint_retarget(&stored, &JointGoal::to_end(JointState { q, qd: vec![0.0; 7] })).unwrap_err();
    assert!(
        matches!(e, DeformError::JointStateOutsideLimits { ref joint, quantity: "position", .. } if joint == "panda_joint4"),
        "{e}"
    );
    let mut qd = reach_end_velocity();
    qd[0] = 3.0;
    let e = joint_retarget(&stored, &JointGoal::to_end(JointState { q: reach_end(), qd })).unwrap_err();
    assert!(
        matches!(
            e,
            DeformError::JointStateOutsideLimits {
                quantity: "velocity",
                ..
            }
        ),
        "{e}"
    );
    let e = joint_retarget(
        &stored,
        &JointGoal::to_end(JointState {
            q: vec![0.0; 6],
            qd: vec![0.0; 7],
        }),
    )
    .unwrap_err();
    assert!(
        matches!(e, DeformError::JointStateSize { q: 6, dof: 7, .. }),
        "{e}"
    );
    let mut q = reach_end();
    q[2] = f64::NAN;
    let e = joint_retarget(&stored, &JointGoal::to_end(JointState { q, qd: vec![0.0; 7] })).unwrap_err();
    assert!(matches!(e, DeformError::JointStateNotFinite { .. }), "{e}");
    let e = joint_retarget(&stored, &JointGoal::default().with_motion_time(-1.0)).unwrap_err();
    assert!(matches!(e, DeformError::InvalidMotionTime(_)));
    // an entry of another arm
    let ur5 = robot::Chain::from_file(&root().join("robots/ur5.toml")).unwrap();
    assert!(matches!(
        JointStored::from_entry(&panda_reach(&chain), &ur5),
        Err(DeformError::BadTrajectory(_))
    ));
}
