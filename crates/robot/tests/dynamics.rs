//! Dynamics against independent truth: symmetry and definiteness of M, the skew-symmetry of
//! Mdot - 2C, energy balance under RK4, and an independent recursive Newton-Euler pass.
mod common;
use common::*;
use nalgebra::Matrix3;
use robot::{Planar3, Vec3};

fn m3(a: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| a[i][j])
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_over_the_workspace() {
    let arm = planar3();
    let mut r = rng(10);
    let mut min_eig = f64::INFINITY;
    for _ in 0..5_000 {
        let q = random_q(&mut r, &arm);
        let m = m3(&arm.mass_matrix(&q));
        assert!((m - m.transpose()).amax() < 1e-15, "M symmetric");
        let e = m.symmetric_eigen().eigenvalues.min();
        min_eig = min_eig.min(e);
    }
    // The armature alone puts the smallest eigenvalue at or above min(armature) = 0.01.
    assert!(min_eig >= 0.01, "smallest eigenvalue of M = {min_eig}");
}

#[test]
fn mdot_minus_two_c_is_skew_symmetric() {
    let arm = planar3();
    let mut r = rng(11);
    for _ in 0..1_000 {
        let q = random_q(&mut r, &arm);
        let qd = random_vec(&mut r, 3.0);
        let h = 1e-6;
        let qp: Vec3<f64> = std::array::from_fn(|i| q[i] + h * qd[i]);
        let qm: Vec3<f64> = std::array::from_fn(|i| q[i] - h * qd[i]);
        let mdot = (m3(&arm.mass_matrix(&qp)) - m3(&arm.mass_matrix(&qm))) / (2.0 * h);
        let n = mdot - 2.0 * m3(&arm.coriolis_matrix(&q, &qd));
        assert!(
            (n + n.transpose()).amax() < 1e-8,
            "N + N^T = {}",
            (n + n.transpose()).amax()
        );
        // and the analytic partials agree with the finite difference
        let dm = arm.mass_matrix_partials(&q);
        let mdot_exact: Matrix3<f64> = (0..3).map(|k| m3(&dm[k]) * qd[k]).sum();
        assert!((mdot_exact - mdot).amax() < 1e-8);
    }
}

/// Kinetic + potential energy.
fn energy(arm: &Planar3, s: &[f64; 6]) -> f64 {
    let q = [s[0], s[1], s[2]];
    let qd = [s[3], s[4], s[5]];
    arm.kinetic_energy(&q, &qd) + arm.potential_energy(&q)
}

