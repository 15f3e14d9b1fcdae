//! `ocp-bake` on a serial chain: the bake of a joint-space spec ([`bake::joint::JointBake`]),
//! `check` of a joint-space library against its spec, and `info` on one (robot, joint names,
//! per-entry status, objective and iterations; table or JSON). The flags are the task-space
//! commands'; they dispatch here on the spec's robot file or the library's magic bytes.

use super::check::CheckArgs;
use super::info::InfoArgs;
use super::interrupt::Interrupt;
use super::run::{
    BakeArgs, PlanNote, Terminal, finish, guard_files, jobs_or_default, print_plan, stopped_error,
};
use crate::common::{CliError, EXIT_OK, fmt_num, hex, note, print_out, shown};
use crate::outln;
use ::bake::BakeEnd;
use ::bake::joint::{JointBake, JointSpec, check_joint_entries, check_joint_structure};
use ::bake::output::spread_sample;
use library::format::joint as jformat;
use library::{EntryStatus, JointEntry, JointLibrary};
use serde_json::json;
use std::time::Instant;

fn fmt_vec(v: &[f64], prec: usize) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.prec$}")).collect();
    format!("[{}]", parts.join(", "))
}

/// Bakes a joint-space spec (the spec is read; `args.limits` not yet applied).
pub fn bake(args: &BakeArgs, mut spec: JointSpec, t0: Instant) -> Result<i32, CliError> {
    let out = args.out.as_deref().expect("checked by the caller");
    let config = args.config.as_deref().expect("checked by the caller");
    let _lock = guard_files(config, Some(&spec.robot_path), out)?;
    if args.prune {
        return Err(CliError::input(
            "--prune is for planar3 specs; a joint-space --resume keeps every entry of the spec and reuses those whose problem hash matches",
        ));
    }
    args.limits.apply_joint(&mut spec);
    let jobs = jobs_or_default(args.jobs);
    let plan = JointBake::new(&spec, out)
        .jobs(jobs)
        .resume(args.resume)
        .shard(args.shard)
        .checkpoint_every(args.checkpoint_every)
        .plan()?;
    if let Some(partial) = plan.stale_checkpoint() {
        note(&format!(
            "ocp-bake: note: {} holds entries of an interrupted bake; this fresh bake does not use them and replaces the file (pass --resume to use it)",
            partial.display()
        ));
    }
    note(&format!(
        "ocp-bake: robot {} ({} joints: {}) from {}",
        shown(&spec.chain.model.name),
        spec.chain.dof(),
        shown(&spec.chain.joint_names().join(", ")),
        spec.robot_path.display()
    ));
    let mut text = String::new();
    print_plan(
        &mut text,
        args,
        &spec.path,
        PlanNote {
            total: spec.entries.len(),
            range: plan.range(),
            to_solve: plan.to_solve(),
            jobs,
            sources: plan.sources(),
            reused: plan.reused(),
        },
    );
    let interrupt = Interrupt::install();
    let mut progress = Terminal::new("bake", interrupt.clone());
    let report = match plan.run(interrupt.cancel(), &mut progress)? {
        BakeEnd::Done(report) => {
            interrupt.release();
            report
        }
        BakeEnd::Stopped(s) => return Err(stopped_error(&s, &interrupt, out)),
    };
    finish(
        text,
        args,
        &report,
        &report.library.entries,
        t0.elapsed(),
        jobs,
        |e: &JointEntry| {
            let p = &e.problem;
            format!(
                "problem {}: tf = {} s, N = {}, cost {}, start q {}, end q {}, end qd {}",
                shown(&e.name),
                p.tf,
                p.intervals,
                p.cost.name(),
                fmt_vec(&p.start.q, 4),
                fmt_vec(&p.end.q, 4),
                fmt_vec(&p.end.qd, 4)
            )
        },
    )
}

