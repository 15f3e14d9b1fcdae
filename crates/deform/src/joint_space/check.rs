//! The feasibility check of §V in joint space, for any serial chain: per interval of the
//! superimposed grid, boxes of q_d, qdot_d, qddot_d, the joint limits proven on them, the
//! tracking error by the L1 bound, and a sound enclosure of the commanded torque. See the
//! [module docs](super) for why each bound is sound.

use super::lte::{JointDeformed, JointGoal, joint_retarget};
use super::minv::{MinvWork, armature_bound, row_sums};
use super::mvf::{Dual2, DualN, MvfWork};
use super::stored::JointStored;
use crate::check::{IN_FACT_GUARD, PointOver, REFINE_DEPTH, Refinement};
use crate::error::DeformError;
use crate::grid::{GridInterval, MERGE_TOLERANCE};
use crate::poly::{Ball, Coef, CubicB, diff};
use crate::tracking::impulse_l1;
use robot::Interval;
use robot::chain::{self, Data, Model};
use serde::Serialize;
use std::sync::Mutex;

/// The default [`JointSettings::refine_budget`] (interval evaluations of the torque).
pub const JOINT_REFINE_BUDGET: u32 = 256;

/// Bisection depth (in time) to which a position or velocity limit is proven on one grid
/// interval before the proof is given up (2^-12 of the interval).
pub const LIMIT_DEPTH: u32 = 12;

/// The plain inverse-inertia bound of a box is kept when within this factor of the value at
/// the box's centre (else the centred enclosure is computed too).
const PLAIN_SLACK: f64 = 1.25;

/// The fixed point's first guess of |e|: the bound from the point values of |M^-1| times this.
const FIRST_GUESS: f64 = 1.05;

/// Largest number of iterations of the tracking bound's fixed point.
const FIXED_POINT_ITERATIONS: usize = 16;

/// Each guess of the fixed point is the last bound times this (the accepted bound must be
/// strictly below the guess it was computed on).
const FIXED_POINT_STEP: f64 = 1.1;

/// Bisection depth (in time) of one grid interval when the inverse-inertia bound fails on
/// its box (||E||_inf >= 1); beyond it the armature's global bound serves.
const MINV_DEPTH: u32 = 2;

/// Derivative directions of the centred inertia enclosure: one per joint up to this many
/// joints (longer chains take one direction for all, sound and looser).
const INERTIA_DIRECTIONS: usize = 8;

/// Settings of a joint-space check (builder). Defaults: K = 16 segments, d_bar = 0 N m
/// (no disturbance: the robots' disturbance scenarios are data, docs/method.md §6), the
/// robot file's gains, refinement budget [`JOINT_REFINE_BUDGET`], the mean-value form on.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointSettings {
    /// Number of deformation segments K.
    pub segments: usize,
    /// Disturbance bound d_bar (N m or N, every joint).
    pub d_bar: f64,
    /// Tracking gains (kp, kv) per joint; `None` takes the robot file's.
    pub gains: Option<(Vec<f64>, Vec<f64>)>,
    /// Interval evaluations the verdict-driven refinement may spend on one check.
    pub refine_budget: u32,
    /// Bisection depth of the position and velocity limit proofs.
    pub limit_depth: u32,
    /// Intersect a torque enclosure with its mean-value form (the private `mvf` module) where the
    /// plain enclosure reaches `mean_value_band` x tau_max on some joint.
    pub mean_value: bool,
    /// Fraction of a joint's limit from which the mean-value form is applied (0: always;
    /// it costs about six plain evaluations, and far from every limit the plain enclosure
    /// decides alone).
    pub mean_value_band: f64,
}

/// The default [`JointSettings::mean_value_band`].
pub const MEAN_VALUE_BAND: f64 = 0.5;

impl Default for JointSettings {
    fn default() -> Self {
        Self {
            segments: 16,
            d_bar: 0.0,
            gains: None,
            refine_budget: JOINT_REFINE_BUDGET,
            limit_depth: LIMIT_DEPTH,
            mean_value: true,
            mean_value_band: MEAN_VALUE_BAND,
        }
    }
}

impl JointSettings {
    /// Sets K.
    pub fn segments(mut self, k: usize) -> Self {
        self.segments = k;
        self
    }
    /// Sets d_bar.
    pub fn d_bar(mut self, d: f64) -> Self {
        self.d_bar = d;
        self
    }
    /// Overrides the tracking gains.
    pub fn gains(mut self, kp: Vec<f64>, kv: Vec<f64>) -> Self {
        self.gains = Some((kp, kv));
        self
    }
    /// Sets the refinement budget.
    pub fn refine_budget(mut self, evaluations: u32) -> Self {
        self.refine_budget = evaluations;
        self
    }
    /// Sets the limit proofs' bisection depth.
    pub fn limit_depth(mut self, depth: u32) -> Self {
        self.limit_depth = depth;
        self
    }
    /// Turns the mean-value form on or off.
    pub fn mean_value(mut self, on: bool) -> Self {
        self.mean_value = on;
        self
    }
    /// Sets the fraction of a limit from which the mean-value form is applied.
    pub fn mean_value_band(mut self, band: f64) -> Self {
        self.mean_value_band = band;
        self
    }
}

/// Which kinematic limit a verdict refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LimitKind {
    /// q_min <= q <= q_max.
    Position,
    /// |qdot| <= v_max.
    Velocity,
}

