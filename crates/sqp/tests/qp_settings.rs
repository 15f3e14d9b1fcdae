//! The Clarabel-facing settings: inexact QPs (`qp_tol_max`), iterative refinement on or off,
//! the step fraction. Each variant must reach the same KKT point; the inexact QPs must really be
//! looser early and tight at the end.

// The shared helpers index by loop variable, as the formulas do.
#![allow(clippy::needless_range_loop)]

mod common;

use common::{Dense, assert_close, assert_kkt};
use sqp::{IterationInfo, SolveStatus, SqpCache, SqpError, SqpOptimizer, SqpSettings, SqpSolution};

/// HS007: min ln(1 + x1^2) - x2  s.t.  (1 + x1^2)^2 + x2^2 = 4, from (2, 2); x* = (0, sqrt 3).
fn hs007() -> Dense {
    let mut p = Dense::unbounded(2, 1, 0);
    p.f = Box::new(|x| Ok((1.0 + x[0] * x[0]).ln() - x[1]));
    p.grad = Box::new(|x, g| {
        g[0] = 2.0 * x[0] / (1.0 + x[0] * x[0]);
        g[1] = -1.0;
        Ok(())
    });
    p.cons = Box::new(|x, c| {
        c[0] = (1.0 + x[0] * x[0]).powi(2) + x[1] * x[1] - 4.0;
        Ok(())
    });
    p.jac = Box::new(|x, j| {
        j[0] = 4.0 * x[0] * (1.0 + x[0] * x[0]);
        j[1] = 2.0 * x[1];
        Ok(())
    });
    p.hess = Box::new(|x, s, w, h| {
        let u = 1.0 + x[0] * x[0];
        h[0] = s * 2.0 * (1.0 - x[0] * x[0]) / (u * u) + w[0] * (4.0 + 12.0 * x[0] * x[0]);
        h[1] = 0.0;
        h[2] = 0.0;
        h[3] = w[0] * 2.0;
        Ok(())
    });
    p
}

fn run(p: &Dense, settings: SqpSettings) -> (SqpSolution, Vec<IterationInfo>) {
    let mut cache = SqpCache::new(p).unwrap();
    let mut log = Vec::new();
    let sol = SqpOptimizer::new(p, &mut cache)
        .with_settings(settings)
        .with_callback(|it| log.push(*it))
        .solve(&[2.0, 2.0])
        .unwrap();
    (sol, log)
}

fn check(p: &Dense, sol: &SqpSolution, label: &str) {
    assert_eq!(
        sol.stats.status,
        SolveStatus::Converged,
        "{label}: {:?}",
        sol.stats
    );
    assert_close(sol.x[0], 0.0, 1e-6, "x1");
    assert_close(sol.x[1], 3f64.sqrt(), 1e-8, "x2");
    assert_kkt(p, sol, 1e-8, 1e-6);
}

#[test]
fn every_qp_variant_reaches_the_same_kkt_point() {
    let p = hs007();
    common::check_derivatives(&p, &[0.7, 1.3], &[0.4]);
    let variants = [
        ("default", SqpSettings::default()),
        ("refined", SqpSettings::default().qp_refine(true)),
        (
            "clarabel step fraction",
            SqpSettings::default().qp_max_step_fraction(0.99),
        ),
        ("inexact", SqpSettings::default().qp_tol_max(1e-4)),
    ];
    for (label, s) in variants {
        let (sol, log) = run(&p, s.clone());
        check(&p, &sol, label);
        // Every step's QP ran at a tolerance inside [qp_tol, max(qp_tol, qp_tol_max)].
        let hi = s.qp_tol.max(s.qp_tol_max);
        assert!(
            log[1..].iter().all(|it| it.qp_tol >= s.qp_tol && it.qp_tol <= hi),
            "{label}: {:?}",
            log.iter().map(|it| it.qp_tol).collect::<Vec<_>>()
        );
    }
}

#[test]
fn inexact_qps_are_loose_early_and_tight_at_the_end() {
    let p = hs007();
    let s = SqpSettings::default().qp_tol_max(1e-4);
    let (sol, log) = run(&p, s.clone());
    check(&p, &sol, "inexact");
    let tols: Vec<f64> = log[1..].iter().map(|it| it.qp_tol).collect();
    assert_eq!(tols[0], 1e-4, "first QP at the loosest tolerance: {tols:?}");
    assert!(*tols.last().unwrap() < 1e-7, "last QP tight: {tols:?}");
    // The default solves every QP to qp_tol.
    let (_, log) = run(&p, SqpSettings::default());
    assert!(log[1..].iter().all(|it| it.qp_tol == 1e-10));
}

#[test]
fn out_of_range_step_fraction_is_a_settings_error() {
    let p = hs007();
    let mut cache = SqpCache::new(&p).unwrap();
    for bad in [0.0, 1.0, f64::NAN] {
        let r = SqpOptimizer::new(&p, &mut cache)
            .with_settings(SqpSettings::default().qp_max_step_fraction(bad))
            .solve(&[2.0, 2.0]);
        assert!(
            matches!(r, Err(SqpError::Settings("qp_max_step_fraction"))),
            "{bad}: {:?}",
            r.map(|s| s.stats.status)
        );
    }
}
