//! The convexification's augmentation `gamma J_i^T J_i / |J_i|^2` must not leak into the
//! multipliers: on a problem whose Hessian is indefinite but positive definite on the
//! constraints' null space (so the QP is augmented, not shifted), one SQP step from any point is
//! the exact Newton step, and the stationarity residual after it must be at rounding level,
//! not `gamma` times the QP's primal residual.

// The shared helpers index by loop variable, as the formulas do.
#![allow(clippy::needless_range_loop)]

mod common;

use common::{Dense, assert_kkt, check_derivatives};
use sqp::{SqpCache, SqpOptimizer, SqpSettings};

/// `min s (x0 x1 + x1 x2 + x2 x3 + ...) + sum_i x_i` subject to linear equalities
/// `x_i - x_{i+1} = a_i` (i < n - 1): an indefinite quadratic (curvature `s` large, gradient
/// O(1) at the solution) that is convex on the one-dimensional null space.
fn chain(n: usize, s: f64) -> Dense {
    let mut p = Dense::unbounded(n, n - 1, 0);
    let a: Vec<f64> = (0..n - 1).map(|i| 1e-3 * (1.0 + i as f64)).collect();
    p.f = Box::new(move |x| {
        let q: f64 = (0..n - 1).map(|i| x[i] * x[i + 1]).sum();
        Ok(s * q + x.iter().sum::<f64>())
    });
    p.grad = Box::new(move |x, g| {
        g.fill(1.0);
        for i in 0..n - 1 {
            g[i] += s * x[i + 1];
            g[i + 1] += s * x[i];
        }
        Ok(())
    });
    let a2 = a.clone();
    p.cons = Box::new(move |x, c| {
        for i in 0..n - 1 {
            c[i] = x[i] - x[i + 1] - a2[i];
        }
        Ok(())
    });
    p.jac = Box::new(move |_, j| {
        j.fill(0.0);
        for i in 0..n - 1 {
            j[i * n + i] = 1.0;
            j[i * n + i + 1] = -1.0;
        }
        Ok(())
    });
    p.hess = Box::new(move |_, sig, _, h| {
        h.fill(0.0);
        for i in 0..n - 1 {
            h[i * n + i + 1] = sig * s;
            h[(i + 1) * n + i] = sig * s;
        }
        Ok(())
    });
    p
}

#[test]
fn augmented_qp_step_gives_exact_multipliers() {
    let n = 8;
    let p = chain(n, 1e4);
    check_derivatives(&p, &[0.3, -0.2, 0.1, 0.5, -0.4, 0.2, 0.0, 0.7], &[0.5; 7]);
    let x0 = vec![0.5; n];
    let mut log = Vec::new();
    let mut cache = SqpCache::new(&p).unwrap();
    let sol = SqpOptimizer::new(&p, &mut cache)
        .with_settings(SqpSettings::default().max_iter(1).tol_opt(1e-12))
        .with_callback(|it| log.push(*it))
        .solve(&x0)
        .unwrap();
    assert_eq!(log.len(), 2);
    assert_eq!(log[1].step_length, 1.0, "the Newton step of a QP is accepted");
    let kkt = sol.stats.kkt_residual;
    assert!(kkt <= 1e-10, "stationarity after the exact step: {kkt:e}");
    assert_kkt(&p, &sol, 1e-9, 1e-10);
}
