//! Hock-Schittkowski and closed-form test problems, checked against independent truth.
// Index loops mirror the formulas of the test problems.
#![allow(clippy::needless_range_loop)]

mod common;

use common::{Dense, assert_close, assert_kkt, check_derivatives};
use sqp::{ElasticMode, SolveStatus, SqpCache, SqpOptimizer, SqpSettings, SqpSolution};

fn run(nlp: &Dense, x0: &[f64], settings: SqpSettings) -> SqpSolution {
    let mut cache = SqpCache::new(nlp).unwrap();
    SqpOptimizer::new(nlp, &mut cache)
        .with_settings(settings)
        .solve(x0)
        .unwrap()
}

/// HS071: min x1 x4 (x1+x2+x3) + x3, x1x2x3x4 >= 25, sum x_i^2 = 40, 1 <= x <= 5.
pub fn hs071() -> Dense {
    let mut p = Dense::unbounded(4, 1, 1);
    p.lb = vec![1.0; 4];
    p.ub = vec![5.0; 4];
    p.f = Box::new(|x| Ok(x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]));
    p.grad = Box::new(|x, g| {
        g[0] = x[3] * (2.0 * x[0] + x[1] + x[2]);
        g[1] = x[0] * x[3];
        g[2] = x[0] * x[3] + 1.0;
        g[3] = x[0] * (x[0] + x[1] + x[2]);
        Ok(())
    });
    p.cons = Box::new(|x, c| {
        c[0] = x.iter().map(|v| v * v).sum::<f64>() - 40.0;
        c[1] = x[0] * x[1] * x[2] * x[3] - 25.0;
        Ok(())
    });
    p.jac = Box::new(|x, j| {
        for i in 0..4 {
            j[i] = 2.0 * x[i];
        }
        j[4] = x[1] * x[2] * x[3];
        j[5] = x[0] * x[2] * x[3];
        j[6] = x[0] * x[1] * x[3];
        j[7] = x[0] * x[1] * x[2];
        Ok(())
    });
    p.hess = Box::new(|x, s, w, h| {
        let mut set = |i: usize, j: usize, v: f64| {
            h[i * 4 + j] += v;
            if i != j {
                h[j * 4 + i] += v;
            }
        };
        set(0, 0, s * 2.0 * x[3]);
        set(0, 1, s * x[3]);
        set(0, 2, s * x[3]);
        set(0, 3, s * (2.0 * x[0] + x[1] + x[2]));
        set(1, 3, s * x[0]);
        set(2, 3, s * x[0]);
        for i in 0..4 {
            set(i, i, w[0] * 2.0);
        }
        set(0, 1, w[1] * x[2] * x[3]);
        set(0, 2, w[1] * x[1] * x[3]);
        set(0, 3, w[1] * x[1] * x[2]);
        set(1, 2, w[1] * x[0] * x[3]);
        set(1, 3, w[1] * x[0] * x[2]);
        set(2, 3, w[1] * x[0] * x[1]);
        Ok(())
    });
    p
}

#[test]
fn hs071_reference_solution() {
    let p = hs071();
    let x0 = [1.0, 5.0, 5.0, 1.0];
    check_derivatives(&p, &[1.3, 4.1, 3.7, 1.9], &[0.7, -1.3]);
    let mut log = Vec::new();
    let mut cache = SqpCache::new(&p).unwrap();
    let sol = SqpOptimizer::new(&p, &mut cache)
        .with_callback(|it| log.push(*it))
        .solve(&x0)
        .unwrap();
    let st = &sol.stats;
    assert_eq!(st.status, SolveStatus::Converged, "{st:?}");
    assert_close(st.objective, 17.014_017_3, 1e-6, "objective");
    let xs = [1.0, 4.742_999_4, 3.821_150_3, 1.379_408_2];
    for i in 0..4 {
        assert_close(sol.x[i], xs[i], 1e-6, "x*");
    }
    assert_kkt(&p, &sol, 1e-8, 1e-6);
    // Both constraints active, x1 at its lower bound with a positive multiplier.
    assert!(sol.lambda[1] > 1e-3);
    assert!(sol.bound_multipliers[0] > 1e-3);
    // One Clarabel solver, updated in place, never rebuilt; QP work is reported.
    assert_eq!(st.solver_builds, 1);
    assert_eq!(st.solver_rebuilds, 0);
    assert!(st.qp_iterations >= st.qp_solves && st.qp_solves >= st.iterations);
    assert!(st.iterations < 20, "{st:?}");
    assert!(st.times.total >= st.times.qp);
    // The log starts at the initial point and ends at the solution.
    assert_eq!(log.len(), st.iterations + 1);
    assert_eq!(log[0].iter, 0);
    assert!(log.last().unwrap().infeasibility <= 1e-8);
    eprintln!("hs071: {st:?}");
}

