//! The batch: solve every entry of a spec in parallel and write the library.
//!
//! Work is never lost to an interruption or a full disk: the entries finished so far go to a
//! checkpoint (`<out>.partial`, see [`crate::checkpoint`]); the output is written once,
//! complete, through a rename; a [`Cancel`] request stops the batch between entries.

use crate::BakeError;
use crate::checkpoint::{self, Checkpoint};
use crate::output::{Shard, ensure_space, ensure_writable, entry_bytes_estimate};
use crate::solve::Timing;
use crate::solve::{Outcome, STATUS_TIME_LIMIT, best_of, solve_entry, solve_warm};
use crate::spec::{BakeSpec, SpecEntry};
use library::{Entry, EntryStatus, Library, SolveRecord, Start};
use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::RecvTimeoutError;
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

/// How often the batch loop looks at the cancel token while no entry finishes.
const POLL: Duration = Duration::from_millis(50);

/// A request to stop a batch, shared between the batch and whoever may stop it (a signal
/// handler's thread, a GUI, a test). The first request stops the hand-out of new entries
/// (the ones in flight finish, when the batch drains); a second one stops at once.
#[derive(Debug, Clone, Default)]
pub struct Cancel {
    requests: Arc<AtomicUsize>,
}

impl Cancel {
    /// A token nobody has asked to stop yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks the batch to stop (see the type's docs for the first and the second request).
    pub fn request(&self) {
        self.requests.fetch_add(1, Ordering::SeqCst);
    }

    /// How many stop requests have arrived.
    pub fn requests(&self) -> usize {
        self.requests.load(Ordering::SeqCst)
    }
}

/// What a batch tells its caller while it runs (all on the caller's thread). Every method
/// has an empty default.
pub trait Progress {
    /// The batch starts `total` solves (never called when there is nothing to solve).
    fn started(&mut self, _total: usize) {}
    /// An entry finished: `done` of `total` so far, `failed` of them failed.
    fn finished(&mut self, _done: usize, _total: usize, _failed: usize, _entry: &Finished<'_>) {}
    /// The first stop request arrived while `in_flight` entries run, which the batch awaits.
    fn stopping(&mut self, _in_flight: usize) {}
    /// Something went wrong that does not stop the batch (a checkpoint write failed).
    fn warning(&mut self, _message: &str) {}
    /// The batch is over (finished or stopped).
    fn ended(&mut self) {}
}

/// A [`Progress`] that reports nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {}

/// What a [`Progress`] sees of a finished entry, task-space or joint-space alike.
#[derive(Debug, Clone, Copy)]
pub struct Finished<'a> {
    /// Entry name.
    pub name: &'a str,
    /// Solved, or failed with its reason.
    pub status: &'a EntryStatus,
    /// The solver's record.
    pub solve: &'a SolveRecord,
    /// Wall times of the solve.
    pub timing: &'a Timing,
}

/// What the batch needs of a library entry of either kind ([`Entry`], [`library::JointEntry`]).
pub trait BakedEntry: Clone + Send + 'static {
    /// Entry name.
    fn name(&self) -> &str;
    /// Solved, or failed with its reason.
    fn status(&self) -> &EntryStatus;
    /// The solver's record.
    fn solve(&self) -> &SolveRecord;
    /// The problem hash (what resume, merge and check match on).
    fn problem_hash(&self) -> &[u8; 32];
}

impl BakedEntry for Entry {
    fn name(&self) -> &str {
        &self.name
    }
    fn status(&self) -> &EntryStatus {
        &self.status
    }
    fn solve(&self) -> &SolveRecord {
        &self.solve
    }
    fn problem_hash(&self) -> &[u8; 32] {
        &self.problem_hash
    }
}

impl BakedEntry for library::JointEntry {
    fn name(&self) -> &str {
        &self.name
    }
    fn status(&self) -> &EntryStatus {
        &self.status
    }
    fn solve(&self) -> &SolveRecord {
        &self.solve
    }
    fn problem_hash(&self) -> &[u8; 32] {
        &self.problem_hash
    }
}

/// How a batch ended.
#[derive(Debug)]
pub enum BatchEnd<E = Entry> {
    /// Every entry has its outcome, in `todo`'s order.
    Done(Vec<Outcome<E>>),
    /// A stop request ended the batch; the outcomes of the entries that finished (by `todo`
    /// index).
    Stopped(Vec<Option<Outcome<E>>>),
}

