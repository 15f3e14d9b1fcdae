//! The soundness campaign on a serial chain (issue 12 §4): random retargets of a joint
//! library, checked by the joint-space checker and simulated in closed loop under the n-joint
//! disturbance set. Prints a markdown section (and writes `--json-out`); exits 1 on any
//! violation of a sound bound, simulation or check failure, or wrong "feasible".
//!
//! `cargo run --release -p campaign --example joint_soundness -- --robot robots/panda.toml --n 1000 --d-bar 0,1.2`
//!
//! Without `--library` it takes `trajectories/<robot name>.lib` when that joint library
//! exists, else the hand-made reference library ([`campaign::joint::reference_entries`]).

use clap::Parser;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(about = "Random joint-space retargets, checked and simulated under bounded disturbances")]
struct Args {
    /// Robot file (a chain overlay).
    #[arg(long, default_value = "robots/panda.toml")]
    robot: PathBuf,
    /// Joint library (default: trajectories/<robot>.lib, else the hand-made reference library).
    #[arg(long)]
    library: Option<PathBuf>,
    /// Retargets.
    #[arg(long, default_value_t = 1000)]
    n: usize,
    /// Seed of goals and random disturbances.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Disturbance bounds d_bar (N m), comma separated.
    #[arg(long = "d-bar", value_delimiter = ',', default_value = "0")]
    d_bar: Vec<f64>,
    /// Worker threads (0: all cores).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Run the full disturbance set on every k-th retarget (0: never).
    #[arg(long, default_value_t = 50)]
    full_every: usize,
    /// Aimed worst cases per joint beyond the binding interval.
    #[arg(long, default_value_t = 1)]
    aim: usize,
    /// The checker's segments K.
    #[arg(long, default_value_t = 16)]
    segments: usize,
    /// Write the whole result as JSON here.
    #[arg(long)]
    json_out: Option<PathBuf>,
}

fn rooted(p: &Path) -> PathBuf {
    if p.is_absolute() || p.exists() {
        p.to_path_buf()
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(p)
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    let chain = match robot::Chain::from_file(&rooted(&args.robot)) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let default = PathBuf::from(format!("trajectories/{}.lib", chain.model.name));
    let path = args.library.clone().unwrap_or(default.clone());
    let (entries, label) = if rooted(&path).exists() {
        match library::format::joint::read_for_robot(&rooted(&path), &chain.fingerprint(), &chain.model.name)
        {
            Ok(l) => (l.entries, format!("`{}`", path.display())),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        }
    } else if args.library.is_some() {
        eprintln!("error: library {} does not exist", path.display());
        return ExitCode::from(2);
    } else {
        match campaign::joint::reference_entries(&chain) {
            Some(e) => (
                e,
                format!(
                    "hand-made: quintics around `{}-reach` (campaign::joint::reference_entries; `{}` does not exist yet)",
                    chain.model.name,
                    default.display()
                ),
            ),
            None => {
                eprintln!(
                    "error: no library {} and no reference motion for `{}`: pass --library FILE",
                    default.display(),
                    chain.model.name
                );
                return ExitCode::from(2);
            }
        }
    };
    let cfg = campaign::joint::JointConfig {
        retargets: args.n,
        seed: args.seed,
        d_bars: args.d_bar.clone(),
        full_every: args.full_every,
        aim_per_joint: args.aim,
        segments: args.segments,
        progress: true,
        ..Default::default()
    };
    if args.jobs > 0
        && let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(args.jobs)
            .build_global()
    {
        eprintln!("error: thread pool: {e}");
        return ExitCode::from(2);
    }
    eprintln!(
        "joint campaign: {} retargets on {} entries of {label}, d_bar {:?}, seed {}",
        cfg.retargets,
        entries.len(),
        cfg.d_bars,
        cfg.seed
    );
    let r = match campaign::joint::run_joint(&chain, &entries, &cfg) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    print!("{}", campaign::joint::joint_markdown(&r, &label));
    for (case, o) in &r.violations {
        eprintln!(
            "BAD retarget #{} (entry {}, d_bar {}): feasible {}, sim-feasible {}, violations {:?}, failures {:?}, check {:?}\n  {case:?}\n  {o:?}",
            case.index,
            case.entry,
            o.d_bar,
            o.feasible,
            o.sim_feasible,
            o.violations,
            o.failures,
            o.check_error
        );
    }
    if let Some(p) = &args.json_out {
        let tmp = p.with_extension("json.tmp");
        let json = serde_json::to_string_pretty(&r).expect("the result serialises");
        if let Err(e) = std::fs::write(&tmp, json).and_then(|_| std::fs::rename(&tmp, p)) {
            eprintln!("error: writing {}: {e}", p.display());
            return ExitCode::from(2);
        }
    }
    if r.bad() > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}
