//! `Session` and `Report`: the online stage, for either kind of library. A session is opened
//! once on a robot and a library: a planar3 (task-space) library as a `deform::Session` (the
//! robot, the open library, its workspace constants), a joint-space one (any serial chain) as
//! the chain and the library read whole. `deform` answers one query through the function
//! behind the `deform` binary (`query::answer`, `query::joint::answer`), so the report's
//! `to_dict()` is the binary's `--json` document of that kind. One `Session` and one `Report`
//! class serve both kinds (`kind` says which); what exists for one kind only raises
//! `AttributeError` on the other with the name to use instead.

use crate::library_py::{Library, matrix, rows3, vector};
use crate::{bad_input, json_loads, query_err};
use deform::{
    BoundKind, FallbackOutcome, FallbackPlan, Gains, JointSampler, JointSettings, Request, Selection,
    Settings,
};
use library::{BoundaryState, JointLibrary};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyAttributeError;
use pyo3::prelude::*;
use pyo3::types::{PyAny, PyDict};
use std::path::PathBuf;
use std::sync::Arc;

/// The robot and library of a session, by kind.
enum Mode {
    /// planar3: the deform crate's session.
    Task(Box<deform::Session>),
    /// A serial chain and its joint-space library.
    Joint {
        chain: Box<robot::Chain>,
        library: JointLibrary,
    },
}

/// What a session and its reports share.
struct Core {
    mode: Mode,
    robot_file: PathBuf,
    library_file: PathBuf,
}

impl Core {
    fn kind(&self) -> &'static str {
        match self.mode {
            Mode::Task(_) => "planar3",
            Mode::Joint { .. } => "joint",
        }
    }
}

/// A robot and its open library (planar3 or joint space), queried many times (see the module
/// docs).
///
/// Safe to share between threads: `deform` releases the GIL, a planar3 session's lazily read
/// entries are behind `OnceLock`s and the file behind a `Mutex`, a joint-space session is
/// read-only, so queries from several Python threads run in parallel.
#[pyclass(module = "lte_motion", frozen)]
pub struct Session {
    core: Arc<Core>,
}

