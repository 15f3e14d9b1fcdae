//! The joint-space batch: every entry of a [`JointSpec`] solved on the shared worker pool
//! ([`crate::run_pool`]: progress, cancel, drain), resumed by problem hash from the output and
//! its checkpoint, checkpointed through the shared [`Checkpoint`], and written once through
//! `library::format::joint::write` (temporary file, rename).

use super::solve::solve_joint_entry;
use super::spec::{JointSpec, JointSpecEntry};
use crate::BakeError;
use crate::batch::{
    BakeEnd, BakeReport, BatchEnd, Cancel, NoProgress, Progress, Stopped, reusable, run_pool,
};
use crate::checkpoint::{self, Checkpoint};
use crate::output::{Shard, ensure_space, ensure_writable};
use crate::solve::Outcome;
use library::format::joint as jformat;
use library::{JointEntry, JointLibrary};
use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// An upper estimate of the encoded size of one solved joint-space entry: five arrays of
/// (N + 1) values (t, and q, qd, qdd, tau of `dof` each), the problem, the name and slack.
pub fn joint_entry_bytes_estimate(intervals: usize, dof: usize, name_len: usize) -> u64 {
    let nodes = intervals as u64 + 1;
    8 * nodes * (1 + 4 * dof as u64) + 32 * dof as u64 + name_len as u64 + 512
}

/// Reads a joint-space checkpoint for `--resume` (`None` when there is none).
pub fn load_checkpoint(path: &Path, spec: &JointSpec) -> Result<Option<JointLibrary>, BakeError> {
    if !path.exists() {
        return Ok(None);
    }
    jformat::read_for_robot(path, &spec.fingerprint, &spec.chain.model.name)
        .map(Some)
        .map_err(|e| {
            BakeError::Input(format!(
                "--resume: checkpoint {e}; or delete it to solve its entries again"
            ))
        })
}

/// Solves joint-space spec entries on `jobs` threads ([`crate::solve_all`]'s behaviour).
pub fn solve_all_joint(
    spec: &JointSpec,
    todo: &[&JointSpecEntry],
    jobs: usize,
    cancel: &Cancel,
    drain: bool,
    progress: &mut dyn Progress,
    on_result: impl FnMut(&[Option<Outcome<JointEntry>>], bool, &mut dyn Progress),
) -> Result<BatchEnd<JointEntry>, BakeError> {
    let chain = spec.chain.clone();
    let solver = spec.solver.clone();
    let entries: Vec<JointSpecEntry> = todo.iter().map(|e| (*e).clone()).collect();
    run_pool(
        entries,
        jobs,
        cancel,
        drain,
        progress,
        move |e| solve_joint_entry(&chain, e, &solver),
        on_result,
    )
}

/// A bake of a joint-space spec into a joint-space library file, with the settings of
/// [`crate::Bake`] (jobs, resume, shard, checkpoint interval).
#[derive(Debug, Clone)]
pub struct JointBake<'a> {
    spec: &'a JointSpec,
    out: PathBuf,
    jobs: usize,
    resume: bool,
    shard: Option<Shard>,
    checkpoint_every: Duration,
}

impl<'a> JointBake<'a> {
    /// A fresh bake of every entry of `spec` into `out` on every available core, with a
    /// checkpoint at most every 30 s.
    pub fn new(spec: &'a JointSpec, out: impl Into<PathBuf>) -> Self {
        Self {
            spec,
            out: out.into(),
            jobs: std::thread::available_parallelism().map_or(1, |n| n.get()),
            resume: false,
            shard: None,
            checkpoint_every: Duration::from_secs(30),
        }
    }

    /// Entries solved in parallel (at least 1). The library is byte-identical whatever this is.
    #[must_use]
    pub fn jobs(mut self, jobs: usize) -> Self {
        self.jobs = jobs.max(1);
        self
    }

    /// Keep entries of the existing output and its checkpoint whose problem hash matches.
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

