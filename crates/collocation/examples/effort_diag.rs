//! Diagnostic: solves one plain-effort library entry and prints the SQP iteration log.
//!
//! `cargo run --release -p collocation --example effort_diag -- [tf dx dy vs [N]]`

use collocation::{Collocation, CostKind, OcpProblem};
use robot::{Planar3, RobotSpec};
use sqp::{Nlp, SqpCache, SqpOptimizer, SqpSettings};
use std::f64::consts::FRAC_PI_4;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<f64> = std::env::args().skip(1).map(|s| s.parse().unwrap()).collect();
    let (tf, dx, dy, vs) = if a.len() >= 4 {
        (a[0], a[1], a[2], a[3])
    } else {
        (1.25, -0.05, 0.0, 0.5)
    };
    let n = if a.len() >= 5 { a[4] as usize } else { 40 };
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/planar3.toml");
    let arm = Planar3::from_spec(&RobotSpec::from_file(&path)?);
    let p = OcpProblem {
        start: [0.0, 0.30, FRAC_PI_4, 0.0, 0.0, 0.0],
        end: [-0.18 + dx, 0.46 + dy, FRAC_PI_4, -0.40 * vs, 0.40 * vs, 0.08 * vs],
        tf,
        cost: if std::env::var("COST_AG").is_ok() {
            CostKind::EffortAboveGravity
        } else {
            CostKind::Effort
        },
        intervals: n,
        time_weight: None,
    };
    let nlp = Collocation::new(arm, p)?;
    let mut cache = SqpCache::new(&nlp)?;
    let max_iter = std::env::var("MAXIT").map(|s| s.parse().unwrap()).unwrap_or(200);
    let sol = SqpOptimizer::new(&nlp, &mut cache)
        .with_settings({
            let mut s = SqpSettings::default().max_iter(max_iter);
            if let Ok(v) = std::env::var("QP_TOL") {
                s.qp_tol = v.parse().unwrap();
            }
            if let Ok(v) = std::env::var("QP_TOL_MAX") {
                s.qp_tol_max = v.parse().unwrap();
            }
            s
        })
        .with_callback(|it| {
            println!(
                "{:4} f {:.10e} viol {:.2e} kkt {:.2e} a {:.2e} |d| {:.2e} rho {:.2e} delta {:.2e} g {:.1e} tol {:.0e} qp {:3} el {} soc {}",
                it.iter, it.objective, it.infeasibility, it.kkt, it.step_length, it.step_norm, it.rho,
                it.delta, it.gamma, it.qp_tol, it.qp_iterations, it.elastic as u8, it.soc as u8
            )
        })
        .solve(&nlp.initial_guess())?;
    let st = &sol.stats;
    println!(
        "{:?} iters {} f {:.12} kkt {:.3e} compl {:.3e}",
        st.status, st.iterations, st.objective, st.kkt_residual, st.complementarity
    );
    // where is the residual?
    let nv = nlp.n_vars();
    let mut g = vec![0.0; nv];
    nlp.gradient(&sol.x, &mut g)?;
    let gmax = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    println!("|g|_inf {gmax:.3e}");
    let inf = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    println!(
        "|lambda|_inf {:.3e} |nu|_inf {:.3e}",
        inf(&sol.lambda),
        inf(&sol.bound_multipliers)
    );
    let m = nlp.n_eq() + nlp.n_ineq();
    let mut c = vec![0.0; m];
    nlp.constraints(&sol.x, &mut c)?;
    let js = nlp.jacobian_structure();
    let mut jv = vec![0.0; js.len()];
    nlp.jacobian_values(&sol.x, &mut jv)?;
    let mut r = g.clone();
    for (k, &(row, col)) in js.iter().enumerate() {
        r[col] -= jv[k] * sol.lambda[row];
    }
    let mut lb = vec![0.0; nv];
    let mut ub = vec![0.0; nv];
    nlp.bounds(&mut lb, &mut ub);
    let mut worst: Vec<(f64, usize)> = (0..nv)
        .map(|i| ((r[i] - sol.bound_multipliers[i]).abs(), i))
        .collect();
    worst.sort_by(|a, b| b.0.total_cmp(&a.0));
    for &(v, i) in worst.iter().take(12) {
        println!(
            "resid {v:.3e} var node {} comp {} x {:.6} lb {:.3} ub {:.3} g {:.3e} r(no nu) {:.3e} nu {:.3e}",
            i / 9,
            i % 9,
            sol.x[i],
            lb[i],
            ub[i],
            g[i],
            r[i],
            sol.bound_multipliers[i]
        );
    }
    let neq = nlp.n_eq();
    for j in 0..=n {
        let (l0, l1) = (sol.lambda[neq + 2 * j], sol.lambda[neq + 2 * j + 1]);
        let (c0, c1) = (c[neq + 2 * j], c[neq + 2 * j + 1]);
        if l0.abs() > 1e-8 || l1.abs() > 1e-8 || c0.min(c1) < 1e-4 {
            println!("node {j:2} q2 rows: c {c0:.3e} {c1:.3e} lambda {l0:.3e} {l1:.3e}");
        }
    }
    Ok(())
}
