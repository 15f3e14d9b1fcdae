//! Kinematics against independent truth: FK against IK both ways, on the elbow branch.
mod common;
use common::*;
use rand::Rng;
use robot::IkError;

#[test]
fn fk_of_ik_is_identity_on_random_reachable_poses() {
    let arm = planar3();
    let mut r = rng(1);
    let (l1, l2, l3) = (arm.length[0], arm.length[1], arm.length[2]);
    let mut worst = 0.0f64;
    for _ in 0..10_000 {
        // A reachable pose drawn in task space: wrist radius strictly inside the annulus.
        let rad = r.random_range((l1 - l2).abs() + 1e-6..l1 + l2 - 1e-6);
        let ang = r.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let phi = r.random_range(-6.0..6.0);
        let x = [
            rad * f64::cos(ang) + l3 * f64::cos(phi),
            rad * f64::sin(ang) + l3 * f64::sin(phi),
            phi,
        ];
        let q = arm
            .inverse_kinematics_branch(&x)
            .expect("reachable by construction");
        assert!(q[1] >= 0.0 && q[1] <= std::f64::consts::PI, "elbow branch");
        let x2 = arm.forward_kinematics(&q);
        for i in 0..3 {
            worst = worst.max((x2[i] - x[i]).abs());
        }
    }
    assert!(worst <= 1e-12, "max |FK(IK(x)) - x| = {worst:e}");
}

#[test]
fn ik_of_fk_recovers_the_branch_configuration() {
    let arm = planar3();
    let mut r = rng(2);
    let mut worst = 0.0f64;
    for _ in 0..10_000 {
        let q = random_q(&mut r, &arm);
        let q2 = arm
            .inverse_kinematics(&arm.forward_kinematics(&q))
            .expect("inside workspace");
        for i in 0..3 {
            worst = worst.max(wrap(q2[i] - q[i]).abs());
        }
    }
    assert!(worst <= 1e-10, "max |IK(FK(q)) - q| = {worst:e}");
}

#[test]
fn ik_distinguishes_unreachable_from_outside_workspace() {
    let arm = planar3();
    // Far beyond l1 + l2 + l3.
    assert!(matches!(
        arm.inverse_kinematics(&[2.0, 0.0, 0.0]),
        Err(IkError::Unreachable { .. })
    ));
    // Almost stretched out: reachable, but q2 < q2_min.
    let x = arm.forward_kinematics(&[0.3, 0.05, 0.1]);
    assert!(matches!(
        arm.inverse_kinematics(&x),
        Err(IkError::OutsideWorkspace { .. })
    ));
    assert!(arm.inverse_kinematics_branch(&x).is_ok());
}

#[test]
fn jacobian_matches_finite_differences_and_inverse_kinematics_of_velocity() {
    let arm = planar3();
    let mut r = rng(3);
    for _ in 0..200 {
        let q = random_q(&mut r, &arm);
        let qd = random_vec(&mut r, 2.0);
        let qdd = random_vec(&mut r, 5.0);
        let j = arm.jacobian(&q);
        let h = 1e-6;
        for k in 0..3 {
            let (mut qp, mut qm) = (q, q);
            qp[k] += h;
            qm[k] -= h;
            let (xp, xm) = (arm.forward_kinematics(&qp), arm.forward_kinematics(&qm));
            for i in 0..3 {
                let fd = (xp[i] - xm[i]) / (2.0 * h);
                assert!((fd - j[i][k]).abs() < 1e-8, "J[{i}][{k}]");
            }
        }
        // xddot = J qdd + Jdot qd against a second difference of FK along a path q + t qd + t^2/2 qdd.
        let path = |t: f64| std::array::from_fn::<f64, 3, _>(|i| q[i] + t * qd[i] + 0.5 * t * t * qdd[i]);
        let h = 1e-4;
        let (xp, x0, xm) = (
            arm.forward_kinematics(&path(h)),
            arm.forward_kinematics(&path(0.0)),
            arm.forward_kinematics(&path(-h)),
        );
        let jq = robot::mat_vec(&j, &qdd);
        let jd = arm.jdot_qdot(&q, &qd);
        for i in 0..3 {
            let fd = (xp[i] - 2.0 * x0[i] + xm[i]) / (h * h);
            assert!(
                (fd - (jq[i] + jd[i])).abs() < 1e-5,
                "xddot[{i}]: fd {fd} vs {}",
                jq[i] + jd[i]
            );
        }
        // (9) and (12) invert: xdot = J qd and xddot give back qd and qdd.
        let xd = robot::mat_vec(&j, &qd);
        let xdd: [f64; 3] = std::array::from_fn(|i| jq[i] + jd[i]);
        let qd2 = arm.inverse_velocity(&q, &xd);
        let qdd2 = arm.inverse_acceleration(&q, &qd, &xdd);
        for i in 0..3 {
            assert!((qd2[i] - qd[i]).abs() < 1e-9 && (qdd2[i] - qdd[i]).abs() < 1e-8);
        }
    }
}

#[test]
fn link_points_end_at_the_forward_kinematics_and_keep_the_link_lengths() {
    let arm = planar3();
    let mut r = rng(7);
    for _ in 0..1000 {
        let q = random_q(&mut r, &arm);
        let p = arm.link_points(&q);
        assert_eq!(p[0], [0.0, 0.0]);
        for i in 0..3 {
            let len = (p[i + 1][0] - p[i][0]).hypot(p[i + 1][1] - p[i][1]);
            assert!((len - arm.length[i]).abs() < 1e-14, "link {i}: {len}");
        }
        let x = arm.forward_kinematics(&q);
        assert!((p[3][0] - x[0]).abs() < 1e-14 && (p[3][1] - x[1]).abs() < 1e-14);
    }
}

#[test]
fn task_inverse_dynamics_inverts_the_task_acceleration() {
    // tau from (x, xdot, xddot), fed to the forward model of the OCP, gives xddot back
    let arm = planar3();
    let mut r = rng(8);
    for _ in 0..1000 {
        let q = random_q(&mut r, &arm);
        let x = arm.forward_kinematics(&q);
        let xd = random_vec(&mut r, 1.0);
        let xdd = random_vec(&mut r, 5.0);
        let (q2, tau) = arm.task_inverse_dynamics(&x, &xd, &xdd).expect("reachable");
        for i in 0..3 {
            assert!((wrap(q2[i] - q[i])).abs() < 1e-9, "q[{i}]");
        }
        let xdd2 = arm.task_acceleration(&x, &xd, &tau).unwrap();
        for i in 0..3 {
            assert!((xdd2[i] - xdd[i]).abs() < 1e-7 * (1.0 + xdd[i].abs()), "xdd[{i}]");
        }
    }
}
