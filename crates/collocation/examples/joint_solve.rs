//! Solves a joint-space reference problem (`panda-reach` or `ur5-reach`, docs/method.md §6) from
//! the linear initial guess several times and prints the objective and the median wall time:
//! the Rust side of `scripts/compare-ipopt --joint`.
//!
//! `cargo run --release --example joint_solve -p collocation -- [--problem panda-reach|ur5-reach]
//! [--intervals N] [--reps R] [--dump PATH]` (`--dump` writes the solution vector, one number a
//! line, node-major (q, qdot, tau), so the script can compare optima).

use collocation::joint::{JointCollocation, JointProblem};
use robot::Chain;
use sqp::SqpSettings;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (mut name, mut n, mut reps, mut dump) =
        (String::from("panda-reach"), 40usize, 10usize, None::<PathBuf>);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{a} needs a value"));
        match a.as_str() {
            "--problem" => name = value()?,
            "--intervals" => n = value()?.parse()?,
            "--reps" => reps = value()?.parse()?,
            "--dump" => dump = Some(value()?.into()),
            _ => return Err(format!("unknown argument {a}").into()),
        }
    }
    let (robot, problem) = match name.as_str() {
        "panda-reach" => ("panda", JointProblem::panda_reach()),
        "ur5-reach" => ("ur5", JointProblem::ur5_reach()),
        other => return Err(format!("unknown problem {other}: use panda-reach or ur5-reach").into()),
    };
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../robots/{robot}.toml"));
    let chain = Chain::from_file(&path)?;
    let nlp = JointCollocation::new(&chain, problem.with_intervals(n))?;
    let mut times = Vec::with_capacity(reps);
    let mut last = None;
    for _ in 0..reps.max(1) {
        // a fresh solver cache each time: the timed figure includes building the Clarabel
        // solvers, as IPOPT's t_wall_total includes its own set-up
        let sol = nlp.solve(SqpSettings::default())?;
        times.push(sol.elapsed.as_secs_f64());
        last = Some(sol);
    }
    let sol = last.expect("at least one solve");
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    let r = &sol.residuals;
    println!("status {:?}", sol.sqp.stats.status);
    println!("solved {}", sol.is_solved(1e-8));
    println!("objective {:.15e}", sol.sqp.stats.objective);
    println!("iterations {}", sol.sqp.stats.iterations);
    println!("max_defect {:.3e}", r.max_equality());
    println!("median_s {median:.6}");
    println!("min_s {:.6}", times[0]);
    println!("reps {}", times.len());
    let t = &sol.sqp.stats.times;
    println!(
        "phases_ms derivatives {:.1} convexify {:.1} qp {:.1} line_search {:.1} (last solve)",
        t.derivatives.as_secs_f64() * 1e3,
        t.convexify.as_secs_f64() * 1e3,
        t.qp.as_secs_f64() * 1e3,
        t.line_search.as_secs_f64() * 1e3
    );
    if let Some(p) = dump {
        let text: String = sol.sqp.x.iter().map(|v| format!("{v:.17e}\n")).collect();
        std::fs::write(p, text)?;
    }
    Ok(())
}