/// The multi-start's memo over a spec's entries (issue 18): each entry's solve from
/// docs/method.md §3's guess (the *first pass*) and its first-round multi-start, each computed
/// once, by whichever worker needs it first (the entry's own solve, or a neighbour's start),
/// and shared: each is a pure function of the spec, so which worker computes it changes
/// nothing and the library is byte-identical for any `--jobs`, shard or resume.
#[derive(Debug)]
pub struct FirstPass {
    spec: Arc<BakeSpec>,
    solved: Vec<OnceLock<Outcome>>,
    round1: Vec<OnceLock<Outcome>>,
}

impl FirstPass {
    /// An empty memo over `spec`'s entries.
    pub fn new(spec: &BakeSpec) -> Self {
        Self {
            spec: Arc::new(spec.clone()),
            solved: (0..spec.entries.len()).map(|_| OnceLock::new()).collect(),
            round1: (0..spec.entries.len()).map(|_| OnceLock::new()).collect(),
        }
    }

    /// Entry `i`'s solve from docs/method.md §3's guess (solved now, or awaited when another
    /// worker is solving it).
    pub fn get(&self, i: usize) -> &Outcome {
        self.solved[i].get_or_init(|| solve_entry(&self.spec.arm, &self.spec.entries[i], &self.spec.solver))
    }

    /// The first round of entry `i`'s multi-start: its solve from docs/method.md §3's guess and
    /// one from each grid neighbour's first-pass solution (one- and two-axis steps; those
    /// whose own first pass is solved), in spec order, the best kept by [`best_of`].
    pub fn round1(&self, i: usize) -> &Outcome {
        self.round1[i].get_or_init(|| {
            let spec = &self.spec;
            let e = &spec.entries[i];
            let warm: Vec<Outcome> = e
                .neighbours
                .iter()
                .filter_map(|n| self.warm_from(i, n.start, &self.get(n.index).entry))
                .collect();
            best_of(self.get(i).clone(), warm)
        })
    }

    /// Entry `i`'s multi-start: [`FirstPass::round1`], then a second round from the
    /// first-round result of each one-axis neighbour whose own first round moved it away from
    /// its first-pass solution (the others' would repeat a first-round start), the best kept
    /// by [`best_of`]. An optimum two grid steps away reaches the entry this way.
    pub fn multistart(&self, i: usize) -> Outcome {
        let e = &self.spec.entries[i];
        let warm: Vec<Outcome> = e
            .axis_neighbours()
            .filter_map(|n| {
                let from = self.round1(n.index);
                let moved = from
                    .entry
                    .optimality
                    .winning_start()
                    .is_some_and(|w| w.start != Start::Spec);
                let Start::Neighbour { axis, step } = n.start else {
                    return None;
                };
                moved
                    .then(|| self.warm_from(i, Start::Refined { axis, step }, &from.entry))
                    .flatten()
            })
            .collect();
        best_of(self.round1(i).clone(), warm)
    }

    /// The solve of entry `i` from `from`'s solution when it is solved.
    fn warm_from(&self, i: usize, start: Start, from: &Entry) -> Option<Outcome> {
        let spec = &self.spec;
        let traj = from
            .trajectory
            .as_ref()
            .filter(|_| from.status == EntryStatus::Solved)?;
        Some(solve_warm(
            &spec.arm,
            &spec.entries[i],
            &spec.solver,
            start,
            &from.problem,
            traj,
        ))
    }

    /// The spec the memo is over.
    pub fn spec(&self) -> &BakeSpec {
        &self.spec
    }
}

/// Solves `todo` (spec entries) on `jobs` worker threads, each by the multi-start
/// ([`FirstPass::multistart`]), telling `progress` about each finished entry and calling
/// `on_result(results, stopping, progress)` on this thread after each (for checkpoints).
///
/// The workers take entries in order from a shared counter and check nothing else: the
/// SQP has no cancellation hook, so an entry, once started, runs to its end (bounded by its
/// iteration and time limits). On the first [`Cancel::request`] no new entry is started; with
/// `drain` the ones in flight are awaited (a second request stops at once), without it the
/// batch stops at once. A request after the last entry has finished changes nothing.
pub fn solve_all(
    spec: &BakeSpec,
    todo: &[&SpecEntry],
    jobs: usize,
    cancel: &Cancel,
    drain: bool,
    progress: &mut dyn Progress,
    on_result: impl FnMut(&[Option<Outcome>], bool, &mut dyn Progress),
) -> Result<BatchEnd, BakeError> {
    let first = Arc::new(FirstPass::new(spec));
    solve_with(&first, todo, jobs, cancel, drain, progress, on_result)
}

