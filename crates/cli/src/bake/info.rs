//! `ocp-bake info LIB [--json]`: what a library holds.

use crate::common::{CliError, EXIT_OK, fmt_num, hex, print_out, shown};
use crate::outln;
use clap::Args;
use library::{Entry, EntryStatus, Optimality, Start, StartRecord};
use serde_json::json;
use std::path::PathBuf;

/// Flags of `ocp-bake info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// Library file.
    #[arg(value_name = "LIB")]
    pub library: PathBuf,
    /// Print one JSON document instead of tables.
    #[arg(long)]
    pub json: bool,
}

/// Version of `info --json`'s layout (both library kinds); bumped on any incompatible change.
pub const INFO_SCHEMA_VERSION: u32 = 1;

fn start_json(s: &Start) -> serde_json::Value {
    match s {
        Start::Spec => json!({"kind": "spec"}),
        Start::Neighbour { axis, step } => json!({"kind": "neighbour", "axis": axis.name(), "step": step}),
        Start::Diagonal { axes, steps } => json!({
            "kind": "diagonal",
            "axes": [axes[0].name(), axes[1].name()],
            "steps": steps
        }),
        Start::Refined { axis, step } => json!({"kind": "refined", "axis": axis.name(), "step": step}),
    }
}

fn optimality_json(o: &Optimality) -> serde_json::Value {
    let (warm_n, warm_sum) = o.warm_iterations();
    json!({
        "second_order": o.second_order.name(),
        "winner": o.winning_start().map(|s| s.start.to_string()),
        "sqp_iterations_spec_start": o.spec_iterations(),
        "warm_starts": warm_n,
        "sqp_iterations_warm_starts": warm_sum,
        "starts": o.starts.iter().map(|s: &StartRecord| json!({
            "start": start_json(&s.start),
            "name": s.start.to_string(),
            "solved": s.solved,
            "objective": s.objective,
            "sqp_iterations": s.sqp_iterations,
            "second_order": s.second_order.name(),
        })).collect::<Vec<_>>(),
    })
}

/// The entry's multi-start in a few words: the winning start, the iterations from the spec's
/// guess and the mean of the warm starts'.
fn starts_words(o: &Optimality) -> String {
    if o.starts.is_empty() {
        return "-".into();
    }
    let won = o
        .winning_start()
        .map_or("none".to_string(), |s| s.start.to_string());
    let spec = o.spec_iterations().map_or("-".to_string(), |n| n.to_string());
    let (n, sum) = o.warm_iterations();
    let warm = if n == 0 {
        "-".to_string()
    } else {
        format!("{:.1}", sum as f64 / n as f64)
    };
    format!(
        "{won} ({}/{}) {spec}/{warm}",
        o.starts.iter().filter(|s| s.solved).count(),
        o.starts.len()
    )
}

/// Entry `index` (0-based, as `--entry INDEX` takes it) as JSON.
fn entry_json(index: usize, e: &Entry) -> serde_json::Value {
    let (status, reason) = match &e.status {
        EntryStatus::Solved => ("solved", None),
        EntryStatus::Failed { reason } => ("failed", Some(reason.clone())),
    };
    let p = &e.problem;
    json!({
        "index": index,
        "name": e.name,
        "problem": {
            "start": p.start, "end": p.end, "tf": p.tf, "cost": p.cost.name(),
            "intervals": p.intervals, "time_weight": p.time_weight,
        },
        "problem_hash": hex(&e.problem_hash),
        "status": status,
        "reason": reason,
        "solver_status": e.solve.status,
        "sqp_iterations": e.solve.sqp_iterations,
        "qp_iterations": e.solve.qp_iterations,
        "objective": e.solve.objective,
        "max_defect": e.solve.max_defect,
        "kkt_residual": e.solve.kkt_residual,
        "nodes": e.trajectory.as_ref().map_or(0, |t| t.t.len()),
        "interval_summaries": e.intervals.len(),
        "optimality": optimality_json(&e.optimality),
    })
}

/// The line above an entry table: what its first column is.
pub const INDEX_NOTE: &str =
    "# is the entry's index, 0-based: what `--entry INDEX` of deform, plot and export takes";

/// Width of the index column for `n` entries (at least the header's `#`).
pub fn index_width(n: usize) -> usize {
    n.saturating_sub(1).to_string().len()
}

/// Whether the library carries its robot, in words for the listing.
pub fn carried_words(robot: Option<&library::RobotFile>) -> String {
    match robot {
        Some(r) => format!("robot file carried (baked from {})", shown(r.file())),
        None => {
            "robot file not carried (an older format: pass --robot, or attach it with `ocp-bake upgrade`)"
                .into()
        }
    }
}

