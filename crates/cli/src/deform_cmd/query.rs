//! One query: open a [`deform::Session`] on the robot and the library, name the entry, ask
//! the session (which selects, deforms, checks and runs the fallbacks); and the header facts
//! (entry, distance, deformation size, grid) both outputs print.

use super::config::{DeformConfig, EntryChoice};
use crate::common::{CliError, entry_index, load_robot, shown};
use deform::{
    Answer, BoundKind, Boundary, DeformError, EntryMetric, Report, Selection, Session, SessionError,
};
use library::{BoundaryState, EntryOutline, EntryStatus, LibraryFile, OcpProblem};
use robot::{IkError, Planar3};
use serde::Serialize;

/// The robot as the header reports it.
#[derive(Debug, Clone, Serialize)]
pub struct RobotInfo {
    /// Robot name.
    pub name: String,
    /// Its file.
    pub file: String,
    /// Torque limits tau_max,i (N m).
    pub tau_max: [f64; 3],
    /// Workspace of the elbow [q2_min, q2_max] (rad).
    pub q2_range: [f64; 2],
}

/// The library as the header reports it.
#[derive(Debug, Clone, Serialize)]
pub struct LibraryInfo {
    /// Its file.
    pub file: String,
    /// Number of entries.
    pub entries: usize,
    /// Number of solved entries (the ones that can be deformed).
    pub solved: usize,
}

/// The chosen entry.
#[derive(Debug, Clone, Serialize)]
pub struct EntryInfo {
    /// 0-based index in the library.
    pub index: usize,
    /// Its name.
    pub name: String,
    /// `nearest` (chosen by [`deform::nearest_entry`]), `flag` (by --entry) or `fallback` (the
    /// entry a fallback accepted, re-checked).
    pub selected_by: &'static str,
    /// Scaled distance of its boundary states to the query's (m): the square root of
    /// [`EntryMetric::distance_squared`] of the end states, plus of the start states when
    /// --start is given.
    pub distance: f64,
    /// The weights of that distance.
    pub metric: EntryMetric,
    /// The problem the entry solved.
    pub problem: OcpProblem,
}

/// The query as run.
#[derive(Debug, Clone, Serialize)]
pub struct QueryInfo {
    /// Start state the deformation meets (x, y, phi, xdot, ydot, phidot).
    pub start: BoundaryState,
    /// End state it meets.
    pub end: BoundaryState,
    /// Whether the start came from --start (else from the entry, time-scaled).
    pub start_given: bool,
    /// Motion time t_h (s).
    pub motion_time: f64,
    /// K.
    pub segments: usize,
    /// Largest bisection depth of a grid interval for the sound bound.
    pub split_depth: u32,
    /// Bisection tolerance, a fraction of tau_max.
    pub split_tolerance: f64,
    /// Interval evaluations the refinement may add (--refine-budget).
    pub refine_budget: u32,
    /// PD gains.
    pub gains: deform::Gains,
    /// d_bar (N m).
    pub d_bar: f64,
    /// Which bound decides.
    pub bound: BoundKind,
}

/// How large the deformation is.
#[derive(Debug, Clone, Serialize)]
pub struct DeformationInfo {
    /// Time-scale factor r = tf / t_h.
    pub time_scale: f64,
    /// New start minus the time-scaled stored start (m, m, rad, m/s, m/s, rad/s).
    pub start_delta: BoundaryState,
    /// New end minus the time-scaled stored end.
    pub end_delta: BoundaryState,
    /// Per component, max |control point| of the deviation cubic: a bound on |delta(t)|
    /// over the motion (the Bernstein hull).
    pub max_deviation: [f64; 3],
    /// Bernstein control points a0..a3 of the deviation per component (paper (8)).
    pub control_points: [[f64; 4]; 3],
}