/// [`solve_all`] with a given first-pass memo (shared by several batches over one spec).
pub fn solve_with(
    first: &Arc<FirstPass>,
    todo: &[&SpecEntry],
    jobs: usize,
    cancel: &Cancel,
    drain: bool,
    progress: &mut dyn Progress,
    on_result: impl FnMut(&[Option<Outcome>], bool, &mut dyn Progress),
) -> Result<BatchEnd, BakeError> {
    let spec = first.spec();
    let index: HashMap<&str, usize> = spec
        .entries
        .iter()
        .enumerate()
        .map(|(i, e)| (e.name.as_str(), i))
        .collect();
    let todo: Vec<usize> = todo
        .iter()
        .map(|e| {
            index.get(e.name.as_str()).copied().ok_or_else(|| {
                BakeError::Internal(format!(
                    "entry {:?} is not in the spec it is solved with; this is a bug, please report it",
                    e.name
                ))
            })
        })
        .collect::<Result<_, _>>()?;
    let first = first.clone();
    run_pool(
        todo,
        jobs,
        cancel,
        drain,
        progress,
        move |&i| first.multistart(i),
        on_result,
    )
}

/// The worker pool behind [`solve_all`] and the joint-space batch: solves `todo` with `solve`
/// on `jobs` threads, with the progress, cancel and `on_result` behaviour documented there.
pub fn run_pool<J, E>(
    todo: Vec<J>,
    jobs: usize,
    cancel: &Cancel,
    drain: bool,
    progress: &mut dyn Progress,
    solve: impl Fn(&J) -> Outcome<E> + Send + Sync + 'static,
    mut on_result: impl FnMut(&[Option<Outcome<E>>], bool, &mut dyn Progress),
) -> Result<BatchEnd<E>, BakeError>
where
    J: Send + Sync + 'static,
    E: BakedEntry,
{
    let total = todo.len();
    if total == 0 {
        return Ok(BatchEnd::Done(Vec::new()));
    }
    let solve = Arc::new(solve);
    let entries: Arc<Vec<J>> = Arc::new(todo);
    let next = Arc::new(AtomicUsize::new(0));
    let (tx, rx) = std::sync::mpsc::channel::<(usize, Outcome<E>)>();
    // Detached threads (not scoped): after a second request this thread returns while they
    // still solve, and a process that exits then ends them.
    for k in 0..jobs.min(total) {
        let (solve, entries, next, tx) = (solve.clone(), entries.clone(), next.clone(), tx.clone());
        std::thread::Builder::new()
            .name(format!("bake-{k}"))
            .spawn(move || {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= entries.len() {
                        break;
                    }
                    let o = solve(&entries[i]);
                    if tx.send((i, o)).is_err() {
                        break;
                    }
                }
            })
            .map_err(|e| BakeError::Internal(format!("cannot start worker thread {k} of {jobs}: {e}")))?;
    }
    drop(tx);

    progress.started(total);
    let mut results: Vec<Option<Outcome<E>>> = (0..total).map(|_| None).collect();
    let (mut done, mut failed) = (0usize, 0usize);
    // Set on the first request: how many entries had been handed out then.
    let mut started: Option<usize> = None;
    let stopped = loop {
        match rx.recv_timeout(POLL) {
            Ok((i, o)) => {
                done += 1;
                failed += usize::from(!o.solved());
                progress.finished(done, total, failed, &o.finished());
                results[i] = Some(o);
                on_result(&results, started.is_some(), progress);
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break false,
        }
        let requests = cancel.requests();
        if requests > 0 && started.is_none() {
            // Hand out no more entries: every later fetch_add lands past the end.
            let n = next.swap(usize::MAX / 2, Ordering::SeqCst).min(total);
            started = Some(n);
            on_result(&results, true, progress);
            let in_flight = n - done;
            if done < total && !drain {
                break true;
            }
            if in_flight > 0 {
                progress.stopping(in_flight);
            }
        }
        if requests >= 2 && done < total {
            break true;
        }
    };
    progress.ended();
    if stopped {
        return Ok(BatchEnd::Stopped(results));
    }
    if done < total {
        if started.is_some() {
            return Ok(BatchEnd::Stopped(results));
        }
        return Err(BakeError::Internal(format!(
            "{} of {total} entries got no result: a worker thread died; this is a bug, please report it",
            total - done
        )));
    }
    Ok(BatchEnd::Done(
        results
            .into_iter()
            .map(|o| o.expect("every entry done"))
            .collect(),
    ))
}

