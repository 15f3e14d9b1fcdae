//! `ocp-bake --config SPEC --out LIB`: the flags of a bake, its progress on the terminal and
//! its tables; the bake itself is [`bake::Bake`].
//!
//! Work is never lost to an interruption or a full disk: the entries finished so far go to a
//! checkpoint (`<out>.partial`); `--out` is written once, complete, through a rename;
//! SIGINT/SIGTERM stop the batch between entries ([`super::interrupt`]).

use super::interrupt::Interrupt;
use crate::common::{CliError, EXIT_FAILED, EXIT_OK, fmt_num, note, print_out, shown};
use crate::outln;
use ::bake::joint::JointSpec;
use ::bake::output::Shard;
use ::bake::spec::MAX_ITER_LIMIT;
use ::bake::spec::SolverConfig;
use ::bake::{
    AnySpec, Bake, BakeEnd, BakeReport, BakeSpec, BakedEntry, Finished, Outcome, Progress, Stopped,
};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use library::{Entry, EntryStatus, SolveRecord};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Flags of a bake (`ocp-bake --config SPEC --out LIB`).
// the flags' docs are clap's help text, where `[defaults]` names a TOML table, not a link
#[allow(rustdoc::broken_intra_doc_links)]
#[derive(Debug, Args)]
pub struct BakeArgs {
    /// Bake spec (TOML): robot file, solver settings, [defaults], [[problem]] and [[grid]]
    /// tables. See configs/paper.toml (one problem) and configs/library.toml (a batch).
    #[arg(long, value_name = "SPEC", required = true)]
    pub config: Option<PathBuf>,
    /// Library file to write (atomically: temporary file, then rename), only once every entry
    /// is done. Its folder must exist, be writable and have room for it and its checkpoint;
    /// this is checked before anything is solved.
    #[arg(short = 'o', long, value_name = "LIB", required = true)]
    pub out: Option<PathBuf>,
    /// Entries solved in parallel [default: the number of available cores]. The library is
    /// byte-identical whatever this is.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    pub jobs: Option<u16>,
    /// Keep the entries of an existing --out and of its checkpoint LIB.partial (left by an
    /// interrupted bake) whose problem hash (problem, robot and solver settings) matches the
    /// spec's, and solve only the rest (and entries a --max-time stopped). Without either
    /// file this is a fresh bake.
    #[arg(long)]
    pub resume: bool,
    /// With --resume: drop the entries of --out and its checkpoint that the spec (or the
    /// shard) no longer defines. Without it such a resume is refused, naming them.
    #[arg(long, requires = "resume")]
    pub prune: bool,
    /// Bake only slice I of N (0 <= I < N) of the spec's entries: contiguous, in spec order,
    /// sizes differing by at most one. Join the slices with `ocp-bake merge`.
    #[arg(long, value_name = "I/N", value_parser = Shard::parse)]
    pub shard: Option<Shard>,
    /// Exit with code 3 when any entry failed (by default only when every entry failed).
    #[arg(long)]
    pub strict: bool,
    /// Rewrite the checkpoint LIB.partial (every entry finished so far) at most every SECS
    /// seconds while the bake runs; 0: after every entry. It is also written on SIGINT/SIGTERM
    /// and when --out cannot be written, and removed once --out is.
    #[arg(
        long,
        value_name = "SECS",
        default_value = "30",
        value_parser = parse_checkpoint_every,
        allow_hyphen_values = true
    )]
    pub checkpoint_every: Duration,
    #[command(flatten)]
    pub limits: SolverLimits,
}

/// Per-entry solver limits, shared by a bake and `check`.
#[allow(rustdoc::broken_intra_doc_links)] // help text: `[solver]` is a TOML table
#[derive(Debug, Clone, Default, Args)]
pub struct SolverLimits {
    /// SQP iteration limit per entry [default: the spec's [solver] max_iter, else 200]. It is
    /// part of every problem hash, so --resume solves entries baked with another limit again
    /// and `check` needs the same value.
    #[arg(
        long,
        value_name = "N",
        value_parser = clap::value_parser!(u32).range(1..=MAX_ITER_LIMIT as i64),
        allow_hyphen_values = true
    )]
    pub max_iter: Option<u32>,
    /// Wall-clock limit per entry (seconds, > 0) [default: none]. An entry that reaches it is
    /// stored as failed ("time limit reached") and the batch goes on. Off by default because
    /// it makes the library depend on the machine and its load: with it, two machines may
    /// bake different libraries. --resume solves such entries again.
    #[arg(long, value_name = "SECS", value_parser = parse_max_time, allow_hyphen_values = true)]
    pub max_time: Option<Duration>,
}