// A pyclass must be Send + Sync; this says why that holds without an `unsendable` escape.
const _: fn() = || {
    fn shared<T: Send + Sync>() {}
    shared::<deform::Session>();
    shared::<robot::Chain>();
    shared::<JointLibrary>();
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

/// A joint state of `n` positions then `n` velocities: length and finiteness checked, as
/// `deform --goal-q` checks its flag (the limits are the deform crate's to check).
fn joint_state(
    name: &str,
    v: Option<Vec<f64>>,
    n: usize,
    robot: &str,
) -> PyResult<Option<collocation::JointState>> {
    let Some(v) = v else { return Ok(None) };
    if v.len() != 2 * n {
        return Err(bad_input(format!(
            "{name}: {} numbers; give {} (q1..q{n}, then qdot1..qdot{n}) for the {n} joints of {}",
            v.len(),
            2 * n,
            query::shown(robot)
        )));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(bad_input(format!(
            "{name}: number {} is `{}`; give a finite number",
            i + 1,
            v[i]
        )));
    }
    Ok(Some(collocation::JointState {
        q: v[..n].to_vec(),
        qd: v[n..].to_vec(),
    }))
}

/// Six finite numbers (a tip pose or twist).
fn six(name: &str, v: Option<Vec<f64>>, what: &str) -> PyResult<Option<[f64; 6]>> {
    let Some(v) = v else { return Ok(None) };
    let s: [f64; 6] = v
        .as_slice()
        .try_into()
        .map_err(|_| bad_input(format!("{name}: {} numbers; give 6 ({what})", v.len())))?;
    if let Some(i) = s.iter().position(|x| !x.is_finite()) {
        return Err(bad_input(format!(
            "{name}: number {} is `{}`; give a finite number",
            i + 1,
            s[i]
        )));
    }
    Ok(Some(s))
}

/// An `entry` argument as `deform --entry`'s text.
fn entry_text(entry: Option<&Bound<'_, PyAny>>) -> PyResult<Option<String>> {
    entry
        .map(|e| {
            e.extract::<String>()
                .or_else(|_| e.extract::<u64>().map(|i| i.to_string()))
                .map_err(|_| bad_input("entry: give an entry name (str) or a 0-based index (int)"))
        })
        .transpose()
}

/// Refuses the arguments of the other kind: `given` holds (name, whether given, the kind it
/// belongs to).
fn refuse_foreign(kind: &str, given: &[(&str, bool)], other: &str) -> PyResult<()> {
    match given.iter().find(|(_, g)| *g) {
        Some((name, _)) => Err(bad_input(format!(
            "{name}: an argument of a {other} library; this session's library is {kind}, whose deform has no such flag"
        ))),
        None => Ok(()),
    }
}

#[pymethods]
impl Session {
    /// Opens a session on `library` (a `Library` or a path) of either kind with the robot the
    /// library carries, or the robot file `robot` when given, which must be that robot (a
    /// mismatch names the parameter that differs), as `deform --robot`. An older library
    /// that carries none needs `robot` (a planar3 one defaults to `configs/planar3.toml`,
    /// relative to the working folder). The workspace constants a planar3
    /// library stores are used; a library without them has them computed here (a few tenths
    /// of a second, the GIL released). Raises `BadInput` for a robot or library file `deform`
    /// refuses, with its message.
    #[new]
    #[pyo3(signature = (library, robot = None))]
    fn new(py: Python<'_>, library: &Bound<'_, PyAny>, robot: Option<PathBuf>) -> PyResult<Self> {
        let library_file = match library.downcast::<Library>() {
            Ok(l) => l.get().path.clone(),
            Err(_) => library
                .extract::<PathBuf>()
                .map_err(|_| bad_input("library: give a Library or the path of a library file"))?,
        };
        py.allow_threads(|| {
            if library::format::joint::is_joint_library_file(&library_file) {
                let (library, chain, source) =
                    query::joint::open_library(&library_file, robot.as_deref()).map_err(query_err)?;
                return Ok(Self {
                    core: Arc::new(Core {
                        mode: Mode::Joint {
                            chain: Box::new(chain),
                            library,
                        },
                        robot_file: PathBuf::from(source),
                        library_file,
                    }),
                });
            }
            let (lib, arm, source) =
                query::open_library(&library_file, robot.as_deref()).map_err(query_err)?;
            Ok(Self {
                core: Arc::new(Core {
                    mode: Mode::Task(Box::new(deform::Session::new(arm, lib))),
                    robot_file: PathBuf::from(source),
                    library_file,
                }),
            })
        })
    }

    /// `"planar3"` (task space) or `"joint"` (a serial chain, joint space).
    #[getter]
    fn kind(&self) -> &'static str {
        self.core.kind()
    }

    /// The robot's name.
    #[getter]
    fn robot(&self) -> String {
        match &self.core.mode {
            Mode::Task(s) => s.arm().name.clone(),
            Mode::Joint { chain, .. } => chain.model.name.clone(),
        }
    }

    /// The robot's source: the robot file given, or the library's own robot.
    #[getter]
    fn robot_file(&self) -> String {
        self.core.robot_file.display().to_string()
    }

    /// The library file as given.
    #[getter]
    fn library_file(&self) -> String {
        self.core.library_file.display().to_string()
    }

    /// Number of joints n (3 for planar3).
    #[getter]
    fn dof(&self) -> usize {
        match &self.core.mode {
            Mode::Task(_) => 3,
            Mode::Joint { chain, .. } => chain.dof(),
        }
    }

    /// The joints' names, base first; index i of every per-joint array and of every `joint`
    /// in a report's dict is 0-based into it (planar3's: `joint 1`..`joint 3`).
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        match &self.core.mode {
            Mode::Task(_) => query::PLANAR3_JOINT_NAMES.map(String::from).to_vec(),
            Mode::Joint { chain, .. } => chain.joint_names(),
        }
    }

    /// Torque limits tau_max,i (N m), shape (n,).
    #[getter]
    fn tau_max(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        match &self.core.mode {
            Mode::Task(s) => vector(py, s.arm().tau_max.to_vec()),
            Mode::Joint { chain, .. } => vector(py, chain.model.joints.iter().map(|j| j.tau_max).collect()),
        }
    }

    /// Deforms the library entry nearest to `goal` (or `entry`) and checks the motion: the
    /// `deform` binary's query of the library's kind, argument for flag, `None` keeping the
    /// binary's default.
    ///
    /// planar3: `goal` is `--goal` and `start` `--start`, states (x, y, phi, xdot, ydot,
    /// phidot); `time` `--time`; `disturbance` `--disturbance` (d_bar, N m, default 0.01);
    /// `gains` `--kp`/`--kv` as `(kp, kv)`; `segments` K; `fallbacks` `--fallbacks` as a list
    /// or string; `allow_retime`, `split_depth`, `split_tolerance`, `refine_budget`; `bound`
    /// `"sound"` or `"paper"`; `entry` a name or index.
    ///
    /// joint space (n joints): `goal` is `--goal-q` and `start` `--start-q`, 2n numbers (q1..qn,
    /// then qdot1..qdotn; `goal` may be omitted: the entry's end), or `goal_pose` (x, y, z,
    /// roll, pitch, yaw of the tip) with `goal_twist` (vx, vy, vz, wx, wy, wz) for the end;
    /// `time`; `disturbance` `--d-bar` (default 0); `segments`; `refine_budget`; `entry`. The
    /// gains are the robot file's; `gains`, `fallbacks`, `allow_retime`, `split_*` and `bound`
    /// are planar3's and refused here.
    ///
    /// Returns a `Report` whatever the verdict (an infeasible motion is an answer); raises
    /// `BadInput` with the binary's one-line message for a query it refuses (an unreachable
    /// goal, a joint state outside its limits, a bad setting, an unknown entry) and
    /// `InternalError` for a fault. The GIL is released while the query runs.
    #[pyo3(signature = (
        goal = None, start = None, time = None, disturbance = None, gains = None, segments = None,
        fallbacks = None, allow_retime = false, entry = None, split_depth = None,
        split_tolerance = None, refine_budget = None, bound = None, goal_pose = None,
        goal_twist = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn deform(
        &self,
        py: Python<'_>,
        goal: Option<Vec<f64>>,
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
        goal_pose: Option<Vec<f64>>,
        goal_twist: Option<Vec<f64>>,
    ) -> PyResult<Report> {
        let core = &self.core;
        // deform's own check gives K's range; a negative K must not wrap round
        let segments = segments.map(|k| usize::try_from(k).unwrap_or(0));
        let entry_text = entry_text(entry)?;
        let (chain, library) = match &core.mode {
            Mode::Joint { chain, library } => (chain, library),
            Mode::Task(session) => {
                refuse_foreign(
                    "planar3",
                    &[
                        ("goal_pose", goal_pose.is_some()),
                        ("goal_twist", goal_twist.is_some()),
                    ],
                    "joint-space",
                )?;
                let goal = goal.ok_or_else(|| {
                    bad_input("goal: give the end state (x, y, phi, xdot, ydot, phidot), as deform's --goal")
                })?;
                return self.deform_task(
                    py,
                    session,
                    TaskArgs {
                        goal,
                        start,
                        time,
                        disturbance,
                        gains,
                        segments,
                        fallbacks,
                        allow_retime,
                        entry_text,
                        split_depth,
                        split_tolerance,
                        refine_budget,
                        bound,
                    },
                );
            }
        };
        refuse_foreign(
            "joint-space",
            &[
                ("gains (the robot file's [gains] are used)", gains.is_some()),
                ("fallbacks", fallbacks.is_some()),
                ("allow_retime", allow_retime),
                ("split_depth", split_depth.is_some()),
                ("split_tolerance", split_tolerance.is_some()),
                ("bound", bound.is_some()),
            ],
            "planar3",
        )?;
        let n = chain.dof();
        let robot = &chain.model.name;
        if goal.is_some() && goal_pose.is_some() {
            return Err(bad_input(
                "goal and goal_pose: give one end, a joint state or a tip pose (deform's --goal-q conflicts with --goal-pose)",
            ));
        }
        if goal_twist.is_some() && goal_pose.is_none() {
            return Err(bad_input(
                "goal_twist: it needs goal_pose (as deform's --goal-twist needs --goal-pose)",
            ));
        }
        let mut request = query::joint::JointRequest {
            goal: deform::JointGoal {
                end: joint_state("goal", goal, n, robot)?,
                start: joint_state("start", start, n, robot)?,
                motion_time: None,
            },
            pose: six("goal_pose", goal_pose, "x, y, z, roll, pitch, yaw")?,
            twist: six("goal_twist", goal_twist, "vx, vy, vz, wx, wy, wz")?,
            entry: entry_text,
            settings: JointSettings::default(),
        };
        if let Some(t) = time {
            if t.is_nan() || t <= 0.0 {
                return Err(bad_input(format!(
                    "--time {t}: the motion time must be > 0 s; give e.g. --time 0.8"
                )));
            }
            request.goal.motion_time = Some(t);
        }
        if let Some(d) = disturbance {
            request.settings = request.settings.d_bar(d);
        }
        if let Some(k) = segments {
            request.settings = request.settings.segments(k);
        }
        if let Some(b) = refine_budget {
            request.settings = request.settings.refine_budget(b);
        }
        let answer = py
            .allow_threads(|| query::joint::answer(chain, library, &request))
            .map_err(query_err)?;
        Ok(Report {
            core: self.core.clone(),
            answer: Answer::Joint(Box::new(answer)),
        })
    }

    /// For `scripts/bench-python`: the wall time (µs) of each of `calls` calls of the Rust
    /// in-process query on this session for `goal` and `time` (the defaults otherwise):
    /// `deform::Session::answer` (planar3) or `query::joint::answer` (joint space), timed in
    /// Rust, so that the binding's overhead is measured against the same query in the same
    /// process. Not part of the API.
    #[pyo3(signature = (goal, time, calls))]
    fn _time_answer(&self, py: Python<'_>, goal: Vec<f64>, time: f64, calls: usize) -> PyResult<Vec<f64>> {
        let timed = |f: &dyn Fn() -> Result<(), query::QueryError>| {
            (0..calls)
                .map(|_| {
                    let t = std::time::Instant::now();
                    f().map(|_| t.elapsed().as_secs_f64() * 1e6)
                })
                .collect::<Result<Vec<f64>, _>>()
        };
        match &self.core.mode {
            Mode::Task(session) => {
                let goal = state("goal", Some(goal))?.expect("given");
                let request = Request::new(deform::Goal::to_end(goal).with_motion_time(time));
                let lib = &self.core.library_file;
                py.allow_threads(|| {
                    timed(&|| {
                        let a = session
                            .answer(&request)
                            .map_err(|e| query::session_error(e, lib))?;
                        std::hint::black_box(a);
                        Ok(())
                    })
                })
                .map_err(query_err)
            }
            Mode::Joint { chain, library } => {
                let end = joint_state("goal", Some(goal), chain.dof(), &chain.model.name)?;
                let request = query::joint::JointRequest {
                    goal: deform::JointGoal {
                        end,
                        start: None,
                        motion_time: Some(time),
                    },
                    ..Default::default()
                };
                py.allow_threads(|| {
                    timed(&|| {
                        std::hint::black_box(query::joint::answer(chain, library, &request)?);
                        Ok(())
                    })
                })
                .map_err(query_err)
            }
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Session(library={:?}, robot={:?}, kind={:?})",
            self.library_file(),
            self.robot_file(),
            self.kind()
        )
    }
}