/// Why a deformed joint-space motion is or is not accepted. Serialised as an object with its
/// `kind` (`feasible`, `torque_limit`, `joint_limit`, `tracking_unbounded`) beside its details
/// (a joint limit's position or velocity as `limit`), the planar3 verdict's shape and names.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum JointVerdict {
    /// Every torque bound is within its limit, and the desired positions and velocities are
    /// proven within theirs on every interval.
    #[default]
    Feasible,
    /// A torque bound exceeds its limit (the binding interval and joint). Infeasible in fact
    /// when [`JointReport::infeasible_in_fact`], else undecided within the budget.
    TorqueLimit {
        /// Grid interval.
        interval: usize,
        /// Joint (0-based).
        joint: usize,
    },
    /// A position or velocity could not be proven within its limit on an interval: the
    /// desired one, or the measured one (the desired box widened by the tracking bound, what
    /// the robot actually reaches under the disturbance); `certain` when a sampled point of
    /// the desired motion is outside it.
    JointLimit {
        /// Grid interval.
        interval: usize,
        /// Joint (0-based).
        joint: usize,
        /// Position or velocity.
        #[serde(rename = "limit")]
        kind: LimitKind,
        /// A sampled point violates the limit.
        certain: bool,
    },
    /// The tracking bound's fixed point did not close (d_bar too large for the inverse
    /// inertia bound to hold on the inflated boxes): no torque bound is available.
    TrackingUnbounded,
}

/// Everything known about one interval of the superimposed grid; every per-joint vector has
/// n entries.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct JointIntervalReport {
    /// Start time (s).
    pub t0: f64,
    /// End time (s).
    pub t1: f64,
    /// Stored interval j it lies in.
    pub piece: usize,
    /// Deformation segment k it lies in.
    pub segment: usize,
    /// Enclosure of q_d over the interval: lower ends.
    pub q_lo: Vec<f64>,
    /// Upper ends.
    pub q_hi: Vec<f64>,
    /// Bound on |qdot_d| over the interval.
    pub qd_abs: Vec<f64>,
    /// Bound on |qddot_d| over the interval.
    pub qdd_abs: Vec<f64>,
    /// Sound enclosure of the commanded torque over the interval under every disturbance
    /// within d_bar: lower ends (N m).
    pub torque_lo: Vec<f64>,
    /// Upper ends (N m).
    pub torque_hi: Vec<f64>,
    /// The paper's scalar (34) on this interval with the constants of (35) bounded over the
    /// interval's boxes (the `joint_space` module docs); `None` when they cannot be bounded.
    pub torque_paper: Option<f64>,
    /// Interval evaluations of the torque spent on this interval.
    pub evaluations: u32,
}

/// The tracking-error bounds of a check (per joint, the whole motion).
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct JointTracking {
    /// W_i = d_bar sup rowsum_i |M^-1| over the boxes inflated by `inflation`.
    pub w: Vec<f64>,
    /// |e_i| <= e_max_i.
    pub e_max: Vec<f64>,
    /// |edot_i| <= edot_max_i.
    pub edot_max: Vec<f64>,
    /// |u_i| = |kv_i edot_i + kp_i e_i| <= u_max_i.
    pub u_max: Vec<f64>,
    /// The accepted guess of the fixed point (e_max < inflation).
    pub inflation: Vec<f64>,
    /// Fixed-point iterations.
    pub iterations: u32,
}

/// The (interval, joint) with the smallest relative torque margin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct JointBinding {
    /// Grid interval.
    pub interval: usize,
    /// Joint (0-based).
    pub joint: usize,
    /// Interval start (s).
    pub t0: f64,
    /// Interval end (s).
    pub t1: f64,
    /// The bound max |torque| there (N m).
    pub bound: f64,
    /// The limit (N m).
    pub tau_max: f64,
    /// tau_max - bound.
    pub margin: f64,
    /// (tau_max - bound) / tau_max.
    pub relative_margin: f64,
}

/// The answer to one joint-space query.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct JointReport {
    /// The verdict.
    pub verdict: JointVerdict,
    /// `verdict == Feasible`.
    pub feasible: bool,
    /// The joints' names, base first.
    pub joint_names: Vec<String>,
    /// Torque limits per joint.
    pub tau_max: Vec<f64>,
    /// Motion time t_h (s).
    pub motion_time: f64,
    /// K.
    pub segments: usize,
    /// d_bar (N m).
    pub d_bar: f64,
    /// Tracking-error bounds.
    pub tracking: JointTracking,
    /// Per joint, the interval whose torque bound binds (smallest relative margin) and that
    /// margin; `None` without a torque bound.
    pub binding_per_joint: Vec<Option<JointBinding>>,
    /// The binding (interval, joint) over all joints.
    pub binding: Option<JointBinding>,
    /// Smallest relative torque margin min (tau_max - bound) / tau_max (minus infinity when
    /// no torque bound is available or a kinematic limit failed).
    pub margin: f64,
    /// The verdict-driven refinement.
    pub refinement: Refinement,
    /// Interval evaluations of the torque.
    pub evaluations: u32,
    /// The intervals of the superimposed grid.
    pub intervals: Vec<JointIntervalReport>,
}

impl JointReport {
    /// A torque bound failed without a point of the undisturbed motion above a limit: the
    /// enclosure, not the motion, decided (a larger budget may prove it).
    pub fn undecided(&self) -> bool {
        (matches!(self.verdict, JointVerdict::TorqueLimit { .. }) && self.refinement.in_fact.is_none())
            || matches!(self.verdict, JointVerdict::TrackingUnbounded)
            || matches!(self.verdict, JointVerdict::JointLimit { certain: false, .. })
    }

    /// A point of the undisturbed motion violates a limit: no bound can make it feasible.
    pub fn infeasible_in_fact(&self) -> bool {
        match self.verdict {
            JointVerdict::TorqueLimit { .. } => self.refinement.in_fact.is_some(),
            JointVerdict::JointLimit { certain, .. } => certain,
            _ => false,
        }
    }
}

/// One grid interval as the check keeps it: times and the deformed cubic of every joint in
/// Taylor form about t0.
#[derive(Debug, Clone, Copy)]
struct Cell {
    g: GridInterval,
}

/// A time sub-interval of a grid interval and its bisection depth.
#[derive(Debug, Clone, Copy)]
struct Leaf {
    a: f64,
    b: f64,
    depth: u32,
}

