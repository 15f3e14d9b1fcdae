//! `ocp-bake --config SPEC --out LIB`: solve every entry of a spec in parallel and write the
//! library.

use super::output::{Shard, ensure_writable};
use super::solve::{Outcome, solve_entry};
use super::spec::{BakeSpec, SpecEntry, cost_name};
use crate::common::{CliError, EXIT_FAILED, EXIT_OK, fmt_num};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use library::{Entry, EntryStatus, Library};
use rayon::prelude::*;
use std::collections::HashMap;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Flags of a bake (`ocp-bake --config SPEC --out LIB`).
#[derive(Debug, Args)]
pub struct BakeArgs {
    /// Bake spec (TOML): robot file, solver settings, [defaults], [[problem]] and [[grid]]
    /// tables. See configs/paper.toml (one problem) and configs/library.toml (a batch).
    #[arg(long, value_name = "SPEC", required = true)]
    pub config: Option<PathBuf>,
    /// Library file to write (atomically: temporary file, then rename). Its folder must exist
    /// and be writable; this is checked before anything is solved.
    #[arg(long, value_name = "LIB", required = true)]
    pub out: Option<PathBuf>,
    /// Entries solved in parallel [default: the number of available cores]. The library is
    /// byte-identical whatever this is.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    pub jobs: Option<u16>,
    /// Keep the entries of an existing --out whose problem hash (problem, robot and solver
    /// settings) matches the spec's, and solve only the rest. Without an existing --out this
    /// is a fresh bake.
    #[arg(long)]
    pub resume: bool,
    /// Bake only slice I of N (0 <= I < N) of the spec's entries: contiguous, in spec order,
    /// sizes differing by at most one. Join the slices with `ocp-bake merge`.
    #[arg(long, value_name = "I/N", value_parser = Shard::parse)]
    pub shard: Option<Shard>,
    /// Exit with code 3 when any entry failed (by default only when every entry failed).
    #[arg(long)]
    pub strict: bool,
}