/// The planar3 arguments of `Session.deform`.
struct TaskArgs<'a, 'py> {
    goal: Vec<f64>,
    start: Option<Vec<f64>>,
    time: Option<f64>,
    disturbance: Option<f64>,
    gains: Option<&'a Bound<'py, PyAny>>,
    segments: Option<usize>,
    fallbacks: Option<&'a Bound<'py, PyAny>>,
    allow_retime: bool,
    entry_text: Option<String>,
    split_depth: Option<u32>,
    split_tolerance: Option<f64>,
    refine_budget: Option<u32>,
    bound: Option<&'a str>,
}

impl Session {
    /// `deform` on a planar3 library.
    fn deform_task(
        &self,
        py: Python<'_>,
        session: &deform::Session,
        a: TaskArgs<'_, '_>,
    ) -> PyResult<Report> {
        let goal = state("goal", Some(a.goal))?.expect("given");
        let start = state("start", a.start)?;
        let mut settings = Settings::default();
        if let Some(k) = a.segments {
            settings = settings.segments(k);
        }
        if let Some(g) = a.gains {
            settings = settings.gains(self::gains(g)?);
        }
        if let Some(d) = a.disturbance {
            settings = settings.d_bar(d);
        }
        if let Some(b) = a.bound {
            settings = settings.bound_kind(match b {
                "sound" => BoundKind::Sound,
                "paper" => BoundKind::Paper,
                _ => return Err(bad_input(format!("bound `{b}`: give \"sound\" or \"paper\""))),
            });
        }
        let (depth, tolerance) = (settings.split_depth, settings.split_tolerance);
        settings = settings.split(
            a.split_depth.unwrap_or(depth),
            a.split_tolerance.unwrap_or(tolerance),
        );
        if let Some(n) = a.refine_budget {
            settings = settings.refine_budget(n);
        }
        let plan = self::fallbacks(a.fallbacks, a.allow_retime)?;
        let (entry_text, time) = (a.entry_text, a.time);
        let core = &self.core;
        let task = py
            .allow_threads(|| {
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
                Ok::<_, query::QueryError>(TaskAnswer {
                    index: answer.entry,
                    selection: answer.selection,
                    request: answer.request,
                    report: answer.report,
                    fallback: answer.fallback,
                    header,
                })
            })
            .map_err(query_err)?;
        Ok(Report {
            core: self.core.clone(),
            answer: Answer::Task(Box::new(task)),
        })
    }
}

