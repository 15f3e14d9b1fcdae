//! `bake` and `check`: the offline stage through the `bake` crate (what `ocp-bake` and
//! `ocp-bake check` run), for planar3 and joint-space specs alike, with the GIL released and
//! progress reported to a Python callable.

use crate::{bad_input, bake_err};
use ::bake::joint::{JointBake, check_joint_entries, check_joint_structure};
use ::bake::output::spread_sample;
use ::bake::{
    AnySpec, Bake, BakeEnd, Cancel, EntryCheck, Finished, Progress, check_entries, check_structure,
};
use library::EntryStatus;
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pyo3::types::PyAny;
use std::path::{Path, PathBuf};

/// Reports each finished entry to the caller's `progress(done, total, failed, name)` and
/// turns Ctrl-C (Python's pending KeyboardInterrupt) or an exception of the callable into a
/// stop of the batch, the exception kept to raise after it.
struct PyProgress {
    callback: Option<Py<PyAny>>,
    cancel: Cancel,
    error: Option<PyErr>,
}

impl PyProgress {
    fn new(callback: Option<Py<PyAny>>) -> Self {
        Self {
            callback,
            cancel: Cancel::new(),
            error: None,
        }
    }

    /// Stops the batch at once (twice: the second request does not await the running
    /// entries) and keeps the first error.
    fn stop(&mut self, e: PyErr) {
        if self.error.is_none() {
            self.error = Some(e);
        }
        self.cancel.request();
        self.cancel.request();
    }
}

impl Progress for PyProgress {
    fn finished(&mut self, done: usize, total: usize, failed: usize, entry: &Finished<'_>) {
        let result = Python::with_gil(|py| {
            py.check_signals()?;
            if let Some(cb) = &self.callback {
                cb.call1(py, (done, total, failed, entry.name))?;
            }
            Ok::<_, PyErr>(())
        });
        if let Err(e) = result {
            self.stop(e);
        }
    }
}

/// Worker threads: `jobs`, or one per available core.
fn jobs_or_default(jobs: Option<usize>) -> PyResult<usize> {
    match jobs {
        Some(0) => Err(bad_input(
            "jobs 0: give at least 1 worker thread (or None: one per core)",
        )),
        Some(j) => Ok(j),
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}

/// What a bake wrote.
#[pyclass(module = "lte_motion", frozen, get_all)]
pub struct BakeResult {
    /// The library file written.
    path: String,
    /// `"planar3"` or `"joint"`.
    kind: String,
    /// Entries in the library.
    entries: usize,
    /// Entries solved.
    solved: usize,
    /// Names of the entries that failed, with their reasons.
    failed: Vec<(String, String)>,
    /// Entries reused from the existing output or checkpoint (`resume=True`).
    reused: usize,
    /// Wall time of the solves (s).
    solve_time: f64,
}

#[pymethods]
impl BakeResult {
    fn __repr__(&self) -> String {
        format!(
            "BakeResult(path={:?}, kind={:?}, entries={}, solved={}, failed={}, reused={})",
            self.path,
            self.kind,
            self.entries,
            self.solved,
            self.failed.len(),
            self.reused
        )
    }
}

/// The result of a finished bake of `kind` written to `path`, from its entries' names and
/// statuses (either kind of library).
fn result<'a>(
    path: String,
    kind: &str,
    statuses: impl Iterator<Item = (&'a str, &'a EntryStatus)>,
    reused: usize,
    solve_time: std::time::Duration,
) -> BakeResult {
    let statuses: Vec<_> = statuses.collect();
    BakeResult {
        path,
        kind: kind.into(),
        entries: statuses.len(),
        solved: statuses
            .iter()
            .filter(|(_, s)| **s == EntryStatus::Solved)
            .count(),
        failed: statuses
            .iter()
            .filter_map(|(n, s)| match s {
                EntryStatus::Failed { reason } => Some((n.to_string(), reason.clone())),
                EntryStatus::Solved => None,
            })
            .collect(),
        reused,
        solve_time: solve_time.as_secs_f64(),
    }
}

