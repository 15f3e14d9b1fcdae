//! `Session` and `Report`: the online stage (planar3). A session is a `deform::Session` (the
//! robot, the open library, its workspace constants) opened once; `deform` answers one query
//! through `query::answer`, the function behind the `deform` binary, so the report's
//! `to_dict()` is the binary's `--json` document.

use crate::library_py::{Library, matrix, rows3, vector};
use crate::{bad_input, json_loads, query_err};
use deform::{
    BoundKind, FallbackOutcome, FallbackPlan, Gains, JointSampler, Request, Selection, Settings, Verdict,
};
use library::BoundaryState;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyAny, PyDict};
use std::path::PathBuf;
use std::sync::Arc;

/// The robot file a session uses when none is given: the `deform` binary's default.
const DEFAULT_ROBOT: &str = "configs/planar3.toml";

/// What a session and its reports share.
struct Core {
    session: deform::Session,
    robot_file: PathBuf,
    library_file: PathBuf,
}

/// A robot and its open planar3 library, queried many times (see the module docs).
///
/// Safe to share between threads: `deform` releases the GIL and the session's lazily read
/// entries are behind `OnceLock`s and the file behind a `Mutex`, so queries from several
/// Python threads run in parallel.
#[pyclass(module = "lte_motion", frozen)]
pub struct Session {
    core: Arc<Core>,
}

// A pyclass must be Send + Sync; this says why that holds without an `unsendable` escape.
const _: fn() = || {
    fn shared<T: Send + Sync>() {}
    shared::<deform::Session>();
};

/// A 6-vector argument: length and finiteness checked, as `deform` checks its flags.
fn state(name: &str, v: Option<Vec<f64>>) -> PyResult<Option<BoundaryState>> {
    let Some(v) = v else { return Ok(None) };
    let s: BoundaryState = v.as_slice().try_into().map_err(|_| {
        bad_input(format!(
            "{name}: {} numbers; give 6 (x, y, phi, xdot, ydot, phidot)",
            v.len()
        ))
    })?;
    if let Some(i) = s.iter().position(|x| !x.is_finite()) {
        return Err(bad_input(format!(
            "{name}: number {} is `{}`; give a finite number",
            i + 1,
            s[i]
        )));
    }
    Ok(Some(s))
}

/// Three gains from a sequence.
fn three(name: &str, v: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
    let g: Vec<f64> = v
        .extract()
        .map_err(|_| bad_input(format!("gains: {name} must be a sequence of 3 numbers")))?;
    g.as_slice()
        .try_into()
        .map_err(|_| bad_input(format!("gains: {name} has {} numbers; give 3", g.len())))
}

/// `gains=(kp, kv)` or `{"kp": kp, "kv": kv}`.
fn gains(v: &Bound<'_, PyAny>) -> PyResult<Gains> {
    if let Ok(d) = v.downcast::<PyDict>() {
        let get = |k: &str| {
            d.get_item(k)?.ok_or_else(|| {
                bad_input(format!(
                    "gains: the dict has no `{k}`; give {{\"kp\": [...], \"kv\": [...]}}"
                ))
            })
        };
        return Ok(Gains {
            kp: three("kp", &get("kp")?)?,
            kv: three("kv", &get("kv")?)?,
        });
    }
    let (kp, kv): (Bound<'_, PyAny>, Bound<'_, PyAny>) = v
        .extract()
        .map_err(|_| bad_input("gains: give (kp, kv), each 3 numbers, or {\"kp\": ..., \"kv\": ...}"))?;
    Ok(Gains {
        kp: three("kp", &kp)?,
        kv: three("kv", &kv)?,
    })
}

/// `fallbacks=None` (the paper's three), a `deform --fallbacks` list as a string
/// (`"gains,segments"`, `"none"`) or a sequence of step names.
fn fallbacks(v: Option<&Bound<'_, PyAny>>, allow_retime: bool) -> PyResult<FallbackPlan> {
    let list = match v {
        None => None,
        Some(v) => Some(match v.extract::<String>() {
            Ok(s) => s,
            Err(_) => v
                .extract::<Vec<String>>()
                .map_err(|_| bad_input("fallbacks: give a list of step names or a comma-separated string"))?
                .join(","),
        }),
    };
    FallbackPlan::from_cli(list.as_deref(), allow_retime).map_err(|e| bad_input(format!("--fallbacks: {e}")))
}