    /// Checks that the output can be written and has room, and reads what a resume keeps.
    pub fn plan(self) -> Result<JointPlan<'a>, BakeError> {
        let spec = self.spec;
        let out = self.out;
        let range = self
            .shard
            .map_or(0..spec.entries.len(), |s| s.range(spec.entries.len()));
        let selected = &spec.entries[range.clone()];
        ensure_writable(&out, "--out")?;
        let partial = checkpoint::path_for(&out);
        let mut kept: HashMap<[u8; 32], JointEntry> = HashMap::new();
        let mut sources = Vec::new();
        if self.resume {
            if out.exists() {
                let old = jformat::read_for_robot(&out, &spec.fingerprint, &spec.chain.model.name)
                    .map_err(|e| BakeError::Input(format!("--resume: {e}")))?;
                for e in old.entries.into_iter().filter(reusable) {
                    kept.entry(e.problem_hash).or_insert(e);
                }
                sources.push(out.clone());
            }
            if let Some(ck) = load_checkpoint(&partial, spec)? {
                for e in ck.entries.into_iter().filter(reusable) {
                    kept.entry(e.problem_hash).or_insert(e);
                }
                sources.push(partial.clone());
            }
        }
        let stale_checkpoint = (!self.resume && partial.exists()).then(|| partial.clone());
        let slots: Vec<Option<JointEntry>> = selected
            .iter()
            .map(|s| {
                kept.get(&s.hash).map(|e| JointEntry {
                    name: s.name.clone(),
                    ..e.clone()
                })
            })
            .collect();
        let plan = JointPlan {
            spec,
            out,
            partial,
            jobs: self.jobs,
            checkpoint_every: self.checkpoint_every,
            range,
            slots,
            sources,
            stale_checkpoint,
        };
        let base = jformat::to_bytes(&plan.library_of(Vec::new())).len() as u64;
        let dof = spec.chain.dof();
        let estimate: u64 = base
            + selected
                .iter()
                .map(|e| joint_entry_bytes_estimate(e.problem.intervals, dof, e.name.len()))
                .sum::<u64>();
        ensure_space(&plan.out, 2 * estimate + 64 * 1024, "--out")?;
        Ok(plan)
    }

    /// Plans and runs the bake with no progress reports and nobody to stop it.
    pub fn run(self) -> Result<BakeReport<JointLibrary, JointEntry>, BakeError> {
        match self.plan()?.run(&Cancel::new(), &mut NoProgress)? {
            BakeEnd::Done(report) => Ok(*report),
            BakeEnd::Stopped(_) => Err(BakeError::Internal(
                "the bake stopped though nobody asked it to; this is a bug, please report it".into(),
            )),
        }
    }
}

/// A joint-space bake ready to run: the output checked, the reused entries read.
#[derive(Debug)]
pub struct JointPlan<'a> {
    spec: &'a JointSpec,
    out: PathBuf,
    partial: PathBuf,
    jobs: usize,
    checkpoint_every: Duration,
    range: Range<usize>,
    slots: Vec<Option<JointEntry>>,
    sources: Vec<PathBuf>,
    stale_checkpoint: Option<PathBuf>,
}