/// Whether a stored entry is a result a resumed bake keeps: not one a `max_time` stopped.
pub(crate) fn reusable<E: BakedEntry>(e: &E) -> bool {
    e.solve().status != STATUS_TIME_LIMIT
}

/// A bake of a spec into a library file: settings by builder, then [`plan`](Bake::plan)
/// (which checks the output and reads what a resume keeps) and [`Plan::run`], or both at once
/// by [`run`](Bake::run).
#[derive(Debug, Clone)]
pub struct Bake<'a> {
    spec: &'a BakeSpec,
    out: PathBuf,
    jobs: usize,
    resume: bool,
    shard: Option<Shard>,
    checkpoint_every: Duration,
    prune: bool,
}

impl<'a> Bake<'a> {
    /// A bake of every entry of `spec` into `out`: fresh (no resume), on every available
    /// core, with a checkpoint at most every 30 s.
    pub fn new(spec: &'a BakeSpec, out: impl Into<PathBuf>) -> Self {
        Self {
            spec,
            out: out.into(),
            jobs: std::thread::available_parallelism().map_or(1, |n| n.get()),
            resume: false,
            shard: None,
            checkpoint_every: Duration::from_secs(30),
            prune: false,
        }
    }

    /// With [`resume`](Self::resume): drop the entries of the old output and checkpoint that
    /// the spec (or the shard) does not define; without it, such a resume is refused.
    #[must_use]
    pub fn prune(mut self, prune: bool) -> Self {
        self.prune = prune;
        self
    }

    /// Entries solved in parallel (at least 1). The library is byte-identical whatever this is.
    #[must_use]
    pub fn jobs(mut self, jobs: usize) -> Self {
        self.jobs = jobs.max(1);
        self
    }

    /// Keep the entries of an existing output and of its checkpoint whose problem hash
    /// matches the spec's, and solve only the rest (and entries a time limit stopped).
    #[must_use]
    pub fn resume(mut self, resume: bool) -> Self {
        self.resume = resume;
        self
    }

    /// Bake only this slice of the spec's entries.
    #[must_use]
    pub fn shard(mut self, shard: Option<Shard>) -> Self {
        self.shard = shard;
        self
    }

    /// Rewrite the checkpoint at most this often (zero: after every entry).
    #[must_use]
    pub fn checkpoint_every(mut self, every: Duration) -> Self {
        self.checkpoint_every = every;
        self
    }

    /// Checks that the output can be written and has room, reads what a resume keeps, and
    /// computes the workspace constants every library of this bake stores.
    pub fn plan(self) -> Result<Plan<'a>, BakeError> {
        let spec = self.spec;
        let out = self.out;
        let range = self
            .shard
            .map_or(0..spec.entries.len(), |s| s.range(spec.entries.len()));
        let selected = &spec.entries[range.clone()];
        ensure_writable(&out, "--out")?;
        let partial = checkpoint::path_for(&out);

        // Resume: what the existing output and its checkpoint already hold, by problem hash.
        let mut kept: HashMap<[u8; 32], Entry> = HashMap::new();
        let mut sources: Vec<PathBuf> = Vec::new();
        let mut old_names: Vec<(String, [u8; 32])> = Vec::new();
        if self.resume {
            if out.exists() {
                let old = library::read_for_robot(&out, &spec.fingerprint, &spec.arm.name)
                    .map_err(|e| BakeError::Input(format!("--resume: {e}")))?;
                old_names.extend(old.entries.iter().map(|e| (e.name.clone(), e.problem_hash)));
                for e in old.entries.into_iter().filter(reusable) {
                    kept.entry(e.problem_hash).or_insert(e);
                }
                sources.push(out.clone());
            }
            if let Some(ck) = checkpoint::load(&partial, &spec.fingerprint, &spec.arm.name)? {
                old_names.extend(ck.entries.iter().map(|e| (e.name.clone(), e.problem_hash)));
                for e in ck.entries.into_iter().filter(reusable) {
                    kept.entry(e.problem_hash).or_insert(e);
                }
                sources.push(partial.clone());
            }
        }
        let dropped = crate::resume::dropped(old_names.iter().map(|(n, h)| (n.as_str(), h)), selected);
        crate::resume::refuse_drops(&dropped, &sources, self.prune)?;
        let stale_checkpoint = (!self.resume && partial.exists()).then(|| partial.clone());
        let slots: Vec<Option<Entry>> = selected
            .iter()
            .map(|s| {
                kept.get(&s.hash).map(|e| Entry {
                    name: s.name.clone(),
                    ..e.clone()
                })
            })
            .collect();