/// RK4 of the free arm (tau = 0), with the friction work integrated alongside as a 7th state.
fn rk4_free(arm: &Planar3, s0: [f64; 6], dt: f64, steps: usize) -> ([f64; 6], f64) {
    let f = |s: &[f64; 7]| -> [f64; 7] {
        let q = [s[0], s[1], s[2]];
        let qd = [s[3], s[4], s[5]];
        let qdd = arm.forward_dynamics(&q, &qd, &[0.0; 3]);
        let fr = arm.friction_torque(&qd);
        let power = -(qd[0] * fr[0] + qd[1] * fr[1] + qd[2] * fr[2]);
        [qd[0], qd[1], qd[2], qdd[0], qdd[1], qdd[2], power]
    };
    let mut s = [s0[0], s0[1], s0[2], s0[3], s0[4], s0[5], 0.0];
    let add = |a: &[f64; 7], b: &[f64; 7], c: f64| -> [f64; 7] { std::array::from_fn(|i| a[i] + c * b[i]) };
    for _ in 0..steps {
        let k1 = f(&s);
        let k2 = f(&add(&s, &k1, dt / 2.0));
        let k3 = f(&add(&s, &k2, dt / 2.0));
        let k4 = f(&add(&s, &k3, dt));
        s = std::array::from_fn(|i| s[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    ([s[0], s[1], s[2], s[3], s[4], s[5]], s[6])
}

#[test]
fn frictionless_free_motion_conserves_energy() {
    let mut arm = planar3();
    arm.viscous = [0.0; 3];
    arm.coulomb = [0.0; 3];
    let s0 = [0.3, 1.0, -0.5, 1.0, -2.0, 3.0];
    let e0 = energy(&arm, &s0);
    let (s1, _) = rk4_free(&arm, s0, 2.5e-4, 8_000);
    let e1 = energy(&arm, &s1);
    // the arm has moved a lot (no trivial equilibrium), yet the energy is kept
    assert!((s1[0] - s0[0]).abs() > 0.1);
    let scale = arm
        .kinetic_energy(&[s0[0], s0[1], s0[2]], &[s0[3], s0[4], s0[5]])
        .max(1.0);
    assert!(
        (e1 - e0).abs() / scale < 1e-8,
        "energy drift {:e}",
        (e1 - e0).abs() / scale
    );
}

#[test]
fn with_friction_energy_falls_by_the_friction_work() {
    let arm = planar3();
    let s0 = [0.3, 1.0, -0.5, 1.0, -2.0, 3.0];
    let e0 = energy(&arm, &s0);
    let (s1, work) = rk4_free(&arm, s0, 2.5e-4, 8_000);
    let e1 = energy(&arm, &s1);
    assert!(work < -0.1, "friction dissipates: {work}");
    assert!(
        ((e1 - e0) - work).abs() / work.abs() < 1e-8,
        "dE = {} vs -int qd.F = {}",
        e1 - e0,
        work
    );
}

/// An independent recursive Newton-Euler pass for the planar chain (armature as rotor
/// inertia on each joint, friction added at the joint).
fn rnea(arm: &Planar3, q: &Vec3<f64>, qd: &Vec3<f64>, qdd: &Vec3<f64>) -> Vec3<f64> {
    let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
    let mut th = 0.0;
    let (mut w, mut al) = (0.0, 0.0);
    let mut a_joint = [0.0, arm.gravity]; // base accelerates up by g: gravity for free
    let mut e = [[0.0; 2]; 3];
    let mut a_com = [[0.0; 2]; 3];
    let mut alpha = [0.0; 3];
    for i in 0..3 {
        th += q[i];
        w += qd[i];
        al += qdd[i];
        e[i] = [th.cos(), th.sin()];
        let n = [-th.sin(), th.cos()];
        let rel = |r: f64| {
            [
                r * (al * n[0] - w * w * e[i][0]),
                r * (al * n[1] - w * w * e[i][1]),
            ]
        };
        let ac = rel(arm.com[i]);
        a_com[i] = [a_joint[0] + ac[0], a_joint[1] + ac[1]];
        let aj = rel(arm.length[i]);
        a_joint = [a_joint[0] + aj[0], a_joint[1] + aj[1]];
        alpha[i] = al;
    }
    let mut f_next = [0.0; 2];
    let mut n_next = 0.0;
    let mut tau = [0.0; 3];
    let fr = arm.friction_torque(qd);
    for i in (0..3).rev() {
        let fm = [arm.mass[i] * a_com[i][0], arm.mass[i] * a_com[i][1]];
        let r_c = [arm.com[i] * e[i][0], arm.com[i] * e[i][1]];
        let r_l = [arm.length[i] * e[i][0], arm.length[i] * e[i][1]];
        let n = n_next + arm.inertia[i] * alpha[i] + cross(r_c, fm) + cross(r_l, f_next);
        f_next = [fm[0] + f_next[0], fm[1] + f_next[1]];
        n_next = n;
        tau[i] = n + arm.armature[i] * qdd[i] + fr[i];
    }
    tau
}

#[test]
fn closed_form_matches_recursive_newton_euler() {
    let arm = planar3();
    let mut r = rng(12);
    let mut worst = 0.0f64;
    for _ in 0..10_000 {
        let q = random_q(&mut r, &arm);
        let qd = random_vec(&mut r, 4.0);
        let qdd = random_vec(&mut r, 20.0);
        let a = arm.inverse_dynamics(&q, &qd, &qdd);
        let b = rnea(&arm, &q, &qd, &qdd);
        let scale = b.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for i in 0..3 {
            worst = worst.max((a[i] - b[i]).abs() / scale);
        }
        // forward dynamics inverts inverse dynamics
        let qdd2 = arm.forward_dynamics(&q, &qd, &a);
        for i in 0..3 {
            assert!((qdd2[i] - qdd[i]).abs() < 1e-9 * (1.0 + qdd[i].abs()));
        }
    }
    assert!(worst <= 1e-12, "closed form vs RNEA: {worst:e} relative");
}
