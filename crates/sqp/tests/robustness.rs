//! Failure handling: restricted domains, infeasible problems, bad inputs.
// Index loops mirror the formulas of the test problems.
#![allow(clippy::needless_range_loop)]

mod common;

use common::{Dense, assert_close, assert_kkt, check_derivatives};
use sqp::{EvalError, SolveStatus, SqpCache, SqpError, SqpOptimizer, SqpSettings, solve};

/// min (x-2)^2 + (y-2)^2  s.t.  sqrt(1 - x^2) - y = 0: the closest point of the upper unit
/// semicircle to (2, 2) is (1/sqrt 2, 1/sqrt 2). From (0, 0) the first QP step is
/// d = (2, 1), which leaves the domain |x| < 1 of the constraint.
fn semicircle() -> Dense {
    fn root(x: f64) -> Result<f64, EvalError> {
        let r = 1.0 - x * x;
        if r > 0.0 {
            Ok(r.sqrt())
        } else {
            Err(EvalError::OutsideDomain(format!("sqrt(1 - x^2) at x = {x}")))
        }
    }
    let mut p = Dense::unbounded(2, 1, 0);
    p.f = Box::new(|x| Ok((x[0] - 2.0).powi(2) + (x[1] - 2.0).powi(2)));
    p.grad = Box::new(|x, g| {
        g[0] = 2.0 * (x[0] - 2.0);
        g[1] = 2.0 * (x[1] - 2.0);
        Ok(())
    });
    p.cons = Box::new(|x, c| {
        c[0] = root(x[0])? - x[1];
        Ok(())
    });
    p.jac = Box::new(|x, j| {
        j[0] = -x[0] / root(x[0])?;
        j[1] = -1.0;
        Ok(())
    });
    p.hess = Box::new(|x, s, w, h| {
        let r = root(x[0])?;
        h[0] = 2.0 * s - w[0] / (r * r * r);
        h[3] = 2.0 * s;
        Ok(())
    });
    p
}

#[test]
fn domain_violation_is_a_rejected_step() {
    let p = semicircle();
    check_derivatives(&p, &[0.3, 0.5], &[0.7]);
    let mut first_step = None;
    let mut cache = SqpCache::new(&p).unwrap();
    // Start from lambda = 0 so the first QP step is d = (2, 1), out of the domain (with the
    // least-squares multiplier estimate the first step happens to stay inside).
    let sol = SqpOptimizer::new(&p, &mut cache)
        .with_settings(SqpSettings::default().lambda_init_max(0.0))
        .with_callback(|it| {
            if it.iter == 1 {
                first_step = Some((it.step_length, it.step_norm));
            }
        })
        .solve(&[0.0, 0.0])
        .unwrap();
    let st = &sol.stats;
    assert_eq!(st.status, SolveStatus::Converged, "{st:?}");
    let s = 0.5f64.sqrt();
    assert_close(sol.x[0], s, 1e-8, "x");
    assert_close(sol.x[1], s, 1e-8, "y");
    assert_kkt(&p, &sol, 1e-8, 1e-6);
    // The full first step left the domain and was cut back. (At alpha = 0.5 the trial point is
    // x = 1, the domain's edge: whether it is rejected depends on the QP step's last digits,
    // 2 or 2 - 1e-11, within Clarabel's tolerance.)
    assert!(st.eval_rejections >= 1, "{st:?}");
    let (alpha, norm) = first_step.unwrap();
    assert!(alpha <= 0.5 && norm > 1.0, "first step {alpha} x {norm}");
    assert!(sol.x.iter().all(|v| v.is_finite()));
    eprintln!("semicircle: {st:?}");
    // With the default start the same solution is found.
    let sol = solve(&p, &[0.0, 0.0], SqpSettings::default()).unwrap();
    assert_eq!(sol.stats.status, SolveStatus::Converged, "{:?}", sol.stats);
    assert_close(sol.x[0], s, 1e-8, "x");
}

#[test]
fn start_outside_domain_is_an_evaluation_failure() {
    let p = semicircle();
    let sol = solve(&p, &[1.5, 0.0], SqpSettings::default()).unwrap();
    assert!(
        matches!(
            sol.stats.status,
            SolveStatus::EvaluationFailed(EvalError::OutsideDomain(_))
        ),
        "{:?}",
        sol.stats.status
    );
    assert_eq!(sol.stats.iterations, 0);
}

