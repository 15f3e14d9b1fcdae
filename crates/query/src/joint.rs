//! One joint-space `deform` query (any serial chain, e.g. the Panda or the UR5): the robot
//! file and the library opened for it, the entry chosen, a tip-pose goal turned into a joint
//! state, the check run, and the verdict line and `--json` document its outputs print. The
//! `deform` binary and the Python bindings both answer through [`answer`], so they say the
//! same thing from the same code.
//!
//! Entry selection (without an entry given): among the usable entries, the one whose
//! (stored) end state is nearest to the goal's, and when a start is given whose start is
//! nearest too, by d^2 = sum_i (q_i - q*_i)^2 + (VELOCITY_WEIGHT (qdot_i - qdot*_i))^2 (rad^2;
//! a velocity difference of 1 rad/s weighs as VELOCITY_WEIGHT rad), the entry's velocities
//! time-scaled to the motion time. Ties go to the earlier entry. With a goal pose the end is
//! compared in the tip's pose instead: d^2 = |p - p*|^2 + (POSE_WEIGHT |log(R* R^T)|)^2 (m^2)
//! between the tip pose at the entry's end and the goal, and the goal joint state is the IK
//! solution seeded at the chosen entry's end (with the minimum-norm joint velocity of the
//! goal twist).
//!
//! Joints are named by the robot file's names in text and JSON; every `joint` number in the
//! JSON is a 0-based index into `joint_names`.

use crate::{QueryError, deform_error, fmt_num, shown};
use collocation::JointState;
use deform::{JointChecker, JointGoal, JointReport, JointSettings, JointStored, JointVerdict, LimitKind};
use library::{JointEntry, JointLibrary};
use robot::Chain;
use serde::Serialize;
use std::path::Path;

/// The weight (s) of a velocity difference in the entry-selection metric (module docs): the
/// distance a joint covers in 0.1 s at that velocity difference.
pub const VELOCITY_WEIGHT: f64 = 0.1;

/// The weight (m/rad) of an orientation difference in the pose metric (module docs).
pub const POSE_WEIGHT: f64 = 0.1;

/// Version of the joint-space document's layout ([`JointDocument`]); bumped on any
/// incompatible change (2: `verdict` objects with a `kind`, `joint_names` at the top).
pub const JOINT_SCHEMA_VERSION: u32 = 2;

/// The joint-space library at `path` and its chain: the one it carries, or the robot file
/// `robot` when given, which must be that chain ([`library::robot_file::open_joint`]; a
/// mismatch names the parameter that differs). Returns the library, the chain and how
/// messages name the chain's source.
pub fn open_library(path: &Path, robot: Option<&Path>) -> Result<(JointLibrary, Chain, String), QueryError> {
    library::robot_file::open_joint(path, robot)
        .map_err(|e| QueryError::input(e.to_string().replace('\n', " ")))
}

/// What a query asks: the joint-state goal (end, start, motion time), or a tip pose and
/// twist for the end, the entry (a name or 0-based index; `None`: the nearest) and the
/// check's settings.
#[derive(Debug, Clone, Default)]
pub struct JointRequest {
    /// End and start joint states and the motion time; `end` is replaced by the IK solution
    /// when `pose` is given.
    pub goal: JointGoal,
    /// End tip pose x, y, z, roll, pitch, yaw (m, rad; URDF's R = Rz(yaw) Ry(pitch) Rx(roll)).
    pub pose: Option<[f64; 6]>,
    /// End tip twist vx, vy, vz, wx, wy, wz (m/s, rad/s, base frame) with `pose`.
    pub twist: Option<[f64; 6]>,
    /// The entry to deform, by name or 0-based index.
    pub entry: Option<String>,
    /// d_bar, K, the refinement budget.
    pub settings: JointSettings,
}

/// How the entry was chosen.
#[derive(Debug, Clone, Serialize)]
pub struct JointSelection {
    /// The entry's name.
    pub entry: String,
    /// Its 0-based index in the library.
    pub index: usize,
    /// `--entry`, `nearest end state`, `nearest end tip pose` or `first solved entry`.
    pub selected_by: &'static str,
    /// sqrt(d^2) of the module docs (rad, or m with a pose); `None` when chosen by `--entry`
    /// or without a goal.
    pub distance: Option<f64>,
}

