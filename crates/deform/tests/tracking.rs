//! The tracking-error gains against independent truth: the simulator's impulse responses
//! (sim::ErrorDynamics) integrated numerically, and a worst-case input that attains them.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
use deform::{ErrorGains, Gains, impulse_l1};
use sim::ErrorDynamics;

/// int_0^T |f(t)| dt by the composite Simpson rule on a fine grid, T = 60 / (decay rate).
fn l1_numeric(f: impl Fn(f64) -> f64, decay: f64) -> f64 {
    let t_end = 60.0 / decay;
    let n = 400_000;
    let h = t_end / n as f64;
    let mut s = f(0.0).abs() + f(t_end).abs();
    for k in 1..n {
        let w = if k % 2 == 1 { 4.0 } else { 2.0 };
        s += w * f(k as f64 * h).abs();
    }
    s * h / 3.0
}

#[test]
fn impulse_l1_norms_match_numeric_integration_for_every_damping() {
    for zeta in [0.2, 0.5, 0.9, 0.999, 1.0, 1.001, 1.1, 2.0, 4.0] {
        for kp in [841.0, 100.0] {
            let kv = 2.0 * zeta * f64::sqrt(kp);
            let d = ErrorDynamics::new(kp, kv);
            // slowest decay rate of the error dynamics
            let decay = if zeta < 1.0 {
                0.5 * kv
            } else {
                0.5 * kv - (0.25 * kv * kv - kp).max(0.0).sqrt()
            };
            let cases = [
                (
                    "e",
                    impulse_l1(0.0, 1.0, kv, kp),
                    l1_numeric(|t| d.e_impulse(t), decay),
                ),
                (
                    "edot",
                    impulse_l1(1.0, 0.0, kv, kp),
                    l1_numeric(|t| d.edot_impulse(t), decay),
                ),
                (
                    "u",
                    impulse_l1(kv, kp, kv, kp),
                    l1_numeric(|t| d.u_impulse(t), decay),
                ),
            ];
            for (name, closed, numeric) in cases {
                let rel = (closed - numeric) / numeric;
                assert!(
                    rel.abs() < 2e-6,
                    "zeta {zeta} kp {kp} {name}: closed {closed} numeric {numeric}"
                );
                assert!(closed >= numeric * (1.0 - 1e-9) || rel.abs() < 2e-6);
            }
        }
    }
}

#[test]
fn critical_damping_gains_are_specs_closed_forms() {
    let g = ErrorGains::new(&Gains::PAPER);
    for i in 0..3 {
        let kp = Gains::PAPER.kp[i];
        let w = kp.sqrt();
        assert!((g.e[i] - 1.0 / kp).abs() < 1e-9 / kp);
        assert!((g.edot[i] - 2.0 / (std::f64::consts::E * w)).abs() < 1e-9 / w);
        // the feedback u = kv edot + kp e has its own kernel, with L1 norm 1 + 2 e^-2,
        // independent of kp and well below kv ||g'||_1 + kp ||g||_1 = 4/e + 1
        assert!((g.u[i] - (1.0 + 2.0 * (-2.0f64).exp())).abs() < 1e-9);
        let termwise = Gains::PAPER.kv[i] * g.edot[i] + kp * g.e[i];
        assert!((termwise - (4.0 / std::f64::consts::E + 1.0)).abs() < 1e-9);
        assert!(g.u[i] < termwise);
        // the paper's H2 norms (31)
        assert!((g.e_h2[i] - (1.0 / (4.0 * kp * w)).sqrt()).abs() < 1e-15);
        assert!((g.edot_h2[i] - (1.0 / (4.0 * w)).sqrt()).abs() < 1e-15);
    }
}

/// The L1 gain is attained: the bang-bang input w(t) = sign(k(T - t)) drives the error
/// dynamics (RK4 on the linear ODE) to |x(T)| = ||k||_1 (up to the horizon's tail), for e,
/// edot and u. So the bounds cannot be lowered, and a disturbance this bad exists.
#[test]
fn worst_case_input_attains_the_l1_gain() {
    let (kp, kv) = (841.0, 58.0);
    let d = ErrorDynamics::new(kp, kv);
    let t_end = 1.0;
    let dt = 1e-5;
    let n = (t_end / dt) as usize;
    for (name, kernel, gain) in [
        (
            "e",
            &(|t: f64| d.e_impulse(t)) as &dyn Fn(f64) -> f64,
            impulse_l1(0.0, 1.0, kv, kp),
        ),
        ("edot", &|t: f64| d.edot_impulse(t), impulse_l1(1.0, 0.0, kv, kp)),
        ("u", &|t: f64| d.u_impulse(t), impulse_l1(kv, kp, kv, kp)),
    ] {
        // e'' + kv e' + kp e = -w with w = -sign(kernel(T - t)): then x(T) = int |kernel|
        let w = |t: f64| -kernel(t_end - t).signum();
        let (mut e, mut ed) = (0.0f64, 0.0f64);
        let f = |t: f64, e: f64, ed: f64| (ed, -w(t) - kv * ed - kp * e);
        for k in 0..n {
            let t = k as f64 * dt;
            let (a1, b1) = f(t, e, ed);
            let (a2, b2) = f(t + dt / 2.0, e + dt / 2.0 * a1, ed + dt / 2.0 * b1);
            let (a3, b3) = f(t + dt / 2.0, e + dt / 2.0 * a2, ed + dt / 2.0 * b2);
            let (a4, b4) = f(t + dt, e + dt * a3, ed + dt * b3);
            e += dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
            ed += dt / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
        }
        let x = match name {
            "e" => e,
            "edot" => ed,
            _ => kv * ed + kp * e,
        };
        eprintln!("{name}: attained {x:.6e}, L1 gain {gain:.6e}");
        assert!(x <= gain * (1.0 + 1e-6), "{name}: {x} beats the gain {gain}");
        assert!(
            x >= gain * 0.995,
            "{name}: worst case {x} far below the gain {gain}"
        );
    }
}