#[test]
fn nan_is_treated_like_an_evaluation_error() {
    // Same problem, but the model returns NaN outside the domain instead of an error.
    let mut p = semicircle();
    p.cons = Box::new(|x, c| {
        c[0] = (1.0 - x[0] * x[0]).sqrt() - x[1];
        Ok(())
    });
    p.jac = Box::new(|x, j| {
        j[0] = -x[0] / (1.0 - x[0] * x[0]).sqrt();
        j[1] = -1.0;
        Ok(())
    });
    let sol = solve(&p, &[0.0, 0.0], SqpSettings::default().lambda_init_max(0.0)).unwrap();
    assert_eq!(sol.stats.status, SolveStatus::Converged, "{:?}", sol.stats);
    assert!(sol.stats.eval_rejections >= 1);
    assert_close(sol.x[0], 0.5f64.sqrt(), 1e-8, "x");
}

/// min x^2  s.t.  x^2 + 1 = 0: no feasible point; x = 0 minimises the violation.
fn no_real_root() -> Dense {
    let mut p = Dense::unbounded(1, 1, 0);
    p.f = Box::new(|x| Ok(x[0] * x[0]));
    p.grad = Box::new(|x, g| {
        g[0] = 2.0 * x[0];
        Ok(())
    });
    p.cons = Box::new(|x, c| {
        c[0] = x[0] * x[0] + 1.0;
        Ok(())
    });
    p.jac = Box::new(|x, j| {
        j[0] = 2.0 * x[0];
        Ok(())
    });
    p.hess = Box::new(|_, s, w, h| {
        h[0] = 2.0 * s + 2.0 * w[0];
        Ok(())
    });
    p
}

#[test]
fn locally_infeasible_problem_fails_cleanly() {
    let p = no_real_root();
    check_derivatives(&p, &[0.7], &[0.3]);
    for x0 in [1.0, 0.0, -3.0] {
        let sol = solve(&p, &[x0], SqpSettings::default()).unwrap();
        let st = &sol.stats;
        assert_eq!(st.status, SolveStatus::LocallyInfeasible, "x0 = {x0}: {st:?}");
        // It stops near the minimiser of the violation, with the violation ~ 1.
        assert!(sol.x[0].abs() < 1e-2, "x0 = {x0}: x = {}", sol.x[0]);
        assert!(st.constraint_violation >= 1.0 - 1e-6);
        assert!(st.iterations < 100, "x0 = {x0}: {st:?}");
        eprintln!("x^2 + 1 from {x0}: x = {:?} {st:?}", sol.x);
    }
}

#[test]
fn inconsistent_linear_constraints_fail_cleanly() {
    // x + y = 1 and x + y = 2: every linearisation is infeasible (elastic mode).
    let mut p = Dense::unbounded(2, 2, 0);
    p.f = Box::new(|x| Ok(x[0] * x[0] + x[1] * x[1]));
    p.grad = Box::new(|x, g| {
        g[0] = 2.0 * x[0];
        g[1] = 2.0 * x[1];
        Ok(())
    });
    p.cons = Box::new(|x, c| {
        c[0] = x[0] + x[1] - 1.0;
        c[1] = x[0] + x[1] - 2.0;
        Ok(())
    });
    p.jac = Box::new(|_, j| {
        j.copy_from_slice(&[1.0, 1.0, 1.0, 1.0]);
        Ok(())
    });
    p.hess = Box::new(|_, s, _, h| {
        h[0] = 2.0 * s;
        h[3] = 2.0 * s;
        Ok(())
    });
    let sol = solve(&p, &[0.0, 0.0], SqpSettings::default()).unwrap();
    let st = &sol.stats;
    assert_eq!(st.status, SolveStatus::LocallyInfeasible, "{st:?}");
    assert!(st.elastic_iterations >= 1);
    // Any point with 1 <= x + y <= 2 minimises the l1 violation (= 1).
    let s = sol.x[0] + sol.x[1];
    assert!((1.0 - 1e-6..=2.0 + 1e-6).contains(&s), "x + y = {s}");
    eprintln!("inconsistent: x = {:?} {st:?}", sol.x);
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let mut p = no_real_root();
    p.lb[0] = 2.0;
    p.ub[0] = 1.0;
    assert!(matches!(
        SqpCache::new(&p),
        Err(SqpError::Bounds { index: 0, .. })
    ));
    let p = no_real_root();
    assert!(matches!(
        solve(&p, &[0.0, 1.0], SqpSettings::default()),
        Err(SqpError::Dimension { .. })
    ));
    assert!(matches!(
        solve(&p, &[0.0], SqpSettings::default().tol_feas(-1.0)),
        Err(SqpError::Settings("tol_feas"))
    ));
    assert!(matches!(
        solve(&p, &[0.0], SqpSettings::default().tol_opt(f64::NAN)),
        Err(SqpError::Settings("tol_opt"))
    ));
}

#[test]
fn time_limit_is_honoured() {
    let p = no_real_root();
    let sol = solve(
        &p,
        &[1.0],
        SqpSettings::default().max_time(Some(std::time::Duration::ZERO)),
    )
    .unwrap();
    assert_eq!(sol.stats.status, SolveStatus::MaxTime);
}
