//! The joint-space bake spec: the same TOML shape as the task-space one ([`crate::spec`]), for
//! a serial chain (`robot = "../robots/panda.toml"`, a chain overlay naming a URDF).
//!
//! ```toml
//! robot = "../robots/panda.toml"     # chain file, relative to this spec
//!
//! [solver]
//! max_iter = 200
//!
//! [defaults]                         # any key below may also be given per [[problem]] / [[grid]]
//! tf = 0.8
//! intervals = 40
//! cost = "effort-above-gravity"      # or "effort"
//! start_q = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]   # n values; start_qd defaults to rest
//! end_q = [1.0, -0.35, 0.0, -2.2, 0.0, 1.9, 0.785]
//! end_qd = [1.2, 0.6, 0.0, 0.6, 0.0, 0.0, 0.0]              # defaults to rest
//! # or the end as a tip pose (base frame, URDF's R = Rz(yaw) Ry(pitch) Rx(roll)) and twist:
//! # end_pose = [x, y, z, roll, pitch, yaw]
//! # end_twist = [vx, vy, vz, wx, wy, wz]                     # defaults to rest
//! # ik_seed = [...]                                          # IK seed (default: start_q)
//!
//! [[problem]]
//! name = "panda-reach"
//!
//! [[grid]]                           # the product of its lists around the centre end
//! name = "around-reach"
//! tf = [0.7, 0.8]
//! cost = ["effort-above-gravity", "effort"]
//! end_dx = [-0.05, 0.0, 0.05]        # offsets of the tip position, base frame (m)
//! end_dy = [0.0]
//! end_dz = [0.0]
//! end_velocity_scale = [0.5, 1.0]
//! ```
//!
//! A grid point's end: the centre's tip position plus (end_dx, end_dy, end_dz), the centre's
//! orientation, and the centre's end velocity scaled by `end_velocity_scale`. With a
//! joint-space centre (`end_q`, `end_qd`) the tip pose is FK(end_q), the IK is seeded at
//! end_q (so every entry stays on the centre's branch), and the end joint velocity is the one
//! nearest to end_qd * scale that gives the tip the centre's twist * scale (end_qd * scale plus
//! the least-squares correction through J), which is end_qd * scale itself at zero offset.
//! With a pose centre the IK is seeded at `ik_seed` (or start_q) and the joint velocity is the
//! least-squares solution for the twist. A grid point without offsets keeps the centre's end
//! joints exactly (no IK). Order: tf outermost, then cost, end_dx, end_dy, end_dz,
//! end_velocity_scale innermost.
//!
//! The IK runs when the spec is read (it is fast and deterministic, and the problem hash needs
//! its result). An end it cannot reach within the joint limits, or an end velocity past a
//! joint's velocity limit, is not a spec error: the entry is baked as failed with the reason.

use crate::BakeError;
use crate::spec::{
    Ctx, HashedSolver, SolverConfig, Val, check_intervals, check_name, check_tf, list, pick, required,
    solver_config,
};
use collocation::{CostKind, JointProblem, JointState};
use robot::Chain;
use robot::chain::{Data, Model};
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    robot: Spanned<String>,
    #[serde(default)]
    solver: RawSolver,
    #[serde(default)]
    defaults: RawEnds,
    #[serde(default)]
    problem: Vec<RawProblem>,
    #[serde(default)]
    grid: Vec<RawGrid>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSolver {
    max_iter: Option<Spanned<i64>>,
}

type Vector = Option<Spanned<Vec<f64>>>;