#[pymethods]
impl Session {
    /// Opens a session on `library` (a `Library` or a path) for the robot file `robot`
    /// (default `configs/planar3.toml`, as `deform`'s, relative to the working folder). The
    /// workspace constants the library stores are used; a library without them has them
    /// computed here (a few tenths of a second, the GIL released). Raises `BadInput` for a
    /// robot or library file `deform` refuses, with its message.
    #[new]
    #[pyo3(signature = (library, robot = None))]
    fn new(py: Python<'_>, library: &Bound<'_, PyAny>, robot: Option<PathBuf>) -> PyResult<Self> {
        let library_file = match library.downcast::<Library>() {
            Ok(l) => l.get().path.clone(),
            Err(_) => library
                .extract::<PathBuf>()
                .map_err(|_| bad_input("library: give a Library or the path of a library file"))?,
        };
        let robot_file = robot.unwrap_or_else(|| PathBuf::from(DEFAULT_ROBOT));
        py.allow_threads(|| {
            if library::format::joint::is_joint_library_file(&library_file) {
                return Err(bad_input(format!(
                    "{}: a joint-space library; Session binds the planar3 (task-space) mode only so far: \
                     query it with the deform binary (deform --library {} --robot ROBOT.toml --goal-pose ...)",
                    library_file.display(),
                    library_file.display()
                )));
            }
            let arm = query::load_robot(&robot_file).map_err(query_err)?;
            let lib = query::load_library(&library_file, &arm).map_err(query_err)?;
            Ok(Self {
                core: Arc::new(Core {
                    session: deform::Session::new(arm, lib),
                    robot_file,
                    library_file,
                }),
            })
        })
    }

    /// The robot's name.
    #[getter]
    fn robot(&self) -> String {
        self.core.session.arm().name.clone()
    }

    /// The robot file as given.
    #[getter]
    fn robot_file(&self) -> String {
        self.core.robot_file.display().to_string()
    }

    /// The library file as given.
    #[getter]
    fn library_file(&self) -> String {
        self.core.library_file.display().to_string()
    }

    /// Torque limits tau_max,i (N m), shape (3,).
    #[getter]
    fn tau_max(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        vector(py, self.core.session.arm().tau_max.to_vec())
    }

    /// Deforms the library entry nearest to `goal` (or `entry`) and checks the motion: the
    /// `deform` binary's query, argument for flag (`goal` is `--goal`, `time` `--time`,
    /// `disturbance` `--disturbance` (d_bar, N m), `gains` `--kp`/`--kv` as `(kp, kv)`,
    /// `segments` K, `fallbacks` `--fallbacks` as a list or string, `allow_retime`,
    /// `split_depth`, `split_tolerance`, `refine_budget`, `bound` `"sound"` or `"paper"`,
    /// `entry` a name or index). States are (x, y, phi, xdot, ydot, phidot).
    ///
    /// Returns a `Report` whatever the verdict (an infeasible motion is an answer); raises
    /// `BadInput` with the binary's one-line message for a query it refuses (an unreachable
    /// goal, a bad setting, an unknown entry) and `InternalError` for a fault. The GIL is
    /// released while the query runs.
    #[pyo3(signature = (
        goal, start = None, time = None, disturbance = None, gains = None, segments = None,
        fallbacks = None, allow_retime = false, entry = None, split_depth = None,
        split_tolerance = None, refine_budget = None, bound = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn deform(
        &self,
        py: Python<'_>,
        goal: Vec<f64>,
        start: Option<Vec<f64>>,
        time: Option<f64>,
        disturbance: Option<f64>,
        gains: Option<&Bound<'_, PyAny>>,
        segments: Option<i64>,
        fallbacks: Option<&Bound<'_, PyAny>>,
        allow_retime: bool,
        entry: Option<&Bound<'_, PyAny>>,
        split_depth: Option<u32>,
        split_tolerance: Option<f64>,
        refine_budget: Option<u32>,
        bound: Option<&str>,
    ) -> PyResult<Report> {
        let goal = state("goal", Some(goal))?.expect("given");
        let start = state("start", start)?;
        let mut settings = Settings::default();
        if let Some(k) = segments {
            // deform's own check gives the range; a negative K must not wrap round
            settings = settings.segments(usize::try_from(k).unwrap_or(0));
        }
        if let Some(g) = gains {
            settings = settings.gains(self::gains(g)?);
        }
        if let Some(d) = disturbance {
            settings = settings.d_bar(d);
        }
        if let Some(b) = bound {
            settings = settings.bound_kind(match b {
                "sound" => BoundKind::Sound,
                "paper" => BoundKind::Paper,
                _ => return Err(bad_input(format!("bound `{b}`: give \"sound\" or \"paper\""))),
            });
        }
        let (depth, tolerance) = (settings.split_depth, settings.split_tolerance);
        settings = settings.split(split_depth.unwrap_or(depth), split_tolerance.unwrap_or(tolerance));
        if let Some(n) = refine_budget {
            settings = settings.refine_budget(n);
        }
        let plan = self::fallbacks(fallbacks, allow_retime)?;
        let entry_text = entry
            .map(|e| {
                e.extract::<String>()
                    .or_else(|_| e.extract::<u64>().map(|i| i.to_string()))
                    .map_err(|_| bad_input("entry: give an entry name (str) or a 0-based index (int)"))
            })
            .transpose()?;
        let core = &self.core;
        let (request, report, fallback, header, index, selection) = py
            .allow_threads(|| {
                let session = &core.session;
                query::check_poses(session.arm(), &goal, start.as_ref())?;
                query::refuse_overflowing_goal(&goal, start.as_ref(), session.library())?;
                let entry = entry_text
                    .as_deref()
                    .map(|t| query::select_entry(session.library(), &core.library_file, t))
                    .transpose()?;
                let mut g = deform::Goal::to_end(goal);
                if let Some(s) = start {
                    g = g.with_start(s);
                }
                if let Some(t) = time {
                    g = g.with_motion_time(t);
                }
                let request = Request {
                    goal: g,
                    entry,
                    settings,
                    fallbacks: plan,
                };
                let (answer, header) =
                    query::answer(session, &request, &core.robot_file, &core.library_file)?;
                Ok::<_, query::QueryError>((
                    answer.request,
                    answer.report,
                    answer.fallback,
                    header,
                    answer.entry,
                    answer.selection,
                ))
            })
            .map_err(query_err)?;
        Ok(Report {
            core: self.core.clone(),
            index,
            selection,
            request,
            report,
            fallback,
            header,
        })
    }