/// The pose distance of the module docs between the tip at `q` and `target`.
fn pose_distance(
    model: &robot::chain::Model,
    data: &mut robot::chain::Data<f64>,
    q: &[f64],
    target: &robot::chain::Pose<f64>,
) -> f64 {
    robot::chain::forward_kinematics(model, data, q);
    let e = robot::chain::pose_error(target, &data.tip_pose);
    let p2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
    let o2 = e[3] * e[3] + e[4] * e[4] + e[5] * e[5];
    (p2 + POSE_WEIGHT * POSE_WEIGHT * o2).sqrt()
}

/// d^2 of the module docs between a stored state (velocities times `r`) and a goal state.
fn distance2(stored: &JointState, r: f64, goal: &JointState) -> f64 {
    (0..goal.q.len())
        .map(|i| {
            let dq = stored.q[i] - goal.q[i];
            let dv = VELOCITY_WEIGHT * (stored.qd[i] * r - goal.qd[i]);
            dq * dq + dv * dv
        })
        .sum()
}

/// The entry `wanted` names (a 0-based index or a name), else the nearest usable entry to
/// `goal` (and to the tip `pose` when given) by the module docs' metric.
pub fn select(
    lib: &JointLibrary,
    n: usize,
    wanted: Option<&str>,
    goal: &JointGoal,
    pose: Option<(&Chain, &robot::chain::Pose<f64>)>,
) -> Result<JointSelection, QueryError> {
    if let Some(w) = wanted {
        let idx = match w.parse::<usize>() {
            Ok(i) if i < lib.entries.len() => Some(i),
            _ => lib.entries.iter().position(|e| e.name == w),
        };
        let Some(index) = idx else {
            return Err(QueryError::input(format!(
                "--entry {}: no such entry (by name or index) in the library of {} entries; `ocp-bake info LIB` lists them",
                shown(w),
                lib.entries.len()
            )));
        };
        return Ok(JointSelection {
            entry: lib.entries[index].name.clone(),
            index,
            selected_by: "--entry",
            distance: None,
        });
    }
    let mut best: Option<(f64, usize)> = None;
    let mut data = pose.map(|(c, _)| robot::chain::Data::<f64>::new(&c.model));
    for (i, e) in lib.entries.iter().enumerate() {
        if !e.is_usable(n) {
            continue;
        }
        let r = goal.motion_time.map_or(1.0, |t_h| e.problem.tf / t_h);
        let traj = e.trajectory.as_ref().expect("usable entries hold a trajectory");
        let last = traj.nodes() - 1;
        let at = |j: usize| JointState {
            q: traj.q_at(j).to_vec(),
            qd: traj.qd_at(j).to_vec(),
        };
        let mut d2 = 0.0;
        if let Some(g) = &goal.end {
            d2 += distance2(&at(last), r, g);
        }
        if let Some(g) = &goal.start {
            d2 += distance2(&at(0), r, g);
        }
        if let (Some((c, target)), Some(data)) = (pose, data.as_mut()) {
            d2 += pose_distance(&c.model, data, traj.q_at(last), target).powi(2);
        }
        if best.is_none_or(|(b, _)| d2 < b) {
            best = Some((d2, i));
        }
    }
    let Some((d2, index)) = best else {
        return Err(QueryError::input(format!(
            "the library has no solved entry of {n} joints to deform; re-bake it with ocp-bake"
        )));
    };
    let any_goal = goal.end.is_some() || goal.start.is_some() || pose.is_some();
    Ok(JointSelection {
        entry: lib.entries[index].name.clone(),
        index,
        selected_by: if pose.is_some() {
            "nearest end tip pose"
        } else if any_goal {
            "nearest end state"
        } else {
            "first solved entry"
        },
        distance: any_goal.then(|| d2.sqrt()),
    })
}