/// Runs `ocp-bake info`.
pub fn run(args: &InfoArgs) -> Result<i32, CliError> {
    super::guard::input_file("LIB", &args.library)?;
    if library::format::joint::is_joint_library_file(&args.library) {
        return super::joint::info(args);
    }
    // The header and the index first (what `deform` reads), then the entries: a file that is
    // no library is refused after its first bytes, whatever its size.
    let file = library::LibraryFile::open(&args.library).map_err(|e| CliError::input(e.to_string()))?;
    let version = file.version();
    let lib = file.into_library().map_err(|e| CliError::input(e.to_string()))?;
    let solved = lib
        .entries
        .iter()
        .filter(|e| e.status == EntryStatus::Solved)
        .count();
    let so = |v: library::SecondOrder| {
        lib.entries
            .iter()
            .filter(|e| e.optimality.second_order == v)
            .count()
    };
    let verified = so(library::SecondOrder::LocalMinimum);
    let (spec_iters, spec_n) = lib
        .entries
        .iter()
        .filter_map(|e| e.optimality.spec_iterations())
        .fold((0u64, 0usize), |(s, n), k| (s + u64::from(k), n + 1));
    let (warm_iters, warm_n) = lib.entries.iter().fold((0u64, 0usize), |(s, n), e| {
        let (k, sum) = e.optimality.warm_iterations();
        (s + sum, n + k)
    });
    let won_warm = lib
        .entries
        .iter()
        .filter(|e| {
            e.optimality
                .winning_start()
                .is_some_and(|s| s.start != Start::Spec)
        })
        .count();
    let mean = |s: u64, n: usize| (n > 0).then(|| s as f64 / n as f64);
    if args.json {
        let doc = json!({
            "schema_version": INFO_SCHEMA_VERSION,
            "file": args.library.display().to_string(),
            "format_version": version,
            "robot": lib.robot_name,
            "robot_fingerprint": hex(&lib.robot_fingerprint),
            "robot_file": lib.robot.as_ref().map(|r| r.file()),
            "solved": solved,
            "failed": lib.entries.len() - solved,
            "second_order": {
                "local_minimum": verified,
                "inconclusive": so(library::SecondOrder::Inconclusive),
                "saddle": so(library::SecondOrder::Saddle),
                "not_checked": so(library::SecondOrder::NotChecked),
            },
            "multistart": {
                "won_by_warm_start": won_warm,
                "spec_start_solves": spec_n,
                "mean_sqp_iterations_spec_start": mean(spec_iters, spec_n),
                "warm_start_solves": warm_n,
                "mean_sqp_iterations_warm_start": mean(warm_iters, warm_n),
            },
            "entry_index_base": 0,
            "entries": lib.entries.iter().enumerate().map(|(i, e)| entry_json(i, e)).collect::<Vec<_>>(),
        });
        let mut text = serde_json::to_string_pretty(&doc).map_err(|e| CliError::internal(e.to_string()))?;
        text.push('\n');
        print_out(&text, "the library's listing")?;
        return Ok(EXIT_OK);
    }
    let mut out = String::new();
    let o = &mut out;
    outln!(
        o,
        "library {} (format version {version})",
        shown(&args.library.display().to_string())
    );
    outln!(
        o,
        "robot {} (fingerprint {}), {}",
        shown(&lib.robot_name),
        hex(&lib.robot_fingerprint[..8]),
        carried_words(lib.robot.as_ref())
    );
    outln!(
        o,
        "{} entries: {solved} solved, {} failed",
        lib.entries.len(),
        lib.entries.len() - solved
    );
    outln!(
        o,
        "second-order check: {verified} local minima, {} inconclusive, {} saddles, {} not checked",
        so(library::SecondOrder::Inconclusive),
        so(library::SecondOrder::Saddle),
        so(library::SecondOrder::NotChecked)
    );
    let per = |s: u64, n: usize| mean(s, n).map_or("-".to_string(), |m| format!("{m:.1}"));
    outln!(
        o,
        "multi-start: {won_warm} entries won by a warm start; SQP iterations per solve {} from the spec's guess ({spec_n} solves), {} from a neighbour's solution ({warm_n} solves)",
        per(spec_iters, spec_n),
        per(warm_iters, warm_n)
    );
    let w = lib
        .entries
        .iter()
        .map(|e| shown(&e.name).len())
        .max()
        .unwrap_or(4)
        .max(5);
    let iw = index_width(lib.entries.len());
    outln!(o, "{}", INDEX_NOTE);
    outln!(
        o,
        "{:>iw$}  {:<w$}  {:>5} {:>4} {:<20} {:<34} {:<7} {:>13} {:>10} {:>10}  {:<13} start (solved/tried) iters spec/warm",
        "#",
        "entry",
        "tf",
        "N",
        "cost",
        "end (x, y, phi, xd, yd, phid)",
        "status",
        "objective",
        "max defect",
        "KKT rel",
        "2nd order",
    );
    for (i, e) in lib.entries.iter().enumerate() {
        let p = &e.problem;
        let end = p
            .end
            .iter()
            .map(|v| format!("{v:.3}"))
            .collect::<Vec<_>>()
            .join(",");
        let st = if e.status == EntryStatus::Solved {
            "solved"
        } else {
            "FAILED"
        };
        outln!(
            o,
            "{i:>iw$}  {:<w$}  {:>5} {:>4} {:<20} {:<34} {st:<7} {:>13} {:>10} {:>10}  {:<13} {}",
            shown(&e.name),
            p.tf,
            p.intervals,
            p.cost.name(),
            end,
            fmt_num(e.solve.objective, 6),
            format!("{:.2e}", e.solve.max_defect),
            format!("{:.2e}", e.solve.kkt_residual),
            e.optimality.second_order.name(),
            starts_words(&e.optimality),
        );
        if let EntryStatus::Failed { reason } = &e.status {
            outln!(o, "{:>iw$}  {:<w$}  reason: {}", "", "", shown(reason));
        }
    }
    print_out(&out, "the library's listing")?;
    Ok(EXIT_OK)
}