/// The boundary keys, shared by [defaults], [[problem]] and [[grid]].
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEnds {
    start_q: Vector,
    start_qd: Vector,
    end_q: Vector,
    end_qd: Vector,
    end_pose: Vector,
    end_twist: Vector,
    ik_seed: Vector,
    tf: Option<Spanned<f64>>,
    intervals: Option<Spanned<i64>>,
    cost: Option<Spanned<CostKind>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProblem {
    name: Spanned<String>,
    start_q: Vector,
    start_qd: Vector,
    end_q: Vector,
    end_qd: Vector,
    end_pose: Vector,
    end_twist: Vector,
    ik_seed: Vector,
    tf: Option<Spanned<f64>>,
    intervals: Option<Spanned<i64>>,
    cost: Option<Spanned<CostKind>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    name: Spanned<String>,
    start_q: Vector,
    start_qd: Vector,
    end_q: Vector,
    end_qd: Vector,
    end_pose: Vector,
    end_twist: Vector,
    ik_seed: Vector,
    tf: Option<Spanned<Vec<f64>>>,
    cost: Option<Spanned<Vec<CostKind>>>,
    intervals: Option<Spanned<i64>>,
    end_dx: Vector,
    end_dy: Vector,
    end_dz: Vector,
    end_velocity_scale: Vector,
}

/// A tip pose target: position and rotation (columns: the tip's axes) in the base frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PoseTarget {
    /// Tip position (m).
    pub position: [f64; 3],
    /// Tip rotation, row-major.
    pub rotation: [[f64; 3]; 3],
    /// Tip twist (linear, angular) in the base frame.
    pub twist: [f64; 6],
    /// Where the IK starts.
    pub seed: Vec<f64>,
    /// The joint velocity the end velocity is nearest to (a joint-space grid centre's end_qd
    /// times the scale), or `None` for the least-squares solution of the twist alone.
    pub qd_near: Option<Vec<f64>>,
}

/// One entry of a joint-space spec, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSpecEntry {
    /// Entry name (unique in the spec).
    pub name: String,
    /// The problem. When the end came from a pose whose IK failed ([`unresolved`](Self::unresolved)),
    /// its end state is the IK's seed at rest (the requested pose is in the reason).
    pub problem: JointProblem,
    /// The end pose the end state was computed from, if it was given as a pose.
    pub target: Option<PoseTarget>,
    /// Why the end state could not be computed (IK failure, end velocity past a limit): the
    /// entry is baked as failed with this reason, without a solve.
    pub unresolved: Option<String>,
    /// [`joint_problem_hash`] of the entry on the spec's chain and solver.
    pub hash: [u8; 32],
    /// Line of the spec that defines it.
    pub line: usize,
}

/// A validated joint-space bake spec.
#[derive(Debug, Clone)]
pub struct JointSpec {
    /// The spec file.
    pub path: PathBuf,
    /// The chain file it names.
    pub robot_path: PathBuf,
    /// The robot.
    pub chain: Chain,
    /// The robot file's texts (overlay and URDF), which the library carries.
    pub robot_file: library::RobotFile,
    /// [`Chain::fingerprint`].
    pub fingerprint: [u8; 32],
    /// Solver settings.
    pub solver: SolverConfig,
    /// Every entry, in spec order.
    pub entries: Vec<JointSpecEntry>,
}

/// The identity of a baked joint-space computation (stored as
/// [`library::JointEntry::problem_hash`]): BLAKE3 over the JSON of the chain's fingerprint,
/// the problem, the pose target it came from (if any) and every solver setting but the
/// wall-clock limit, as [`crate::problem_hash`] does for planar3.
pub fn joint_problem_hash(
    problem: &JointProblem,
    target: Option<&PoseTarget>,
    fingerprint: &[u8; 32],
    solver: &SolverConfig,
) -> [u8; 32] {
    #[derive(Serialize)]
    struct Hashed<'a> {
        robot: &'a [u8; 32],
        problem: &'a JointProblem,
        target: Option<&'a PoseTarget>,
        solver: HashedSolver,
    }
    let hashed = Hashed {
        robot: fingerprint,
        problem,
        target,
        solver: HashedSolver::of(solver),
    };
    let json = serde_json::to_vec(&hashed).expect("plain data serialises");
    let mut h = blake3::Hasher::new();
    h.update(b"lte-motion joint problem v1\n");
    h.update(&json);
    *h.finalize().as_bytes()
}

/// The tip pose and Jacobian at `q`.
fn tip(model: &Model, q: &[f64]) -> (robot::chain::Pose<f64>, Vec<[f64; 6]>) {
    let mut data = Data::<f64>::new(model);
    robot::chain::forward_kinematics(model, &mut data, q);
    robot::chain::jacobian(model, &mut data, q);
    (data.tip_pose, data.j)
}