    /// For `scripts/bench-python`: the wall time (µs) of each of `calls` calls of the Rust
    /// `deform::Session::answer` on this session for `goal` and `time` (the defaults
    /// otherwise), timed in Rust, so that the binding's overhead is measured against the
    /// same query in the same process. Not part of the API.
    #[pyo3(signature = (goal, time, calls))]
    fn _time_answer(&self, py: Python<'_>, goal: Vec<f64>, time: f64, calls: usize) -> PyResult<Vec<f64>> {
        let goal = state("goal", Some(goal))?.expect("given");
        let request = Request::new(deform::Goal::to_end(goal).with_motion_time(time));
        let session = &self.core.session;
        py.allow_threads(|| {
            (0..calls)
                .map(|_| {
                    let t = std::time::Instant::now();
                    let a = session.answer(&request);
                    let us = t.elapsed().as_secs_f64() * 1e6;
                    std::hint::black_box(a).map(|_| us)
                })
                .collect::<Result<Vec<f64>, _>>()
        })
        .map_err(|e| query_err(query::session_error(e, &self.core.library_file)))
    }

    fn __repr__(&self) -> String {
        format!(
            "Session(library={:?}, robot={:?})",
            self.library_file(),
            self.robot_file()
        )
    }
}

/// The answer to one `Session.deform`: the verdict, the margins, the per-interval bounds of
/// the superimposed grid (numpy arrays, one row per interval), the entry deformed and what
/// the fallbacks did. After a rescue by a fallback it describes the accepted motion.
#[pyclass(module = "lte_motion", frozen)]
pub struct Report {
    core: Arc<Core>,
    index: usize,
    selection: Selection,
    request: Request,
    report: deform::Report,
    fallback: Option<FallbackOutcome>,
    header: query::Header,
}

impl Report {
    /// A per-interval quantity of three joints as an (intervals, 3) array.
    fn per_joint(
        &self,
        py: Python<'_>,
        f: fn(&deform::IntervalReport) -> [f64; 3],
    ) -> PyResult<Py<PyArray2<f64>>> {
        let rows: Vec<[f64; 3]> = self.report.intervals.iter().map(f).collect();
        rows3(py, &rows)
    }