/// The per-check buffers (allocated once per checker, grown on demand).
#[derive(Debug)]
struct Workspace {
    n: usize,
    cells: Vec<Cell>,
    /// Cubics per cell, cell-major (n per cell).
    cubics: Vec<CubicB>,
    di: Data<Interval>,
    df: Data<f64>,
    dd: Data<DualN<INERTIA_DIRECTIONS>>,
    qdual: Vec<DualN<INERTIA_DIRECTIONS>>,
    d1: Data<Dual2>,
    qdual1: Vec<Dual2>,
    qc: Vec<Interval>,
    minv: MinvWork,
    mvf: MvfWork,
    stack: Vec<Leaf>,
    q: Vec<Interval>,
    qd: Vec<Interval>,
    qdd: Vec<Interval>,
    jerk: Vec<Interval>,
    tau: Vec<Interval>,
    acc: Vec<Interval>,
    qi: Vec<Interval>,
    qdi: Vec<Interval>,
    rows: Vec<f64>,
    w_centre: Vec<f64>,
    w: Vec<f64>,
    g: Vec<f64>,
    fq: Vec<f64>,
    fqd: Vec<f64>,
    fqdd: Vec<f64>,
    delta: Vec<crate::poly::Cubic>,
    start: collocation::JointState,
    end: collocation::JointState,
}

impl Workspace {
    fn new(model: &Model) -> Self {
        let n = model.nq();
        let zi = vec![Interval::point(0.0); n];
        Self {
            n,
            cells: Vec::new(),
            cubics: Vec::new(),
            di: Data::new(model),
            df: Data::new(model),
            dd: Data::new(model),
            qdual: vec![robot::Scalar::cst(0.0); n],
            d1: Data::new(model),
            qdual1: vec![robot::Scalar::cst(0.0); n],
            qc: vec![Interval::point(0.0); n],
            minv: MinvWork::new(n),
            mvf: MvfWork::new(model),
            stack: Vec::new(),
            q: zi.clone(),
            qd: zi.clone(),
            qdd: zi.clone(),
            jerk: zi.clone(),
            tau: zi.clone(),
            acc: zi.clone(),
            qi: zi.clone(),
            qdi: zi,
            rows: vec![0.0; n],
            w_centre: vec![0.0; n],
            w: vec![0.0; n],
            g: vec![0.0; n],
            fq: vec![0.0; n],
            fqd: vec![0.0; n],
            fqdd: vec![0.0; n],
            delta: Vec::with_capacity(n),
            start: collocation::JointState::at_rest(vec![0.0; n]),
            end: collocation::JointState::at_rest(vec![0.0; n]),
        }
    }
}

/// A state with no joints (a placeholder that does not allocate).
fn empty_state() -> collocation::JointState {
    collocation::JointState {
        q: Vec::new(),
        qd: Vec::new(),
    }
}

/// The symmetric interval [-a, a].
#[inline]
fn sym(a: f64) -> Interval {
    Interval::new(-a, a)
}

/// a b rounded up for a, b >= 0; exactly 0 when either is 0.
#[inline]
fn mul_up(a: f64, b: f64) -> f64 {
    if a == 0.0 || b == 0.0 {
        0.0
    } else {
        (Interval::point(a) * b).hi()
    }
}

/// The tracking-error boxes a torque enclosure takes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Errors<'e> {
    pub(crate) e: &'e [f64],
    pub(crate) edot: &'e [f64],
    pub(crate) u: &'e [f64],
}

/// The joint-space checker: a chain, its limits and gains, the settings, and the workspace
/// buffers (behind a mutex; a concurrent check that finds it busy uses fresh buffers).
#[derive(Debug)]
pub struct JointChecker {
    model: Model,
    joint_names: Vec<String>,
    tau_max: Vec<f64>,
    q_min: Vec<f64>,
    q_max: Vec<f64>,
    v_max: Vec<f64>,
    /// L1 gains |w|_inf -> |e|_inf, |edot|_inf, |u|_inf per joint ([`impulse_l1`]).
    gain_e: Vec<f64>,
    gain_edot: Vec<f64>,
    gain_u: Vec<f64>,
    kp: Vec<f64>,
    kv: Vec<f64>,
    /// The armature's global bound on the row sums of |M^-1| (`minv::armature_bound`).
    minv_global: Option<Vec<f64>>,
    settings: JointSettings,
    ws: Mutex<Workspace>,
}

impl Clone for JointChecker {
    fn clone(&self) -> Self {
        Self {
            model: self.model.clone(),
            joint_names: self.joint_names.clone(),
            tau_max: self.tau_max.clone(),
            q_min: self.q_min.clone(),
            q_max: self.q_max.clone(),
            v_max: self.v_max.clone(),
            gain_e: self.gain_e.clone(),
            gain_edot: self.gain_edot.clone(),
            gain_u: self.gain_u.clone(),
            kp: self.kp.clone(),
            kv: self.kv.clone(),
            minv_global: self.minv_global.clone(),
            settings: self.settings.clone(),
            ws: Mutex::new(Workspace::new(&self.model)),
        }
    }
}