/// `ocp-bake check` of a joint-space library against its joint-space spec.
pub fn check(args: &CheckArgs, mut spec: JointSpec) -> Result<i32, CliError> {
    args.limits.apply_joint(&mut spec);
    let lib_name = shown(&args.library.display().to_string());
    if !jformat::is_joint_library_file(&args.library) && args.library.is_file() {
        return Err(CliError::input(format!(
            "{lib_name}: not a joint-space library, but {} names the chain {}; give the library baked from it",
            shown(&args.config.display().to_string()),
            shown(&spec.robot_path.display().to_string())
        )));
    }
    let lib = jformat::read(&args.library).map_err(|e| CliError::input(e.to_string()))?;
    if let Some(msg) = check_joint_structure(&lib, &spec) {
        return super::check::failed(&lib_name, &msg);
    }
    let k = args.sample.map_or(lib.entries.len(), |k| k as usize);
    let picks = spread_sample(lib.entries.len(), k);
    let jobs = jobs_or_default(args.jobs);
    note(&format!(
        "ocp-bake: check {lib_name}: re-solving {} of {} entries on {jobs} threads",
        picks.len(),
        lib.entries.len()
    ));
    let interrupt = Interrupt::install();
    let mut progress = Terminal::new("check", interrupt.clone());
    let Some(checks) = check_joint_entries(&lib, &spec, &picks, jobs, interrupt.cancel(), &mut progress)?
    else {
        return Err(super::check::interrupted(&interrupt, &lib_name));
    };
    interrupt.release();
    super::check::report(&lib_name, &checks, lib.entries.len())
}

/// Entry `index` (0-based, as `--entry INDEX` takes it) as JSON.
fn entry_json(index: usize, e: &JointEntry) -> serde_json::Value {
    let (status, reason) = match &e.status {
        EntryStatus::Solved => ("solved", None),
        EntryStatus::Failed { reason } => ("failed", Some(reason.clone())),
    };
    let p = &e.problem;
    json!({
        "index": index,
        "name": e.name,
        "problem": {
            "start": { "q": p.start.q, "qd": p.start.qd },
            "end": { "q": p.end.q, "qd": p.end.qd },
            "tf": p.tf, "cost": p.cost.name(), "intervals": p.intervals,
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
        "nodes": e.trajectory.as_ref().map_or(0, |t| t.nodes()),
    })
}

/// `ocp-bake info` on a joint-space library.
pub fn info(args: &InfoArgs) -> Result<i32, CliError> {
    let lib: JointLibrary = jformat::read(&args.library).map_err(|e| CliError::input(e.to_string()))?;
    let solved = lib
        .entries
        .iter()
        .filter(|e| e.status == EntryStatus::Solved)
        .count();
    if args.json {
        let doc = json!({
            "schema_version": super::info::INFO_SCHEMA_VERSION,
            "file": args.library.display().to_string(),
            "kind": "joint",
            "format_version": lib.robot_of("").version,
            "robot": lib.robot_name,
            "robot_fingerprint": hex(&lib.robot_fingerprint),
            "robot_file": lib.robot.as_ref().map(|r| r.file()),
            "joints": lib.joint_names,
            "solved": solved,
            "failed": lib.entries.len() - solved,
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
        "joint-space library {} (format version {})",
        shown(&args.library.display().to_string()),
        lib.robot_of("").version
    );
    let joints: Vec<String> = lib.joint_names.iter().map(|n| shown(n)).collect();
    outln!(
        o,
        "robot {} (fingerprint {}), {} joints: {}",
        shown(&lib.robot_name),
        hex(&lib.robot_fingerprint[..8]),
        lib.dof(),
        joints.join(", ")
    );
    outln!(o, "{}", super::info::carried_words(lib.robot.as_ref()));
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
    let iw = super::info::index_width(lib.entries.len());
    outln!(o, "{}", super::info::INDEX_NOTE);
    outln!(
        o,
        "{:>iw$}  {:<w$}  {:>5} {:>4} {:<20} {:<7} {:>5} {:>6} {:>13} {:>10} {:>10}",
        "#",
        "entry",
        "tf",
        "N",
        "cost",
        "status",
        "SQP",
        "QP it",
        "objective",
        "max defect",
        "KKT rel"
    );
    for (i, e) in lib.entries.iter().enumerate() {
        let p = &e.problem;
        let st = if e.status == EntryStatus::Solved {
            "solved"
        } else {
            "FAILED"
        };
        outln!(
            o,
            "{i:>iw$}  {:<w$}  {:>5} {:>4} {:<20} {st:<7} {:>5} {:>6} {:>13} {:>10} {:>10}",
            shown(&e.name),
            p.tf,
            p.intervals,
            p.cost.name(),
            e.solve.sqp_iterations,
            e.solve.qp_iterations,
            fmt_num(e.solve.objective, 6),
            format!("{:.2e}", e.solve.max_defect),
            format!("{:.2e}", e.solve.kkt_residual),
        );
        if let EntryStatus::Failed { reason } = &e.status {
            outln!(o, "{:>iw$}  {:<w$}  reason: {}", "", "", shown(reason));
        }
    }
    print_out(&out, "the library's listing")?;
    Ok(EXIT_OK)
}