    /// A per-interval scalar as an (intervals,) array.
    fn per_interval(&self, py: Python<'_>, f: fn(&deform::IntervalReport) -> f64) -> Py<PyArray1<f64>> {
        vector(py, self.report.intervals.iter().map(f).collect())
    }

    fn document(&self) -> query::Document<'_, query::NoOutputs> {
        query::Document::new(
            &self.header,
            &self.report,
            self.fallback.as_ref(),
            query::exit_code(&self.report),
            query::NoOutputs {},
        )
    }
}

#[pymethods]
impl Report {
    /// Whether the motion is proven feasible (torques within their limits under every
    /// disturbance |tau_d,i| <= d_bar, q2 inside the workspace).
    #[getter]
    fn feasible(&self) -> bool {
        self.report.feasible
    }

    /// `"feasible"`, `"torque_limit"` or `"workspace"`.
    #[getter]
    fn verdict(&self) -> &'static str {
        match self.report.verdict {
            Verdict::Feasible => "feasible",
            Verdict::TorqueLimit { .. } => "torque_limit",
            Verdict::Workspace { .. } => "workspace",
        }
    }

    /// The verdict in words, as `deform` ends its report.
    #[getter]
    fn verdict_line(&self) -> String {
        query::verdict_line(&self.report, &self.header)
    }

    /// Not proven feasible, but no point of the undisturbed torque is above a limit either:
    /// the refinement's budget, depth or the tracking-error share decided.
    #[getter]
    fn undecided(&self) -> bool {
        self.report.undecided()
    }

    /// The deciding bound kind's smallest relative torque margin (tau_max - bound) / tau_max
    /// over every interval and joint (negative: a bound above its limit).
    #[getter]
    fn margin(&self) -> f64 {
        self.report.deciding_margin()
    }

    /// `"sound"` or `"paper"`: the bound kind that decided.
    #[getter]
    fn decided_by(&self) -> &'static str {
        match self.report.decided_by {
            BoundKind::Sound => "sound",
            BoundKind::Paper => "paper",
        }
    }

    /// The binding (interval, joint) of the deciding bound as a dict (`interval`, `joint`,
    /// `t0`, `t1`, `bound`, `tau_max`, `margin`, `relative_margin`), or `None`.
    #[getter]
    fn binding<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let kind = match self.report.decided_by {
            BoundKind::Sound => &self.report.sound,
            BoundKind::Paper => &self.report.paper,
        };
        crate::to_py(py, &kind.binding)
    }

    /// Motion time t_h (s).
    #[getter]
    fn motion_time(&self) -> f64 {
        self.report.motion_time
    }

    /// K, the deformation segments.
    #[getter]
    fn segments(&self) -> usize {
        self.report.segments
    }

    /// The deformed entry's name.
    #[getter]
    fn entry(&self) -> String {
        self.header.entry.name.clone()
    }

    /// The deformed entry's 0-based index.
    #[getter]
    fn entry_index(&self) -> usize {
        self.index
    }

    /// `"nearest"`, `"flag"` (given by `entry`) or `"fallback"` (a fallback's accepted entry).
    #[getter]
    fn selected_by(&self) -> &'static str {
        self.header.entry.selected_by
    }

    /// Whether a fallback rescued the motion (the report then describes the accepted one).
    #[getter]
    fn rescued(&self) -> bool {
        self.selection == Selection::Fallback
    }

    /// What the fallbacks did, as `deform --json`'s `fallback` object, or `None` when they
    /// did not run.
    #[getter]
    fn fallback<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::to_py(py, &self.fallback)
    }

    /// Torque limits tau_max,i (N m), shape (3,).
    #[getter]
    fn tau_max(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        vector(py, self.header.robot.tau_max.to_vec())
    }

    /// Interval starts (s), shape (intervals,).
    #[getter]
    fn t0(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.per_interval(py, |i| i.t0)
    }

    /// Interval ends (s), shape (intervals,).
    #[getter]
    fn t1(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.per_interval(py, |i| i.t1)
    }

    /// The sound per-joint torque bound (N m), shape (intervals, 3).
    #[getter]
    fn tau_sound(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        self.per_joint(py, |i| i.tau_sound)
    }

    /// The paper-style per-joint bound (row constants of (35)) (N m), shape (intervals, 3).
    #[getter]
    fn tau_paper_joint(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        self.per_joint(py, |i| i.tau_paper_joint)
    }

    /// The paper's scalar bound (34) (N m), shape (intervals,).
    #[getter]
    fn tau_paper(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.per_interval(py, |i| i.tau_paper)
    }

    /// tau_max,i - tau_sound,i (N m), shape (intervals, 3).
    #[getter]
    fn margins(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        self.per_joint(py, |i| i.margin)
    }

    /// (tau_max,i - tau_sound,i) / tau_max,i, shape (intervals, 3).
    #[getter]
    fn relative_margins(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        self.per_joint(py, |i| i.relative_margin)
    }

    /// Proven range [lo, hi] of q2 (rad), shape (intervals, 2).
    #[getter]
    fn q2_range(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        let flat = self.report.intervals.iter().flat_map(|i| i.q2_range).collect();
        matrix(py, flat, 2)
    }

    /// Sound tracking-error bounds |e_i| (rad), shape (intervals, 3).
    #[getter]
    fn e(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        self.per_joint(py, |i| i.e)
    }

    /// Sound |edot_i| bounds (rad/s), shape (intervals, 3).
    #[getter]
    fn edot(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        self.per_joint(py, |i| i.edot)
    }

    /// Sound bounds of the feedback |u_i| (rad/s^2), shape (intervals, 3).
    #[getter]
    fn u(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        self.per_joint(py, |i| i.u)
    }

    /// Samples the motion at `rate` Hz (the rows of `deform --emit`: t = k / rate, and t_h
    /// last): `(t, q, qdot, qddot, tau)`, t of shape (rows,), the others (rows, 3); tau is
    /// the feed-forward torque M(q) qddot + C qdot + G + F. Rows where inverse kinematics
    /// fails (a motion that leaves the reachable set) are NaN. The GIL is released.
    #[allow(clippy::type_complexity)]
    fn sample(
        &self,
        py: Python<'_>,
        rate: f64,
    ) -> PyResult<(
        Py<PyArray1<f64>>,
        Py<PyArray2<f64>>,
        Py<PyArray2<f64>>,
        Py<PyArray2<f64>>,
        Py<PyArray2<f64>>,
    )> {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(bad_input(format!(
                "--rate {rate}: the sample rate must be > 0 Hz; give e.g. rate=100"
            )));
        }
        let core = &self.core;
        let (t, cols) = py
            .allow_threads(|| {
                let session = &core.session;
                let lib = &core.library_file;
                let stored = session
                    .stored(self.index)
                    .map_err(|e| query::session_error(e, lib))?;
                let name = &self.header.entry.name;
                let checker = session
                    .checker(self.request.settings.clone())
                    .map_err(|e| query::deform_error(e, name))?;
                let deformed = checker
                    .retarget(stored, &self.request.goal)
                    .map_err(|e| query::deform_error(e, name))?;
                let times = query::SampleTimes::new(deformed.motion_time(), rate)?;
                let arm = session.arm();
                let sampler = JointSampler::new(arm, &deformed);
                let n = times.len();
                let mut t = Vec::with_capacity(n);
                let mut cols: [Vec<f64>; 4] = std::array::from_fn(|_| Vec::with_capacity(3 * n));
                for k in 0..n {
                    let tk = times.at(k);
                    let (q, qd, qdd) = sampler.sample(tk);
                    let tau = arm.inverse_dynamics(&q, &qd, &qdd);
                    t.push(tk);
                    for (c, v) in cols.iter_mut().zip([q, qd, qdd, tau]) {
                        c.extend_from_slice(&v);
                    }
                }
                Ok::<_, query::QueryError>((t, cols))
            })
            .map_err(query_err)?;
        let [q, qd, qdd, tau] = cols;
        Ok((
            vector(py, t),
            matrix(py, q, 3)?,
            matrix(py, qd, 3)?,
            matrix(py, qdd, 3)?,
            matrix(py, tau, 3)?,
        ))
    }

    /// The `deform --json` document of this query as a dict: the same keys and values as
    /// `json.loads` of the binary's output (without `--simulate`, `--emit` or `--plot`).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = self.document().to_json().map_err(query_err)?;
        json_loads(py, &text)
    }

    /// The `deform --json` document as the binary prints it (pretty JSON, no final newline).
    fn to_json(&self) -> PyResult<String> {
        self.document().to_json().map_err(query_err)
    }

    fn __repr__(&self) -> String {
        format!(
            "Report(verdict={:?}, margin={:.4}, entry={:?}, motion_time={})",
            self.verdict(),
            self.margin(),
            self.entry(),
            self.motion_time()
        )
    }
}