/// The number of worker threads for `--jobs`.
pub fn jobs_or_default(jobs: Option<u16>) -> usize {
    jobs.map(usize::from)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// Solves `todo` (spec entries) on `jobs` threads, reporting each finished entry through the
/// progress bar (terminal) or one log line (otherwise). Results come back in `todo`'s order.
pub fn solve_all(
    spec: &BakeSpec,
    todo: &[&SpecEntry],
    jobs: usize,
    verb: &str,
) -> Result<Vec<Outcome>, CliError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| CliError::internal(format!("cannot start {jobs} worker threads: {e}")))?;
    let total = todo.len();
    let terminal = std::io::stderr().is_terminal();
    let bar = if terminal && total > 0 {
        let b = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
        b.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:32} {pos}/{len} ({per_sec}, ETA {eta}) {msg}",
            )
            .expect("static template")
            .progress_chars("=> "),
        );
        b.set_message("0 failed");
        b.enable_steady_tick(Duration::from_millis(200));
        Some(b)
    } else {
        None
    };
    let done = AtomicUsize::new(0);
    let failed = AtomicUsize::new(0);
    let outcomes: Vec<Outcome> = pool.install(|| {
        todo.par_iter()
            .map(|e| {
                let o = solve_entry(&spec.arm, e, &spec.solver);
                let k = done.fetch_add(1, Ordering::SeqCst) + 1;
                let f = failed.fetch_add(usize::from(!o.solved()), Ordering::SeqCst) + usize::from(!o.solved());
                match &bar {
                    Some(b) => {
                        b.inc(1);
                        b.set_message(format!("{f} failed"));
                    }
                    None => {
                        let what = match &o.entry.status {
                            EntryStatus::Solved => "solved".to_string(),
                            EntryStatus::Failed { reason } => format!("FAILED: {reason}"),
                        };
                        eprintln!(
                            "ocp-bake: {verb} [{k}/{total}] {} {what} ({} SQP it, {:.2} s; {f} failed so far)",
                            o.entry.name,
                            o.entry.solve.sqp_iterations,
                            o.timing.wall.as_secs_f64()
                        );
                    }
                }
                o
            })
            .collect()
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(outcomes)
}

fn secs(d: Duration) -> String {
    format!("{:.3}", d.as_secs_f64())
}

/// Prints one row per solved entry: the statistics SPEC's solve reports.
fn print_table(outcomes: &[Outcome]) {
    let w = outcomes
        .iter()
        .map(|o| o.entry.name.len())
        .max()
        .unwrap_or(4)
        .max(5);
    println!(
        "{:<w$}  {:<7} {:>5} {:>6} {:>13} {:>10} {:>10} {:>8} {:>8} {:>8} {:>8}",
        "entry",
        "status",
        "SQP",
        "QP it",
        "objective",
        "max defect",
        "KKT rel",
        "total s",
        "deriv s",
        "QP s",
        "LS s"
    );
    for o in outcomes {
        let s = &o.entry.solve;
        let st = if o.solved() { "solved" } else { "FAILED" };
        println!(
            "{:<w$}  {st:<7} {:>5} {:>6} {:>13} {:>10} {:>10} {:>8} {:>8} {:>8} {:>8}",
            o.entry.name,
            s.sqp_iterations,
            s.qp_iterations,
            fmt_num(s.objective, 6),
            format!("{:.2e}", s.max_defect),
            format!("{:.2e}", s.kkt_residual),
            secs(o.timing.wall),
            secs(o.timing.derivatives),
            secs(o.timing.qp),
            secs(o.timing.line_search),
        );
    }
}

/// The closing summary of a set of entries: counts, worst residuals, failures with reasons.
pub fn print_summary(entries: &[Entry]) {
    let solved: Vec<&Entry> = entries
        .iter()
        .filter(|e| e.status == EntryStatus::Solved)
        .collect();
    let failed = entries.len() - solved.len();
    println!(
        "{} entries: {} solved, {failed} failed",
        entries.len(),
        solved.len()
    );
    let worst = |f: fn(&Entry) -> f64| {
        solved
            .iter()
            .max_by(|a, b| f(a).total_cmp(&f(b)))
            .map(|e| (f(e), e.name.clone()))
    };
    if let Some((v, n)) = worst(|e| e.solve.max_defect) {
        println!("worst max defect: {v:.3e} ({n})");
    }
    if let Some((v, n)) = worst(|e| e.solve.kkt_residual) {
        println!("worst KKT residual (relative): {v:.3e} ({n})");
    }
    if let Some((v, n)) = worst(|e| e.solve.sqp_iterations as f64) {
        println!("most SQP iterations: {v} ({n})");
    }
    for e in entries {
        if let EntryStatus::Failed { reason } = &e.status {
            println!("failed: {}: {reason}", e.name);
        }
    }
}

/// Runs a bake.
pub fn run(args: &BakeArgs) -> Result<i32, CliError> {
    let (Some(config), Some(out)) = (&args.config, &args.out) else {
        return Err(CliError::input(
            "a bake needs --config SPEC and --out LIB (see --help)",
        ));
    };
    let t0 = Instant::now();
    let spec = BakeSpec::from_file(config)?;
    let range = args
        .shard
        .map_or(0..spec.entries.len(), |s| s.range(spec.entries.len()));
    let selected = &spec.entries[range.clone()];
    ensure_writable(out, "--out")?;
    let jobs = jobs_or_default(args.jobs);

    // --resume: what the existing output already holds, by problem hash.
    let mut kept: HashMap<[u8; 32], Entry> = HashMap::new();
    if args.resume && out.exists() {
        let old = library::read_for_robot(out, &spec.fingerprint, &spec.arm.name)
            .map_err(|e| CliError::input(format!("--resume: {e}")))?;
        for e in old.entries {
            kept.entry(e.problem_hash).or_insert(e);
        }
    }
    let mut slots: Vec<Option<Entry>> = selected
        .iter()
        .map(|s| {
            kept.get(&s.hash).map(|e| Entry {
                name: s.name.clone(),
                ..e.clone()
            })
        })
        .collect();
    let reused = slots.iter().filter(|s| s.is_some()).count();
    let todo: Vec<&SpecEntry> = selected
        .iter()
        .zip(&slots)
        .filter(|(_, s)| s.is_none())
        .map(|(e, _)| e)
        .collect();

    let shard_note = args.shard.map_or(String::new(), |s| {
        format!(
            ", shard {}/{} = entries {}..{} of {}",
            s.index,
            s.count,
            range.start,
            range.end,
            spec.entries.len()
        )
    });
    eprintln!(
        "ocp-bake: {}: {} entries{shard_note}; solving {} on {jobs} threads",
        spec.path.display(),
        selected.len(),
        todo.len()
    );
    if args.resume {
        println!("reused {reused} entries from {}", out.display());
    }
    let t_solve = Instant::now();
    let outcomes = solve_all(&spec, &todo, jobs, "bake")?;
    let solve_time = t_solve.elapsed();

    let mut it = outcomes.iter();
    for slot in slots.iter_mut().filter(|s| s.is_none()) {
        *slot = Some(it.next().expect("one outcome per unsolved entry").entry.clone());
    }
    let entries: Vec<Entry> = slots.into_iter().map(|s| s.expect("every slot filled")).collect();
    let lib = Library {
        robot_name: spec.arm.name.clone(),
        robot_fingerprint: spec.fingerprint,
        entries,
        constants: Some(deform::WorkspaceConstants::cached(&spec.arm).to_stored()),
    };
    library::write(out, &lib).map_err(|e| CliError::input(e.to_string()))?;

    if !outcomes.is_empty() {
        print_table(&outcomes);
        println!();
    }
    if outcomes.len() == 1 {
        let o = &outcomes[0];
        let p = &o.entry.problem;
        println!(
            "problem {}: tf = {} s, N = {}, cost {}, start {:?}, end {:?}",
            o.entry.name,
            p.tf,
            p.intervals,
            cost_name(p.cost),
            p.start,
            p.end
        );
        println!("status: {}", o.entry.solve.status);
    }
    print_summary(&lib.entries);
    if let Some(o) = outcomes.iter().max_by_key(|o| o.timing.wall) {
        println!(
            "slowest entry: {} ({:.2} s)",
            o.entry.name,
            o.timing.wall.as_secs_f64()
        );
    }
    println!(
        "wrote {} ({} entries, {reused} reused, {} solved now) in {:.1} s ({:.1} s solving on {jobs} threads)",
        out.display(),
        lib.entries.len(),
        outcomes.len(),
        t0.elapsed().as_secs_f64(),
        solve_time.as_secs_f64()
    );
    let failed = lib
        .entries
        .iter()
        .filter(|e| e.status != EntryStatus::Solved)
        .count();
    Ok(if failed > 0 && (args.strict || failed == lib.entries.len()) {
        EXIT_FAILED
    } else {
        EXIT_OK
    })
}
