//! A/B tool for solver settings: iterations, QP iterations, CPU and wall time on `paper`
//! N = 20/40/80 and two plain-effort entries, or (`GRID=k`) totals over every k-th entry of the
//! 108-entry library grid. Settings come from environment variables (QP_TOL, QP_TOL_MAX,
//! GAMMA_STEPS, ...; see `main`), e.g.
//! `QP_TOL_MAX=1e-6 GRID=3 cargo run --release -p collocation --example settings_sweep`.
use collocation::{Collocation, CostKind, OcpProblem};
use robot::{Planar3, RobotSpec};
use sqp::SqpSettings;
use std::f64::consts::FRAC_PI_4;
use std::path::PathBuf;

/// CPU seconds (user + system) of this process so far, from /proc (less sensitive to the load
/// of a shared machine than wall time).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/planar3.toml");
    let arm = Planar3::from_spec(&RobotSpec::from_file(&path)?);
    let env = |k: &str, d: f64| std::env::var(k).ok().map_or(d, |v| v.parse().unwrap());
    let mut s = SqpSettings::default();
    s.qp_tol = env("QP_TOL", s.qp_tol);
    s.qp_refine_tol = env("QP_REFINE", s.qp_refine_tol);
    s.qp_tol_max = env("QP_TOL_MAX", s.qp_tol_max);
    s.gamma_steps = env("GAMMA_STEPS", s.gamma_steps as f64) as u32;
    s.gamma_factor = env("GAMMA_FACTOR", s.gamma_factor);
    s.max_soc = env("MAX_SOC", s.max_soc as f64) as usize;
    s.delta_shrink = env("DELTA_SHRINK", s.delta_shrink);
    let reps = env("REPS", 3.0) as usize;
    let entry = |tf: f64, dx: f64, dy: f64, vs: f64| OcpProblem {
        start: [0.0, 0.30, FRAC_PI_4, 0.0, 0.0, 0.0],
        end: [-0.18 + dx, 0.46 + dy, FRAC_PI_4, -0.40 * vs, 0.40 * vs, 0.08 * vs],
        tf,
        cost: CostKind::Effort,
        intervals: 40,
        time_weight: None,
    };
    let cost_of = |ag: bool| {
        if ag {
            CostKind::EffortAboveGravity
        } else {
            CostKind::Effort
        }
    };
    if let Ok(stride) = std::env::var("GRID") {
        // The library grid (configs/library.toml before the plain-effort cut: 108 entries),
        // every `stride`-th entry, single-threaded: totals for A/B comparisons.
        let stride: usize = stride.parse()?;
        let (mut k, mut solved, mut total, mut its, mut qpits) = (0usize, 0usize, 0usize, 0usize, 0usize);
        let mut time = 0.0;
        let (mut ncut, mut ntiny) = (0usize, 0usize);
        let mut fails = Vec::new();
        for tf in [0.8, 1.0, 1.25] {
            for ag in [true, false] {
                for dx in [-0.05, 0.0, 0.05] {
                    for dy in [-0.05, 0.0, 0.05] {
                        for vs in [0.5, 1.0] {
                            k += 1;
                            if (k - 1) % stride != 0 {
                                continue;
                            }
                            let mut p = entry(tf, dx, dy, vs);
                            p.cost = cost_of(ag);
                            let nlp = Collocation::new(arm.clone(), p)?;
                            let mut cache = sqp::SqpCache::new(&nlp)?;
                            let mut cuts = (0usize, 0usize);
                            let sol = {
                                let opt = sqp::SqpOptimizer::new(&nlp, &mut cache)
                                    .with_settings(s.clone())
                                    .with_callback(|it| {
                                        if it.iter > 0 && it.step_length < 1.0 {
                                            cuts.0 += 1;
                                            if it.step_length < 0.1 {
                                                cuts.1 += 1;
                                            }
                                        }
                                    });
                                let mut opt = opt;
                                opt.solve(&nlp.initial_guess())?
                            };
                            ncut += cuts.0;
                            ntiny += cuts.1;
                            let sol = collocation::OcpSolution {
                                residuals: nlp.residuals(&sol.x).ok(),
                                trajectory: None,
                                elapsed: sol.stats.times.total,
                                sqp: sol,
                            };
                            total += 1;
                            let st = &sol.sqp.stats;
                            if sol.is_solved(1e-8) {
                                solved += 1;
                            } else {
                                fails.push(format!(
                                    "tf={tf} ag={ag} dx={dx} dy={dy} vs={vs}: {:?}",
                                    st.status
                                ));
                            }
                            its += st.iterations;
                            qpits += st.qp_iterations;
                            time += sol.elapsed.as_secs_f64();
                        }
                    }
                }
            }
        }
        println!(
            "grid/{stride}: {solved}/{total} solved, {its} SQP it ({ncut} cut, {ntiny} below 0.1), {qpits} QP it, {time:.2} s"
        );
        for f in fails {
            println!("  FAIL {f}");
        }
        return Ok(());
    }
    let probs = vec![
        ("paper20", OcpProblem::paper().with_intervals(20)),
        ("paper40", OcpProblem::paper()),
        ("paper80", OcpProblem::paper().with_intervals(80)),
        ("eff1.25", entry(1.25, -0.05, 0.0, 0.5)),
        ("eff0.8", entry(0.8, -0.05, -0.05, 1.0)),
    ];
    let only = std::env::var("ONLY").ok();
    for (name, p) in probs {
        if only.as_deref().is_some_and(|o| !name.starts_with(o)) {
            continue;
        }
        let nlp = Collocation::new(arm.clone(), p)?;
        let mut times = Vec::new();
        let mut last = None;
        let cpu0 = cpu_seconds();
        for _ in 0..reps {
            let sol = nlp.solve(s.clone())?;
            times.push(sol.elapsed.as_secs_f64());
            last = Some(sol);
        }
        let cpu = (cpu_seconds() - cpu0) / reps as f64;
        times.sort_by(f64::total_cmp);
        let sol = last.unwrap();
        let st = &sol.sqp.stats;
        println!(
            "{name:8} {:5} it {:3} qp {:2} qpit {:5} obj {:.12} kkt {:.1e} cpu {:.3} min {:.3} med {:.3} qp_ms {:.0} der_ms {:.0}",
            sol.is_solved(1e-8),
            st.iterations,
            st.qp_solves,
            st.qp_iterations,
            st.objective,
            st.kkt_residual,
            cpu,
            times[0],
            times[times.len() / 2],
            st.times.qp.as_secs_f64() * 1e3,
            st.times.derivatives.as_secs_f64() * 1e3
        );
    }
    Ok(())
}