        // The workspace constants go into every library this bake writes, checkpoints included.
        let constants = Some(deform::constants::compute(
            &spec.arm,
            deform::constants::DEFAULT_TOLERANCE,
        ));
        let plan = Plan {
            spec,
            out,
            partial,
            jobs: self.jobs,
            checkpoint_every: self.checkpoint_every,
            range,
            slots,
            sources,
            stale_checkpoint,
            constants,
            dropped,
        };
        // Room for the library and its checkpoint (each briefly beside its temporary copy is
        // not needed at once: the checkpoint is replaced, then the output written).
        let base = library::format::to_bytes(&plan.library_of(Vec::new())).len() as u64;
        let estimate: u64 = base
            + selected
                .iter()
                .map(|e| entry_bytes_estimate(e.problem.intervals, e.name.len()))
                .sum::<u64>();
        ensure_space(&plan.out, 2 * estimate + 64 * 1024, "--out")?;
        Ok(plan)
    }

    /// Plans and runs the bake with no progress reports and nobody to stop it.
    pub fn run(self) -> Result<BakeReport, BakeError> {
        match self.plan()?.run(&Cancel::new(), &mut NoProgress)? {
            BakeEnd::Done(report) => Ok(*report),
            BakeEnd::Stopped(_) => Err(BakeError::Internal(
                "the bake stopped though nobody asked it to; this is a bug, please report it".into(),
            )),
        }
    }
}

/// A bake ready to run: the output checked, the reused entries read.
#[derive(Debug)]
pub struct Plan<'a> {
    spec: &'a BakeSpec,
    out: PathBuf,
    partial: PathBuf,
    jobs: usize,
    checkpoint_every: Duration,
    range: Range<usize>,
    /// One per selected spec entry, in spec order: `Some` when reused.
    slots: Vec<Option<Entry>>,
    sources: Vec<PathBuf>,
    stale_checkpoint: Option<PathBuf>,
    constants: Option<library::WorkspaceConstants>,
    dropped: Vec<String>,
}

/// A finished bake: of a task-space [`Library`] by default, or of a [`library::JointLibrary`].
#[derive(Debug)]
pub struct BakeReport<L = Library, E = Entry> {
    /// The library as written.
    pub library: L,
    /// The entries solved by this run (not the reused ones), in spec order, with wall times.
    pub outcomes: Vec<Outcome<E>>,
    /// How many entries were reused.
    pub reused: usize,
    /// Wall time of the solves.
    pub solve_time: Duration,
}

/// A bake a [`Cancel`] request stopped; the output was not touched.
#[derive(Debug)]
pub struct Stopped {
    /// Entries finished (reused or solved) when it stopped.
    pub finished: usize,
    /// Entries of the bake (its shard).
    pub selected: usize,
    /// Whether the checkpoint holds the finished entries.
    pub saved: bool,
    /// The checkpoint file.
    pub checkpoint: PathBuf,
    /// Why the checkpoint could not be written, when it could not.
    pub checkpoint_error: Option<String>,
}

/// How a bake ended.
#[derive(Debug)]
pub enum BakeEnd<L = Library, E = Entry> {
    /// Every entry done and the library written (boxed: the report holds the library).
    Done(Box<BakeReport<L, E>>),
    /// Stopped by a request.
    Stopped(Stopped),
}