/// The superimposed grid (Fig. 3).
#[derive(Debug, Clone, Serialize)]
pub struct GridInfo {
    /// Intervals of the superimposed grid.
    pub intervals: usize,
    /// K deformation segments.
    pub segments: usize,
    /// N intervals of the optimal grid.
    pub optimal_intervals: usize,
    /// N + 1 optimal nodes.
    pub optimal_nodes: usize,
    /// The optimal nodes scaled to the motion time, tau_j = t_j t_h / tf (s).
    pub node_times: Vec<f64>,
    /// The deformation knots k t_h / K (s).
    pub knot_times: Vec<f64>,
}

/// Everything the header says.
#[derive(Debug, Clone, Serialize)]
pub struct Header {
    /// Robot.
    pub robot: RobotInfo,
    /// Library.
    pub library: LibraryInfo,
    /// Chosen entry.
    pub entry: EntryInfo,
    /// Query.
    pub query: QueryInfo,
    /// Deformation size.
    pub deformation: DeformationInfo,
    /// Grid.
    pub grid: GridInfo,
}

/// A checked query: what the outputs, the simulation, the plot and --emit work on.
pub struct Query<'s> {
    /// The robot, the open library and its constants.
    pub session: &'s Session,
    /// The session's answer: the motion as finally checked (after a rescue, the accepted
    /// one), its report and what the fallbacks did.
    pub answer: Answer<'s>,
    /// Header facts.
    pub header: Header,
}

/// The flag a boundary refers to.
fn flag_of(which: Boundary) -> &'static str {
    match which {
        Boundary::Start => "--start",
        Boundary::End => "--goal",
    }
}

/// One line for a boundary pose inverse kinematics refuses: unreachable and outside the
/// workspace are different problems with different fixes.
pub fn pose_message(which: Boundary, pose: &[f64; 3], err: &IkError) -> String {
    let flag = flag_of(which);
    let p = format!("({:.4} m, {:.4} m, {:.4} rad)", pose[0], pose[1], pose[2]);
    match err {
        IkError::Unreachable {
            wrist_distance,
            min_reach,
            max_reach,
        } => format!(
            "{flag}: the {which} pose {p} is outside the reachable set: its wrist point (tip minus the last \
             link along phi) is {wrist_distance:.4} m from the base but the arm reaches only \
             [{min_reach:.4}, {max_reach:.4}] m; move the position or change phi"
        ),
        IkError::OutsideWorkspace { q2, q2_min, q2_max } => format!(
            "{flag}: the {which} pose {p} is reachable but outside the workspace: it needs the elbow at \
             q2 = {q2:.4} rad, outside [{q2_min:.4}, {q2_max:.4}] rad; pick a pose that bends the elbow less \
             (or more)"
        ),
    }
}

/// The joint-space flag that sets a boundary.
fn joint_flag_of(which: deform::Boundary) -> &'static str {
    match which {
        deform::Boundary::Start => "--start-q",
        deform::Boundary::End => "--goal-q",
    }
}

