//! `ocp-bake check LIB --config SPEC [--sample K] [--optimality]`: re-solve entries and fail on
//! drift ([`bake::check`](mod@bake::check)). This is how CI guards the committed libraries against
//! changes of the solver, the model or the spec that were not followed by a re-bake. With
//! `--optimality`, the entries are re-solved from every start (the bake's and the neighbours'
//! stored solutions) and fail when a stored one is worse than the best found.

use super::interrupt::Interrupt;
use super::run::{SolverLimits, Terminal, jobs_or_default};
use crate::common::{CliError, EXIT_FAILED, EXIT_OK, note, one_line, print_err, print_out, shown};
use crate::outln;
use ::bake::check::TOL_OPTIMALITY_REL;
use ::bake::output::spread_sample;
use ::bake::{AnySpec, check_entries, check_optimality, check_structure};
use clap::Args;
use std::path::PathBuf;

/// Flags of `ocp-bake check`.
#[derive(Debug, Args)]
#[command(after_help = "\
Drift tolerances (exit 3 when any is exceeded):
  objective        |J_new - J_lib| <= 1e-6 |J_lib|
  torques          |tau_new - tau_lib| <= 1e-5 tau_max,i at every node and joint
  node states      |x_new - x_lib|, |xd_new - xd_lib| <= 1e-5 at every node
  boundary states  stored first/last node within 1e-7 of the spec's start/end (docs/method.md §3: 1e-8 when solved)
  status           solved/failed as stored (failure reasons may differ in words)
  summaries        stored interval summaries within 1e-9 (relative) of ones recomputed from the stored trajectory
Also exit 3 when the library's robot, entry names, order or problem hashes differ from the spec.

--optimality (planar3 libraries): each sampled entry is re-solved from every start: the
bake's multi-start (the spec's guess and each grid neighbour's solution from it) and each
neighbour's stored solution; exit 3 when a stored objective exceeds the best found by more
than 1e-6 relative, or a failed entry is solved from some start.")]
pub struct CheckArgs {
    /// Library file to check.
    #[arg(value_name = "LIB")]
    pub library: PathBuf,
    /// The spec the library was baked from.
    #[arg(long, value_name = "SPEC")]
    pub config: PathBuf,
    /// Re-solve K entries, spread evenly over the library [default: all].
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u32).range(1..))]
    pub sample: Option<u32>,
    /// Entries solved in parallel [default: the number of available cores].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    pub jobs: Option<u16>,
    /// Re-solve from every start and fail when a stored entry is worse than the best found
    /// (instead of the drift check).
    #[arg(long)]
    pub optimality: bool,
    #[command(flatten)]
    pub limits: SolverLimits,
}