/// The exception of a batch stopped without an exception of `progress` (Ctrl-C arrives as
/// one, so this is a stop nobody here asked for).
fn stopped(_progress: &mut PyProgress, what: &str) -> PyErr {
    PyKeyboardInterrupt::new_err(format!("{what} stopped"))
}

/// Bakes the library that the spec file `spec` defines (planar3 or a serial chain, as
/// `ocp-bake --config SPEC --out OUT`) into `out`, written by rename so that it is never
/// partial. `jobs` worker threads (None: one per core); `resume=True` reuses the entries of
/// an existing `out` or of an interrupted bake's checkpoint. `progress(done, total, failed,
/// name)` is called after each finished entry (e.g. a tqdm bar's update); Ctrl-C or an
/// exception raised by it stops the bake (finished entries stay in the checkpoint) and is
/// raised. The GIL is released while entries are solved. Raises `BadInput` with
/// `ocp-bake`'s message for a bad spec or output.
#[pyfunction(name = "bake")]
#[pyo3(signature = (spec, out, jobs = None, progress = None, resume = false))]
pub fn bake_library(
    py: Python<'_>,
    spec: PathBuf,
    out: PathBuf,
    jobs: Option<usize>,
    progress: Option<Py<PyAny>>,
    resume: bool,
) -> PyResult<BakeResult> {
    let jobs = jobs_or_default(jobs)?;
    let mut progress = PyProgress::new(progress);
    let done = py.allow_threads(|| -> Result<Option<BakeResult>, ::bake::BakeError> {
        let path = out.display().to_string();
        // ocp-bake's checks: the spec and its robot file are regular files and neither is the
        // output or its checkpoint; no other writer holds the output (until this returns)
        ::bake::guard::guard_files(&spec, None, &out)?;
        Ok(match AnySpec::from_file(&spec)? {
            AnySpec::Task(s) => {
                let _lock = ::bake::guard::guard_files(&spec, Some(&s.robot_path), &out)?;
                let plan = Bake::new(&s, &out).jobs(jobs).resume(resume).plan()?;
                match plan.run(&progress.cancel.clone(), &mut progress)? {
                    BakeEnd::Done(r) => Some(result(
                        path,
                        "planar3",
                        r.library.entries.iter().map(|e| (e.name.as_str(), &e.status)),
                        r.reused,
                        r.solve_time,
                    )),
                    BakeEnd::Stopped(_) => None,
                }
            }
            AnySpec::Joint(s) => {
                let _lock = ::bake::guard::guard_files(&spec, Some(&s.robot_path), &out)?;
                let plan = JointBake::new(&s, &out).jobs(jobs).resume(resume).plan()?;
                match plan.run(&progress.cancel.clone(), &mut progress)? {
                    BakeEnd::Done(r) => Some(result(
                        path,
                        "joint",
                        r.library.entries.iter().map(|e| (e.name.as_str(), &e.status)),
                        r.reused,
                        r.solve_time,
                    )),
                    BakeEnd::Stopped(_) => None,
                }
            }
        })
    });
    let done = done.map_err(bake_err)?;
    // an exception of `progress` is raised even when it came with the last entry
    match (done, progress.error.take()) {
        (_, Some(e)) => Err(e),
        (Some(r), None) => Ok(r),
        (None, None) => Err(stopped(&mut progress, "the bake")),
    }
}

/// What a check found.
#[pyclass(module = "lte_motion", frozen, get_all)]
pub struct CheckResult {
    /// No drift and the library's structure matches the spec (`ocp-bake check`'s exit 0).
    passed: bool,
    /// Why the structure does not match the spec (entry names, order, problem hashes,
    /// robot), when it does not; then nothing was re-solved.
    structure: Option<String>,
    /// Entries in the library.
    entries: usize,
    /// Entries re-solved.
    checked: usize,
    /// Per re-solved entry: `(name, drift, detail)`, `drift` the list of what drifted past
    /// its tolerance (empty: nothing), `detail` the measured changes.
    results: Vec<(String, Vec<String>, String)>,
}

#[pymethods]
impl CheckResult {
    /// The entries that drifted: `(name, drift)`.
    #[getter]
    fn drifted(&self) -> Vec<(String, Vec<String>)> {
        self.results
            .iter()
            .filter(|r| !r.1.is_empty())
            .map(|r| (r.0.clone(), r.1.clone()))
            .collect()
    }