#[test]
fn hs071_always_elastic_and_cache_reuse() {
    let p = hs071();
    let x0 = [1.0, 5.0, 5.0, 1.0];
    let mut cache = SqpCache::new(&p).unwrap();
    let settings = SqpSettings::default().elastic(ElasticMode::Always);
    let a = SqpOptimizer::new(&p, &mut cache)
        .with_settings(settings.clone())
        .solve(&x0)
        .unwrap();
    assert_eq!(a.stats.status, SolveStatus::Converged, "{:?}", a.stats);
    assert_close(a.stats.objective, 17.014_017_3, 1e-6, "objective");
    assert_kkt(&p, &a, 1e-8, 1e-6);
    assert_eq!(a.stats.elastic_iterations, a.stats.iterations);
    eprintln!("first: {:?}", a.stats);
    // Second solve on the same cache: the solver built by the first is reused.
    let b = SqpOptimizer::new(&p, &mut cache)
        .with_settings(settings)
        .solve(&[2.0, 2.0, 2.0, 2.0])
        .unwrap();
    assert_eq!(b.stats.status, SolveStatus::Converged, "{:?}", b.stats);
    assert_close(b.stats.objective, 17.014_017_3, 1e-6, "objective");
    eprintln!("second: {:?}", b.stats);
    assert_eq!(b.stats.solver_builds, 0);
    assert_eq!(b.stats.solver_rebuilds, 0);
    assert_eq!(cache.solver_builds(), 1);
}

#[test]
fn hs071_iteration_limit() {
    let p = hs071();
    let sol = run(&p, &[1.0, 5.0, 5.0, 1.0], SqpSettings::default().max_iter(1));
    assert_eq!(sol.stats.status, SolveStatus::MaxIterations);
    assert_eq!(sol.stats.iterations, 1);
}

/// min (x-2)^2 + (y-1)^2  s.t.  y - x^2 + shift >= 0.
fn parabola(shift: f64) -> Dense {
    let mut p = Dense::unbounded(2, 0, 1);
    p.f = Box::new(|x| Ok((x[0] - 2.0).powi(2) + (x[1] - 1.0).powi(2)));
    p.grad = Box::new(|x, g| {
        g[0] = 2.0 * (x[0] - 2.0);
        g[1] = 2.0 * (x[1] - 1.0);
        Ok(())
    });
    p.cons = Box::new(move |x, c| {
        c[0] = x[1] - x[0] * x[0] + shift;
        Ok(())
    });
    p.jac = Box::new(|x, j| {
        j[0] = -2.0 * x[0];
        j[1] = 1.0;
        Ok(())
    });
    p.hess = Box::new(|_, s, w, h| {
        h[0] = 2.0 * s - 2.0 * w[0];
        h[3] = 2.0 * s;
        Ok(())
    });
    p
}

#[test]
fn active_nonlinear_inequality_closed_form() {
    // On y = x^2 stationarity of (x-2)^2 + (x^2-1)^2 gives x^3 - x/2 - 1 = 0 (Cardano, one
    // real root); the multiplier is lambda = (2 - x) / x > 0.
    let (p3, q) = (-0.5f64, -1.0f64);
    let disc = (q / 2.0).powi(2) + (p3 / 3.0).powi(3);
    let xs = (-q / 2.0 + disc.sqrt()).cbrt() + (-q / 2.0 - disc.sqrt()).cbrt();
    let ys = xs * xs;
    let lam = (2.0 - xs) / xs;
    let p = parabola(0.0);
    check_derivatives(&p, &[0.3, -0.4], &[0.8]);
    let sol = run(&p, &[0.0, 0.0], SqpSettings::default());
    assert_eq!(sol.stats.status, SolveStatus::Converged, "{:?}", sol.stats);
    assert_close(sol.x[0], xs, 1e-8, "x");
    assert_close(sol.x[1], ys, 1e-8, "y");
    assert_close(sol.lambda[0], lam, 1e-7, "lambda");
    assert_close(
        sol.stats.objective,
        (xs - 2.0).powi(2) + (ys - 1.0).powi(2),
        1e-10,
        "f",
    );
    assert_kkt(&p, &sol, 1e-8, 1e-6);
    eprintln!("parabola: {:?}", sol.stats);
}