impl Plan<'_> {
    /// The spec entries this bake covers (all, or its shard), as indices into the spec.
    pub fn range(&self) -> Range<usize> {
        self.range.clone()
    }

    /// How many entries are reused from an earlier bake.
    pub fn reused(&self) -> usize {
        self.slots.iter().filter(|s| s.is_some()).count()
    }

    /// How many entries will be solved.
    pub fn to_solve(&self) -> usize {
        self.slots.iter().filter(|s| s.is_none()).count()
    }

    /// The files the reused entries were read from (output, then checkpoint).
    pub fn sources(&self) -> &[PathBuf] {
        &self.sources
    }

    /// A checkpoint of an interrupted bake that this fresh bake ignores and replaces.
    pub fn stale_checkpoint(&self) -> Option<&Path> {
        self.stale_checkpoint.as_deref()
    }

    /// Entries of the resumed files that this bake drops (allowed by [`Bake::prune`]).
    pub fn dropped(&self) -> &[String] {
        &self.dropped
    }

    /// Worker threads.
    pub fn jobs(&self) -> usize {
        self.jobs
    }

    /// The output file.
    pub fn out(&self) -> &Path {
        &self.out
    }

    fn library_of(&self, entries: Vec<Entry>) -> Library {
        Library {
            robot_name: self.spec.arm.name.clone(),
            robot_fingerprint: self.spec.fingerprint,
            entries,
            constants: self.constants.clone(),
            robot: Some(self.spec.robot_file.clone()),
        }
    }

    /// The finished entries in spec order: the reused ones and those solved so far.
    /// (`results` are in the order of the empty slots.)
    fn finished(&self, results: &[Option<Outcome>]) -> Vec<Entry> {
        let mut solved = results.iter();
        let mut v = Vec::new();
        for slot in &self.slots {
            match slot {
                Some(e) => v.push(e.clone()),
                None => {
                    if let Some(Some(o)) = solved.next() {
                        v.push(o.entry.clone());
                    }
                }
            }
        }
        v
    }

    /// Solves what is left, checkpointing as it goes, and writes the output once every entry
    /// is done. A failed write of the output keeps the work in the checkpoint and says so.
    pub fn run(self, cancel: &Cancel, progress: &mut dyn Progress) -> Result<BakeEnd, BakeError> {
        let selected = &self.spec.entries[self.range.clone()];
        let todo_slots: Vec<usize> = (0..self.slots.len())
            .filter(|&j| self.slots[j].is_none())
            .collect();
        let todo: Vec<&SpecEntry> = todo_slots.iter().map(|&j| &selected[j]).collect();
        let reused = self.reused();
        let count = |results: &[Option<Outcome>]| reused + results.iter().filter(|o| o.is_some()).count();
        let mut ck = Checkpoint::new(self.partial.clone(), self.checkpoint_every);
        let t_solve = Instant::now();
        let mut warned = 0;
        let mut offer = |ck: &mut Checkpoint,
                         progress: &mut dyn Progress,
                         n: usize,
                         force: bool,
                         build: &dyn Fn() -> Library| {
            let saved = ck.offer(n, force, build);
            // The first failed write is reported; the bake goes on, its results in memory.
            if ck.failures() > warned {
                if warned == 0 {
                    progress.warning(&format!(
                        "{}; the bake goes on, but until a checkpoint is written an interruption loses its entries",
                        ck.error().unwrap_or("unknown error")
                    ));
                }
                warned = ck.failures();
            }
            saved
        };
        let end = solve_all(
            self.spec,
            &todo,
            self.jobs,
            cancel,
            true,
            progress,
            |results, stopping, progress| {
                offer(&mut ck, progress, count(results), stopping, &|| {
                    self.library_of(self.finished(results))
                });
            },
        )?;
        let solve_time = t_solve.elapsed();
        let outcomes = match end {
            BatchEnd::Done(o) => o,
            BatchEnd::Stopped(results) => {
                let n = count(&results);
                let saved = offer(&mut ck, progress, n, true, &|| {
                    self.library_of(self.finished(&results))
                });
                return Ok(BakeEnd::Stopped(Stopped {
                    finished: n,
                    selected: selected.len(),
                    saved,
                    checkpoint: ck.path().to_path_buf(),
                    checkpoint_error: ck.error().map(str::to_string),
                }));
            }
        };
        let mut slots = self.slots.clone();
        for (&j, o) in todo_slots.iter().zip(&outcomes) {
            slots[j] = Some(o.entry.clone());
        }
        let entries: Vec<Entry> = slots.into_iter().map(|s| s.expect("every slot filled")).collect();
        let lib = self.library_of(entries);
        if let Err(e) = library::write(&self.out, &lib) {
            // Keep the work: the checkpoint can hold what the output could not.
            let n = lib.entries.len();
            let saved = offer(&mut ck, progress, n, true, &|| lib.clone());
            let what = if saved {
                format!(
                    "all {n} entries are saved in {}; once it can be written, run the same command with --resume (nothing is solved again)",
                    ck.path().display()
                )
            } else if ck.saved() > 0 {
                format!(
                    "the checkpoint {} could not be updated either; it holds {} of the {n} entries (use --resume once there is room)",
                    ck.path().display(),
                    ck.saved()
                )
            } else {
                "the checkpoint could not be written either, so the solved entries are lost".to_string()
            };
            return Err(BakeError::Input(format!("{e}; {what}")));
        }
        ck.remove();
        Ok(BakeEnd::Done(Box::new(BakeReport {
            library: lib,
            outcomes,
            reused,
            solve_time,
        })))
    }
}