/// Maps the deform crate's errors to one-line input errors.
pub fn deform_error(e: DeformError, entry: &str) -> CliError {
    match e {
        DeformError::GoalOutsideWorkspace { which, pose, source } => {
            CliError::input(pose_message(which, &pose, &source))
        }
        DeformError::GoalNotFinite { which, .. } => CliError::input(format!(
            "{}: the {which} state has a component that is not a finite number; give finite numbers",
            flag_of(which)
        )),
        DeformError::InvalidMotionTime(t) => CliError::input(format!(
            "--time {t}: the motion time t_h must be a finite number > 0 s (and longer than the stored \
             motion's node spacing allows); give e.g. --time 1.0"
        )),
        DeformError::FailedEntry { name, reason } => CliError::input(format!(
            "entry `{}` has no trajectory to deform ({}); pick a solved entry (`ocp-bake info LIB` lists them)",
            shown(&name),
            shown(&reason)
        )),
        DeformError::BadSetting { name, value, problem } => {
            CliError::input(format!("setting {name} = {value}: {problem}; fix the flag"))
        }
        DeformError::JointStateSize { which, q, qd, dof } => CliError::input(format!(
            "{}: the {which} joint state has {q} positions and {qd} velocities; give {dof} of each (q1,...,qn,qd1,...,qdn)",
            joint_flag_of(which)
        )),
        DeformError::JointStateNotFinite { which, joint } => CliError::input(format!(
            "{}: the {which} joint state of `{}` is not a finite number; give finite numbers",
            joint_flag_of(which),
            shown(&joint)
        )),
        DeformError::JointStateOutsideLimits {
            which,
            joint,
            quantity,
            value,
            lo,
            hi,
        } => CliError::input(format!(
            "{}: the {which} {quantity} {value} of `{}` is outside its limits [{lo}, {hi}]; pick one inside",
            joint_flag_of(which),
            shown(&joint)
        )),
        other @ (DeformError::BadTrajectory(_)
        | DeformError::SummaryMismatch { .. }
        | DeformError::StoredUnreachable { .. }) => CliError::input(format!(
            "library entry `{}` is malformed: {other}; re-bake the library with ocp-bake",
            shown(entry)
        )),
    }
}

/// The library's header and index (no entry payload is read), refusing one of another robot
/// and one with nothing to deform.
pub fn load_library(cfg: &DeformConfig, arm: &Planar3) -> Result<LibraryFile, CliError> {
    let lib = LibraryFile::open_for_robot(&cfg.library, &arm.fingerprint(), &arm.name)
        .map_err(|e| CliError::input(e.to_string()))?;
    let path = cfg.library.display();
    if lib.is_empty() {
        return Err(CliError::input(format!(
            "{path}: the library has no entries; bake one with `ocp-bake --config configs/library.toml --out {path}`"
        )));
    }
    if !lib.outlines().any(EntryOutline::is_solved) {
        return Err(CliError::input(format!(
            "{path}: none of the library's {} entries is solved (see `ocp-bake info {path}`); re-bake it, \
             e.g. with a larger [solver] max_iter",
            lib.len()
        )));
    }
    Ok(lib)
}

/// The session of `cfg`: the robot, the boundary poses checked against it (a goal the arm
/// cannot reach is the user's to fix, whatever the library), the library opened for it. The
/// constants baked into the library spare a one-shot query the workspace analysis; a library
/// without them (or from another analysis version) has them computed.
pub fn open_session(cfg: &DeformConfig) -> Result<Session, CliError> {
    let arm = load_robot(&cfg.robot)?;
    for (which, state) in [(Boundary::End, Some(cfg.goal)), (Boundary::Start, cfg.start)] {
        if let Some(s) = state {
            let pose = [s[0], s[1], s[2]];
            arm.inverse_kinematics(&pose)
                .map_err(|e| CliError::input(pose_message(which, &pose, &e)))?;
        }
    }
    let lib = load_library(cfg, &arm)?;
    refuse_overflowing_goal(cfg, &lib)?;
    Ok(Session::new(arm, lib))
}

/// Refuses a goal (or start) so large that the selection metric overflows against every solved
/// entry: the nearest entry is then undefined, and the fault is the state's, not the library's.
fn refuse_overflowing_goal(cfg: &DeformConfig, lib: &LibraryFile) -> Result<(), CliError> {
    let metric = EntryMetric::default();
    for (flag, state, of_end) in [("--goal", Some(cfg.goal), true), ("--start", cfg.start, false)] {
        let Some(s) = state else { continue };
        let finite = lib.outlines().filter(|e| e.is_solved()).any(|e| {
            let stored = if of_end { &e.problem.end } else { &e.problem.start };
            metric.distance_squared(stored, &s).is_finite()
        });
        if !finite {
            let (i, v) = s
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
                .expect("six components");
            return Err(CliError::input(format!(
                "{flag}: component {} is {v:e}, so large that the scaled distance to every entry overflows (d^2 is not finite); give a state of physical size (m, rad, m/s, rad/s)",
                i + 1
            )));
        }
    }
    Ok(())
}