    fn __bool__(&self) -> bool {
        self.passed
    }

    fn __repr__(&self) -> String {
        format!(
            "CheckResult(passed={}, checked={} of {}, drifted={})",
            self.passed,
            self.checked,
            self.entries,
            self.results.iter().filter(|r| !r.1.is_empty()).count()
        )
    }
}

fn check_result(entries: usize, structure: Option<String>, checks: Vec<EntryCheck>) -> CheckResult {
    CheckResult {
        passed: structure.is_none() && checks.iter().all(|c| c.drift.is_empty()),
        structure,
        entries,
        checked: checks.len(),
        results: checks.into_iter().map(|c| (c.name, c.drift, c.detail)).collect(),
    }
}

/// Re-solves `sample` entries of `library` (spread evenly; None: all) from the spec file
/// `spec` it was baked from and compares them with the stored ones, as `ocp-bake check LIB
/// --config SPEC --sample K`. A drift or a structure mismatch is a `CheckResult` with
/// `passed` False, not an exception; a file `ocp-bake check` refuses raises `BadInput`.
/// `jobs` and `progress` as for `bake`; the GIL is released while entries are solved.
#[pyfunction(name = "check")]
#[pyo3(signature = (library, spec, sample = None, jobs = None, progress = None))]
pub fn check_library(
    py: Python<'_>,
    library: &Bound<'_, PyAny>,
    spec: PathBuf,
    sample: Option<usize>,
    jobs: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<CheckResult> {
    let library: PathBuf = match library.downcast::<crate::library_py::Library>() {
        Ok(l) => l.get().path.clone(),
        Err(_) => library
            .extract()
            .map_err(|_| bad_input("library: give a Library or the path of a library file"))?,
    };
    if sample == Some(0) {
        return Err(bad_input("sample 0: re-solve at least 1 entry (or None: all)"));
    }
    let jobs = jobs_or_default(jobs)?;
    let mut progress = PyProgress::new(progress);
    let lib_path: &Path = &library;
    let outcome = py.allow_threads(|| -> PyResult<Option<CheckResult>> {
        let shown = lib_path.display();
        let cancel = progress.cancel.clone();
        match AnySpec::from_file(&spec).map_err(bake_err)? {
            AnySpec::Task(s) => {
                if library::format::joint::is_joint_library_file(lib_path) {
                    return Err(bad_input(format!(
                        "{shown}: a joint-space library, but {} is a planar3 spec; give the spec it was baked from",
                        spec.display()
                    )));
                }
                let lib = library::read(lib_path).map_err(|e| bad_input(e.to_string()))?;
                let n = lib.entries.len();
                if let Some(msg) = check_structure(&lib, &s) {
                    return Ok(Some(check_result(n, Some(msg), Vec::new())));
                }
                let picks = spread_sample(n, sample.unwrap_or(n));
                let checks = check_entries(&lib, &s, &picks, jobs, &cancel, &mut progress).map_err(bake_err)?;
                Ok(checks.map(|c| check_result(n, None, c)))
            }
            AnySpec::Joint(s) => {
                if !library::format::joint::is_joint_library_file(lib_path) && lib_path.is_file() {
                    return Err(bad_input(format!(
                        "{shown}: not a joint-space library, but {} names the chain {}; give the library baked from it",
                        spec.display(),
                        s.robot_path.display()
                    )));
                }
                let lib = library::format::joint::read(lib_path).map_err(|e| bad_input(e.to_string()))?;
                let n = lib.entries.len();
                if let Some(msg) = check_joint_structure(&lib, &s) {
                    return Ok(Some(check_result(n, Some(msg), Vec::new())));
                }
                let picks = spread_sample(n, sample.unwrap_or(n));
                let checks =
                    check_joint_entries(&lib, &s, &picks, jobs, &cancel, &mut progress).map_err(bake_err)?;
                Ok(checks.map(|c| check_result(n, None, c)))
            }
        }
    })?;
    match (outcome, progress.error.take()) {
        (_, Some(e)) => Err(e),
        (Some(r), None) => Ok(r),
        (None, None) => Err(stopped(&mut progress, "the check")),
    }
}
