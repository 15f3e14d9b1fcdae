//! Inverse kinematics of the chain: FK -> IK round trips on random states of the Panda and the
//! UR5, refusal of unreachable and out-of-limit targets, and the tip twist -> joint velocity
//! round trip.

mod chain_util;

use chain_util::{model, rng};
use rand::Rng;
use robot::chain::{
    self, ChainIkError, Data, IkSettings, inverse_kinematics, joint_velocity, pose_error, pose_from_xyz_rpy,
    rotation_vector,
};
use std::f64::consts::PI;

fn random_q(r: &mut impl Rng, m: &chain::Model) -> Vec<f64> {
    m.joints
        .iter()
        .map(|j| r.random_range(j.q_min.max(-PI)..=j.q_max.min(PI)))
        .collect()
}

#[test]
fn fk_then_ik_returns_the_pose_within_the_limits() {
    let settings = IkSettings::default();
    for name in ["panda", "ur5"] {
        let m = model(name);
        let mut data = Data::<f64>::new(&m);
        let mut r = rng(17);
        let mut iterations_needed = 0;
        for trial in 0..100 {
            let q = random_q(&mut r, &m);
            chain::forward_kinematics(&m, &mut data, &q);
            let target = data.tip_pose;
            // seed: the state moved by up to 0.3 rad per joint
            let seed: Vec<f64> = q.iter().map(|v| v + r.random_range(-0.3..0.3)).collect();
            let sol = inverse_kinematics(&m, &mut data, &target, &seed, &settings)
                .unwrap_or_else(|e| panic!("{name} trial {trial}: {e}"));
            for (i, (v, jt)) in sol.iter().zip(&m.joints).enumerate() {
                assert!(
                    (jt.q_min..=jt.q_max).contains(v),
                    "{name} trial {trial}: joint {i} at {v} outside [{}, {}]",
                    jt.q_min,
                    jt.q_max
                );
            }
            chain::forward_kinematics(&m, &mut data, &sol);
            let e = pose_error(&target, &data.tip_pose);
            let (ep, eo) = (
                (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt(),
                (e[3] * e[3] + e[4] * e[4] + e[5] * e[5]).sqrt(),
            );
            assert!(
                ep <= 1e-10 && eo <= 1e-10,
                "{name} trial {trial}: errors {ep:e} m, {eo:e} rad"
            );
            iterations_needed += 1;
        }
        assert_eq!(iterations_needed, 100);
    }
}

#[test]
fn an_out_of_reach_target_is_refused() {
    for name in ["panda", "ur5"] {
        let m = model(name);
        let mut data = Data::<f64>::new(&m);
        let seed: Vec<f64> = m
            .joints
            .iter()
            .map(|j| 0.5 * (j.q_min.max(-PI) + j.q_max.min(PI)))
            .collect();
        let far = pose_from_xyz_rpy([3.0, 0.0, 0.5], [0.0, 0.0, 0.0]);
        match inverse_kinematics(&m, &mut data, &far, &seed, &IkSettings::default()) {
            Err(ChainIkError::NotConverged { position_error, .. }) => {
                assert!(
                    position_error > 1.0,
                    "{name}: a 3 m target is missed by {position_error}"
                )
            }
            other => panic!("{name}: a target 3 m away gave {other:?}"),
        }
    }
}

#[test]
fn a_target_that_needs_a_joint_beyond_its_limit_is_refused() {
    // Panda joint 4 must stay in [-3.07, -0.07]: the pose at joint 4 = +0.5 (bent the wrong
    // way), with the other joints at zero, cannot be reached inside the limits from nearby.
    let mut m = model("panda");
    let mut data = Data::<f64>::new(&m);
    let q_out = [0.0, 0.3, 0.0, 0.5, 0.0, 1.5, 0.0];
    chain::forward_kinematics(&m, &mut data, &q_out);
    let target = data.tip_pose;
    // the same arm without limits reaches it: the refusal is the limits'
    let limits: Vec<(f64, f64)> = m.joints.iter().map(|j| (j.q_min, j.q_max)).collect();
    for j in &mut m.joints {
        (j.q_min, j.q_max) = (-10.0, 10.0);
    }
    let seed = [0.0, 0.3, 0.0, 0.3, 0.0, 1.5, 0.0];
    assert!(inverse_kinematics(&m, &mut data, &target, &seed, &IkSettings::default()).is_ok());
    for (j, (lo, hi)) in m.joints.iter_mut().zip(limits) {
        (j.q_min, j.q_max) = (lo, hi);
    }
    let seed = [0.0, 0.3, 0.0, -0.1, 0.0, 1.5, 0.0];
    let r = inverse_kinematics(&m, &mut data, &target, &seed, &IkSettings::default());
    assert!(matches!(r, Err(ChainIkError::NotConverged { .. })), "{r:?}");
}

#[test]
fn bad_seeds_are_refused_with_a_reason() {
    let m = model("ur5");
    let mut data = Data::<f64>::new(&m);
    let target = pose_from_xyz_rpy([0.4, 0.1, 0.3], [0.0, PI, 0.0]);
    let r = inverse_kinematics(&m, &mut data, &target, &[0.0; 5], &IkSettings::default());
    assert!(
        matches!(r, Err(ChainIkError::WrongDof { found: 5, dof: 6, .. })),
        "{r:?}"
    );
    let r = inverse_kinematics(&m, &mut data, &target, &[f64::NAN; 6], &IkSettings::default());
    assert!(matches!(r, Err(ChainIkError::NonFinite("seed"))), "{r:?}");
}

#[test]
fn the_twist_of_a_joint_velocity_maps_back_to_it() {
    let settings = IkSettings::default();
    for name in ["panda", "ur5"] {
        let m = model(name);
        let mut data = Data::<f64>::new(&m);
        let mut r = rng(5);
        let mut checked = 0;
        for _ in 0..100 {
            let q = random_q(&mut r, &m);
            let qd: Vec<f64> = (0..m.nq()).map(|_| r.random_range(-1.0..1.0)).collect();
            chain::jacobian(&m, &mut data, &q);
            let twist: [f64; 6] = std::array::from_fn(|k| (0..m.nq()).map(|c| data.j[c][k] * qd[c]).sum());
            let back = match joint_velocity(&m, &mut data, &q, &twist, &settings) {
                Ok(v) => v,
                Err(ChainIkError::Singular { .. }) => continue,
                Err(e) => panic!("{name}: {e}"),
            };
            checked += 1;
            let again: [f64; 6] = std::array::from_fn(|k| (0..m.nq()).map(|c| data.j[c][k] * back[c]).sum());
            for k in 0..6 {
                assert!(
                    (again[k] - twist[k]).abs() <= 1e-9,
                    "{name}: J qdot misses the twist"
                );
            }
            let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if m.nq() == 6 {
                for (a, b) in back.iter().zip(&qd) {
                    assert!((a - b).abs() <= 1e-8 * (1.0 + b.abs()), "{name}: {a} vs {b}");
                }
            } else {
                // redundant: the minimum-norm joint velocity is no longer than the one given
                assert!(
                    norm(&back) <= norm(&qd) + 1e-12,
                    "{name}: not the minimum-norm qdot"
                );
            }
        }
        assert!(
            checked >= 90,
            "{name}: only {checked} of 100 random states were regular"
        );
    }
}

#[test]
fn a_singular_jacobian_is_refused_and_an_impossible_twist_too() {
    // UR5 with wrist 2 at 0: the wrist 1 and wrist 3 axes align
    let m = model("ur5");
    let mut data = Data::<f64>::new(&m);
    let q = [0.3, -1.2, 1.4, -1.0, 0.0, 0.4];
    let r = joint_velocity(
        &m,
        &mut data,
        &q,
        &[0.1, 0.0, 0.0, 0.0, 0.0, 0.0],
        &IkSettings::default(),
    );
    match r {
        Err(ChainIkError::Singular { sigma_min, threshold }) => assert!(sigma_min < threshold),
        other => panic!("wrist singularity gave {other:?}"),
    }
    // planar3 moves in a plane: a twist out of it is refused
    let m = model("planar3");
    let mut data = Data::<f64>::new(&m);
    let q = [0.3, 1.0, -0.6];
    chain::jacobian(&m, &mut data, &q);
    let normal: Vec<usize> = (0..6)
        .filter(|&k| (0..3).all(|c| data.j[c][k].abs() < 1e-12))
        .collect();
    assert!(
        !normal.is_empty(),
        "planar3's Jacobian has directions it cannot move in"
    );
    let mut twist = [0.0; 6];
    twist[normal[0]] = 0.5;
    let r = joint_velocity(&m, &mut data, &q, &twist, &IkSettings::default());
    assert!(matches!(r, Err(ChainIkError::TwistUnreachable { .. })), "{r:?}");
}

#[test]
fn the_rotation_vector_is_accurate_at_small_angles_and_near_pi() {
    for (axis, angle) in [
        ([0.0, 0.0, 1.0], 1e-12),
        ([0.6, 0.0, 0.8], 3e-9),
        ([0.0, 1.0, 0.0], 1.0),
        ([0.48, 0.6, 0.64], PI - 1e-9),
        ([1.0, 0.0, 0.0], PI),
    ] {
        let a = nalgebra::Unit::new_normalize(nalgebra::Vector3::from(axis));
        let r = nalgebra::Rotation3::from_axis_angle(&a, angle);
        let w = rotation_vector(r.matrix());
        let norm = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        assert!(
            (norm - angle).abs() <= 1e-15 + 1e-12 * angle,
            "angle {angle}: |w| = {norm}"
        );
        let dot: f64 = (0..3).map(|i| w[i] * a[i]).sum::<f64>() / norm;
        assert!(dot.abs() > 1.0 - 1e-9, "angle {angle}: axis {w:?} vs {axis:?}");
    }
}