/// A planar3 answer: what the report keeps of `deform::Answer` (which borrows the session).
struct TaskAnswer {
    index: usize,
    selection: Selection,
    request: Request,
    report: deform::Report,
    fallback: Option<FallbackOutcome>,
    header: query::Header,
}

/// Sampled rows: the times, then q, qd, qdd, tau row-major, and the number of columns n.
type Samples = (Vec<f64>, [Vec<f64>; 4], usize);

/// The answer of either kind.
enum Answer {
    Task(Box<TaskAnswer>),
    Joint(Box<query::joint::JointAnswer>),
}

/// The answer to one `Session.deform`: the verdict, the margins, the per-interval bounds of
/// the superimposed grid (numpy arrays, one row per interval, one column per joint), the
/// entry deformed and (planar3) what the fallbacks did. After a rescue by a fallback it
/// describes the accepted motion. `kind` says the library's kind; an attribute of the other
/// kind raises `AttributeError`.
#[pyclass(module = "lte_motion", frozen)]
pub struct Report {
    core: Arc<Core>,
    answer: Answer,
}

/// A per-interval quantity of n joints as an (intervals, n) array.
fn joint_rows(
    py: Python<'_>,
    r: &deform::JointReport,
    f: impl Fn(&deform::JointIntervalReport) -> Vec<f64>,
) -> PyResult<Py<PyArray2<f64>>> {
    let flat: Vec<f64> = r.intervals.iter().flat_map(f).collect();
    matrix(py, flat, r.joint_names.len())
}

