//! The facts a query's outputs print beside the report (robot, library, entry, query,
//! deformation, grid), the session a query runs on, and one request answered.

use crate::{QueryError, session_error, shown};
use deform::{Answer, BoundKind, Boundary, EntryMetric, Report, Request, Selection, Session};
use library::{BoundaryState, EntryOutline, EntryStatus, LibraryFile, OcpProblem};
use robot::Planar3;
use serde::Serialize;
use std::path::Path;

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

/// The robot file at `path`, read and validated.
pub fn load_robot(path: &Path) -> Result<Planar3, QueryError> {
    let spec = robot::RobotSpec::from_file(path).map_err(|e| QueryError::input(e.to_string()))?;
    Ok(Planar3::from_spec(&spec))
}

/// Refuses a goal or start pose the arm cannot take (unreachable, or outside the workspace):
/// the user's to fix, whatever the library.
pub fn check_poses(
    arm: &Planar3,
    goal: &BoundaryState,
    start: Option<&BoundaryState>,
) -> Result<(), QueryError> {
    for (which, state) in [(Boundary::End, Some(goal)), (Boundary::Start, start)] {
        if let Some(s) = state {
            let pose = [s[0], s[1], s[2]];
            arm.inverse_kinematics(&pose)
                .map_err(|e| QueryError::input(crate::pose_message(which, &pose, &e)))?;
        }
    }
    Ok(())
}

/// The robot file an older library (one that carries no robot) is read with when no robot
/// file is given, relative to the working directory.
pub const DEFAULT_ROBOT: &str = "configs/planar3.toml";

/// The session of a one-shot query: the library opened, its robot rebuilt from the robot file
/// it carries (or `robot` when given, which must be that robot; an older library without one
/// needs `robot` or [`DEFAULT_ROBOT`]), the boundary poses checked against it, a goal that
/// overflows the selection metric refused. Returns the session and how messages name the
/// robot's source. The constants baked into the library spare the query the workspace
/// analysis; a library without them (or from another analysis version) has them computed.
pub fn open_session(
    robot: Option<&Path>,
    library: &Path,
    goal: &BoundaryState,
    start: Option<&BoundaryState>,
) -> Result<(Session, String), QueryError> {
    let (lib, arm, robot_source) = open_library(library, robot)?;
    check_poses(&arm, goal, start)?;
    refuse_overflowing_goal(goal, start, &lib)?;
    Ok((Session::new(arm, lib), robot_source))
}

/// The library at `path` (header and index) and its robot, with the robot file `robot` when
/// given ([`library::RobotOf::planar3`]); refuses a library with nothing to deform.
pub fn open_library(path: &Path, robot: Option<&Path>) -> Result<(LibraryFile, Planar3, String), QueryError> {
    if let Some(r) = robot {
        // a bad robot file is the first fault named, whatever the library
        library::RobotFile::read_planar3(r).map_err(|e| QueryError::input(e.to_string()))?;
    }
    let lib = LibraryFile::open(path).map_err(|e| QueryError::input(e.to_string()))?;
    let (arm, source) = lib
        .robot_of()
        .planar3(robot, Path::new(DEFAULT_ROBOT))
        .map_err(|e| QueryError::input(e.to_string()))?;
    usable(&lib, path)?;
    Ok((lib, arm, source))
}

/// The library's header and index (no entry payload is read), refusing one of another robot
/// and one with nothing to deform.
pub fn load_library(path: &Path, arm: &Planar3) -> Result<LibraryFile, QueryError> {
    let lib = LibraryFile::open_for_robot(path, &arm.fingerprint(), &arm.name)
        .map_err(|e| QueryError::input(e.to_string()))?;
    usable(&lib, path)?;
    Ok(lib)
}

/// Refuses a library with no entries, or none solved.
fn usable(lib: &LibraryFile, path: &Path) -> Result<(), QueryError> {
    let path = path.display();
    if lib.is_empty() {
        return Err(QueryError::input(format!(
            "{path}: the library has no entries; bake one with `ocp-bake --config configs/library.toml --out {path}`"
        )));
    }
    if !lib.outlines().any(EntryOutline::is_solved) {
        return Err(QueryError::input(format!(
            "{path}: none of the library's {} entries is solved (see `ocp-bake info {path}`); re-bake it, \
             e.g. with a larger [solver] max_iter",
            lib.len()
        )));
    }
    Ok(())
}

