//! `ocp-bake info LIB [--json]`: what a library holds.

use crate::common::{CliError, EXIT_OK, fmt_num, print_out, shown};
use crate::outln;
use clap::Args;
use library::{Entry, EntryStatus};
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

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn entry_json(e: &Entry) -> serde_json::Value {
    let (status, reason) = match &e.status {
        EntryStatus::Solved => ("solved", None),
        EntryStatus::Failed { reason } => ("failed", Some(reason.clone())),
    };
    let p = &e.problem;
    json!({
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
    })
}

/// Runs `ocp-bake info`.
pub fn run(args: &InfoArgs) -> Result<i32, CliError> {
    super::guard::input_file("LIB", &args.library)?;
    if library::format::joint::is_joint_library_file(&args.library) {
        return super::joint::info(args);
    }
    // The header and the index first (what `deform` reads), then the entries: a file that is
    // no library is refused after its first bytes, whatever its size.
    let lib = library::LibraryFile::open(&args.library)
        .and_then(library::LibraryFile::into_library)
        .map_err(|e| CliError::input(e.to_string()))?;
    // open() refuses every other version
    let version = library::format::FORMAT_VERSION;
    let solved = lib
        .entries
        .iter()
        .filter(|e| e.status == EntryStatus::Solved)
        .count();
    if args.json {
        let doc = json!({
            "file": args.library.display().to_string(),
            "format_version": version,
            "robot": lib.robot_name,
            "robot_fingerprint": hex(&lib.robot_fingerprint),
            "solved": solved,
            "failed": lib.entries.len() - solved,
            "entries": lib.entries.iter().map(entry_json).collect::<Vec<_>>(),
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
        "robot {} (fingerprint {})",
        shown(&lib.robot_name),
        hex(&lib.robot_fingerprint[..8])
    );
    outln!(
        o,
        "{} entries: {solved} solved, {} failed",
        lib.entries.len(),
        lib.entries.len() - solved
    );
    let w = lib
        .entries
        .iter()
        .map(|e| shown(&e.name).len())
        .max()
        .unwrap_or(4)
        .max(5);
    outln!(
        o,
        "{:<w$}  {:>5} {:>4} {:<20} {:<34} {:<7} {:>13} {:>10} {:>10}",
        "entry",
        "tf",
        "N",
        "cost",
        "end (x, y, phi, xd, yd, phid)",
        "status",
        "objective",
        "max defect",
        "KKT rel"
    );
    for e in &lib.entries {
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
            "{:<w$}  {:>5} {:>4} {:<20} {:<34} {st:<7} {:>13} {:>10} {:>10}",
            shown(&e.name),
            p.tf,
            p.intervals,
            p.cost.name(),
            end,
            fmt_num(e.solve.objective, 6),
            format!("{:.2e}", e.solve.max_defect),
            format!("{:.2e}", e.solve.kkt_residual),
        );
        if let EntryStatus::Failed { reason } = &e.status {
            outln!(o, "{:<w$}  reason: {}", "", shown(reason));
        }
    }
    print_out(&out, "the library's listing")?;
    Ok(EXIT_OK)
}