/// The joint state of a tip pose and twist: IK seeded at `entry`'s end, then the
/// minimum-norm joint velocity; refused when IK does not reach the pose within the limits,
/// at a singularity, or when the joint velocity exceeds a limit.
pub fn pose_goal(
    chain: &Chain,
    entry: &JointEntry,
    target: &robot::chain::Pose<f64>,
    twist: Option<&[f64; 6]>,
) -> Result<JointState, QueryError> {
    let model = &chain.model;
    let traj = entry.trajectory.as_ref().ok_or_else(|| {
        QueryError::input(format!(
            "entry `{}` has no trajectory to seed IK from; pick a solved entry",
            shown(&entry.name)
        ))
    })?;
    let seed = traj.q_at(traj.nodes() - 1);
    let mut data = robot::chain::Data::<f64>::new(model);
    let settings = robot::chain::IkSettings::default();
    let q = robot::chain::inverse_kinematics(model, &mut data, target, seed, &settings)
        .map_err(|e| QueryError::input(format!("--goal-pose: {e}")))?;
    let qd = match twist {
        Some(t) => robot::chain::joint_velocity(model, &mut data, &q, t, &settings)
            .map_err(|e| QueryError::input(format!("--goal-twist: {e}")))?,
        None => vec![0.0; q.len()],
    };
    for (i, jt) in model.joints.iter().enumerate() {
        if !(qd[i].abs() <= jt.v_max) {
            return Err(QueryError::input(format!(
                "--goal-twist: it needs {:.4} rad/s on `{}`, beyond its velocity limit {}; give a slower twist",
                qd[i],
                shown(&jt.name),
                jt.v_max
            )));
        }
    }
    Ok(JointState { q, qd })
}

/// One query answered: the entry chosen, the goal as checked (with a pose goal, its IK
/// solution as the end), the entry prepared for deformation and the check's report.
#[derive(Debug, Clone)]
pub struct JointAnswer {
    /// How the entry was chosen.
    pub selection: JointSelection,
    /// The goal the motion meets.
    pub goal: JointGoal,
    /// The chosen entry, prepared for deformation (for sampling the motion, --emit).
    pub stored: JointStored,
    /// The check.
    pub report: JointReport,
}

impl JointAnswer {
    /// The deformed motion (what --emit samples).
    pub fn deformed(&self) -> Result<deform::JointDeformed<'_>, QueryError> {
        deform::joint_retarget(&self.stored, &self.goal).map_err(|e| deform_error(e, &self.selection.entry))
    }
}

/// Answers `req` on `chain` and its library `lib`: selects the entry, turns a pose goal
/// into a joint state, deforms and checks (paper (8), (25)-(34) on the chain). An infeasible
/// motion is an answer; bad input (a goal of the wrong size, not finite, outside the limits,
/// an unreachable pose, a bad setting) is an error naming the flag.
pub fn answer(chain: &Chain, lib: &JointLibrary, req: &JointRequest) -> Result<JointAnswer, QueryError> {
    let n = chain.dof();
    let target = req
        .pose
        .map(|p| robot::chain::pose_from_xyz_rpy([p[0], p[1], p[2]], [p[3], p[4], p[5]]));
    let selection = select(
        lib,
        n,
        req.entry.as_deref(),
        &req.goal,
        target.as_ref().map(|t| (chain, t)),
    )?;
    let entry = &lib.entries[selection.index];
    let mut goal = req.goal.clone();
    if let Some(target) = &target {
        goal.end = Some(pose_goal(chain, entry, target, req.twist.as_ref())?);
    }
    let stored = JointStored::from_entry(entry, chain).map_err(|e| deform_error(e, &entry.name))?;
    let checker = JointChecker::new(chain, req.settings.clone()).map_err(|e| deform_error(e, &entry.name))?;
    let report = checker
        .check(&stored, &goal)
        .map_err(|e| deform_error(e, &entry.name))?;
    Ok(JointAnswer {
        selection,
        goal,
        stored,
        report,
    })
}