impl JointPlan<'_> {
    /// The spec entries this bake covers, as indices into the spec.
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

    fn library_of(&self, entries: Vec<JointEntry>) -> JointLibrary {
        JointLibrary {
            robot_name: self.spec.chain.model.name.clone(),
            robot_fingerprint: self.spec.fingerprint,
            joint_names: self.spec.chain.joint_names(),
            entries,
            robot: Some(self.spec.robot_file.clone()),
        }
    }

    fn finished(&self, results: &[Option<Outcome<JointEntry>>]) -> Vec<JointEntry> {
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
    /// is done (as [`crate::Plan::run`]).
    pub fn run(
        self,
        cancel: &Cancel,
        progress: &mut dyn Progress,
    ) -> Result<BakeEnd<JointLibrary, JointEntry>, BakeError> {
        let selected = &self.spec.entries[self.range.clone()];
        let todo_slots: Vec<usize> = (0..self.slots.len())
            .filter(|&j| self.slots[j].is_none())
            .collect();
        let todo: Vec<&JointSpecEntry> = todo_slots.iter().map(|&j| &selected[j]).collect();
        let reused = self.reused();
        let count =
            |results: &[Option<Outcome<JointEntry>>]| reused + results.iter().filter(|o| o.is_some()).count();
        let mut ck = Checkpoint::new(self.partial.clone(), self.checkpoint_every);
        let t_solve = Instant::now();
        let mut warned = 0;
        let mut offer = |ck: &mut Checkpoint,
                         progress: &mut dyn Progress,
                         n: usize,
                         force: bool,
                         build: &dyn Fn() -> JointLibrary| {
            let saved = ck.offer_with(n, force, &|path| jformat::write(path, &build()));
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
        let end = solve_all_joint(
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
        let entries: Vec<JointEntry> = slots.into_iter().map(|s| s.expect("every slot filled")).collect();
        let lib = self.library_of(entries);
        if let Err(e) = jformat::write(&self.out, &lib) {
            let n = lib.entries.len();
            let saved = offer(&mut ck, progress, n, true, &|| lib.clone());
            let what = if saved {
                format!(
                    "all {n} entries are saved in {}; once it can be written, run the same command with --resume (nothing is solved again)",
                    ck.path().display()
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

/// Joins joint-space libraries baked from one spec (its shards), as [`crate::merge_files`]
/// does for planar3: one robot (fingerprint and joints), no entry twice; with `spec` the
/// entries are put back in spec order and every spec entry must be present with its hash
/// (the result then equals a single bake byte for byte).
pub fn merge_joint_files(inputs: &[PathBuf], spec: Option<&JointSpec>) -> Result<JointLibrary, BakeError> {
    let Some(first) = inputs.first() else {
        return Err(BakeError::Input("merge needs at least one library".into()));
    };
    let mut merged: Option<JointLibrary> = None;
    let mut origin: HashMap<String, PathBuf> = HashMap::new();
    for path in inputs {
        let lib = jformat::read(path).map_err(|e| BakeError::Input(e.to_string()))?;
        let m = merged.get_or_insert_with(|| JointLibrary {
            entries: Vec::new(),
            ..lib.clone()
        });
        // the shards of one robot carry the same model; keep the first robot file carried
        if m.robot.is_none() {
            m.robot = lib.robot.clone();
        }
        if lib.robot_fingerprint != m.robot_fingerprint || lib.joint_names != m.joint_names {
            return Err(BakeError::Input(format!(
                "{}: baked for robot `{}` with other parameters than {} (robot `{}`); merge only shards of one robot",
                path.display(),
                lib.robot_name,
                first.display(),
                m.robot_name
            )));
        }
        for e in lib.entries {
            if let Some(other) = origin.get(&e.name) {
                return Err(BakeError::Input(format!(
                    "{}: entry {:?} is also in {}; merge each shard once",
                    path.display(),
                    e.name,
                    other.display()
                )));
            }
            origin.insert(e.name.clone(), path.clone());
            m.entries.push(e);
        }
    }
    let lib = merged.expect("at least one input");
    let Some(spec) = spec else { return Ok(lib) };
    if lib.robot_fingerprint != spec.fingerprint {
        return Err(BakeError::Input(format!(
            "the inputs were baked for robot `{}` with other parameters than {}'s robot; merge with the spec they were baked from",
            lib.robot_name,
            spec.path.display()
        )));
    }
    let mut by_name: HashMap<String, JointEntry> =
        lib.entries.into_iter().map(|e| (e.name.clone(), e)).collect();
    let mut entries = Vec::with_capacity(spec.entries.len());
    let mut missing = Vec::new();
    for s in &spec.entries {
        match by_name.remove(&s.name) {
            Some(e) if e.problem_hash == s.hash => entries.push(e),
            Some(e) => {
                return Err(BakeError::Input(format!(
                    "{}: entry {:?} solves another problem than {} defines under that name; re-bake that shard",
                    origin[&e.name].display(),
                    e.name,
                    spec.path.display()
                )));
            }
            None => missing.push(s.name.as_str()),
        }
    }
    if let Some(name) = by_name.keys().min() {
        return Err(BakeError::Input(format!(
            "{}: entry {name:?} is not in {}; merge with the spec it was baked from",
            origin[name].display(),
            spec.path.display()
        )));
    }
    if !missing.is_empty() {
        return Err(BakeError::Input(format!(
            "the inputs lack {} of the {} entries of {} (first: {:?}); bake the missing shard first (nothing was written)",
            missing.len(),
            spec.entries.len(),
            spec.path.display(),
            missing[0]
        )));
    }
    // shards of an older format carry no robot: the spec's file is the robot they were baked for
    let robot = lib.robot.or_else(|| Some(spec.robot_file.clone()));
    Ok(JointLibrary {
        entries,
        robot,
        ..lib
    })
}