#[test]
fn inactive_inequality_violated_at_start() {
    let p = parabola(5.0);
    let sol = run(&p, &[0.0, -10.0], SqpSettings::default());
    assert_eq!(sol.stats.status, SolveStatus::Converged, "{:?}", sol.stats);
    assert_close(sol.x[0], 2.0, 1e-8, "x");
    assert_close(sol.x[1], 1.0, 1e-8, "y");
    assert!(
        sol.lambda[0].abs() <= 1e-8,
        "inactive multiplier {}",
        sol.lambda[0]
    );
    assert_kkt(&p, &sol, 1e-8, 1e-6);
}

#[test]
fn hs006_rosenbrock_like_equality() {
    // min (1-x1)^2  s.t.  10 (x2 - x1^2) = 0, x0 = (-1.2, 1); x* = (1, 1), f* = 0.
    let mut p = Dense::unbounded(2, 1, 0);
    p.f = Box::new(|x| Ok((1.0 - x[0]).powi(2)));
    p.grad = Box::new(|x, g| {
        g[0] = -2.0 * (1.0 - x[0]);
        g[1] = 0.0;
        Ok(())
    });
    p.cons = Box::new(|x, c| {
        c[0] = 10.0 * (x[1] - x[0] * x[0]);
        Ok(())
    });
    p.jac = Box::new(|x, j| {
        j[0] = -20.0 * x[0];
        j[1] = 10.0;
        Ok(())
    });
    p.hess = Box::new(|_, s, w, h| {
        h[0] = 2.0 * s - 20.0 * w[0];
        Ok(())
    });
    check_derivatives(&p, &[-1.2, 1.0], &[0.3]);
    let sol = run(&p, &[-1.2, 1.0], SqpSettings::default());
    assert_eq!(sol.stats.status, SolveStatus::Converged, "{:?}", sol.stats);
    assert_close(sol.x[0], 1.0, 1e-6, "x1");
    assert_close(sol.x[1], 1.0, 1e-6, "x2");
    assert!(sol.stats.objective <= 1e-12);
    assert_kkt(&p, &sol, 1e-8, 1e-6);
    eprintln!("hs006: {:?}", sol.stats);
}

#[test]
fn hs007() {
    // min ln(1+x1^2) - x2  s.t.  (1+x1^2)^2 + x2^2 - 4 = 0, x0 = (2, 2); x* = (0, sqrt 3).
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
        let a = 1.0 + x[0] * x[0];
        h[0] = s * 2.0 * (1.0 - x[0] * x[0]) / (a * a) + w[0] * (4.0 + 12.0 * x[0] * x[0]);
        h[3] = w[0] * 2.0;
        Ok(())
    });
    check_derivatives(&p, &[2.0, 2.0], &[0.4]);
    let sol = run(&p, &[2.0, 2.0], SqpSettings::default());
    assert_eq!(sol.stats.status, SolveStatus::Converged, "{:?}", sol.stats);
    assert_close(sol.x[0], 0.0, 1e-6, "x1");
    assert_close(sol.x[1], 3f64.sqrt(), 1e-6, "x2");
    assert_close(sol.stats.objective, -(3f64.sqrt()), 1e-8, "f");
    assert_kkt(&p, &sol, 1e-8, 1e-6);
    eprintln!("hs007: {:?}", sol.stats);
}

/// HS039: min -x1  s.t.  x2 - x1^3 - x3^2 = 0,  x1^2 - x2 - x4^2 = 0; x* = (1,1,0,0).
fn hs039_problem() -> Dense {
    let mut p = Dense::unbounded(4, 2, 0);
    p.f = Box::new(|x| Ok(-x[0]));
    p.grad = Box::new(|_, g| {
        g.copy_from_slice(&[-1.0, 0.0, 0.0, 0.0]);
        Ok(())
    });
    p.cons = Box::new(|x, c| {
        c[0] = x[1] - x[0].powi(3) - x[2] * x[2];
        c[1] = x[0] * x[0] - x[1] - x[3] * x[3];
        Ok(())
    });
    p.jac = Box::new(|x, j| {
        j.copy_from_slice(&[
            -3.0 * x[0] * x[0],
            1.0,
            -2.0 * x[2],
            0.0,
            2.0 * x[0],
            -1.0,
            0.0,
            -2.0 * x[3],
        ]);
        Ok(())
    });
    p.hess = Box::new(|x, _, w, h| {
        h[0] = -6.0 * x[0] * w[0] + 2.0 * w[1];
        h[2 * 4 + 2] = -2.0 * w[0];
        h[3 * 4 + 3] = -2.0 * w[1];
        Ok(())
    });
    p
}