/// A joint vector of the spec: n finite values.
fn joints(ctx: &Ctx, v: &Spanned<Vec<f64>>, key: &str, n: usize) -> Result<Vec<f64>, BakeError> {
    let a = v.get_ref();
    if a.len() != n {
        return Err(ctx.err(
            &v.span(),
            key,
            format!("has {} values, the robot {n} joints; give one per joint", a.len()),
        ));
    }
    if let Some(i) = a.iter().position(|x| !x.is_finite()) {
        return Err(ctx.err(
            &v.span(),
            key,
            format!("value {} is {}; give finite numbers", i + 1, a[i]),
        ));
    }
    Ok(a.clone())
}

/// A 6-vector of the spec (pose or twist): 6 finite values.
fn six(ctx: &Ctx, v: &Spanned<Vec<f64>>, key: &str, what: &str) -> Result<[f64; 6], BakeError> {
    let a = v.get_ref();
    if a.len() != 6 {
        return Err(ctx.err(&v.span(), key, format!("has {} values; give 6 ({what})", a.len())));
    }
    if let Some(i) = a.iter().position(|x| !x.is_finite()) {
        return Err(ctx.err(
            &v.span(),
            key,
            format!("value {} is {}; give finite numbers", i + 1, a[i]),
        ));
    }
    Ok(std::array::from_fn(|i| a[i]))
}

/// Positions within the joint limits (a spec error: the problem would be infeasible).
fn within_position_limits(ctx: &Ctx, model: &Model, q: &[f64], v: &Val<()>) -> Result<(), BakeError> {
    for (i, (j, &x)) in model.joints.iter().zip(q).enumerate() {
        if !(j.q_min <= x && x <= j.q_max) {
            return Err(ctx.err(
                &v.span,
                &v.key,
                format!(
                    "joint {} ({}) at {x} is outside its limits [{}, {}]; move it inside",
                    i + 1,
                    j.name,
                    j.q_min,
                    j.q_max
                ),
            ));
        }
    }
    Ok(())
}

fn within_velocity_limits(ctx: &Ctx, model: &Model, qd: &[f64], v: &Val<()>) -> Result<(), BakeError> {
    for (i, (j, &x)) in model.joints.iter().zip(qd).enumerate() {
        if x.abs() > j.v_max {
            return Err(ctx.err(
                &v.span,
                &v.key,
                format!(
                    "joint {} ({}) velocity {x} exceeds its limit {}; lower it",
                    i + 1,
                    j.name,
                    j.v_max
                ),
            ));
        }
    }
    Ok(())
}

/// The boundary keys of one [[problem]] or [[grid]] with [defaults] filled in.
struct Ends {
    start_q: Option<Val<Vec<f64>>>,
    start_qd: Option<Val<Vec<f64>>>,
    end_q: Option<Val<Vec<f64>>>,
    end_qd: Option<Val<Vec<f64>>>,
    end_pose: Option<Val<Vec<f64>>>,
    end_twist: Option<Val<Vec<f64>>>,
    ik_seed: Option<Val<Vec<f64>>>,
}

fn spanned<T: Clone>(v: Val<T>) -> Spanned<T> {
    Spanned::new(v.span, v.value)
}

/// The centre end of a problem or grid: joint state, or pose target.
enum End {
    Joint(JointState),
    Pose(PoseTarget),
}

/// Validated boundary data of one table.
struct Boundary {
    start: JointState,
    end: End,
}

/// A joint vector and where it was given.
type Located = (Vec<f64>, Val<()>);