/// Runs `ocp-bake check`.
pub fn run(args: &CheckArgs) -> Result<i32, CliError> {
    super::guard::input_files(&[("--config", &args.config), ("LIB", &args.library)])?;
    let mut spec = match AnySpec::from_file(&args.config)? {
        AnySpec::Task(s) => s,
        AnySpec::Joint(_) if args.optimality => {
            return Err(CliError::input(format!(
                "--optimality: {} is a joint-space spec, whose bake has no multi-start; check it without --optimality",
                args.config.display()
            )));
        }
        AnySpec::Joint(s) => return super::joint::check(args, s),
    };
    args.limits.apply(&mut spec);
    if library::format::joint::is_joint_library_file(&args.library) {
        return Err(CliError::input(format!(
            "{}: a joint-space library, but {} is a planar3 spec; give the spec it was baked from",
            args.library.display(),
            args.config.display()
        )));
    }
    let lib = library::read(&args.library).map_err(|e| CliError::input(e.to_string()))?;
    let lib_name = shown(&args.library.display().to_string());
    // The verdict line is the result: when stderr cannot take it, that is exit 1, not 3.
    if let Some(msg) = check_structure(&lib, &spec) {
        return failed(&lib_name, &msg);
    }
    let k = args.sample.map_or(lib.entries.len(), |k| k as usize);
    let picks = spread_sample(lib.entries.len(), k);
    let jobs = jobs_or_default(args.jobs);
    note(&format!(
        "ocp-bake: check {lib_name}: re-solving {} of {} entries on {jobs} threads",
        picks.len(),
        lib.entries.len()
    ));
    // Nothing to keep from a stopped check: stop at once, writing nothing.
    let interrupt = Interrupt::install();
    let mut progress = Terminal::new("check", interrupt.clone());
    if args.optimality {
        let Some(checks) = check_optimality(&lib, &spec, &picks, jobs, interrupt.cancel(), &mut progress)?
        else {
            return Err(interrupted(&interrupt, &lib_name));
        };
        interrupt.release();
        let mut worse = 0;
        let mut out = String::new();
        for c in &checks {
            match &c.failure {
                None => outln!(
                    out,
                    "ok     {} (stored {}, best {} from start {}; {} of {} starts solved)",
                    shown(&c.name),
                    c.stored,
                    c.best,
                    if c.best_start.is_empty() {
                        "-"
                    } else {
                        &c.best_start
                    },
                    c.solved,
                    c.tried
                ),
                Some(why) => {
                    worse += 1;
                    outln!(out, "WORSE  {}: {}", shown(&c.name), one_line(why));
                }
            }
        }
        if worse > 0 {
            print_out(&out, "the optimality report")?;
            return failed(
                &lib_name,
                &format!(
                    "{worse} of {} re-solved entries are worse than the best start found (tolerance {TOL_OPTIMALITY_REL:.0e} relative; see above)",
                    picks.len()
                ),
            );
        }
        outln!(
            out,
            "optimality check passed: {} of {} entries within {TOL_OPTIMALITY_REL:.0e} (relative) of the best start found",
            picks.len(),
            lib.entries.len()
        );
        print_out(&out, "the check's report (verdict: passed)")?;
        return Ok(EXIT_OK);
    }
    let Some(checks) = check_entries(&lib, &spec, &picks, jobs, interrupt.cancel(), &mut progress)? else {
        return Err(interrupted(&interrupt, &lib_name));
    };
    interrupt.release();
    report(&lib_name, &checks, lib.entries.len())
}

/// The error of a check stopped by a signal (its exit code is the signal's); nothing is written.
pub fn interrupted(interrupt: &Interrupt, lib_name: &str) -> CliError {
    let signal = interrupt.signal().unwrap_or(super::interrupt::Signal::Interrupt);
    CliError {
        code: signal.exit_code(),
        message: format!(
            "check of {lib_name} interrupted by {}; nothing was written",
            signal.name()
        ),
    }
}

/// The failed verdict of a check: one line on stderr and exit 1 (exit 1 as well, with its own
/// message, when stderr cannot take the line: the verdict is the result).
pub fn failed(lib_name: &str, msg: &str) -> Result<i32, CliError> {
    print_err(
        &format!("ocp-bake: check failed: {lib_name}: {}", one_line(msg)),
        "the verdict (check failed)",
    )?;
    Ok(EXIT_FAILED)
}

/// Prints one line per re-solved entry and the verdict (both library kinds): exit 0 when every
/// entry is within tolerance, 1 when one drifted.
pub fn report(lib_name: &str, checks: &[::bake::EntryCheck], entries: usize) -> Result<i32, CliError> {
    let mut drifted = 0;
    let mut out = String::new();
    for c in checks {
        if c.drift.is_empty() {
            outln!(out, "ok     {} ({})", shown(&c.name), c.detail);
        } else {
            drifted += 1;
            outln!(
                out,
                "DRIFT  {}: {}",
                shown(&c.name),
                one_line(&c.drift.join("; "))
            );
        }
    }
    if drifted > 0 {
        print_out(&out, "the drift report")?;
        return failed(
            lib_name,
            &format!(
                "{drifted} of {} re-solved entries drifted past the tolerances (see above); re-bake it",
                checks.len()
            ),
        );
    }
    outln!(
        out,
        "check passed: {} of {entries} entries re-solved within tolerance",
        checks.len()
    );
    print_out(&out, "the check's report (verdict: passed)")?;
    Ok(EXIT_OK)
}