/// The sound torque bound max(|lo|, |hi|) of joint `j` on an interval, as
/// `deform::JointBinding::bound` defines it.
fn joint_bound(iv: &deform::JointIntervalReport, j: usize) -> f64 {
    iv.torque_lo[j].abs().max(iv.torque_hi[j].abs())
}

impl Report {
    fn task(&self, what: &str) -> PyResult<&TaskAnswer> {
        match &self.answer {
            Answer::Task(t) => Ok(t),
            Answer::Joint(_) => Err(PyAttributeError::new_err(format!(
                "{what}: a planar3 report's; this is a joint-space report (see torque_lo, torque_hi, tau_bound, \
                 margins, q_lo, q_hi, e_max)"
            ))),
        }
    }

    fn joint(&self, what: &str) -> PyResult<&query::joint::JointAnswer> {
        match &self.answer {
            Answer::Joint(j) => Ok(j),
            Answer::Task(_) => Err(PyAttributeError::new_err(format!(
                "{what}: a joint-space report's; this is a planar3 report (see tau_sound, margins, q2_range, e)"
            ))),
        }
    }

    /// A per-interval quantity of three joints as an (intervals, 3) array (planar3).
    fn per_joint(
        &self,
        py: Python<'_>,
        what: &str,
        f: fn(&deform::IntervalReport) -> [f64; 3],
    ) -> PyResult<Py<PyArray2<f64>>> {
        let rows: Vec<[f64; 3]> = self.task(what)?.report.intervals.iter().map(f).collect();
        rows3(py, &rows)
    }

    /// A per-interval scalar as an (intervals,) array.
    fn per_interval(
        &self,
        py: Python<'_>,
        f: fn(&deform::IntervalReport) -> f64,
        g: fn(&deform::JointIntervalReport) -> f64,
    ) -> Py<PyArray1<f64>> {
        match &self.answer {
            Answer::Task(t) => vector(py, t.report.intervals.iter().map(f).collect()),
            Answer::Joint(j) => vector(py, j.report.intervals.iter().map(g).collect()),
        }
    }

    fn to_json_text(&self) -> Result<String, query::QueryError> {
        match &self.answer {
            Answer::Task(t) => query::Document::new(
                &t.header,
                &t.report,
                t.fallback.as_ref(),
                query::exit_code(&t.report),
                query::NoOutputs {},
            )
            .to_json(),
            Answer::Joint(j) => {
                let Mode::Joint { chain, .. } = &self.core.mode else {
                    unreachable!("a joint answer comes from a joint session")
                };
                query::joint::JointDocument::new(
                    &chain.model.name,
                    &self.core.robot_file.display().to_string(),
                    &self.core.library_file,
                    j,
                    query::joint::exit_code(&j.report),
                    query::NoOutputs {},
                )
                .to_json()
            }
        }
    }

    /// The motion sampled at the rows of `times`: (t, [q, qd, qdd, tau] row-major), n columns.
    fn sample_rows(&self, rate: f64) -> Result<Samples, query::QueryError> {
        match (&self.answer, &self.core.mode) {
            (Answer::Task(a), Mode::Task(session)) => {
                let lib = &self.core.library_file;
                let stored = session
                    .stored(a.index)
                    .map_err(|e| query::session_error(e, lib))?;
                let name = &a.header.entry.name;
                let checker = session
                    .checker(a.request.settings.clone())
                    .map_err(|e| query::deform_error(e, name))?;
                let deformed = checker
                    .retarget(stored, &a.request.goal)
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
                Ok((t, cols, 3))
            }
            (Answer::Joint(a), Mode::Joint { chain, .. }) => {
                // the rows of deform --emit on a joint library: the chain's inverse dynamics
                // of the desired motion, friction included
                let deformed = a.deformed()?;
                let times = query::SampleTimes::new(a.report.motion_time, rate)?;
                let n = chain.dof();
                let rows = times.len();
                let mut data = robot::chain::Data::<f64>::new(&chain.model);
                let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                let mut t = Vec::with_capacity(rows);
                let mut cols: [Vec<f64>; 4] = std::array::from_fn(|_| Vec::with_capacity(n * rows));
                for k in 0..rows {
                    let tk = times.at(k);
                    deformed.sample(tk, &mut q, &mut qd, &mut qdd);
                    robot::chain::inverse_dynamics(&chain.model, &mut data, &q, &qd, &qdd);
                    t.push(tk);
                    for (c, v) in cols.iter_mut().zip([&q, &qd, &qdd, &data.tau]) {
                        c.extend_from_slice(v);
                    }
                }
                Ok((t, cols, n))
            }
            _ => Err(query::QueryError::internal("a report of another session kind")),
        }
    }
}