fn boundary(ctx: &Ctx, model: &Model, e: Ends, own: &str, at: &Range<usize>) -> Result<Boundary, BakeError> {
    let n = model.nq();
    let vec_of = |v: Option<Val<Vec<f64>>>| -> Result<Option<Located>, BakeError> {
        v.map(|v| {
            let key = v.key.clone();
            let span = v.span.clone();
            let q = joints(ctx, &spanned(v), &key, n)?;
            Ok((q, Val { value: (), key, span }))
        })
        .transpose()
    };
    let (start_q, sk) = required(ctx, vec_of(e.start_q)?, &format!("{own}.start_q"), at)?;
    within_position_limits(ctx, model, &start_q, &sk)?;
    let start_qd = match vec_of(e.start_qd)? {
        Some((qd, k)) => {
            within_velocity_limits(ctx, model, &qd, &k)?;
            qd
        }
        None => vec![0.0; n],
    };
    let start = JointState {
        q: start_q.clone(),
        qd: start_qd,
    };
    let conflict = |a: &Val<Vec<f64>>, other: &str| {
        ctx.err(
            &a.span,
            &a.key,
            format!(
                "the end is given twice (also by `{other}`); give either end_q/end_qd or end_pose/end_twist"
            ),
        )
    };
    let end = match (e.end_q, e.end_pose) {
        (Some(q), Some(p)) => return Err(conflict(&q, &p.key)),
        (None, None) => {
            return Err(ctx.err(
                at,
                &format!("{own}.end_q"),
                "missing; give end_q (joint space) or end_pose (tip pose) here or in [defaults]",
            ));
        }
        (Some(q), None) => {
            if let Some(t) = &e.end_twist {
                return Err(ctx.err(
                    &t.span,
                    &t.key,
                    "a tip twist needs the end as a tip pose; give end_qd with end_q",
                ));
            }
            let (end_q, k) = vec_of(Some(q))?.expect("given");
            within_position_limits(ctx, model, &end_q, &k)?;
            let end_qd = match vec_of(e.end_qd)? {
                Some((qd, k)) => {
                    within_velocity_limits(ctx, model, &qd, &k)?;
                    qd
                }
                None => vec![0.0; n],
            };
            return Ok(Boundary {
                start,
                end: End::Joint(JointState { q: end_q, qd: end_qd }),
            });
        }
        (None, Some(p)) => p,
    };
    if let Some(qd) = &e.end_qd {
        return Err(ctx.err(
            &qd.span,
            &qd.key,
            "a joint end velocity needs the end in joint space; give end_twist with end_pose",
        ));
    }
    let key = end.key.clone();
    let pose = six(ctx, &spanned(end), &key, "x, y, z, roll, pitch, yaw")?;
    let twist = match e.end_twist {
        Some(t) => {
            let k = t.key.clone();
            six(ctx, &spanned(t), &k, "vx, vy, vz, wx, wy, wz")?
        }
        None => [0.0; 6],
    };
    let seed = match vec_of(e.ik_seed)? {
        Some((s, _)) => s,
        None => start_q,
    };
    Ok(Boundary {
        start,
        end: End::Pose(PoseTarget {
            position: [pose[0], pose[1], pose[2]],
            rotation: robot::chain::pose_from_xyz_rpy(
                [pose[0], pose[1], pose[2]],
                [pose[3], pose[4], pose[5]],
            )
            .rotation,
            twist,
            seed,
            qd_near: None,
        }),
    })
}

/// The end state of a pose target by the chain's IK: the configuration (within the position
/// limits), then the joint velocity for the twist, checked against the velocity limits.
/// `Err` is the reason of a failed entry.
pub fn resolve_end(chain: &Chain, target: &PoseTarget) -> Result<JointState, String> {
    let model = &chain.model;
    let p = target.position;
    let what = format!("end pose at ({:.4}, {:.4}, {:.4})", p[0], p[1], p[2]);
    let q =
        crate::joint::ik::solve_pose(chain, target).map_err(|e| format!("IK failed for the {what}: {e}"))?;
    let qd = crate::joint::ik::solve_twist(chain, &q, target)
        .map_err(|e| format!("no end joint velocity for the {what}: {e}"))?;
    if let Some((i, j)) = model
        .joints
        .iter()
        .enumerate()
        .find(|(i, j)| qd[*i].abs() > j.v_max)
    {
        return Err(format!(
            "the {what}'s twist needs joint {} ({}) at {:.4} rad/s, past its limit {}",
            i + 1,
            j.name,
            qd[i],
            j.v_max
        ));
    }
    Ok(JointState { q, qd })
}