/// Refuses a goal (or start) so large that the selection metric overflows against every solved
/// entry: the nearest entry is then undefined, and the fault is the state's, not the library's.
pub fn refuse_overflowing_goal(
    goal: &BoundaryState,
    start: Option<&BoundaryState>,
    lib: &LibraryFile,
) -> Result<(), QueryError> {
    let metric = EntryMetric::default();
    for (flag, state, of_end) in [("--goal", Some(goal), true), ("--start", start, false)] {
        let Some(s) = state else { continue };
        let finite = lib.outlines().filter(|e| e.is_solved()).any(|e| {
            let stored = if of_end { &e.problem.end } else { &e.problem.start };
            metric.distance_squared(stored, s).is_finite()
        });
        if !finite {
            let (i, v) = s
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
                .expect("six components");
            return Err(QueryError::input(format!(
                "{flag}: component {} is {v:e}, so large that the scaled distance to every entry overflows (d^2 is not finite); give a state of physical size (m, rad, m/s, rad/s)",
                i + 1
            )));
        }
    }
    Ok(())
}

/// Refuses a report whose bounds overflowed: a task-space derivative bound that is not finite
/// (finite for any finite motion, whatever the kinematics), or on an interval proven inside the
/// workspace a torque bound or q2 range that is not. Its verdict says nothing about the motion
/// (an overflowed position reads as a "certain" workspace violation). The usual cause is a tiny
/// --time, whose time scale r = tf/t_h enters as r^2 and beyond.
pub fn refuse_overflow(report: &Report, time_scale: f64) -> Result<(), QueryError> {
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
            Err(QueryError::input(format!(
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

/// Answers `request` on `session` (select, deform, check, fallbacks) and describes it: the
/// [`Header`] both outputs print, with the robot and library files as the caller names them
/// (`robot_file`, `library_file`). A report without grid intervals, or whose bounds
/// overflowed, is refused: it says nothing about the motion.
pub fn answer<'s>(
    session: &'s Session,
    request: &Request,
    robot_file: &Path,
    library_file: &Path,
) -> Result<(Answer<'s>, Header), QueryError> {
    let lib = session.library();
    let answer = session
        .answer(request)
        .map_err(|e| session_error(e, library_file))?;
    let (report, d, req) = (&answer.report, &answer.deformed, &answer.request);
    if report.intervals.is_empty() {
        return Err(QueryError::internal("the check produced no grid intervals"));
    }
    refuse_overflow(report, answer.deformed.time_scale())?;
    let index = answer.entry;
    let outline = lib
        .outline(index)
        .expect("the session answers with an entry of its library");
    let stored = session
        .stored(index)
        .map_err(|e| session_error(e, library_file))?;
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
            file: robot_file.display().to_string(),
            tau_max: arm.tau_max,
            q2_range: [arm.q2_min, arm.q2_max],
        },
        library: LibraryInfo {
            file: library_file.display().to_string(),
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
    Ok((answer, header))
}

/// The index of the library entry that `text` names among `names` (in library order): a
/// name first, then an index in the order `ocp-bake info` lists; an error names the range
/// and where the names are listed.
pub fn entry_index(names: &[&str], text: &str, path: &str) -> Result<usize, QueryError> {
    if let Some(i) = names.iter().position(|&n| n == text) {
        return Ok(i);
    }
    match text.trim().parse::<usize>() {
        Ok(i) if i < names.len() => Ok(i),
        Ok(i) if names.is_empty() => Err(QueryError::input(format!(
            "--entry {i}: the library {path} has no entries; bake one with ocp-bake"
        ))),
        Ok(i) => Err(QueryError::input(format!(
            "--entry {i}: the library has {} entries (indices 0..={}); pick an index or a name from \
             `ocp-bake info {path}`",
            names.len(),
            names.len() - 1
        ))),
        Err(_) => Err(QueryError::input(format!(
            "--entry {text}: no entry has this name; pick one from `ocp-bake info {path}`"
        ))),
    }
}

/// The entry `text` names in `lib` (at `path`, as given): a name first, then an index
/// ([`entry_index`]); an entry that failed to solve is refused.
pub fn select_entry(lib: &LibraryFile, path: &Path, text: &str) -> Result<usize, QueryError> {
    let path = path.display();
    let names: Vec<&str> = lib.outlines().map(|e| e.name.as_str()).collect();
    let idx = entry_index(&names, text, &path.to_string())?;
    let e = lib
        .outline(idx)
        .expect("entry_index answers an index of the library");
    if let EntryStatus::Failed { reason } = &e.status {
        return Err(QueryError::input(format!(
            "--entry {}: entry `{}` failed to solve ({}); pick a solved entry from `ocp-bake info {path}`",
            idx,
            shown(&e.name),
            shown(reason)
        )));
    }
    Ok(idx)
}