/// The entry --entry names (name first, then index; a failed one refused), or `None` for the
/// nearest solved one, which the session chooses.
fn select(cfg: &DeformConfig, lib: &LibraryFile) -> Result<Option<usize>, CliError> {
    let path = cfg.library.display();
    let n = lib.len();
    let idx = match &cfg.entry {
        EntryChoice::Nearest => return Ok(None),
        EntryChoice::Index(i) if *i < n => *i,
        EntryChoice::Index(i) => {
            return Err(CliError::internal(format!(
                "entry index {i} is outside the library"
            )));
        }
        EntryChoice::Named(name) => {
            let names: Vec<&str> = lib.outlines().map(|e| e.name.as_str()).collect();
            entry_index(&names, name, &path.to_string())?
        }
    };
    let e = lib.outline(idx).expect("idx < lib.len()");
    if let EntryStatus::Failed { reason } = &e.status {
        return Err(CliError::input(format!(
            "--entry {}: entry `{}` failed to solve ({}); pick a solved entry from `ocp-bake info {path}`",
            idx,
            shown(&e.name),
            shown(reason)
        )));
    }
    Ok(Some(idx))
}

/// Maps the session's errors to the lines the flags' user can act on.
fn session_error(e: SessionError, cfg: &DeformConfig) -> CliError {
    match e {
        SessionError::Library(e) => CliError::input(e.to_string()),
        SessionError::Deform { entry, source } => deform_error(source, &entry),
        SessionError::NoSolvedEntry | SessionError::NoGoalEnd => CliError::input(format!(
            "{}: no solved entry to deform; re-bake the library",
            cfg.library.display()
        )),
        SessionError::NoSuchEntry { index, .. } => {
            CliError::internal(format!("entry index {index} is outside the library"))
        }
        e @ (SessionError::Fallbacks(_) | SessionError::RescueNotConfirmed) => {
            CliError::internal(e.to_string())
        }
    }
}

/// Refuses a report whose bounds overflowed: a task-space derivative bound that is not finite
/// (finite for any finite motion, whatever the kinematics), or on an interval proven inside the
/// workspace a torque bound or q2 range that is not. Its verdict says nothing about the motion
/// (an overflowed position reads as a "certain" workspace violation). The usual cause is a tiny
/// --time, whose time scale r = tf/t_h enters as r^2 and beyond.
fn refuse_overflow(report: &Report, time_scale: f64) -> Result<(), CliError> {
    let finite = |v: &f64| v.is_finite();
    let bad = report.intervals.iter().position(|ir| {
        let task = [ir.xd_paper, ir.xdd_paper, ir.xd_exact, ir.xdd_exact];
        !task.iter().flatten().all(finite)
            || (ir.kinematic_ok && !ir.q2_range.iter().chain(&ir.tau_sound).all(finite))
    });
    match bad {
        None => Ok(()),
        Some(i) => {
            // r >> 1 overflows through r^2 and beyond; r << 1 through 1/r (a motion time so
            // long that its own grid loses precision)
            let (how, fix) = if time_scale >= 1.0 {
                ("fast", "longer")
            } else {
                ("slow", "shorter")
            };
            Err(CliError::input(format!(
                "the bounds overflow (not finite on grid interval {i}) at the time scale r = tf/t_h = {time_scale:e}: \
                 the motion is too {how} to bound in floating point, so there is no verdict; give a {fix} --time"
            )))
        }
    }
}

/// a - b componentwise.
fn sub6(a: &BoundaryState, b: &BoundaryState) -> BoundaryState {
    std::array::from_fn(|i| a[i] - b[i])
}