#[test]
fn hs039() {
    // From the standard start x0 = (2, 2, 2, 2).
    let p = hs039_problem();
    check_derivatives(&p, &[2.0, 2.0, 2.0, 2.0], &[0.5, -0.7]);
    let sol = run(&p, &[2.0; 4], SqpSettings::default());
    assert_eq!(sol.stats.status, SolveStatus::Converged, "{:?}", sol.stats);
    for (i, v) in [1.0, 1.0, 0.0, 0.0].iter().enumerate() {
        assert_close(sol.x[i], *v, 1e-6, "x*");
    }
    assert_close(sol.stats.objective, -1.0, 1e-8, "f");
    assert_kkt(&p, &sol, 1e-8, 1e-6);
    eprintln!("hs039: {:?}", sol.stats);
}

#[test]
fn fixed_variable_and_bound_multiplier() {
    // min x^2 + y^2  s.t.  x + y = 1, y fixed at 0.3: x = 0.7, lambda = 2x = 1.4,
    // nu_y = 2y - lambda = -0.8 (grad f = J' lambda + nu).
    let mut p = Dense::unbounded(2, 1, 0);
    p.lb[1] = 0.3;
    p.ub[1] = 0.3;
    p.f = Box::new(|x| Ok(x[0] * x[0] + x[1] * x[1]));
    p.grad = Box::new(|x, g| {
        g[0] = 2.0 * x[0];
        g[1] = 2.0 * x[1];
        Ok(())
    });
    p.cons = Box::new(|x, c| {
        c[0] = x[0] + x[1] - 1.0;
        Ok(())
    });
    p.jac = Box::new(|_, j| {
        j.copy_from_slice(&[1.0, 1.0]);
        Ok(())
    });
    p.hess = Box::new(|_, s, _, h| {
        h[0] = 2.0 * s;
        h[3] = 2.0 * s;
        Ok(())
    });
    let sol = run(&p, &[5.0, 5.0], SqpSettings::default());
    assert_eq!(sol.stats.status, SolveStatus::Converged, "{:?}", sol.stats);
    assert_close(sol.x[0], 0.7, 1e-9, "x");
    assert_close(sol.x[1], 0.3, 0.0, "y");
    assert_close(sol.lambda[0], 1.4, 1e-8, "lambda");
    assert_close(sol.bound_multipliers[1], -0.8, 1e-8, "nu_y");
    assert_kkt(&p, &sol, 1e-8, 1e-6);
}

#[test]
fn hs071_and_hs039_under_every_strategy_variant() {
    // Each alternative code path (watchdog, QP-based corrections, no corrections, shift-only
    // convexification, always elastic) must still find the reference solutions.
    let variants = [
        ("watchdog", SqpSettings::default().watchdog(true)),
        ("qp soc", SqpSettings::default().soc(sqp::SocMode::Qp)),
        ("no soc", SqpSettings::default().max_soc(0)),
        ("shift only", SqpSettings::default().augment(false)),
        ("elastic", SqpSettings::default().elastic(ElasticMode::Always)),
    ];
    let p = hs071();
    for (name, s) in variants.iter().cloned() {
        let sol = run(&p, &[1.0, 5.0, 5.0, 1.0], s.max_iter(100));
        assert_eq!(
            sol.stats.status,
            SolveStatus::Converged,
            "{name}: {:?}",
            sol.stats
        );
        assert_close(sol.stats.objective, 17.014_017_3, 1e-6, name);
        assert_kkt(&p, &sol, 1e-8, 1e-6);
    }
    let p = hs039_problem();
    for (name, s) in variants.iter().cloned() {
        let sol = run(&p, &[2.0; 4], s.max_iter(100));
        assert_eq!(
            sol.stats.status,
            SolveStatus::Converged,
            "{name}: {:?}",
            sol.stats
        );
        assert_close(sol.stats.objective, -1.0, 1e-8, name);
    }
}