impl JointChecker {
    /// A checker for `chain` with `settings`. Errors: K = 0, d_bar negative or not finite,
    /// gains of the wrong length or not positive and finite.
    pub fn new(chain: &robot::Chain, settings: JointSettings) -> Result<Self, DeformError> {
        let n = chain.dof();
        let bad = |name, value, problem| Err(DeformError::BadSetting { name, value, problem });
        if settings.segments == 0 {
            return bad("segments", 0.0, "must be at least 1");
        }
        if !(settings.d_bar.is_finite() && settings.d_bar >= 0.0) {
            return bad("d_bar", settings.d_bar, "must be a finite number >= 0");
        }
        if !(settings.mean_value_band >= 0.0 && settings.mean_value_band.is_finite()) {
            return bad(
                "mean_value_band",
                settings.mean_value_band,
                "must be a finite number >= 0",
            );
        }
        let (kp, kv) = match &settings.gains {
            Some((kp, kv)) => (kp.clone(), kv.clone()),
            None => (chain.gains.kp.clone(), chain.gains.kv.clone()),
        };
        if kp.len() != n || kv.len() != n {
            return bad(
                "gains",
                kp.len().max(kv.len()) as f64,
                "need one kp and one kv per joint",
            );
        }
        if let Some(&v) = kp.iter().chain(&kv).find(|v| !(v.is_finite() && **v > 0.0)) {
            return bad("gains", v, "every kp and kv must be a finite number > 0");
        }
        let joints = &chain.model.joints;
        Ok(Self {
            model: chain.model.clone(),
            joint_names: chain.joint_names(),
            tau_max: joints.iter().map(|j| j.tau_max).collect(),
            q_min: joints.iter().map(|j| j.q_min).collect(),
            q_max: joints.iter().map(|j| j.q_max).collect(),
            v_max: joints.iter().map(|j| j.v_max).collect(),
            gain_e: (0..n).map(|i| impulse_l1(0.0, 1.0, kv[i], kp[i])).collect(),
            gain_edot: (0..n).map(|i| impulse_l1(1.0, 0.0, kv[i], kp[i])).collect(),
            gain_u: (0..n).map(|i| impulse_l1(kv[i], kp[i], kv[i], kp[i])).collect(),
            kp,
            kv,
            minv_global: armature_bound(&joints.iter().map(|j| j.armature).collect::<Vec<_>>()),
            settings,
            ws: Mutex::new(Workspace::new(&chain.model)),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &JointSettings {
        &self.settings
    }

    /// The tracking gains in use (kp, kv).
    pub fn gains(&self) -> (&[f64], &[f64]) {
        (&self.kp, &self.kv)
    }

    /// The chain's constants.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Retargets `stored` to `goal` and checks the deformed motion.
    pub fn check(&self, stored: &JointStored, goal: &JointGoal) -> Result<JointReport, DeformError> {
        let mut report = JointReport::default();
        self.check_into(stored, goal, &mut report)?;
        Ok(report)
    }

    /// [`JointChecker::check`] into a report whose buffers are reused: no allocation once
    /// they and the checker's workspace have grown.
    pub fn check_into(
        &self,
        stored: &JointStored,
        goal: &JointGoal,
        report: &mut JointReport,
    ) -> Result<(), DeformError> {
        self.same_dof(stored)?;
        let mut guard = self.ws.try_lock();
        let mut fresh;
        let ws: &mut Workspace = match guard.as_deref_mut() {
            Ok(ws) => ws,
            Err(_) => {
                fresh = Workspace::new(&self.model);
                &mut fresh
            }
        };
        // the deformation lives in the workspace's buffers for the time of the check
        let mut d = JointDeformed {
            stored,
            t_h: stored.tf(),
            r: 1.0,
            node_scale: 1.0,
            delta: std::mem::take(&mut ws.delta),
            start: std::mem::replace(&mut ws.start, empty_state()),
            end: std::mem::replace(&mut ws.end, empty_state()),
        };
        let result = d.retarget(goal);
        if result.is_ok() {
            self.run(&d, ws, report);
        }
        ws.delta = d.delta;
        ws.start = d.start;
        ws.end = d.end;
        result
    }

    /// Checks an already deformed motion.
    pub fn check_deformed(&self, d: &JointDeformed<'_>) -> Result<JointReport, DeformError> {
        self.same_dof(d.stored)?;
        let mut report = JointReport::default();
        let mut ws = Workspace::new(&self.model);
        self.run(d, &mut ws, &mut report);
        Ok(report)
    }

    fn same_dof(&self, stored: &JointStored) -> Result<(), DeformError> {
        if stored.dof != self.model.nq() {
            return Err(DeformError::BadTrajectory(format!(
                "the stored trajectory has {} joints, the checker's robot {}",
                stored.dof,
                self.model.nq()
            )));
        }
        Ok(())
    }

    /// Retargets `stored` to `goal` (the same as [`joint_retarget`]).
    pub fn retarget<'a>(
        &self,
        stored: &'a JointStored,
        goal: &JointGoal,
    ) -> Result<JointDeformed<'a>, DeformError> {
        self.same_dof(stored)?;
        joint_retarget(stored, goal)
    }

    /// The whole check of `d` into `report`.
    fn run(&self, d: &JointDeformed<'_>, ws: &mut Workspace, report: &mut JointReport) {
        let n = ws.n;
        self.build_grid(d, ws);
        report.joint_names.clone_from(&self.joint_names);
        report.tau_max.clone_from(&self.tau_max);
        report.motion_time = d.t_h;
        report.segments = self.settings.segments;
        report.d_bar = self.settings.d_bar;
        report.evaluations = 0;
        report.refinement = Refinement {
            budget: self.settings.refine_budget,
            ..Refinement::default()
        };
        report.binding = None;
        report.binding_per_joint.clear();
        report.binding_per_joint.resize(n, None);
        report.margin = f64::NEG_INFINITY;
        let cells = ws.cells.len();
        report.intervals.truncate(cells);
        while report.intervals.len() < cells {
            report.intervals.push(JointIntervalReport::default());
        }
        // 1. boxes and the kinematic limits
        let mut limit_failure: Option<JointVerdict> = None;
        for c in 0..cells {
            let g = ws.cells[c].g;
            let ir = &mut report.intervals[c];
            ir.t0 = g.t0;
            ir.t1 = g.t1;
            ir.piece = g.piece;
            ir.segment = g.segment;
            ir.evaluations = 0;
            ir.torque_paper = None;
            self.boxes(ws, c, g.t0, g.t1);
            for v in [&mut ir.q_lo, &mut ir.q_hi, &mut ir.qd_abs, &mut ir.qdd_abs] {
                v.clear();
            }
            for i in 0..n {
                ir.q_lo.push(ws.q[i].lo());
                ir.q_hi.push(ws.q[i].hi());
                ir.qd_abs.push(ws.qd[i].mag());
                ir.qdd_abs.push(ws.qdd[i].mag());
            }
            if limit_failure.is_none() {
                limit_failure = self.prove_limits(d, ws, c, None);
            }
        }
        // 2. the tracking bound
        let tracked = self.tracking(ws, &mut report.tracking);
        // 3. the torque
        let mut verdict = limit_failure;
        if tracked {
            let (e, ed, u) = (
                std::mem::take(&mut report.tracking.e_max),
                std::mem::take(&mut report.tracking.edot_max),
                std::mem::take(&mut report.tracking.u_max),
            );
            // The robot's own state is the desired one within the tracking bound: its
            // positions and velocities must stay within the limits too.
            if verdict.is_none() {
                for c in 0..cells {
                    verdict = self.prove_limits(d, ws, c, Some((&e, &ed)));
                    if verdict.is_some() {
                        break;
                    }
                }
            }
            let errs = Errors {
                e: &e,
                edot: &ed,
                u: &u,
            };
            let mut refine = report.refinement;
            for c in 0..cells {
                let ir = &mut report.intervals[c];
                self.torque_cell(d, ws, c, &errs, &mut refine, ir);
                report.evaluations += ir.evaluations;
            }
            report.refinement = refine;
            report.tracking.e_max = e;
            report.tracking.edot_max = ed;
            report.tracking.u_max = u;
            self.bindings(report);
            if verdict.is_none()
                && let Some(b) = &report.binding
                && !(b.relative_margin >= 0.0)
            {
                verdict = Some(JointVerdict::TorqueLimit {
                    interval: b.interval,
                    joint: b.joint,
                });
            }
        } else {
            // No tracking bound: say so in the numbers too (null in JSON), not a last iterate.
            let tr = &mut report.tracking;
            for v in [&mut tr.e_max, &mut tr.edot_max, &mut tr.u_max] {
                v.iter_mut().for_each(|x| *x = f64::INFINITY);
            }
            for ir in report.intervals.iter_mut() {
                ir.torque_lo.clear();
                ir.torque_lo.resize(n, f64::NEG_INFINITY);
                ir.torque_hi.clear();
                ir.torque_hi.resize(n, f64::INFINITY);
            }
            verdict = verdict.or(Some(JointVerdict::TrackingUnbounded));
        }
        if limit_failure.is_some() {
            report.margin = f64::NEG_INFINITY;
        }
        report.verdict = verdict.unwrap_or(JointVerdict::Feasible);
        report.feasible = report.verdict == JointVerdict::Feasible;
    }

    /// The superimposed grid (Fig. 3): scaled optimal nodes and the K segment knots, merged
    /// within [`MERGE_TOLERANCE`] t_h, and every joint's cubic about each interval's start.
    fn build_grid(&self, d: &JointDeformed<'_>, ws: &mut Workspace) {
        ws.cells.clear();
        ws.cubics.clear();
        let k = self.settings.segments;
        let n_int = d.stored.intervals();
        let eps = MERGE_TOLERANCE * d.t_h;
        let knot = |m: usize| {
            if m >= k {
                d.t_h
            } else {
                d.t_h * (m as f64 / k as f64)
            }
        };
        let (mut a, mut piece, mut m) = (0.0f64, 0usize, 1usize);
        let rp = d.r_powers::<Ball>();
        loop {
            let node = d.node_time(piece + 1);
            while m < k && knot(m) <= a + eps {
                m += 1;
            }
            let kt = knot(m);
            let (t0, p) = (a, piece);
            let t1 = if kt < node - eps {
                m += 1;
                kt
            } else {
                piece += 1;
                node
            };
            let mid = 0.5 * (t0 + t1);
            let segment = ((mid / d.t_h * k as f64) as usize).min(k - 1);
            ws.cells.push(Cell {
                g: GridInterval {
                    t0,
                    t1,
                    piece: p,
                    segment,
                },
            });
            for i in 0..ws.n {
                ws.cubics.push(d.cubic_about::<Ball>(p, i, t0, &rp));
            }
            a = t1;
            if piece >= n_int {
                break;
            }
        }
    }

    /// Boxes of q_d, qdot_d, qddot_d and the jerk over [a, b] inside cell `c` into ws.q,
    /// ws.qd, ws.qdd, ws.jerk: the Bernstein hull of the cubic (the convex-hull property of
    /// (20)), the exact ranges of its (quadratic) derivative and (linear) second derivative,
    /// all in rigorous arithmetic, with the 1/Delta factors built in (docs/method.md §5).
    fn boxes(&self, ws: &mut Workspace, c: usize, a: f64, b: f64) {
        let n = ws.n;
        let t0 = ws.cells[c].g.t0;
        let len: Ball = diff(a, b);
        let s0: Ball = diff(t0, a);
        for i in 0..n {
            let cu = ws.cubics[c * n + i];
            let cu = if a == t0 { cu } else { cu.shifted(s0) };
            ws.q[i] = cu.bernstein_hull(len);
            ws.qd[i] = cu.velocity_range(len);
            ws.qdd[i] = cu.acceleration_range(len);
            ws.jerk[i] = cu.0[3].to_interval() * 6.0;
        }
    }

    /// Proves q_min <= q_d <= q_max and |qdot_d| <= v_max on cell `c` (boxes, bisected in
    /// time to [`JointSettings::limit_depth`]); the failure, if any.
    fn prove_limits(
        &self,
        d: &JointDeformed<'_>,
        ws: &mut Workspace,
        c: usize,
        widen: Option<(&[f64], &[f64])>,
    ) -> Option<JointVerdict> {
        let g = ws.cells[c].g;
        ws.stack.clear();
        ws.stack.push(Leaf {
            a: g.t0,
            b: g.t1,
            depth: 0,
        });
        while let Some(leaf) = ws.stack.pop() {
            self.boxes(ws, c, leaf.a, leaf.b);
            let bad = (0..ws.n).find_map(|i| {
                let (e, ed) = widen.map_or((0.0, 0.0), |(e, ed)| (e[i], ed[i]));
                // outward: the widened ends are rounded away from the box
                let (lo, hi) = (
                    robot::interval::round_down(ws.q[i].lo() - e),
                    robot::interval::round_up(ws.q[i].hi() + e),
                );
                if !(lo >= self.q_min[i] && hi <= self.q_max[i]) {
                    Some((i, LimitKind::Position))
                } else if !(robot::interval::round_up(ws.qd[i].mag() + ed) <= self.v_max[i]) {
                    Some((i, LimitKind::Velocity))
                } else {
                    None
                }
            });
            let Some((joint, kind)) = bad else { continue };
            // a sampled point outside the limit decides in fact
            for t in [leaf.a, 0.5 * (leaf.a + leaf.b), leaf.b] {
                d.sample(t, &mut ws.fq, &mut ws.fqd, &mut ws.fqdd);
                let out = match kind {
                    LimitKind::Position => {
                        !(ws.fq[joint] >= self.q_min[joint] && ws.fq[joint] <= self.q_max[joint])
                    }
                    LimitKind::Velocity => !(ws.fqd[joint].abs() <= self.v_max[joint]),
                };
                if out {
                    return Some(JointVerdict::JointLimit {
                        interval: c,
                        joint,
                        kind,
                        certain: true,
                    });
                }
                // Within the limit itself but not by the tracking bound: no split can
                // prove it, the bound is what is too wide (undecided, not in fact).
                if let Some((e, ed)) = widen {
                    let near = match kind {
                        LimitKind::Position => {
                            !(ws.fq[joint] - e[joint] >= self.q_min[joint]
                                && ws.fq[joint] + e[joint] <= self.q_max[joint])
                        }
                        LimitKind::Velocity => !(ws.fqd[joint].abs() + ed[joint] <= self.v_max[joint]),
                    };
                    if near {
                        return Some(JointVerdict::JointLimit {
                            interval: c,
                            joint,
                            kind,
                            certain: false,
                        });
                    }
                }
            }
            if leaf.depth >= self.settings.limit_depth {
                return Some(JointVerdict::JointLimit {
                    interval: c,
                    joint,
                    kind,
                    certain: false,
                });
            }
            let m = 0.5 * (leaf.a + leaf.b);
            ws.stack.push(Leaf {
                a: leaf.a,
                b: m,
                depth: leaf.depth + 1,
            });
            ws.stack.push(Leaf {
                a: m,
                b: leaf.b,
                depth: leaf.depth + 1,
            });
        }
        None
    }

    /// The row sums of |M^-1| over every q_d box of the grid inflated by `ws.g`, maximised
    /// into `ws.w`; `false` when a box's bound fails at [`MINV_DEPTH`].
    fn minv_sup(&self, ws: &mut Workspace) -> bool {
        ws.w.iter_mut().for_each(|v| *v = 0.0);
        for c in 0..ws.cells.len() {
            let g = ws.cells[c].g;
            ws.stack.clear();
            ws.stack.push(Leaf {
                a: g.t0,
                b: g.t1,
                depth: 0,
            });
            while let Some(leaf) = ws.stack.pop() {
                self.boxes(ws, c, leaf.a, leaf.b);
                for i in 0..ws.n {
                    ws.qi[i] = ws.q[i] + sym(ws.g[i]);
                }
                if self.inertia_enclosure(ws) {
                    for i in 0..ws.n {
                        ws.w[i] = ws.w[i].max(ws.rows[i]);
                    }
                } else if leaf.depth < MINV_DEPTH {
                    let m = 0.5 * (leaf.a + leaf.b);
                    ws.stack.push(Leaf {
                        a: leaf.a,
                        b: m,
                        depth: leaf.depth + 1,
                    });
                    ws.stack.push(Leaf {
                        a: m,
                        b: leaf.b,
                        depth: leaf.depth + 1,
                    });
                } else if let Some(global) = &self.minv_global {
                    for i in 0..ws.n {
                        ws.w[i] = ws.w[i].max(global[i]);
                    }
                } else {
                    return false;
                }
            }
        }
        true
    }

    /// The row sums of |M^-1| over the box ws.qi into ws.rows (`false` if no bound holds),
    /// from the plain interval CRBA or, where that is too wide, an enclosure of M(q) over
    /// the box: the plain interval CRBA intersected with its centred form M(q_c) + sum_i dM/dq_i(Q) [-r_i, r_i], q_c the
    /// box's midpoint and r its radius (the mean-value theorem: M(q) - M(q_c) =
    /// sum_i dM/dq_i(xi) (q_i - q_c,i) for some xi in the box), the partial derivatives
    /// enclosed by the CRBA on [`DualN`] with one direction per joint. The plain form is loose by the interval dependency of
    /// the recursion, which amplified by the light wrist's M^-1 defeats the inverse bound
    /// on boxes a few hundredths of a radian wide; the centred form's excess is quadratic.
    fn inertia_enclosure(&self, ws: &mut Workspace) -> bool {
        let n = ws.n;
        // the plain CRBA first: on narrow boxes it is nearly as tight, at an eighth of the
        // cost; it is kept when within PLAIN_SLACK of the value at the box's centre
        for i in 0..n {
            ws.qc[i] = Interval::point(ws.qi[i].mid());
        }
        chain::crba(&self.model, &mut ws.di, &ws.qc);
        let centre_ok = row_sums(&ws.di.m, &mut ws.minv, &mut ws.w_centre);
        chain::crba(&self.model, &mut ws.di, &ws.qi);
        let plain_ok = row_sums(&ws.di.m, &mut ws.minv, &mut ws.rows);
        if plain_ok && centre_ok && (0..n).all(|i| ws.rows[i] <= PLAIN_SLACK * ws.w_centre[i]) {
            return true;
        }
        if plain_ok {
            ws.w_centre.copy_from_slice(&ws.rows);
        }
        let mut rad = [0.0f64; INERTIA_DIRECTIONS];
        for i in 0..n {
            let c = ws.qi[i].mid();
            let r = (Interval::point(ws.qi[i].hi()) - c)
                .hi()
                .max((Interval::point(c) - ws.qi[i].lo()).hi());
            ws.qc[i] = Interval::point(c);
            if n <= INERTIA_DIRECTIONS {
                // direction i: d/dq_i, combined below with the radius of q_i
                rad[i] = r;
                let mut d = [Interval::point(0.0); INERTIA_DIRECTIONS];
                d[i] = Interval::point(1.0);
                ws.qdual[i] = DualN::new(ws.qi[i], d);
            } else {
                ws.qdual1[i] = Dual2::new(ws.qi[i], [sym(r), Interval::point(0.0)]);
            }
        }
        chain::crba(&self.model, &mut ws.di, &ws.qc);
        if n <= INERTIA_DIRECTIONS {
            // value parts: the plain CRBA over the box; derivative parts: dM/dq_i over it
            chain::crba(&self.model, &mut ws.dd, &ws.qdual);
            for k in 0..n * n {
                let m = ws.dd.m[k];
                let mut centred = ws.di.m[k];
                for i in 0..n {
                    centred += m.d[i] * sym(rad[i]);
                }
                ws.di.m[k] = m.v.intersect(centred).unwrap_or(m.v);
            }
        } else {
            chain::crba(&self.model, &mut ws.d1, &ws.qdual1);
            for k in 0..n * n {
                let m = ws.d1.m[k];
                let centred = ws.di.m[k] + m.d[0];
                ws.di.m[k] = m.v.intersect(centred).unwrap_or(m.v);
            }
        }
        let centred_ok = row_sums(&ws.di.m, &mut ws.minv, &mut ws.rows);
        match (centred_ok, plain_ok) {
            (true, true) => {
                for i in 0..n {
                    ws.rows[i] = ws.rows[i].min(ws.w_centre[i]);
                }
                true
            }
            (true, false) => true,
            (false, true) => {
                ws.rows.copy_from_slice(&ws.w_centre);
                true
            }
            (false, false) => false,
        }
    }

    /// The tracking bound (the L1 bound of docs/method.md §5) by its fixed point: a guess g
    /// of |e|, W = d_bar sup rowsum |M^-1| over the boxes inflated by g, e = ||g_e||_1 W;
    /// accepted when e < g componentwise (then the error never reaches g, so the states
    /// reached stay in the inflated boxes and the bound is self-consistent). `false` when
    /// it does not close.
    fn tracking(&self, ws: &mut Workspace, tr: &mut JointTracking) -> bool {
        let n = ws.n;
        let d_bar = self.settings.d_bar;
        for v in [
            &mut tr.w,
            &mut tr.e_max,
            &mut tr.edot_max,
            &mut tr.u_max,
            &mut tr.inflation,
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
        tr.iterations = 0;
        if d_bar == 0.0 {
            return true;
        }
        // the first guess: the point row sums at every cell's midpoint, with a margin
        ws.g.iter_mut().for_each(|v| *v = 0.0);
        for c in 0..ws.cells.len() {
            let g = ws.cells[c].g;
            self.boxes(ws, c, 0.5 * (g.t0 + g.t1), 0.5 * (g.t0 + g.t1));
            for i in 0..n {
                ws.qi[i] = Interval::point(ws.q[i].mid());
            }
            chain::crba(&self.model, &mut ws.di, &ws.qi);
            if row_sums(&ws.di.m, &mut ws.minv, &mut ws.rows) {
                for i in 0..n {
                    let e = self.gain_e[i] * d_bar * ws.rows[i] * FIRST_GUESS;
                    ws.g[i] = ws.g[i].max(e);
                }
            }
        }
        for it in 0..FIXED_POINT_ITERATIONS {
            tr.iterations = it as u32 + 1;
            if !self.minv_sup(ws) {
                return false;
            }
            let mut closed = true;
            for i in 0..n {
                let w = mul_up(d_bar, ws.w[i]);
                let e = mul_up(self.gain_e[i], w);
                closed &= e < ws.g[i];
                tr.w[i] = w;
                tr.e_max[i] = e;
            }
            if closed {
                for i in 0..n {
                    tr.edot_max[i] = mul_up(self.gain_edot[i], tr.w[i]);
                    tr.u_max[i] = mul_up(self.gain_u[i], tr.w[i]);
                    tr.inflation[i] = ws.g[i];
                }
                return true;
            }
            for i in 0..n {
                ws.g[i] = (tr.e_max[i] * FIXED_POINT_STEP).max(ws.g[i] * FIXED_POINT_STEP);
            }
        }
        false
    }

    /// Sound enclosure of the commanded torque over [a, b] of cell `c` with the error
    /// boxes into ws.tau. The torque is linear in the acceleration,
    /// ID(q, qdot, qddot_d + u) = ID(q, qdot, qddot_d) + M(q) u, so it lies in
    /// ID(Q + E, Qdot + Edot, Qddot) + M(Q + E) [-U, U]: the first term the plain interval
    /// inverse dynamics (RNEA with friction), intersected with its mean-value form when on,
    /// the second the interval CRBA's magnitudes times the feedback bound (which the plain
    /// RNEA over Qddot + U would widen by the recursion's dependency).
    fn enclose(&self, ws: &mut Workspace, c: usize, a: f64, b: f64, errs: &Errors<'_>) {
        self.boxes(ws, c, a, b);
        let n = ws.n;
        for i in 0..n {
            ws.qi[i] = ws.q[i] + sym(errs.e[i]);
            ws.qdi[i] = ws.qd[i] + sym(errs.edot[i]);
        }
        chain::inverse_dynamics(&self.model, &mut ws.di, &ws.qi, &ws.qdi, &ws.qdd);
        ws.tau.copy_from_slice(&ws.di.tau);
        let near = (0..n).any(|i| !(ws.tau[i].mag() <= self.settings.mean_value_band * self.tau_max[i]));
        if self.settings.mean_value && near {
            let t0 = ws.cells[c].g.t0;
            let n0 = c * n;
            let mv = ws.mvf.torque(
                &self.model,
                (&ws.cubics[n0..n0 + n], t0),
                a,
                b,
                errs,
                (&ws.q, &ws.qd, &ws.qdd, &ws.jerk),
            );
            for i in 0..n {
                if let Some(x) = ws.tau[i].intersect(mv[i]) {
                    ws.tau[i] = x;
                }
            }
        }
        if errs.u.iter().any(|u| *u > 0.0) {
            chain::crba(&self.model, &mut ws.di, &ws.qi);
            for i in 0..n {
                let mut acc = Interval::point(0.0);
                for j in 0..n {
                    acc += Interval::point(ws.di.m[i * n + j].mag()) * errs.u[j];
                }
                ws.tau[i] += sym(acc.hi());
            }
        }
    }

    /// Whether some joint's enclosure in ws.tau exceeds its limit.
    fn over(&self, ws: &Workspace) -> bool {
        (0..ws.n).any(|i| !(ws.tau[i].mag() <= self.tau_max[i]))
    }

    /// The torque of cell `c`: its enclosure, refined where it exceeds a limit (bisection in
    /// time within the budget) until proven, shown infeasible in fact by the undisturbed
    /// torque at a leaf's midpoint, or out of budget or depth.
    fn torque_cell(
        &self,
        d: &JointDeformed<'_>,
        ws: &mut Workspace,
        c: usize,
        errs: &Errors<'_>,
        refine: &mut Refinement,
        ir: &mut JointIntervalReport,
    ) {
        let n = ws.n;
        let g = ws.cells[c].g;
        // `have`: ws.acc holds the hull of the finished leaves so far
        let (mut have, mut refined) = (false, false);
        ws.stack.clear();
        ws.stack.push(Leaf {
            a: g.t0,
            b: g.t1,
            depth: 0,
        });
        while let Some(leaf) = ws.stack.pop() {
            self.enclose(ws, c, leaf.a, leaf.b, errs);
            ir.evaluations += 1;
            if refined {
                refine.evaluations += 1;
            }
            let done = !self.over(ws) || refine.in_fact.is_some() || {
                let tm = 0.5 * (leaf.a + leaf.b);
                // the undisturbed torque at the midpoint: the inverse dynamics of the
                // desired motion, which zero disturbance commands exactly
                d.sample(tm, &mut ws.fq, &mut ws.fqd, &mut ws.fqdd);
                chain::inverse_dynamics(&self.model, &mut ws.df, &ws.fq, &ws.fqd, &ws.fqdd);
                let hit = (0..n).find(|&i| !(ws.df.tau[i].abs() <= self.tau_max[i] * (1.0 + IN_FACT_GUARD)));
                if let Some(i) = hit {
                    refine.in_fact = Some(PointOver {
                        interval: c,
                        joint: i,
                        t: tm,
                        torque: ws.df.tau[i],
                        tau_max: self.tau_max[i],
                    });
                    true
                } else if leaf.depth >= REFINE_DEPTH {
                    refine.depth_reached = true;
                    true
                } else if refine.budget.saturating_sub(refine.evaluations) < 2 {
                    refine.budget_spent = true;
                    true
                } else {
                    false
                }
            };
            refined = true;
            if done {
                if have {
                    for i in 0..n {
                        ws.acc[i] = ws.acc[i].hull(ws.tau[i]);
                    }
                } else {
                    ws.acc.copy_from_slice(&ws.tau);
                    have = true;
                }
                continue;
            }
            let m = 0.5 * (leaf.a + leaf.b);
            ws.stack.push(Leaf {
                a: leaf.a,
                b: m,
                depth: leaf.depth + 1,
            });
            ws.stack.push(Leaf {
                a: m,
                b: leaf.b,
                depth: leaf.depth + 1,
            });
        }
        ir.torque_lo.clear();
        ir.torque_hi.clear();
        for i in 0..n {
            ir.torque_lo.push(ws.acc[i].lo());
            ir.torque_hi.push(ws.acc[i].hi());
        }
        self.boxes(ws, c, g.t0, g.t1);
    }

    /// The binding interval per joint and over all joints, and the smallest margin.
    fn bindings(&self, report: &mut JointReport) {
        let n = self.tau_max.len();
        let mut best: Option<JointBinding> = None;
        for i in 0..n {
            let mut bj: Option<JointBinding> = None;
            for (c, ir) in report.intervals.iter().enumerate() {
                let bound = ir.torque_lo[i].abs().max(ir.torque_hi[i].abs());
                let bound = if bound.is_nan() { f64::INFINITY } else { bound };
                let tau_max = self.tau_max[i];
                let rel = (tau_max - bound) / tau_max;
                if bj.as_ref().is_none_or(|b| rel < b.relative_margin) {
                    bj = Some(JointBinding {
                        interval: c,
                        joint: i,
                        t0: ir.t0,
                        t1: ir.t1,
                        bound,
                        tau_max,
                        margin: tau_max - bound,
                        relative_margin: rel,
                    });
                }
            }
            if let Some(b) = &bj
                && best
                    .as_ref()
                    .is_none_or(|x| b.relative_margin < x.relative_margin)
            {
                best = Some(*b);
            }
            report.binding_per_joint[i] = bj;
        }
        report.margin = best.as_ref().map_or(f64::NEG_INFINITY, |b| b.relative_margin);
        report.binding = best;
    }
}