#[pymethods]
impl Report {
    /// `"planar3"` or `"joint"`: the kind of the library queried.
    #[getter]
    fn kind(&self) -> &'static str {
        self.core.kind()
    }

    /// Whether the motion is proven feasible (torques within their limits under every
    /// disturbance |tau_d,i| <= d_bar; planar3: q2 inside the workspace; joint space: positions
    /// and velocities within their limits).
    #[getter]
    fn feasible(&self) -> bool {
        match &self.answer {
            Answer::Task(t) => t.report.feasible,
            Answer::Joint(j) => j.report.feasible,
        }
    }

    /// The verdict as the JSON document has it: a dict with its `kind` (`"feasible"`,
    /// `"torque_limit"`; planar3 `"workspace"`; joint space `"joint_limit"`,
    /// `"tracking_unbounded"`) and its details (`interval`, `joint` 0-based, ...).
    #[getter]
    fn verdict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match &self.answer {
            Answer::Task(t) => crate::to_py(py, &t.report.verdict),
            Answer::Joint(j) => crate::to_py(py, &j.report.verdict),
        }
    }

    /// The verdict in words, as `deform` ends its report.
    #[getter]
    fn verdict_line(&self) -> String {
        match &self.answer {
            Answer::Task(t) => query::verdict_line(&t.report, &t.header),
            Answer::Joint(j) => query::joint::verdict_line(&j.report),
        }
    }

    /// Not proven feasible, but no point of the undisturbed motion is beyond a limit either:
    /// the refinement's budget, depth or the tracking-error share decided.
    #[getter]
    fn undecided(&self) -> bool {
        match &self.answer {
            Answer::Task(t) => t.report.undecided(),
            Answer::Joint(j) => j.report.undecided(),
        }
    }

    /// The smallest relative torque margin (tau_max - bound) / tau_max over every interval
    /// and joint, of the deciding bound kind (negative: a bound above its limit; joint space:
    /// minus infinity when no torque bound is available or a kinematic limit failed).
    #[getter]
    fn margin(&self) -> f64 {
        match &self.answer {
            Answer::Task(t) => t.report.deciding_margin(),
            Answer::Joint(j) => j.report.margin,
        }
    }

    /// `"sound"` or `"paper"`: the bound kind that decided (joint space: always `"sound"`).
    #[getter]
    fn decided_by(&self) -> &'static str {
        match &self.answer {
            Answer::Task(t) => match t.report.decided_by {
                BoundKind::Sound => "sound",
                BoundKind::Paper => "paper",
            },
            Answer::Joint(_) => "sound",
        }
    }

    /// The binding (interval, joint) of the deciding bound as a dict (`interval`, `joint`
    /// 0-based, `t0`, `t1`, `bound`, `tau_max`, `margin`, `relative_margin`), or `None`.
    #[getter]
    fn binding<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match &self.answer {
            Answer::Task(t) => {
                let kind = match t.report.decided_by {
                    BoundKind::Sound => &t.report.sound,
                    BoundKind::Paper => &t.report.paper,
                };
                crate::to_py(py, &kind.binding)
            }
            Answer::Joint(j) => crate::to_py(py, &j.report.binding),
        }
    }

    /// Motion time t_h (s).
    #[getter]
    fn motion_time(&self) -> f64 {
        match &self.answer {
            Answer::Task(t) => t.report.motion_time,
            Answer::Joint(j) => j.report.motion_time,
        }
    }

    /// K, the deformation segments.
    #[getter]
    fn segments(&self) -> usize {
        match &self.answer {
            Answer::Task(t) => t.report.segments,
            Answer::Joint(j) => j.report.segments,
        }
    }

    /// The deformed entry's name.
    #[getter]
    fn entry(&self) -> String {
        match &self.answer {
            Answer::Task(t) => t.header.entry.name.clone(),
            Answer::Joint(j) => j.selection.entry.clone(),
        }
    }

    /// The deformed entry's 0-based index.
    #[getter]
    fn entry_index(&self) -> usize {
        match &self.answer {
            Answer::Task(t) => t.index,
            Answer::Joint(j) => j.selection.index,
        }
    }

    /// How the entry was chosen, as the JSON document says: planar3 `"nearest"`, `"flag"`
    /// (given by `entry`) or `"fallback"`; joint space `"nearest end state"`, `"nearest end
    /// tip pose"`, `"first solved entry"` or `"--entry"`.
    #[getter]
    fn selected_by(&self) -> &'static str {
        match &self.answer {
            Answer::Task(t) => t.header.entry.selected_by,
            Answer::Joint(j) => j.selection.selected_by,
        }
    }

    /// Whether a fallback rescued the motion (the report then describes the accepted one;
    /// joint space: no fallbacks, always `False`).
    #[getter]
    fn rescued(&self) -> bool {
        matches!(&self.answer, Answer::Task(t) if t.selection == Selection::Fallback)
    }

    /// What the fallbacks did, as `deform --json`'s `fallback` object, or `None` when they
    /// did not run (always `None` in joint space).
    #[getter]
    fn fallback<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match &self.answer {
            Answer::Task(t) => crate::to_py(py, &t.fallback),
            Answer::Joint(_) => crate::to_py(py, &None::<()>),
        }
    }

    /// The joints' names, base first (planar3: `joint 1`..`joint 3`): column i of every
    /// per-joint array, and `joint` i of the dicts, is `joint_names[i]`.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        match &self.answer {
            Answer::Task(_) => query::PLANAR3_JOINT_NAMES.map(String::from).to_vec(),
            Answer::Joint(j) => j.report.joint_names.clone(),
        }
    }

    /// Torque limits tau_max,i (N m), shape (n,).
    #[getter]
    fn tau_max(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        match &self.answer {
            Answer::Task(t) => vector(py, t.header.robot.tau_max.to_vec()),
            Answer::Joint(j) => vector(py, j.report.tau_max.clone()),
        }
    }

    /// Interval starts (s), shape (intervals,).
    #[getter]
    fn t0(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.per_interval(py, |i| i.t0, |i| i.t0)
    }

    /// Interval ends (s), shape (intervals,).
    #[getter]
    fn t1(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.per_interval(py, |i| i.t1, |i| i.t1)
    }

    /// The paper's scalar bound (34) (N m), shape (intervals,); joint space: NaN where the
    /// constants of (35) cannot be bounded (`null` in the dict).
    #[getter]
    fn tau_paper(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.per_interval(py, |i| i.tau_paper, |i| i.torque_paper.unwrap_or(f64::NAN))
    }

    /// The sound per-joint torque bound (N m), shape (intervals, 3) (planar3; joint space:
    /// `tau_bound`).
    #[getter]
    fn tau_sound(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        self.per_joint(py, "tau_sound", |i| i.tau_sound)
    }

    /// The paper-style per-joint bound (row constants of (35)) (N m), shape (intervals, 3)
    /// (planar3).
    #[getter]
    fn tau_paper_joint(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        self.per_joint(py, "tau_paper_joint", |i| i.tau_paper_joint)
    }

    /// tau_max,i minus the sound bound of joint i (N m), shape (intervals, n).
    #[getter]
    fn margins(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        match &self.answer {
            Answer::Task(_) => self.per_joint(py, "margins", |i| i.margin),
            Answer::Joint(j) => {
                let r = &j.report;
                joint_rows(py, r, |iv| {
                    (0..r.tau_max.len())
                        .map(|k| r.tau_max[k] - joint_bound(iv, k))
                        .collect()
                })
            }
        }
    }

    /// The margins relative to tau_max,i, shape (intervals, n).
    #[getter]
    fn relative_margins(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        match &self.answer {
            Answer::Task(_) => self.per_joint(py, "relative_margins", |i| i.relative_margin),
            Answer::Joint(j) => {
                let r = &j.report;
                joint_rows(py, r, |iv| {
                    (0..r.tau_max.len())
                        .map(|k| (r.tau_max[k] - joint_bound(iv, k)) / r.tau_max[k])
                        .collect()
                })
            }
        }
    }

    /// Proven range [lo, hi] of q2 (rad), shape (intervals, 2) (planar3; joint space: `q_lo`,
    /// `q_hi`).
    #[getter]
    fn q2_range(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        let flat = self
            .task("q2_range")?
            .report
            .intervals
            .iter()
            .flat_map(|i| i.q2_range)
            .collect();
        matrix(py, flat, 2)
    }

    /// Sound tracking-error bounds |e_i| (rad), shape (intervals, 3) (planar3; joint space:
    /// `e_max`).
    #[getter]
    fn e(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        self.per_joint(py, "e", |i| i.e)
    }

    /// Sound |edot_i| bounds (rad/s), shape (intervals, 3) (planar3; joint space: `edot_max`).
    #[getter]
    fn edot(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        self.per_joint(py, "edot", |i| i.edot)
    }

    /// Sound bounds of the feedback |u_i| (rad/s^2), shape (intervals, 3) (planar3; joint
    /// space: `u_max`).
    #[getter]
    fn u(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        self.per_joint(py, "u", |i| i.u)
    }

    /// Joint space: the sound enclosure of the commanded torque under every disturbance
    /// within d_bar, lower ends (N m), shape (intervals, n).
    #[getter]
    fn torque_lo(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        joint_rows(py, &self.joint("torque_lo")?.report, |i| i.torque_lo.clone())
    }

    /// Joint space: the enclosure's upper ends (N m), shape (intervals, n).
    #[getter]
    fn torque_hi(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        joint_rows(py, &self.joint("torque_hi")?.report, |i| i.torque_hi.clone())
    }

    /// Joint space: the sound torque bound max(|torque_lo|, |torque_hi|) (N m), shape
    /// (intervals, n).
    #[getter]
    fn tau_bound(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        let r = &self.joint("tau_bound")?.report;
        joint_rows(py, r, |iv| {
            (0..r.tau_max.len()).map(|k| joint_bound(iv, k)).collect()
        })
    }

    /// Joint space: enclosure of the desired q over the interval, lower ends, shape
    /// (intervals, n).
    #[getter]
    fn q_lo(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        joint_rows(py, &self.joint("q_lo")?.report, |i| i.q_lo.clone())
    }

    /// Joint space: upper ends, shape (intervals, n).
    #[getter]
    fn q_hi(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        joint_rows(py, &self.joint("q_hi")?.report, |i| i.q_hi.clone())
    }

    /// Joint space: bound on |qdot_d| over the interval, shape (intervals, n).
    #[getter]
    fn qd_abs(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        joint_rows(py, &self.joint("qd_abs")?.report, |i| i.qd_abs.clone())
    }

    /// Joint space: bound on |qddot_d| over the interval, shape (intervals, n).
    #[getter]
    fn qdd_abs(&self, py: Python<'_>) -> PyResult<Py<PyArray2<f64>>> {
        joint_rows(py, &self.joint("qdd_abs")?.report, |i| i.qdd_abs.clone())
    }

    /// Joint space: the tracking-error bound |e_i| <= e_max_i over the motion (rad), shape (n,).
    #[getter]
    fn e_max(&self, py: Python<'_>) -> PyResult<Py<PyArray1<f64>>> {
        Ok(vector(py, self.joint("e_max")?.report.tracking.e_max.clone()))
    }

    /// Joint space: |edot_i| <= edot_max_i (rad/s), shape (n,).
    #[getter]
    fn edot_max(&self, py: Python<'_>) -> PyResult<Py<PyArray1<f64>>> {
        Ok(vector(
            py,
            self.joint("edot_max")?.report.tracking.edot_max.clone(),
        ))
    }

    /// Joint space: the feedback |u_i| <= u_max_i (rad/s^2), shape (n,).
    #[getter]
    fn u_max(&self, py: Python<'_>) -> PyResult<Py<PyArray1<f64>>> {
        Ok(vector(py, self.joint("u_max")?.report.tracking.u_max.clone()))
    }

    /// Samples the motion at `rate` Hz (the rows of `deform --emit`: t = k / rate, and t_h
    /// last): `(t, q, qdot, qddot, tau)`, t of shape (rows,), the others (rows, n); tau is
    /// the feed-forward torque, the robot's inverse dynamics of the desired motion (friction
    /// included). planar3 rows where inverse kinematics fails (a motion that leaves the
    /// reachable set) are NaN. The GIL is released.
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
        let (t, cols, n) = py.allow_threads(|| self.sample_rows(rate)).map_err(query_err)?;
        let [q, qd, qdd, tau] = cols;
        Ok((
            vector(py, t),
            matrix(py, q, n)?,
            matrix(py, qd, n)?,
            matrix(py, qdd, n)?,
            matrix(py, tau, n)?,
        ))
    }

    /// The `deform --json` document of this query as a dict: the same keys and values as
    /// `json.loads` of the binary's output for this library's kind (without `--simulate`,
    /// `--emit` or `--plot`).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = self.to_json_text().map_err(query_err)?;
        json_loads(py, &text)
    }

    /// The `deform --json` document as the binary prints it (pretty JSON, no final newline).
    fn to_json(&self) -> PyResult<String> {
        self.to_json_text().map_err(query_err)
    }

    fn __repr__(&self) -> String {
        format!(
            "Report(kind={:?}, feasible={}, margin={:.4}, entry={:?}, motion_time={})",
            self.kind(),
            self.feasible(),
            self.margin(),
            self.entry(),
            self.motion_time()
        )
    }
}