/// Reads the robot key of a spec: is it a chain file? (What `crate::AnySpec` dispatches on;
/// `None` when the spec does not parse far enough to tell, and the task-space reader reports it.)
pub fn names_chain(text: &str, path: &Path) -> bool {
    text.parse::<toml::Table>()
        .ok()
        .and_then(|t| t.get("robot").and_then(|r| r.as_str()).map(str::to_string))
        .is_some_and(|r| robot::chain::is_chain_file(&path.parent().unwrap_or(Path::new("")).join(r)))
}

impl JointSpec {
    /// Reads and validates a joint-space spec file.
    pub fn from_file(path: &Path) -> Result<JointSpec, BakeError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            BakeError::Spec(format!(
                "{}: cannot read the spec ({e}); check the path",
                path.display()
            ))
        })?;
        Self::from_toml(&text, path)
    }

    /// Parses and validates joint-space spec TOML read from `path` (the robot path is
    /// relative to its folder).
    pub fn from_toml(text: &str, path: &Path) -> Result<JointSpec, BakeError> {
        let ctx = Ctx {
            file: path.display().to_string(),
            text,
        };
        let raw: RawSpec = toml::from_str(text).map_err(|e| ctx.parse_error(&e))?;
        let robot_path = path.parent().unwrap_or(Path::new("")).join(raw.robot.get_ref());
        // read once: the model and the texts the library carries come from the same bytes
        let (robot_file, chain) = library::RobotFile::read_chain(&robot_path)
            .map_err(|e| ctx.err(&raw.robot.span(), "robot", e.to_string().replace('\n', " ")))?;
        let fingerprint = chain.fingerprint();
        let solver = solver_config(&ctx, &raw.solver.max_iter)?;
        let d = &raw.defaults;
        if let Some(tf) = &d.tf {
            check_tf(&ctx, *tf.get_ref(), "defaults.tf", &tf.span())?;
        }
        let ends = |own: &str, p: [&Vector; 7]| {
            let k = |f: &str| format!("{own}.{f}");
            let dv = [
                &d.start_q,
                &d.start_qd,
                &d.end_q,
                &d.end_qd,
                &d.end_pose,
                &d.end_twist,
                &d.ik_seed,
            ];
            let names = [
                "start_q",
                "start_qd",
                "end_q",
                "end_qd",
                "end_pose",
                "end_twist",
                "ik_seed",
            ];
            let mut v: Vec<Option<Val<Vec<f64>>>> = (0..7)
                .map(|i| pick(p[i], &k(names[i]), dv[i], &format!("defaults.{}", names[i])))
                .collect();
            // An end given in the table replaces the [defaults] end of the other kind.
            let own_joint = p[2].is_some() || p[3].is_some();
            let own_pose = p[4].is_some() || p[5].is_some();
            if own_joint && !own_pose {
                v[4] = None;
                v[5] = None;
            }
            if own_pose && !own_joint {
                v[2] = None;
                v[3] = None;
            }
            let mut it = v.into_iter();
            let mut next = || it.next().expect("7 values");
            Ends {
                start_q: next(),
                start_qd: next(),
                end_q: next(),
                end_qd: next(),
                end_pose: next(),
                end_twist: next(),
                ik_seed: next(),
            }
        };

        let model = &chain.model;
        let mut entries: Vec<JointSpecEntry> = Vec::new();
        let mut push = |ctx: &Ctx,
                        name: String,
                        problem: JointProblem,
                        target: Option<PoseTarget>,
                        unresolved: Option<String>,
                        span: &Range<usize>,
                        key: &str| {
            if let Some(other) = entries.iter().find(|e| e.name == name) {
                return Err(ctx.err(
                    span,
                    key,
                    format!(
                        "entry name {name:?} is already used on line {}; names must be unique",
                        other.line
                    ),
                ));
            }
            let hash = joint_problem_hash(&problem, target.as_ref(), &fingerprint, &solver);
            entries.push(JointSpecEntry {
                name,
                problem,
                target,
                unresolved,
                hash,
                line: ctx.line(span),
            });
            Ok(())
        };
        // The end state of a target, or the seed at rest with the reason it failed.
        let end_state = |t: &PoseTarget| match resolve_end(&chain, t) {
            Ok(s) => (s, None),
            Err(reason) => (JointState::at_rest(t.seed.clone()), Some(reason)),
        };

        for (i, p) in raw.problem.iter().enumerate() {
            let own = format!("problem[{i}]");
            let k = |f: &str| format!("{own}.{f}");
            let name = check_name(&ctx, &p.name, &k("name"))?;
            let at = p.name.span();
            let b = boundary(
                &ctx,
                model,
                ends(
                    &own,
                    [
                        &p.start_q,
                        &p.start_qd,
                        &p.end_q,
                        &p.end_qd,
                        &p.end_pose,
                        &p.end_twist,
                        &p.ik_seed,
                    ],
                ),
                &own,
                &at,
            )?;
            let tf = required(&ctx, pick(&p.tf, &k("tf"), &d.tf, "defaults.tf"), &k("tf"), &at)?;
            let tf = check_tf(&ctx, tf.value, &tf.key, &tf.span)?;
            let cost = pick(&p.cost, "", &d.cost, "").map_or(CostKind::EffortAboveGravity, |c| c.value);
            let intervals = check_intervals(
                &ctx,
                pick(&p.intervals, &k("intervals"), &d.intervals, "defaults.intervals"),
            )?;
            let (end, target, unresolved) = match b.end {
                End::Joint(s) => (s, None, None),
                End::Pose(t) => {
                    let (s, why) = end_state(&t);
                    (s, Some(t), why)
                }
            };
            let problem = JointProblem {
                start: b.start,
                end,
                tf,
                cost,
                intervals,
            };
            push(&ctx, name, problem, target, unresolved, &at, &k("name"))?;
        }

        for (i, g) in raw.grid.iter().enumerate() {
            let own = format!("grid[{i}]");
            let k = |f: &str| format!("{own}.{f}");
            let gname = check_name(&ctx, &g.name, &k("name"))?;
            let at = g.name.span();
            let b = boundary(
                &ctx,
                model,
                ends(
                    &own,
                    [
                        &g.start_q,
                        &g.start_qd,
                        &g.end_q,
                        &g.end_qd,
                        &g.end_pose,
                        &g.end_twist,
                        &g.ik_seed,
                    ],
                ),
                &own,
                &at,
            )?;
            let tfs: Vec<(f64, Range<usize>)> = match (&g.tf, &d.tf) {
                (Some(l), _) => {
                    if l.get_ref().is_empty() {
                        return Err(ctx.err(
                            &l.span(),
                            &k("tf"),
                            "the list is empty; give at least one value",
                        ));
                    }
                    l.get_ref().iter().map(|v| (*v, l.span())).collect()
                }
                (None, Some(v)) => vec![(*v.get_ref(), v.span())],
                (None, None) => return Err(ctx.err(&at, &k("tf"), "missing; set it here or in [defaults]")),
            };
            for (tf, span) in &tfs {
                check_tf(&ctx, *tf, &k("tf"), span)?;
            }
            let costs: Vec<CostKind> = match (&g.cost, &d.cost) {
                (Some(l), _) if l.get_ref().is_empty() => {
                    return Err(ctx.err(
                        &l.span(),
                        &k("cost"),
                        "the list is empty; give at least one value",
                    ));
                }
                (Some(l), _) => l.get_ref().to_vec(),
                (None, Some(c)) => vec![*c.get_ref()],
                (None, None) => vec![CostKind::EffortAboveGravity],
            };
            let intervals = check_intervals(
                &ctx,
                pick(&g.intervals, &k("intervals"), &d.intervals, "defaults.intervals"),
            )?;
            let (dxs, show_dx) = list(&ctx, &g.end_dx, &k("end_dx"), 0.0)?;
            let (dys, show_dy) = list(&ctx, &g.end_dy, &k("end_dy"), 0.0)?;
            let (dzs, show_dz) = list(&ctx, &g.end_dz, &k("end_dz"), 0.0)?;
            let (scales, show_vs) = list(&ctx, &g.end_velocity_scale, &k("end_velocity_scale"), 1.0)?;
            if let Some(s) = &g.end_velocity_scale
                && let Some(x) = s.get_ref().iter().find(|x| **x < 0.0)
            {
                return Err(ctx.err(
                    &s.span(),
                    &k("end_velocity_scale"),
                    format!("{x} is negative; give factors >= 0"),
                ));
            }
            // The centre as a pose target: a joint-space centre through FK and J.
            let centre = match &b.end {
                End::Pose(t) => t.clone(),
                End::Joint(s) => {
                    let (pose, j) = tip(model, &s.q);
                    let twist: [f64; 6] =
                        std::array::from_fn(|r| j.iter().zip(&s.qd).map(|(col, v)| col[r] * v).sum());
                    PoseTarget {
                        position: pose.translation,
                        rotation: pose.rotation,
                        twist,
                        seed: s.q.clone(),
                        qd_near: Some(s.qd.clone()),
                    }
                }
            };
            for &(tf, _) in &tfs {
                for &cost in &costs {
                    for &dx in &dxs {
                        for &dy in &dys {
                            for &dz in &dzs {
                                for &vs in &scales {
                                    let mut name = format!("{gname}/tf={tf}/{}", cost.name());
                                    if show_dx {
                                        name += &format!("/dx={dx:+}");
                                    }
                                    if show_dy {
                                        name += &format!("/dy={dy:+}");
                                    }
                                    if show_dz {
                                        name += &format!("/dz={dz:+}");
                                    }
                                    if show_vs {
                                        name += &format!("/vs={vs}");
                                    }
                                    let offset = dx != 0.0 || dy != 0.0 || dz != 0.0;
                                    let (end, target, unresolved) = match (&b.end, offset) {
                                        // No offset from a joint-space centre: its end, scaled.
                                        (End::Joint(s), false) => (
                                            JointState {
                                                q: s.q.clone(),
                                                qd: s.qd.iter().map(|v| v * vs).collect(),
                                            },
                                            None,
                                            None,
                                        ),
                                        _ => {
                                            let c = &centre;
                                            let t = PoseTarget {
                                                position: [
                                                    c.position[0] + dx,
                                                    c.position[1] + dy,
                                                    c.position[2] + dz,
                                                ],
                                                rotation: c.rotation,
                                                twist: c.twist.map(|v| v * vs),
                                                seed: c.seed.clone(),
                                                qd_near: c
                                                    .qd_near
                                                    .as_ref()
                                                    .map(|qd| qd.iter().map(|v| v * vs).collect()),
                                            };
                                            let (s, why) = end_state(&t);
                                            (s, Some(t), why)
                                        }
                                    };
                                    let problem = JointProblem {
                                        start: b.start.clone(),
                                        end,
                                        tf,
                                        cost,
                                        intervals,
                                    };
                                    push(&ctx, name, problem, target, unresolved, &at, &k("name"))?;
                                }
                            }
                        }
                    }
                }
            }
        }
        if entries.is_empty() {
            return Err(BakeError::Spec(format!(
                "{}: the spec defines no entry; add a [[problem]] or a [[grid]] table",
                ctx.file
            )));
        }
        Ok(JointSpec {
            path: path.to_path_buf(),
            robot_path,
            chain,
            robot_file,
            fingerprint,
            solver,
            entries,
        })
    }

    /// Replaces the solver settings (command-line overrides) and recomputes every hash.
    pub fn set_solver(&mut self, solver: SolverConfig) {
        for e in &mut self.entries {
            e.hash = joint_problem_hash(&e.problem, e.target.as_ref(), &self.fingerprint, &solver);
        }
        self.solver = solver;
    }

    /// The entry with `name`, if the spec has it.
    pub fn entry(&self, name: &str) -> Option<&JointSpecEntry> {
        self.entries.iter().find(|e| e.name == name)
    }
}