impl SolverLimits {
    /// Applies the limits to `spec` (recomputing its problem hashes).
    pub fn apply(&self, spec: &mut BakeSpec) {
        spec.set_solver(self.over(&spec.solver));
    }

    /// Applies the limits to a joint-space spec (recomputing its problem hashes).
    pub fn apply_joint(&self, spec: &mut JointSpec) {
        spec.set_solver(self.over(&spec.solver));
    }

    /// The spec's solver settings with these limits over them.
    fn over(&self, base: &SolverConfig) -> SolverConfig {
        let mut solver = base.clone();
        if let Some(n) = self.max_iter {
            solver.max_iter = n as usize;
        }
        solver.max_time = self.max_time;
        solver
    }
}

fn seconds(text: &str, example: &str) -> Result<f64, String> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a number of seconds (e.g. {example})"))?;
    if !v.is_finite() || v > 1e9 {
        return Err(format!(
            "`{text}` is not a finite number of seconds (e.g. {example})"
        ));
    }
    Ok(v)
}

/// Parses `--max-time`: seconds, finite and > 0.
pub fn parse_max_time(text: &str) -> Result<Duration, String> {
    let v = seconds(text, "--max-time 60")?;
    if v <= 0.0 {
        return Err(format!(
            "{v} s: the time limit must be > 0 (omit --max-time for none)"
        ));
    }
    Ok(Duration::from_secs_f64(v))
}

/// Parses `--checkpoint-every`: seconds, finite and >= 0.
pub fn parse_checkpoint_every(text: &str) -> Result<Duration, String> {
    let v = seconds(text, "--checkpoint-every 30")?;
    if v < 0.0 {
        return Err(format!("{v} s: the interval must be >= 0 (0: after every entry)"));
    }
    Ok(Duration::from_secs_f64(v))
}

