//! The LTE closed form (translation + Bernstein cubic) against a discrete Laplacian Trajectory
//! Editing solve (Nierhoff-style: uniform Laplacian on n samples, hard positional and
//! finite-difference velocity constraints at both ends, KKT system), converging as n grows.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
mod common;
use common::*;
use deform::{Deformed, Goal, retarget};
use nalgebra::{DMatrix, DVector};

/// Discrete LTE of component c on n uniform samples of [0, t_h]: minimise
/// |L X - L X_s|^2 subject to X_0 = p0, X_n-1 = p1, (X_1 - X_0)/h = v0,
/// (X_n-1 - X_n-2)/h = v1; returns max_i |X_i - x_d(t_i)| against the closed form.
fn discrete_error(d: &Deformed<'_>, c: usize, n: usize) -> f64 {
    let t_h = d.motion_time();
    let h = t_h / (n - 1) as f64;
    let ts: Vec<f64> = (0..n).map(|i| i as f64 * h).collect();
    let xs = DVector::from_iterator(n, ts.iter().map(|&t| d.sample_scaled(t).0[c]));
    let mut l = DMatrix::zeros(n - 2, n);
    for i in 0..n - 2 {
        l[(i, i)] = 1.0;
        l[(i, i + 1)] = -2.0;
        l[(i, i + 2)] = 1.0;
    }
    let (start, end) = (d.start(), d.end());
    let mut a = DMatrix::zeros(4, n);
    let mut b = DVector::zeros(4);
    a[(0, 0)] = 1.0;
    b[0] = start[c];
    a[(1, n - 1)] = 1.0;
    b[1] = end[c];
    a[(2, 0)] = -1.0 / h;
    a[(2, 1)] = 1.0 / h;
    b[2] = start[c + 3];
    a[(3, n - 2)] = -1.0 / h;
    a[(3, n - 1)] = 1.0 / h;
    b[3] = end[c + 3];
    // KKT: [2 L'L  A'; A 0] [X; lambda] = [2 L'L X_s; b]
    let ltl = l.transpose() * &l * 2.0;
    let mut k = DMatrix::zeros(n + 4, n + 4);
    k.view_mut((0, 0), (n, n)).copy_from(&ltl);
    k.view_mut((0, n), (n, 4)).copy_from(&a.transpose());
    k.view_mut((n, 0), (4, n)).copy_from(&a);
    let mut rhs = DVector::zeros(n + 4);
    rhs.rows_mut(0, n).copy_from(&(&ltl * &xs));
    rhs.rows_mut(n, 4).copy_from(&b);
    let sol = k.lu().solve(&rhs).expect("KKT system is regular");
    (0..n)
        .map(|i| (sol[i] - d.sample(ts[i]).0[c]).abs())
        .fold(0.0, f64::max)
}

fn convergence(goal: &Goal) {
    let arm = arm();
    let stored = synthetic_stored(&arm);
    let d = retarget(&arm, &stored, goal).unwrap();
    let cp = d.control_points();
    for c in 0..3 {
        let scale = cp[c].iter().fold(1e-3f64, |m, v| m.max(v.abs()));
        let ns = [26, 51, 101, 201, 401];
        let errs: Vec<f64> = ns.iter().map(|&n| discrete_error(&d, c, n)).collect();
        let rates: Vec<f64> = errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        eprintln!("component {c}: errors {errs:.3?}, observed orders {rates:.3?}");
        // first order in h = t_h/(n-1) (the forward-difference velocity constraints); the
        // coarsest pairs may still be pre-asymptotic
        assert!(
            errs.windows(2).all(|w| w[1] < w[0]),
            "component {c}: errors do not shrink: {errs:?}"
        );
        for r in &rates[rates.len() - 2..] {
            assert!(
                (0.85..1.25).contains(r),
                "component {c}: observed order {r} (errors {errs:?})"
            );
        }
        assert!(
            errs[errs.len() - 1] < 5e-3 * scale,
            "component {c}: error {} at n = 401",
            errs[4]
        );
    }
}

#[test]
fn lte_closed_form_is_the_limit_of_discrete_lte_paper_deform() {
    convergence(&paper_deform_goal());
}

#[test]
fn lte_closed_form_is_the_limit_of_discrete_lte_with_time_scaling_and_new_start() {
    let start = [0.02, 0.29, 0.80, 0.1, -0.05, 0.2];
    convergence(
        &Goal::to_end([-0.20, 0.50, 0.70, -0.3, 0.5, 0.0])
            .with_start(start)
            .with_motion_time(0.8),
    );
}

#[test]
fn deformation_meets_the_boundary_states_and_the_bernstein_form() {
    let arm = arm();
    let stored = synthetic_stored(&arm);
    let goal = Goal::to_end(DEFORM_END)
        .with_start([0.01, 0.31, 0.8, 0.05, 0.0, -0.1])
        .with_motion_time(1.3);
    let d = retarget(&arm, &stored, &goal).unwrap();
    let (x0, v0, _) = d.sample(0.0);
    let (x1, v1, _) = d.sample(1.3);
    for c in 0..3 {
        assert!((x0[c] - goal.start.unwrap()[c]).abs() < 1e-14);
        assert!((v0[c] - goal.start.unwrap()[c + 3]).abs() < 1e-13);
        assert!((x1[c] - DEFORM_END[c]).abs() < 1e-13);
        assert!((v1[c] - DEFORM_END[c + 3]).abs() < 1e-12);
    }
    // delta = sum a_k B_k^3(t / t_h), and x_s is the stored path at t tf / t_h
    let cp = d.control_points();
    for k in 0..=20 {
        let t = 1.3 * (k as f64 + 0.37) / 21.0;
        let u = t / 1.3;
        let b = [
            (1.0 - u).powi(3),
            3.0 * u * (1.0 - u).powi(2),
            3.0 * u * u * (1.0 - u),
            u.powi(3),
        ];
        let (xs, vs, as_) = d.sample_scaled(t);
        let (xo, vo, ao) = stored.sample(t / 1.3);
        let (x, _, _) = d.sample(t);
        for c in 0..3 {
            let delta: f64 = (0..4).map(|i| cp[c][i] * b[i]).sum();
            assert!((x[c] - xs[c] - delta).abs() < 1e-13);
            assert!((xs[c] - xo[c]).abs() < 1e-13);
            assert!((vs[c] - vo[c] / 1.3).abs() < 1e-12);
            assert!((as_[c] - ao[c] / 1.69).abs() < 1e-10);
        }
    }
}