/// The verdict in one line, as the text report ends and the JSON document carries it.
pub fn verdict_line(r: &JointReport) -> String {
    let name = |j: usize| shown(&r.joint_names[j]);
    match r.verdict {
        JointVerdict::Feasible => format!(
            "verdict: FEASIBLE (smallest torque margin {:.1} % of tau_max)",
            100.0 * r.margin
        ),
        JointVerdict::TorqueLimit { interval, joint } => {
            let iv = &r.intervals[interval];
            if let Some(p) = &r.refinement.in_fact {
                format!(
                    "verdict: INFEASIBLE in fact: the undisturbed torque of {} is {:.3} N m at t = {} s, above its limit {:.3} N m",
                    name(p.joint),
                    p.torque,
                    fmt_num(p.t, 4),
                    p.tau_max
                )
            } else {
                format!(
                    "verdict: INFEASIBLE (undecided within budget): the torque bound of {} on [{}, {}] s exceeds its limit by {:.1} % and no point value does; a larger --refine-budget may prove it",
                    name(joint),
                    fmt_num(iv.t0, 4),
                    fmt_num(iv.t1, 4),
                    -100.0 * r.margin
                )
            }
        }
        JointVerdict::JointLimit {
            interval,
            joint,
            kind,
            certain,
        } => {
            let iv = &r.intervals[interval];
            let what = match kind {
                LimitKind::Position => "position",
                LimitKind::Velocity => "velocity",
            };
            if certain {
                format!(
                    "verdict: INFEASIBLE in fact: the desired {what} of {} leaves its limit on [{}, {}] s",
                    name(joint),
                    fmt_num(iv.t0, 4),
                    fmt_num(iv.t1, 4)
                )
            } else {
                format!(
                    "verdict: INFEASIBLE (undecided): the {what} of {} (desired, or the robot's within the tracking bound) could not be proven within its limit on [{}, {}] s",
                    name(joint),
                    fmt_num(iv.t0, 4),
                    fmt_num(iv.t1, 4)
                )
            }
        }
        JointVerdict::TrackingUnbounded => {
            "verdict: INFEASIBLE (undecided): the tracking-error bound does not close at this d_bar"
                .to_string()
        }
    }
}

/// The joint-space `deform --json` document (schema: docs/outputs.md, "`deform --json` on a
/// joint-space library"). `O` holds what only some callers produce (the CLI's simulation),
/// flattened after the report; [`crate::NoOutputs`] when none.
#[derive(Debug, Serialize)]
pub struct JointDocument<'a, O: Serialize> {
    /// [`JOINT_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// `joint`.
    pub mode: &'static str,
    /// The robot's name.
    pub robot: &'a str,
    /// The robot's source: the file given, or the library's own robot.
    pub robot_file: String,
    /// The library file as given.
    pub library: String,
    /// The joints' names, base first: every `joint` index of the document is 0-based into it.
    pub joint_names: &'a [String],
    /// How the entry was chosen.
    pub selection: &'a JointSelection,
    /// The goal the motion meets.
    pub goal: &'a JointGoal,
    /// [`verdict_line`].
    pub verdict_line: String,
    /// The exit code `deform` ends with.
    pub exit_code: i32,
    /// The check.
    pub report: &'a JointReport,
    /// The caller's extra parts.
    #[serde(flatten)]
    pub outputs: O,
}

impl<'a, O: Serialize> JointDocument<'a, O> {
    /// The document of `answer` on the robot `robot` (its source `robot_file`, as
    /// [`open_library`] names it) and the library file `library`, as given.
    pub fn new(
        robot: &'a str,
        robot_file: &str,
        library: &Path,
        answer: &'a JointAnswer,
        exit_code: i32,
        outputs: O,
    ) -> Self {
        Self {
            schema_version: JOINT_SCHEMA_VERSION,
            mode: "joint",
            robot,
            robot_file: robot_file.to_string(),
            library: library.display().to_string(),
            joint_names: &answer.report.joint_names,
            selection: &answer.selection,
            goal: &answer.goal,
            verdict_line: verdict_line(&answer.report),
            exit_code,
            report: &answer.report,
            outputs,
        }
    }

    /// The pretty-printed JSON (what `deform --json` prints, without the final newline).
    pub fn to_json(&self) -> Result<String, QueryError> {
        serde_json::to_string_pretty(self)
            .map_err(|e| QueryError::internal(format!("the JSON report could not be written: {e}")))
    }
}

/// `deform`'s exit code for a joint-space `report`.
pub fn exit_code(report: &JointReport) -> i32 {
    if report.feasible {
        crate::EXIT_FEASIBLE
    } else {
        crate::EXIT_INFEASIBLE
    }
}