/// The number of worker threads for `--jobs`.
pub fn jobs_or_default(jobs: Option<u16>) -> usize {
    jobs.map(usize::from)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// A batch's progress on stderr: a bar on a terminal, otherwise one line per finished entry.
pub struct Terminal {
    verb: &'static str,
    interrupt: Interrupt,
    bar: Option<ProgressBar>,
}

impl Terminal {
    /// Progress of a batch that `verb`s (bake, check), stopped by `interrupt`'s signals.
    pub fn new(verb: &'static str, interrupt: Interrupt) -> Self {
        Self {
            verb,
            interrupt,
            bar: None,
        }
    }

    fn say(&self, line: &str) {
        match &self.bar {
            Some(b) => b.suspend(|| note(line)),
            None => note(line),
        }
    }
}

impl Progress for Terminal {
    fn started(&mut self, total: usize) {
        self.bar = std::io::stderr().is_terminal().then(|| {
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
            b
        });
    }

    fn finished(&mut self, done: usize, total: usize, failed: usize, o: &Finished<'_>) {
        match &self.bar {
            Some(b) => {
                b.inc(1);
                b.set_message(format!("{failed} failed"));
            }
            None => {
                let what = match o.status {
                    EntryStatus::Solved => "solved".to_string(),
                    EntryStatus::Failed { reason } => format!("FAILED: {reason}"),
                };
                note(&format!(
                    "ocp-bake: {} [{done}/{total}] {} {what} ({} SQP it, {:.2} s; {failed} failed so far)",
                    self.verb,
                    shown(o.name),
                    o.solve.sqp_iterations,
                    o.timing.wall.as_secs_f64()
                ));
            }
        }
    }

    fn stopping(&mut self, in_flight: usize) {
        let name = self.interrupt.signal().map_or("stop request", |s| s.name());
        self.say(&format!(
            "ocp-bake: {name}: finishing the {in_flight} entries in flight, then stopping (send it again to stop now)"
        ));
    }

    fn warning(&mut self, message: &str) {
        self.say(&format!("ocp-bake: warning: {message}"));
    }

    fn ended(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }
}

fn secs(d: Duration) -> String {
    format!("{:.3}", d.as_secs_f64())
}

/// One row per solved entry: the statistics each solve reports.
pub fn print_table<E: BakedEntry>(out: &mut String, outcomes: &[Outcome<E>]) {
    let w = outcomes
        .iter()
        .map(|o| shown(o.entry.name()).len())
        .max()
        .unwrap_or(4)
        .max(5);
    outln!(
        out,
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
        let s = o.entry.solve();
        let st = if o.solved() { "solved" } else { "FAILED" };
        outln!(
            out,
            "{:<w$}  {st:<7} {:>5} {:>6} {:>13} {:>10} {:>10} {:>8} {:>8} {:>8} {:>8}",
            shown(o.entry.name()),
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
pub fn print_summary<E: BakedEntry>(out: &mut String, entries: &[E]) {
    let solved: Vec<&E> = entries
        .iter()
        .filter(|e| *e.status() == EntryStatus::Solved)
        .collect();
    let failed = entries.len() - solved.len();
    outln!(
        out,
        "{} entries: {} solved, {failed} failed",
        entries.len(),
        solved.len()
    );
    let worst = |f: fn(&SolveRecord) -> f64| {
        solved
            .iter()
            .max_by(|a, b| f(a.solve()).total_cmp(&f(b.solve())))
            .map(|e| (f(e.solve()), shown(e.name())))
    };
    if let Some((v, n)) = worst(|s| s.max_defect) {
        outln!(out, "worst max defect: {v:.3e} ({n})");
    }
    if let Some((v, n)) = worst(|s| s.kkt_residual) {
        outln!(out, "worst KKT residual (relative): {v:.3e} ({n})");
    }
    if let Some((v, n)) = worst(|s| s.sqp_iterations as f64) {
        outln!(out, "most SQP iterations: {v} ({n})");
    }
    for e in entries {
        if let EntryStatus::Failed { reason } = e.status() {
            outln!(out, "failed: {}: {}", shown(e.name()), shown(reason));
        }
    }
}

/// The one-line error of a bake a signal stopped (exit 130 or 143).
pub fn stopped_error(s: &Stopped, interrupt: &Interrupt, out: &std::path::Path) -> CliError {
    let signal = interrupt.signal().unwrap_or(super::interrupt::Signal::Interrupt);
    let n = s.finished;
    let what = if n == 0 {
        " before any entry finished, so there was nothing to save".to_string()
    } else if s.saved {
        format!(
            ": {n} of {} entries are saved in {}; run the same command with --resume to solve the other {}",
            s.selected,
            s.checkpoint.display(),
            s.selected - n
        )
    } else {
        format!(
            ": the checkpoint {} could not be written ({}), so the {n} finished entries are lost",
            s.checkpoint.display(),
            s.checkpoint_error.as_deref().unwrap_or("unknown error")
        )
    };
    CliError {
        code: signal.exit_code(),
        message: format!(
            "interrupted by {}{what}; {} was not touched",
            signal.name(),
            out.display()
        ),
    }
}

/// What [`print_plan`] reports of a planned bake.
#[derive(Debug, Clone)]
pub struct PlanNote<'a> {
    /// Entries of the spec.
    pub total: usize,
    /// The entries this bake covers.
    pub range: std::ops::Range<usize>,
    /// How many it solves.
    pub to_solve: usize,
    /// Worker threads.
    pub jobs: usize,
    /// Where the reused entries come from.
    pub sources: &'a [PathBuf],
    /// How many are reused.
    pub reused: usize,
}

/// The note on a bake's selection: entries, shard, how many to solve, and (with --resume)
/// where the reused ones come from.
pub fn print_plan(
    out_text: &mut String,
    args: &BakeArgs,
    spec_path: &std::path::Path,
    plan_note: PlanNote<'_>,
) {
    let PlanNote {
        total,
        range,
        to_solve,
        jobs,
        sources,
        reused,
    } = plan_note;
    let out = args.out.as_deref().unwrap_or(std::path::Path::new(""));
    let shard_note = args.shard.map_or(String::new(), |s| {
        format!(
            ", shard {}/{} = entries {}..{} of {total}",
            s.index, s.count, range.start, range.end,
        )
    });
    note(&format!(
        "ocp-bake: {}: {} entries{shard_note}; solving {to_solve} on {jobs} threads",
        spec_path.display(),
        range.len(),
    ));
    if args.resume {
        let from = if sources.is_empty() {
            out.display().to_string()
        } else {
            sources
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(" and ")
        };
        outln!(out_text, "reused {reused} entries from {from}");
    }
}

/// The closing lines of a bake and its exit code: table, summary, slowest entry, the file.
/// `text` holds the report's earlier lines; the whole report goes to stdout at once,
/// checked (a lost report is exit 1; the library is written by then).
pub fn finish<L, E: BakedEntry>(
    mut text: String,
    args: &BakeArgs,
    report: &BakeReport<L, E>,
    entries: &[E],
    elapsed: Duration,
    jobs: usize,
    single: impl Fn(&E) -> String,
) -> Result<i32, CliError> {
    let (outcomes, reused, solve_time) = (&report.outcomes, report.reused, report.solve_time);
    let out = args.out.as_deref().unwrap_or(std::path::Path::new(""));
    let o = &mut text;
    if !outcomes.is_empty() {
        print_table(o, outcomes);
        outln!(o);
    }
    if outcomes.len() == 1 {
        let e = &outcomes[0].entry;
        outln!(o, "{}", single(e));
        outln!(o, "status: {}", shown(&e.solve().status));
    }
    print_summary(o, entries);
    if let Some(s) = outcomes.iter().max_by_key(|s| s.timing.wall) {
        outln!(
            o,
            "slowest entry: {} ({:.2} s)",
            shown(s.entry.name()),
            s.timing.wall.as_secs_f64()
        );
    }
    outln!(
        o,
        "wrote {} ({} entries, {reused} reused, {} solved now) in {:.1} s ({:.1} s solving on {jobs} threads)",
        out.display(),
        entries.len(),
        outcomes.len(),
        elapsed.as_secs_f64(),
        solve_time.as_secs_f64()
    );
    let failed = entries
        .iter()
        .filter(|e| *e.status() != EntryStatus::Solved)
        .count();
    print_out(
        &text,
        &format!("the report (the library {} was written)", out.display()),
    )?;
    Ok(if failed > 0 && (args.strict || failed == entries.len()) {
        EXIT_FAILED
    } else {
        EXIT_OK
    })
}

pub use ::bake::guard::guard_files;

/// Runs a bake.
pub fn run(args: &BakeArgs) -> Result<i32, CliError> {
    let (Some(config), Some(out)) = (&args.config, &args.out) else {
        return Err(CliError::input(
            "a bake needs --config SPEC and --out LIB (see --help)",
        ));
    };
    let t0 = Instant::now();
    // From here to the batch's end a closed progress stream must not kill the bake.
    crate::common::ignore_sigpipe();
    guard_files(config, None, out)?;
    // A large grid takes seconds to expand and check: say how large first (a joint spec's
    // count is its own reader's; an error here is reported by that reader).
    if let Ok(n) = ::bake::spec::entry_count(config) {
        note(&format!(
            "ocp-bake: {}: {n} entries; expanding and checking them",
            config.display()
        ));
    }
    let mut spec = match AnySpec::from_file(config)? {
        AnySpec::Task(s) => s,
        AnySpec::Joint(s) => return super::joint::bake(args, s, t0),
    };
    let _lock = guard_files(config, Some(&spec.robot_path), out)?;
    args.limits.apply(&mut spec);
    let jobs = jobs_or_default(args.jobs);
    note(&format!(
        "ocp-bake: {}: {} entries; planning",
        spec.path.display(),
        spec.entries.len()
    ));
    let plan = Bake::new(&spec, out)
        .jobs(jobs)
        .resume(args.resume)
        .prune(args.prune)
        .shard(args.shard)
        .checkpoint_every(args.checkpoint_every)
        .plan()?;
    if let Some(partial) = plan.stale_checkpoint() {
        note(&format!(
            "ocp-bake: note: {} holds entries of an interrupted bake; this fresh bake does not use them and replaces the file (pass --resume to use it)",
            partial.display()
        ));
    }
    if !plan.dropped().is_empty() {
        note(&format!(
            "ocp-bake: note: --prune: dropping {} entries of the resumed files that this spec (and shard) does not define ({})",
            plan.dropped().len(),
            ::bake::resume::some_names(plan.dropped())
        ));
    }
    // The report goes to stdout at once at the end, checked: a lost report is exit 1.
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
        |e: &Entry| {
            let p = &e.problem;
            format!(
                "problem {}: tf = {} s, N = {}, cost {}, start {:?}, end {:?}",
                shown(&e.name),
                p.tf,
                p.intervals,
                p.cost.name(),
                p.start,
                p.end
            )
        },
    )
}