/// Runs the query of `cfg` on `session` up to the report and the fallbacks (no simulation,
/// plot or file output).
pub fn run_query<'s>(cfg: &DeformConfig, session: &'s Session) -> Result<Query<'s>, CliError> {
    let lib = session.library();
    let request = deform::Request {
        goal: cfg.goal(),
        entry: select(cfg, lib)?,
        settings: cfg.settings.clone(),
        fallbacks: cfg.fallbacks.clone(),
    };
    let answer = session.answer(&request).map_err(|e| session_error(e, cfg))?;
    let (report, d, req) = (&answer.report, &answer.deformed, &answer.request);
    if report.intervals.is_empty() {
        return Err(CliError::internal("the check produced no grid intervals"));
    }
    refuse_overflow(report, answer.deformed.time_scale())?;
    let index = answer.entry;
    let outline = lib
        .outline(index)
        .expect("the session answers with an entry of its library");
    let stored = session.stored(index).map_err(|e| session_error(e, cfg))?;
    let arm = session.arm();

    let metric = EntryMetric::default();
    let mut d2 = 0.0;
    if let Some(end) = &req.goal.end {
        d2 += metric.distance_squared(&outline.problem.end, end);
    }
    if let Some(s) = &req.goal.start {
        d2 += metric.distance_squared(&outline.problem.start, s);
    }
    let r = d.time_scale();
    let scaled = |s: BoundaryState| -> BoundaryState { [s[0], s[1], s[2], s[3] * r, s[4] * r, s[5] * r] };
    let cp = d.control_points();
    let n = stored.intervals();
    let settings = &req.settings;
    let k = settings.segments;
    let t_h = d.motion_time();
    let header = Header {
        robot: RobotInfo {
            name: arm.name.clone(),
            file: cfg.robot.display().to_string(),
            tau_max: arm.tau_max,
            q2_range: [arm.q2_min, arm.q2_max],
        },
        library: LibraryInfo {
            file: cfg.library.display().to_string(),
            entries: lib.len(),
            solved: lib.outlines().filter(|e| e.is_solved()).count(),
        },
        entry: EntryInfo {
            index,
            name: outline.name.clone(),
            selected_by: match answer.selection {
                Selection::Nearest => "nearest",
                Selection::Given => "flag",
                Selection::Fallback => "fallback",
            },
            distance: d2.sqrt(),
            metric,
            problem: outline.problem.clone(),
        },
        query: QueryInfo {
            start: d.start(),
            end: d.end(),
            start_given: req.goal.start.is_some(),
            motion_time: t_h,
            segments: k,
            split_depth: settings.split_depth,
            split_tolerance: settings.split_tolerance,
            refine_budget: settings.refine_budget,
            gains: settings.gains,
            d_bar: settings.d_bar,
            bound: settings.bound_kind,
        },
        deformation: DeformationInfo {
            time_scale: r,
            start_delta: sub6(&d.start(), &scaled(stored.start())),
            end_delta: sub6(&d.end(), &scaled(stored.end())),
            max_deviation: cp.map(|c| c.iter().fold(0.0f64, |m, v| m.max(v.abs()))),
            control_points: cp,
        },
        grid: GridInfo {
            intervals: report.intervals.len(),
            segments: k,
            optimal_intervals: n,
            optimal_nodes: n + 1,
            node_times: (0..=n).map(|j| d.node_time(j)).collect(),
            knot_times: (0..=k)
                .map(|i| if i == k { t_h } else { t_h * i as f64 / k as f64 })
                .collect(),
        },
    };
    Ok(Query {
        session,
        answer,
        header,
    })
}

impl Query<'_> {
    /// The robot.
    pub fn arm(&self) -> &Planar3 {
        self.session.arm()
    }

    /// The check's report.
    pub fn report(&self) -> &Report {
        &self.answer.report
    }

    /// Knots of the superimposed grid: every interval's start and the last end.
    pub fn knots(&self) -> Vec<f64> {
        let r = self.report();
        let mut k: Vec<f64> = r.intervals.iter().map(|i| i.t0).collect();
        k.push(r.intervals.last().map_or(0.0, |i| i.t1));
        k
    }
}
