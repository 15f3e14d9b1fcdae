//! The feasibility check of §V on the superimposed grid: bounds (20)-(21) on the deformed
//! motion, the tracking error (32)-(33) and the torque (34), the paper's way and soundly.
//!
//! # Per interval of the superimposed grid
//!
//! 1. Task space, two bounds per component. (a) The paper's (20) with docs/method.md §5's 1/Delta
//!    factors: the stored part's sup from the offline [`library::IntervalSummary`] (times r,
//!    r^2 for the time scaling) plus the max |Bernstein coefficient| of delta' (resp.
//!    delta'') on the interval (18)-(19). (b) The exact sup of |x_s' + delta'| (a quadratic:
//!    ends and vertex) and of |x_s'' + delta''| (linear: ends).
//! 2. Joint space. (21) with the global s_max and j_max = jdot_rate s_max |xdot_d|
//!    ([`joint_rate_bounds`]); and the local mode: interval IK of the task box (Bernstein hull
//!    of x_d) gives a q box, over which qdot = J^-1 xdot (9) and
//!    qddot = J^-1 (xddot - Jdot qdot) (12) are interval expressions. The same interval IK
//!    proves q2 in the workspace on the whole interval (the kinematic check), bisecting in
//!    time when a box is too wide; it is never sampled.
//! 3. Tracking (22)-(25). |w_i| <= d_bar m_inv_i, globally or (local constants) over the
//!    interval's q box widened by the global |e| bound, as a running maximum in time (e(t)
//!    depends on all of w on [0, t]); then the L1 impulse-response bounds of
//!    [`crate::tracking`] for |e|, |edot| and the feedback |u| itself.
//! 4. Torque. (a) The paper's scalar (34) with the global constants ([`torque_bound`], and its
//!    per-joint form [`torque_bound_per_joint`]); (b) per joint, soundly: the commanded torque
//!    tau = M(q)(qddot_d + u) + C(q, qdot) qdot + G(q) + F(qdot), q = q_d - e,
//!    qdot = qdot_d - edot (the controller acts on the measured state), is one interval
//!    expression over the interval's boxes (Q + E, Qdot + Edot, Qddot + U), which keeps the
//!    correlations inside the dynamics. [`Evaluator::Robot`] evaluates exactly
//!    `arm.inverse_dynamics::<Interval>(Q + E, Qdot + Edot, Qddot + U)`;
//!    [`Evaluator::Closed`] (the default) the same function in the closed form of
//!    [`crate::closed`], with every trigonometric function once per box and E entering as a
//!    Lipschitz widening of those enclosures. Where the enclosure overestimates a nominal
//!    point value by more than `split_tolerance` tau_max,i the interval is bisected in time,
//!    down to `split_depth`. A leaf that stays loose, or whose enclosure exceeds a limit, is
//!    intersected with the mean-value form of [`crate::mvf`]; a leaf still above a limit is
//!    bisected further (the verdict-driven refinement, [`Refinement`]) until proven, shown
//!    infeasible in fact by a point value of the undisturbed torque, or the budget
//!    [`Settings::refine_budget`] is spent.
//!
//! # Soundness of (b)
//!
//! Every enclosure is an interval (or ball) evaluation of the exact reference defined in
//! [`crate::lte`]: Bernstein hulls and exact polynomial ranges in rigorous arithmetic
//! ([`crate::poly::Ball`], [`robot::Interval`]), interval IK, J^-1, Jdot and inverse dynamics
//! (sound over boxes by the inclusion property, all model constants enclosed). The tracking
//! error enters as boxes containing every e(t), edot(t), u(t) a disturbance with
//! |tau_d,i| <= d_bar can cause, given e(0) = edot(0) = 0 (docs/method.md §2). So for every such
//! disturbance the commanded torque lies inside the reported bound on every interval. The
//! global constants of the paper's bounds are sound suprema ([`WorkspaceConstants`]), and its
//! f64 chains only add and multiply non-negative upper bounds (inflated for rounding).
//!
//! At an optimal node the stored acceleration jumps; there the reference takes the values of
//! the following piece, which the following interval's bound covers: interval n's bound holds
//! on [t0, t1) and the last one's on the closed interval.

use crate::closed::{ClosedForm, Trig};
use crate::constants::WorkspaceConstants;
use crate::error::DeformError;
use crate::grid::{GridInterval, SuperimposedGrid};
use crate::ik::task_box_ik;
use crate::lte::{Deformed, Goal, retarget};
use crate::paper::{joint_rate_bounds, pos_up, torque_bound, torque_bound_per_joint};
use crate::poly::{Ball, Coef, CubicB, diff, max_mag};
use crate::stored::StoredTrajectory;
use crate::tracking::{ErrorGains, Gains, paper_error_bounds, tracking_bounds};
use robot::{Interval, Planar3, solve3};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Which bound decides the verdict (both are always computed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum BoundKind {
    /// The paper's scalar (34) with the global constants, against every joint's limit.
    Paper,
    /// The per-joint sound interval bound (the default).
    #[default]
    Sound,
}

/// Settings of a check (defaults: K = 16, the paper's gains, d_bar = 0.01 N m, sound bound,
/// local constants on, split depth 2 with tolerance 5 % of tau_max, kinematic depth 8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// K, the number of equal deformation segments of the superimposed grid.
    pub segments: usize,
    /// PD gains of the outer loop.
    pub gains: Gains,
    /// Bound d_bar on every component of the disturbance torque (N m).
    pub d_bar: f64,
    /// Which bound decides.
    pub bound_kind: BoundKind,
    /// Bound |w| = |M^-1 tau_d| over each interval's q box instead of globally.
    pub local_constants: bool,
    /// Largest bisection depth of one grid interval for the torque bound (0: one interval
    /// evaluation per grid interval).
    pub split_depth: u32,
    /// Bisect an interval while, for some joint, its torque enclosure exceeds the nominal
    /// torque at the interval's midpoint (a point of the true range) by more than this
    /// fraction of the joint's limit (an estimate of the interval overestimation; it only
    /// steers the effort, never the soundness).
    pub split_tolerance: f64,
    /// Largest bisection depth to prove the workspace by interval IK.
    pub kinematic_depth: u32,
    /// Which interval evaluation of the kinematics and dynamics to use.
    pub evaluator: Evaluator,
    /// Interval evaluations the verdict-driven refinement may add to one check (0: off).
    /// A leaf of the bisection whose torque enclosure exceeds a limit is bisected further
    /// (beyond `split_depth`, down to [`REFINE_DEPTH`]) until it is proven, a point value of
    /// the undisturbed torque is found above the limit (infeasible in fact), or the budget
    /// is spent; see [`Refinement`].
    #[serde(default = "default_refine_budget")]
    pub refine_budget: u32,
    /// Intersect the direct torque enclosure with the mean-value form (the private `mvf` module) where
    /// it is loose or above a limit (closed-form evaluator only).
    #[serde(default = "default_true")]
    pub mean_value: bool,
}

fn default_true() -> bool {
    true
}

/// The default [`Settings::refine_budget`]: about 1 ms of interval evaluations, which the
/// soundness campaign found enough to decide almost every retarget (docs/BENCHMARKS.md).
pub const DEFAULT_REFINE_BUDGET: u32 = 512;

/// Largest bisection depth of the refinement below a grid interval (2^-24 of its length).
pub const REFINE_DEPTH: u32 = 24;

/// Largest [`Settings::refine_budget`].
pub const MAX_REFINE_BUDGET: u32 = 1 << 20;

/// Relative guard of "infeasible in fact": an undisturbed point torque counts as above the
/// limit only when it exceeds it by more than this fraction (its f64 evaluation at the
/// coefficients' midpoints is exact to ~1e-14 relative; the guard keeps rounding from
/// deciding).
pub const IN_FACT_GUARD: f64 = 1e-9;

/// Where the tracking error's share of the torque may exceed the split tolerance, a loose
/// leaf gets the mean-value form only when its enclosure reaches this fraction of some
/// joint's limit (a leaf above a limit always does).
pub const MEAN_VALUE_BAND: f64 = 0.75;

fn default_refine_budget() -> u32 {
    DEFAULT_REFINE_BUDGET
}

/// How the joint-space boxes and the torque are evaluated in interval arithmetic (both
/// sound; they enclose the same functions).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Evaluator {
    /// The closed form of [`crate::closed`]: every sine and cosine once per box, J^-1
    /// through the wrist with det J = l1 l2 sin q2, the tracking error as Lipschitz
    /// widening of the trigonometric enclosures: faster and tighter than [`Evaluator::Robot`].
    #[default]
    Closed,
    /// robot's generic interval code: `Planar3::jacobian`, `solve3`,
    /// `inverse_acceleration`, `inverse_dynamics` over the boxes (Q + E, Qdot + Edot,
    /// Qddot + U).
    Robot,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            segments: 16,
            gains: Gains::PAPER,
            d_bar: 0.01,
            bound_kind: BoundKind::Sound,
            local_constants: true,
            split_depth: 2,
            split_tolerance: 0.05,
            kinematic_depth: 8,
            evaluator: Evaluator::Closed,
            refine_budget: DEFAULT_REFINE_BUDGET,
            mean_value: true,
        }
    }
}

impl Settings {
    /// Sets K.
    pub fn segments(mut self, k: usize) -> Self {
        self.segments = k;
        self
    }
    /// Sets the PD gains.
    pub fn gains(mut self, g: Gains) -> Self {
        self.gains = g;
        self
    }
    /// Sets d_bar.
    pub fn d_bar(mut self, d: f64) -> Self {
        self.d_bar = d;
        self
    }
    /// Sets which bound decides.
    pub fn bound_kind(mut self, k: BoundKind) -> Self {
        self.bound_kind = k;
        self
    }
    /// Switches the local constants on or off.
    pub fn local_constants(mut self, on: bool) -> Self {
        self.local_constants = on;
        self
    }
    /// Sets the split depth and tolerance of the torque bound.
    pub fn split(mut self, depth: u32, tolerance: f64) -> Self {
        self.split_depth = depth;
        self.split_tolerance = tolerance;
        self
    }
    /// Sets the interval evaluator.
    pub fn evaluator(mut self, e: Evaluator) -> Self {
        self.evaluator = e;
        self
    }
    /// Sets the kinematic bisection depth.
    pub fn kinematic_depth(mut self, depth: u32) -> Self {
        self.kinematic_depth = depth;
        self
    }
    /// Switches the mean-value form on or off.
    pub fn mean_value(mut self, on: bool) -> Self {
        self.mean_value = on;
        self
    }
    /// Sets the refinement budget (interval evaluations per check; 0 switches it off).
    pub fn refine_budget(mut self, evaluations: u32) -> Self {
        self.refine_budget = evaluations;
        self
    }

    fn validate(&self) -> Result<(), DeformError> {
        let bad = |name, value: f64, problem| Err(DeformError::BadSetting { name, value, problem });
        if self.segments == 0 || self.segments > 1 << 16 {
            return bad("segments", self.segments as f64, "must lie in 1..=65536");
        }
        if !self.gains.is_valid() {
            return bad("gains", f64::NAN, "every kp and kv must be finite and > 0");
        }
        if !(self.d_bar.is_finite() && self.d_bar >= 0.0) {
            return bad("d_bar", self.d_bar, "must be a finite number >= 0");
        }
        if self.split_depth > 16 {
            return bad("split_depth", self.split_depth as f64, "must be <= 16");
        }
        if !(self.split_tolerance.is_finite() && self.split_tolerance > 0.0) {
            return bad(
                "split_tolerance",
                self.split_tolerance,
                "must be a finite number > 0",
            );
        }
        if self.kinematic_depth > 24 {
            return bad("kinematic_depth", self.kinematic_depth as f64, "must be <= 24");
        }
        if self.refine_budget > MAX_REFINE_BUDGET {
            return bad("refine_budget", self.refine_budget as f64, "must be <= 1048576");
        }
        Ok(())
    }
}

/// The (interval, joint) with the smallest relative margin under one bound kind.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Binding {
    /// Grid interval index.
    pub interval: usize,
    /// Joint (0-based).
    pub joint: usize,
    /// Interval start (s).
    pub t0: f64,
    /// Interval end (s).
    pub t1: f64,
    /// The torque bound there (N m).
    pub bound: f64,
    /// The joint's limit tau_max (N m).
    pub tau_max: f64,
    /// tau_max - bound (N m).
    pub margin: f64,
    /// (tau_max - bound) / tau_max.
    pub relative_margin: f64,
}

/// The outcome under one bound kind.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct KindVerdict {
    /// Every bound within its limit and every kinematic check proven.
    pub feasible: bool,
    /// Where the margin is smallest.
    pub binding: Option<Binding>,
    /// Per joint, the largest bound over the intervals (N m).
    pub max_bound: [f64; 3],
}

/// Why a deformed motion is or is not accepted. Serialised as an object with its `kind`
/// (`feasible`, `torque_limit`, `workspace`) beside its details, the joint-space verdict's
/// shape and names.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Verdict {
    /// Every torque bound of the deciding kind is within its limit and q2 is proven inside
    /// the workspace on every interval.
    #[default]
    Feasible,
    /// A torque bound exceeds its limit (the binding one is reported).
    TorqueLimit {
        /// Grid interval.
        interval: usize,
        /// Joint (0-based).
        joint: usize,
    },
    /// q2 could not be proven inside the workspace on an interval; `certain` when a point
    /// of the motion is outside (otherwise the proof failed at the bisection depth).
    Workspace {
        /// Grid interval.
        interval: usize,
        /// Whether a sampled point is outside the workspace.
        certain: bool,
    },
}

/// Everything known about one interval of the superimposed grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct IntervalReport {
    /// Start (s).
    pub t0: f64,
    /// End (s).
    pub t1: f64,
    /// Stored (optimal) interval index.
    pub piece: usize,
    /// Deformation segment index.
    pub segment: usize,
    /// (20) with 1/Delta: sup |xdot_d| per component, paper-style bound.
    pub xd_paper: [f64; 3],
    /// (20) with 1/Delta^2: sup |xddot_d| per component, paper-style bound.
    pub xdd_paper: [f64; 3],
    /// Exact sup |xdot_d| per component (enclosed soundly).
    pub xd_exact: [f64; 3],
    /// Exact sup |xddot_d| per component (enclosed soundly).
    pub xdd_exact: [f64; 3],
    /// (21): |qdot_d|_inf <= s_max |xdot_d|_inf.
    pub qd_paper: f64,
    /// (21): |qddot_d|_inf <= s_max (|xddot_d| + j_max s_max |xdot_d|).
    pub qdd_paper: f64,
    /// Local mode: sup |qdot_d,i| from interval IK and J^-1 over the q box.
    pub qd_local: [f64; 3],
    /// Local mode: sup |qddot_d,i| (12) over the q box.
    pub qdd_local: [f64; 3],
    /// Proven range of q2 (rad).
    pub q2_range: [f64; 2],
    /// q2 proven inside the workspace over the whole interval.
    pub kinematic_ok: bool,
    /// A sampled point of the interval is outside the workspace (the failure is certain,
    /// not only unproven at the bisection depth).
    pub workspace_violated: bool,
    /// Sound |e_i| bound used (rad).
    pub e: [f64; 3],
    /// Sound |edot_i| bound used (rad/s).
    pub edot: [f64; 3],
    /// Sound |u_i| bound used (rad/s^2).
    pub u: [f64; 3],
    /// The paper's scalar (34) (N m).
    pub tau_paper: f64,
    /// The paper-style bound per joint (row constants of (35)) (N m).
    pub tau_paper_joint: [f64; 3],
    /// The sound per-joint bound (N m).
    pub tau_sound: [f64; 3],
    /// tau_max,i - tau_sound,i (N m).
    pub margin: [f64; 3],
    /// (tau_max,i - tau_sound,i) / tau_max,i.
    pub relative_margin: [f64; 3],
    /// Interval inverse-dynamics evaluations spent on this interval.
    pub evaluations: u32,
}

/// Tracking-error bounds of a query, worst case over the motion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct TrackingReport {
    /// Global bound d_bar m_inv_row on |w_i| (rad/s^2).
    pub w_global: [f64; 3],
    /// Sound |e_i| from the global |w| (L1 norm of the impulse response).
    pub e: [f64; 3],
    /// Sound |edot_i|.
    pub edot: [f64; 3],
    /// Sound |u_i| (impulse response of (kv s + kp)/(s^2 + kv s + kp)).
    pub u: [f64; 3],
    /// kv |edot| + kp |e|: what u's bound would be term by term.
    pub u_termwise: [f64; 3],
    /// The paper's (32) for |e_i| (not sound, docs/method.md §5).
    pub e_paper: [f64; 3],
    /// The paper's (32) for |edot_i|.
    pub edot_paper: [f64; 3],
    /// the corrected (33) of docs/method.md §5 for |eddot_i|.
    pub eddot_paper: [f64; 3],
}

/// The answer to one query.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Report {
    /// The verdict of the deciding bound kind.
    pub verdict: Verdict,
    /// `verdict == Feasible`.
    pub feasible: bool,
    /// Which bound kind decided.
    pub decided_by: BoundKind,
    /// The sound per-joint bound's outcome.
    pub sound: KindVerdict,
    /// The paper scalar (34)'s outcome.
    pub paper: KindVerdict,
    /// q2 proven inside the workspace on every interval.
    pub kinematic_ok: bool,
    /// Motion time t_h (s).
    pub motion_time: f64,
    /// K.
    pub segments: usize,
    /// Tracking bounds.
    pub tracking: TrackingReport,
    /// Per interval of the superimposed grid, in time order.
    pub intervals: Vec<IntervalReport>,
    /// Interval inverse-dynamics evaluations in total.
    pub evaluations: u32,
    /// What the verdict-driven refinement spent and found.
    pub refinement: Refinement,
}

/// A point of the motion where the undisturbed commanded torque (the inverse dynamics of the
/// desired motion, which zero disturbance produces exactly) exceeds a limit: no bound and no
/// disturbance model can make that motion feasible.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct PointOver {
    /// Grid interval.
    pub interval: usize,
    /// Joint (0-based).
    pub joint: usize,
    /// The instant (s).
    pub t: f64,
    /// The undisturbed torque there (N m).
    pub torque: f64,
    /// The joint's limit (N m).
    pub tau_max: f64,
}

/// The verdict-driven refinement of one check ([`Settings::refine_budget`]): a leaf of the
/// bisection whose sound torque enclosure exceeds a limit is bisected again, unless a point
/// value of the undisturbed torque at its midpoint is above that limit (then the motion is
/// infeasible in fact and refinement stops) or the budget is spent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Refinement {
    /// The budget (interval evaluations).
    pub budget: u32,
    /// Interval evaluations refinement spent (two per extra bisection).
    pub evaluations: u32,
    /// A leaf above its limit was left as it was because the budget was spent.
    pub budget_spent: bool,
    /// A leaf above its limit was left at [`REFINE_DEPTH`].
    pub depth_reached: bool,
    /// A leaf above its limit was left because its enclosure at the midpoint alone (the
    /// tracking-error boxes' share, which bisection in time does not shrink) is above it.
    pub error_limited: bool,
    /// The first point found where the undisturbed torque exceeds its limit.
    pub in_fact: Option<PointOver>,
}

impl Refinement {
    fn start(budget: u32) -> Self {
        Self {
            budget,
            ..Self::default()
        }
    }
    fn left(&self) -> u32 {
        self.budget.saturating_sub(self.evaluations)
    }
}

impl Report {
    /// The torque verdict failed on the sound bound without a point value above a limit:
    /// the enclosure, not the motion, decided (the budget or the depth of the refinement ran
    /// out). Such a motion may be feasible; a larger [`Settings::refine_budget`] may prove it.
    pub fn undecided(&self) -> bool {
        !self.feasible
            && matches!(self.verdict, Verdict::TorqueLimit { .. })
            && self.decided_by == BoundKind::Sound
            && self.refinement.in_fact.is_none()
    }

    /// The motion is infeasible in fact: a point value of its undisturbed torque is above a
    /// limit ([`Refinement::in_fact`]).
    pub fn infeasible_in_fact(&self) -> bool {
        !self.feasible && self.refinement.in_fact.is_some()
    }

    /// The grid points t_0 < t_1 < ... of the report's intervals (for per-interval comparisons
    /// with a simulation, or for plotting).
    pub fn grid_knots(&self) -> Vec<f64> {
        let mut k: Vec<f64> = self.intervals.iter().map(|i| i.t0).collect();
        if let Some(last) = self.intervals.last() {
            k.push(last.t1);
        }
        k
    }

    /// The outcome of the bound kind that decided ([`Report::decided_by`]).
    pub fn deciding(&self) -> &KindVerdict {
        match self.decided_by {
            BoundKind::Sound => &self.sound,
            BoundKind::Paper => &self.paper,
        }
    }

    /// The deciding bound's smallest relative margin min (tau_max,i - bound) / tau_max,i over
    /// the intervals and joints (>= 0 when every torque bound is within its limit); minus
    /// infinity when the workspace proof failed (no torque bound can make that motion
    /// feasible) or nothing was checked. NaN never appears: it counts as minus infinity.
    pub fn deciding_margin(&self) -> f64 {
        match self.deciding().binding {
            Some(b) if self.kinematic_ok && !b.relative_margin.is_nan() => b.relative_margin,
            _ => f64::NEG_INFINITY,
        }
    }
}

/// Relative slack of a screened failure ([`Checker::prove`]): a screen's bound counts as a
/// failure of the full check only when it exceeds the limit by more than this fraction of
/// it. The screen's boxes are the full check's, or nested in them up to rounding (about
/// 1e-15 relative per operation); the slack keeps that rounding from ever deciding.
pub const SCREEN_GUARD: f64 = 1e-6;

/// Where an early-exit check ([`Checker::prove`]) found the motion not certified: one
/// interval and joint, not the smallest margin over the motion (that needs a full check).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FirstFailure {
    /// Grid interval index.
    pub interval: usize,
    /// Interval start (s).
    pub t0: f64,
    /// Interval end (s).
    pub t1: f64,
    /// Joint (0-based) whose bound exceeds its limit; `None` when q2 is not proven inside
    /// the workspace on the interval.
    pub joint: Option<usize>,
    /// The bound found (N m; infinite for the workspace): the full check's own bound when
    /// `screened` is false, else a lower bound of it (a bound over sub-intervals with a
    /// smaller disturbance response, see [`Checker::prove`]).
    pub bound: f64,
    /// The limit it exceeds (N m; for the paper bound the smallest limit).
    pub tau_max: f64,
    /// (tau_max - bound) / tau_max (minus infinity for the workspace): the full check's
    /// smallest relative margin is at most this (plus [`SCREEN_GUARD`] when `screened`).
    pub relative_margin: f64,
    /// Found by the screen of suspect intervals (out of time order) rather than by the
    /// in-order pass.
    pub screened: bool,
}

/// The answer of [`Checker::prove`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Proof {
    /// Every interval proven: the report is the full check's.
    Feasible,
    /// Not certified: the first failure found.
    Fails(FirstFailure),
}

impl Proof {
    /// Whether every interval was proven.
    pub fn feasible(&self) -> bool {
        matches!(self, Proof::Feasible)
    }
}

/// Per-joint limits tau_max,i.
fn limits(arm: &Planar3) -> [f64; 3] {
    arm.tau_max
}

/// The online checker: a robot, its workspace constants and the settings. Build once, query
/// many times ([`Checker::check`], allocation-free with [`Checker::check_into`]).
#[derive(Debug, Clone)]
pub struct Checker {
    arm: Planar3,
    constants: Arc<WorkspaceConstants>,
    settings: Settings,
    error_gains: ErrorGains,
    /// Global sound |w_i|, |e_i|, |edot_i|, |u_i|.
    w_global: [f64; 3],
    e_global: ([f64; 3], [f64; 3], [f64; 3]),
    tracking: TrackingReport,
    closed: ClosedForm,
    paper_terms: PaperTerms,
    /// The mean-value form may make any loose leaf tight: the tracking error's a-priori
    /// share of every torque, m_bar_row_i max_k |u_k|, is at most the split tolerance (3-4 %
    /// of tau_max at d_bar = 0.01 on planar3, 33-42 % at 0.1; else it is tried only near the
    /// limits, [`MEAN_VALUE_BAND`]).
    mean_value_everywhere: bool,
}

/// Per-angle spreads of an error box e: on theta_a (e1 + ... + ea) and on q2, q3, q2 + q3.
#[inline]
fn angle_spread(e: &[f64; 3]) -> ([f64; 3], [f64; 3]) {
    let s = |v: f64| v * (1.0 + 1e-15);
    (
        [e[0], s(e[0] + e[1]), s(e[0] + e[1] + e[2])],
        [e[1], e[2], s(e[1] + e[2])],
    )
}

/// Accumulates the leaves of one grid interval.
#[derive(Debug, Clone, Copy)]
struct Acc {
    tau: [f64; 3],
    qd: [f64; 3],
    qdd: [f64; 3],
    e: [f64; 3],
    ed: [f64; 3],
    u: [f64; 3],
    q2: Option<Interval>,
    kin_fail: Option<bool>,
    evals: u32,
    /// The query's refinement state, carried from interval to interval.
    refine: Refinement,
    /// The grid interval's index (for [`PointOver`]).
    interval: usize,
}

impl Acc {
    fn new(refine: Refinement, interval: usize) -> Self {
        Self {
            tau: [0.0; 3],
            qd: [0.0; 3],
            qdd: [0.0; 3],
            e: [0.0; 3],
            ed: [0.0; 3],
            u: [0.0; 3],
            q2: None,
            kin_fail: None,
            evals: 0,
            refine,
            interval,
        }
    }
}

/// The interval IK of a node's task box and what follows from it (see
/// [`Checker::motion_node`]).
// kept inline: boxing the large variant would allocate once per node on the hot path
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy)]
enum NodeIk {
    /// IK failed above the kinematic depth: bisect.
    Split,
    /// IK failed at the kinematic depth; `certain` when the midpoint is outside.
    Failed { certain: bool },
    /// The closed form's q box, trigonometric enclosures, task rates and joint rates.
    Closed {
        q: [Interval; 3],
        trig: Trig<Interval>,
        xd: [Interval; 3],
        xdd: [Interval; 3],
        qd: [Interval; 3],
        qdd: [Interval; 3],
    },
    /// robot's q box and the task rates (the joint rates follow with the gains' boxes).
    Robot {
        q: [Interval; 3],
        xd: [Interval; 3],
        xdd: [Interval; 3],
    },
}

/// The gain-independent part of one node of an interval's bisection tree.
#[derive(Debug, Clone, Copy)]
struct MotionNode {
    ik: NodeIk,
    /// The nominal torque at its midpoint, once the split test needed it.
    nominal: Option<[f64; 3]>,
}

/// One node's evaluation with the gains: its q box, the local |w| bound, the tracking-error
/// boxes used, the joint rates and the torque enclosure.
#[derive(Debug, Clone, Copy)]
struct NodeEval {
    q: [Interval; 3],
    w_here: [f64; 3],
    eb: [f64; 3],
    edb: [f64; 3],
    ub: [f64; 3],
    qd: [Interval; 3],
    qdd: [Interval; 3],
    tau: [Interval; 3],
}

/// What the screen of one grid interval found ([`Checker::prove`]): per joint the largest
/// torque-enclosure magnitude over its leaves, whether a leaf's workspace proof failed,
/// whether it stopped at a leaf over `stop` x tau_max, and the running max of the leaves'
/// local |w| bounds.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Screen {
    pub(crate) tau: [f64; 3],
    pub(crate) kin_fail: bool,
    pub(crate) evals: u32,
    stop: f64,
    stopped: bool,
    w_run: [f64; 3],
}

/// The motion-only quantities of every node a check visited, keyed by the node's time
/// interval, for checks of the same deformed motion with the same settings except the gains
/// (the gain search (37) of [`crate::tune_gains`]): those checks then skip the IK, J^-1
/// and the nominal torques, and give exactly the uncached reports.
#[derive(Debug, Default)]
pub(crate) struct NodeCache {
    map: std::collections::HashMap<(u64, u64), usize>,
    nodes: Vec<MotionNode>,
    /// Per node its end time and depth (for [`Checker::w_floor`]).
    meta: Vec<(f64, u32)>,
}

/// Componentwise max.
#[inline]
fn vmax(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| a[i].max(b[i]))
}

/// The symmetric interval [-a, a].
#[inline]
fn sym(a: f64) -> Interval {
    Interval::new(-a, a)
}

/// a b rounded up for a, b >= 0; exactly 0 when either is 0 (no disturbance, no error).
#[inline]
fn mul_up(a: f64, b: f64) -> f64 {
    if a == 0.0 || b == 0.0 {
        0.0
    } else {
        up(Interval::point(a) * b)
    }
}

/// The paper-style tracking terms of (34), fixed per checker.
#[derive(Debug, Clone, Copy)]
struct PaperTerms {
    /// Per joint max((32), L1) bound on |edot_i|.
    ed: [f64; 3],
    /// max_i |edot_i|.
    ed_max: f64,
    /// max_i (kv_i |edot_i| + kp_i |e_i|): the paper's |u|.
    u_max: f64,
}

/// Sound upper bound of a non-negative expression evaluated on intervals.
#[inline]
fn up(v: Interval) -> f64 {
    if v.is_bounded() { v.hi() } else { f64::INFINITY }
}

impl Checker {
    /// A checker for `arm` with `settings` and the workspace constants of `arm`
    /// ([`crate::constants::compute`], or the ones a library stores; shared, since they take
    /// a few tenths of a second to compute and a checker is cheap to build).
    pub fn new(
        arm: &Planar3,
        settings: Settings,
        constants: Arc<WorkspaceConstants>,
    ) -> Result<Self, DeformError> {
        settings.validate()?;
        let error_gains = ErrorGains::new(&settings.gains);
        let w_global: [f64; 3] = std::array::from_fn(|i| mul_up(settings.d_bar, constants.m_inv_row[i]));
        let e_global = tracking_bounds(&error_gains, &w_global);
        let (e_p, ed_p, edd_p) = paper_error_bounds(
            &error_gains,
            &settings.gains,
            mul_up(settings.d_bar, constants.m_inv_bar),
        );
        let e_paper = (vmax(e_p, e_global.0), vmax(ed_p, e_global.1));
        let g = &settings.gains;
        let tracking = TrackingReport {
            w_global,
            e: e_global.0,
            edot: e_global.1,
            u: e_global.2,
            u_termwise: std::array::from_fn(|i| g.kv[i] * e_global.1[i] + g.kp[i] * e_global.0[i]),
            e_paper: e_p,
            edot_paper: ed_p,
            eddot_paper: edd_p,
        };
        let closed = ClosedForm::new(arm);
        let (e_pp, ed_pp) = e_paper;
        let paper_terms = PaperTerms {
            ed: ed_pp,
            ed_max: ed_pp.iter().fold(0.0f64, |m, v| m.max(*v)),
            u_max: (0..3).fold(0.0f64, |m, i| {
                m.max(pos_up(g.kv[i] * ed_pp[i] + g.kp[i] * e_pp[i]))
            }),
        };
        let u_max = e_global.2.iter().fold(0.0f64, |m, v| m.max(*v));
        let mean_value_everywhere =
            (0..3).all(|i| constants.m_bar_row[i] * u_max <= settings.split_tolerance * arm.tau_max[i]);
        Ok(Self {
            mean_value_everywhere,
            arm: arm.clone(),
            constants,
            settings,
            error_gains,
            w_global,
            e_global,
            tracking,
            closed,
            paper_terms,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The robot.
    pub fn arm(&self) -> &Planar3 {
        &self.arm
    }

    /// The workspace constants in use.
    pub fn constants(&self) -> &Arc<WorkspaceConstants> {
        &self.constants
    }

    /// Retargets `stored` to `goal` ([`retarget`]).
    pub fn retarget<'a>(
        &self,
        stored: &'a StoredTrajectory,
        goal: &Goal,
    ) -> Result<Deformed<'a>, DeformError> {
        retarget(&self.arm, stored, goal)
    }

    /// One whole query: deformation, bounds on every interval of the superimposed grid, and
    /// the verdict.
    pub fn check(&self, stored: &StoredTrajectory, goal: &Goal) -> Result<Report, DeformError> {
        let mut report = Report::default();
        self.check_into(stored, goal, &mut report)?;
        Ok(report)
    }

    /// [`Checker::check`] into an existing report, reusing its interval buffer (no
    /// allocation once the buffer is large enough).
    pub fn check_into(
        &self,
        stored: &StoredTrajectory,
        goal: &Goal,
        report: &mut Report,
    ) -> Result<(), DeformError> {
        let d = self.retarget(stored, goal)?;
        self.check_deformed(&d, report);
        Ok(())
    }

    /// The bounds and the verdict for an already deformed trajectory.
    pub fn check_deformed(&self, d: &Deformed<'_>, report: &mut Report) {
        self.check_deformed_cached(d, report, None);
    }

    /// [`Checker::check_deformed`] with a [`NodeCache`] of an earlier check of the same
    /// motion `d` with the same settings but for the gains (the caller guarantees it).
    pub(crate) fn check_deformed_cached(
        &self,
        d: &Deformed<'_>,
        report: &mut Report,
        cache: Option<&mut NodeCache>,
    ) {
        let stopped = self.run_grid(d, report, cache, false);
        debug_assert!(stopped.is_none());
    }

    /// The grid in time order into `report`; with `stop_at_failure`, stops after the first
    /// interval that fails the deciding bound (returned; the report then holds the intervals
    /// up to it and no verdict), else (or when none fails) ends with the verdict: the full
    /// check. Time order is what the running max of the local |w| bound needs, so every
    /// interval it evaluates is the full check's, bit for bit.
    fn run_grid(
        &self,
        d: &Deformed<'_>,
        report: &mut Report,
        mut cache: Option<&mut NodeCache>,
        stop_at_failure: bool,
    ) -> Option<usize> {
        self.report_header(d, report);
        let rp = d.r_powers::<Ball>();
        let mut w_running = [0.0f64; 3];
        let mut refine = Refinement::start(self.effective_refine_budget());
        for g in SuperimposedGrid::new(d, self.settings.segments) {
            let n = report.intervals.len();
            let ir = self.interval(d, &g, n, &rp, &mut w_running, &mut refine, cache.as_deref_mut());
            report.evaluations += ir.evaluations;
            report.intervals.push(ir);
            if stop_at_failure && self.interval_fails(&ir) {
                report.refinement = refine;
                return Some(report.intervals.len() - 1);
            }
        }
        report.refinement = refine;
        self.verdict(report);
        None
    }

    /// Whether the screen of [`Checker::prove`] bounds the full check's bound from below: for
    /// the sound bound without refinement and without the mean-value form (a mean-value
    /// enclosure on a sub-interval need not lie inside the one on the interval holding it).
    fn screen_applies(&self) -> bool {
        let s = &self.settings;
        s.bound_kind == BoundKind::Sound && s.refine_budget == 0 && !s.mean_value
    }

    /// The refinement budget in effect: the settings', for the sound bound only (the paper's
    /// scalar is not bisected).
    fn effective_refine_budget(&self) -> u32 {
        match self.settings.bound_kind {
            BoundKind::Sound => self.settings.refine_budget,
            BoundKind::Paper => 0,
        }
    }

    /// A report's fields that do not depend on the intervals.
    fn report_header(&self, d: &Deformed<'_>, report: &mut Report) {
        report.intervals.clear();
        report.refinement = Refinement::start(self.effective_refine_budget());
        report.motion_time = d.t_h;
        report.segments = self.settings.segments;
        report.tracking = self.tracking;
        report.decided_by = self.settings.bound_kind;
        report.evaluations = 0;
    }

    /// Whether one interval makes the deciding bound's verdict infeasible (exactly the test
    /// of [`Checker::verdict`], interval by interval).
    fn interval_fails(&self, ir: &IntervalReport) -> bool {
        if !ir.kinematic_ok {
            return true;
        }
        match self.settings.bound_kind {
            BoundKind::Sound => (0..3).any(|i| !(ir.relative_margin[i] >= 0.0)),
            BoundKind::Paper => {
                let min_limit = limits(&self.arm).iter().fold(f64::INFINITY, |m, v| m.min(*v));
                !((min_limit - ir.tau_paper) / min_limit >= 0.0)
            }
        }
    }

    /// The failure of interval `n` of a full-check pass (`ir` failed [`Checker::interval_fails`]).
    fn failure_of(&self, n: usize, ir: &IntervalReport) -> FirstFailure {
        let tau_max = limits(&self.arm);
        let (joint, bound, limit, rel) = if !ir.kinematic_ok {
            (None, f64::INFINITY, f64::NAN, f64::NEG_INFINITY)
        } else {
            match self.settings.bound_kind {
                BoundKind::Sound => {
                    let j = (0..3).fold(0, |b, i| {
                        let (r, rb) = (ir.relative_margin[i], ir.relative_margin[b]);
                        if r < rb || (r.is_nan() && !rb.is_nan()) {
                            i
                        } else {
                            b
                        }
                    });
                    (Some(j), ir.tau_sound[j], tau_max[j], ir.relative_margin[j])
                }
                BoundKind::Paper => {
                    let m = tau_max.iter().fold(f64::INFINITY, |m, v| m.min(*v));
                    let j = (0..3).fold(0, |b, i| if tau_max[i] < tau_max[b] { i } else { b });
                    (Some(j), ir.tau_paper, m, (m - ir.tau_paper) / m)
                }
            }
        };
        FirstFailure {
            interval: n,
            t0: ir.t0,
            t1: ir.t1,
            joint,
            bound,
            tau_max: limit,
            relative_margin: if rel.is_nan() { f64::NEG_INFINITY } else { rel },
            screened: false,
        }
    }

    /// Early-exit check: is the deformed motion `d` certified feasible? Stops at the first
    /// failure it finds, looking first where failures are likely: the intervals holding the
    /// instants `hints` (fractions of t_h in [0, 1], e.g. where an earlier attempt failed),
    /// then the two intervals with the largest undisturbed torque at their midpoint relative
    /// to the limits (an f64 score, one point of each interval's torque range). Those are
    /// screened out of time order; then the grid is checked in time order as by
    /// [`Checker::check_deformed`], stopping at its first failing interval.
    ///
    /// `Proof::Feasible` only comes from that in-order pass having proven every interval,
    /// and then `report` is the full check's report, bit for bit. On `Proof::Fails`,
    /// `report` holds the intervals the in-order pass evaluated (none when a screen found
    /// the failure) and the verdict of the failure found, not the binding one.
    ///
    /// The screen of an interval (sound bound only) bisects it to `split_depth` everywhere
    /// (the full check bisects only where loose, and deeper only for the workspace proof,
    /// as the screen does) and bounds each leaf with the tracking-error boxes of the running
    /// max of the local |w| bound over the screen's own leaves since the interval's start
    /// (where the full check's running max starts at time 0 and runs over its coarser
    /// leaves: every screen leaf lies in a leaf of the full check, whose box and so whose
    /// local |w| bound is at least as large). So each screen leaf is a leaf of the full
    /// check evaluated with a smaller |w| (a subset: every operation is inclusion-isotone),
    /// or lies inside one (nested boxes, up to rounding): the screen's bound is at most the
    /// full check's on that interval, and a screened failure beyond [`SCREEN_GUARD`] is a
    /// failure of the full check. A screen can only say "fails", never "feasible".
    pub fn prove(&self, d: &Deformed<'_>, hints: &[f64], report: &mut Report) -> Proof {
        self.prove_cached(d, hints, report, None)
    }

    /// [`Checker::prove`] with the node cache of [`Checker::check_deformed_cached`].
    pub(crate) fn prove_cached(
        &self,
        d: &Deformed<'_>,
        hints: &[f64],
        report: &mut Report,
        mut cache: Option<&mut NodeCache>,
    ) -> Proof {
        // The screen is a lower bound of the plain check's bound only (refinement bisects the
        // full check's failing leaves below the screen's, the mean-value form is not
        // inclusion-isotone), so otherwise the in-order pass alone decides.
        if self.screen_applies() {
            let grid: Vec<GridInterval> = SuperimposedGrid::new(d, self.settings.segments).collect();
            let rp = d.r_powers::<Ball>();
            for n in self.suspects(d, &grid, hints, 2) {
                let floor = cache.as_deref().map_or([0.0; 3], |c| self.w_floor(c, grid[n].t0));
                let sc =
                    self.screen_interval(d, &grid[n], &rp, 1.0 + SCREEN_GUARD, floor, cache.as_deref_mut());
                if let Some(f) = self.screened_failure(n, &grid[n], &sc) {
                    self.report_header(d, report);
                    report.evaluations = sc.evals;
                    report.feasible = false;
                    report.verdict = Verdict::TorqueLimit {
                        interval: n,
                        joint: f.joint.unwrap_or(0),
                    };
                    return Proof::Fails(f);
                }
            }
        }
        match self.run_grid(d, report, cache, true) {
            None if report.feasible => Proof::Feasible,
            None => unreachable!("a pass without a failing interval is feasible"),
            Some(n) => {
                let f = self.failure_of(n, &report.intervals[n]);
                report.feasible = false;
                report.verdict = match f.joint {
                    None => Verdict::Workspace {
                        interval: n,
                        certain: report.intervals[n].workspace_violated,
                    },
                    Some(joint) => Verdict::TorqueLimit { interval: n, joint },
                };
                Proof::Fails(f)
            }
        }
    }

    /// The screen's bound per joint on grid interval `n` of `d` (see [`Checker::prove`]):
    /// the largest torque enclosure over its leaves (bisected to `split_depth` everywhere,
    /// the local |w| bound as a running max from the interval's start), at most the full
    /// check's `tau_sound` there up to rounding. `None` when `n` is not an interval of the grid or a leaf's workspace proof
    /// failed (the screen then says nothing). For tests and diagnostics.
    pub fn screen_bound(&self, d: &Deformed<'_>, n: usize) -> Option<[f64; 3]> {
        let g = SuperimposedGrid::new(d, self.settings.segments).nth(n)?;
        let sc = self.screen_interval(d, &g, &d.r_powers::<Ball>(), f64::INFINITY, [0.0; 3], None);
        (!sc.kin_fail).then_some(sc.tau)
    }

    /// The intervals to screen, in order: those holding the instants `hints` (fractions of
    /// t_h), then the `by_score` best by the f64 score max_i |tau_i| / tau_max,i of the
    /// undisturbed torque at the midpoint; no interval twice.
    pub(crate) fn suspects(
        &self,
        d: &Deformed<'_>,
        grid: &[GridInterval],
        hints: &[f64],
        by_score: usize,
    ) -> Vec<usize> {
        let mut out: Vec<usize> = Vec::new();
        let t_h = d.t_h;
        for h in hints {
            let t = (h * t_h).clamp(0.0, t_h);
            let n = grid.partition_point(|g| g.t0 <= t).saturating_sub(1);
            if n < grid.len() && !out.contains(&n) {
                out.push(n);
            }
        }
        if by_score > 0 {
            let tau_max = limits(&self.arm);
            let mut scored: Vec<(f64, usize)> = grid
                .iter()
                .enumerate()
                .filter(|(n, _)| !out.contains(n))
                .map(|(n, g)| {
                    let (x, v, a) = d.sample(0.5 * (g.t0 + g.t1));
                    let p = self.nominal_at(&x, &v, &a);
                    let r = (0..3).fold(f64::NEG_INFINITY, |m, i| m.max(p[i].abs() / tau_max[i]));
                    // NaN (IK fails at the midpoint): the in-order pass will find it
                    (if r.is_nan() { f64::NEG_INFINITY } else { r }, n)
                })
                .collect();
            scored.sort_by(|a, b| b.0.total_cmp(&a.0));
            out.extend(scored.into_iter().take(by_score).map(|(_, n)| n));
        }
        out
    }

    /// The screen of one grid interval (see [`Checker::prove`]), stopping at the first leaf
    /// whose bound exceeds `stop` x tau_max,i for some joint.
    pub(crate) fn screen_interval(
        &self,
        d: &Deformed<'_>,
        g: &GridInterval,
        rp: &[Ball; 4],
        stop: f64,
        w_floor: [f64; 3],
        cache: Option<&mut NodeCache>,
    ) -> Screen {
        let len: Ball = diff(g.t0, g.t1);
        let (xs, dl) = d.parts_about(g.piece, g.t0, rp);
        let x: [CubicB; 3] = std::array::from_fn(|c| xs[c].add(&dl[c]));
        // the root's rate ranges as the full check passes them (used only at split depth 0)
        let ranges = (self.settings.split_depth == 0).then(|| {
            (
                std::array::from_fn(|c| x[c].velocity_range(len)),
                std::array::from_fn(|c| x[c].acceleration_range(len)),
            )
        });
        let mut sc = Screen {
            tau: [0.0; 3],
            kin_fail: false,
            evals: 0,
            stop,
            stopped: false,
            w_run: w_floor,
        };
        self.screen_node(&x, len, g.t0, g.t1, 0, ranges, &mut sc, cache);
        sc
    }

    /// One node of a screen: bisected down to `split_depth` without evaluating (the same
    /// sub-intervals and Taylor cubics as the full check's bisection), then as in
    /// [`Checker::sound`]: the local |w| bound is the running max over the screen's own
    /// leaves (from `w_floor` at the interval's start).
    #[allow(clippy::too_many_arguments)]
    fn screen_node(
        &self,
        x: &[CubicB; 3],
        len: Ball,
        ta: f64,
        tb: f64,
        depth: u32,
        ranges: Option<([Interval; 3], [Interval; 3])>,
        sc: &mut Screen,
        mut cache: Option<&mut NodeCache>,
    ) {
        if sc.stopped {
            return;
        }
        let descend = |me: &Self, sc: &mut Screen, mut cache: Option<&mut NodeCache>| {
            let half = len * 0.5;
            let tm = 0.5 * (ta + tb);
            me.screen_node(x, half, ta, tm, depth + 1, None, sc, cache.as_deref_mut());
            let x2: [CubicB; 3] = std::array::from_fn(|c| x[c].shifted(half));
            me.screen_node(&x2, half, tm, tb, depth + 1, None, sc, cache);
        };
        if depth < self.settings.split_depth {
            return descend(self, sc, cache);
        }
        let (node, _) = self.node(x, len, ta, tb, depth, ranges, cache.as_deref_mut());
        match node.ik {
            NodeIk::Split => return descend(self, sc, cache),
            NodeIk::Failed { .. } => {
                sc.kin_fail = true;
                return;
            }
            NodeIk::Closed { .. } | NodeIk::Robot { .. } => {}
        }
        let ev = self.eval_node(&node.ik, Some(&sc.w_run));
        sc.w_run = vmax(sc.w_run, ev.w_here);
        let tau = ev.tau;
        sc.evals += 1;
        let tau_max = limits(&self.arm);
        sc.tau = vmax(
            sc.tau,
            tau.map(|t| if t.is_bounded() { t.mag() } else { f64::INFINITY }),
        );
        if (0..3).any(|i| !(sc.tau[i] <= sc.stop * tau_max[i])) {
            sc.stopped = true;
        }
    }

    /// A screen's failure when some joint's screened bound exceeds its limit by more than
    /// [`SCREEN_GUARD`] (the joint with the smallest relative margin).
    fn screened_failure(&self, n: usize, g: &GridInterval, sc: &Screen) -> Option<FirstFailure> {
        let tau_max = limits(&self.arm);
        let rel: [f64; 3] = std::array::from_fn(|i| (tau_max[i] - sc.tau[i]) / tau_max[i]);
        let j = (0..3).fold(0, |b, i| if rel[i] < rel[b] { i } else { b });
        (rel[j] < -SCREEN_GUARD).then_some(FirstFailure {
            interval: n,
            t0: g.t0,
            t1: g.t1,
            joint: Some(j),
            bound: sc.tau[j],
            tau_max: tau_max[j],
            relative_margin: rel[j],
            screened: true,
        })
    }

    /// All bounds on grid interval `n`, `g`.
    #[allow(clippy::too_many_arguments)]
    fn interval(
        &self,
        d: &Deformed<'_>,
        g: &GridInterval,
        n: usize,
        rp: &[Ball; 4],
        w_running: &mut [f64; 3],
        refine: &mut Refinement,
        cache: Option<&mut NodeCache>,
    ) -> IntervalReport {
        let len: Ball = diff(g.t0, g.t1);
        let (xs, dl) = d.parts_about(g.piece, g.t0, rp);
        let x: [CubicB; 3] = std::array::from_fn(|c| xs[c].add(&dl[c]));
        let sum = &d.stored.summaries[g.piece];
        let (r, r2) = (d.r, d.r * d.r);
        let xd_paper: [f64; 3] =
            std::array::from_fn(|c| pos_up(r * sum.xd_sup[c] + max_mag(&dl[c].velocity_bernstein(len))));
        let xdd_paper: [f64; 3] = std::array::from_fn(|c| {
            pos_up(r2 * sum.xdd_sup[c] + max_mag(&dl[c].acceleration_bernstein(len)))
        });
        let xd_range: [Interval; 3] = std::array::from_fn(|c| x[c].velocity_range(len));
        let xdd_range: [Interval; 3] = std::array::from_fn(|c| x[c].acceleration_range(len));
        let xd_exact = xd_range.map(|v| v.mag());
        let xdd_exact = xdd_range.map(|v| v.mag());

        // (21) and (34) with the global constants
        let k = &self.constants;
        let vx = xd_paper.iter().fold(0.0f64, |m, v| m.max(*v));
        let ax = xdd_paper.iter().fold(0.0f64, |m, v| m.max(*v));
        let (qd_p, qdd_p) = joint_rate_bounds(k, vx, ax);
        let pt = &self.paper_terms;
        let tau_paper = torque_bound(k, qd_p, qdd_p, pt.ed_max, pt.u_max);
        let tau_paper_joint = torque_bound_per_joint(k, &self.arm, qd_p, qdd_p, &pt.ed, pt.u_max);

        // the sound per-joint bound, with the kinematic check
        let mut acc = Acc::new(*refine, n);
        self.sound(
            &x,
            len,
            g.t0,
            g.t1,
            0,
            Some((xd_range, xdd_range)),
            w_running,
            &mut acc,
            cache,
        );
        *refine = acc.refine;
        let tau_max = limits(&self.arm);
        let kinematic_ok = acc.kin_fail.is_none();
        let tau_sound = if kinematic_ok { acc.tau } else { [f64::INFINITY; 3] };
        let q2 = acc.q2.unwrap_or(Interval::ENTIRE);
        IntervalReport {
            t0: g.t0,
            t1: g.t1,
            piece: g.piece,
            segment: g.segment,
            xd_paper,
            xdd_paper,
            xd_exact,
            xdd_exact,
            qd_paper: qd_p,
            qdd_paper: qdd_p,
            qd_local: acc.qd,
            qdd_local: acc.qdd,
            q2_range: [q2.lo(), q2.hi()],
            kinematic_ok,
            workspace_violated: acc.kin_fail == Some(true),
            e: acc.e,
            edot: acc.ed,
            u: acc.u,
            tau_paper,
            tau_paper_joint,
            tau_sound,
            margin: std::array::from_fn(|i| tau_max[i] - tau_sound[i]),
            relative_margin: std::array::from_fn(|i| (tau_max[i] - tau_sound[i]) / tau_max[i]),
            evaluations: acc.evals,
        }
    }

    /// The sound bound on the sub-interval of length `len` whose Taylor cubics (about its
    /// start) are `x`; bisects for the kinematic proof and for tightness; leaves are visited
    /// in time order, so `w_running` is the running max of the local |w| bound. With a
    /// `cache`, what does not depend on the gains (IK, J^-1, the rates, the nominal torque) is
    /// taken from it or stored in it (see [`NodeCache`]).
    #[allow(clippy::too_many_arguments)]
    fn sound(
        &self,
        x: &[CubicB; 3],
        len: Ball,
        ta: f64,
        tb: f64,
        depth: u32,
        ranges: Option<([Interval; 3], [Interval; 3])>,
        w_running: &mut [f64; 3],
        acc: &mut Acc,
        mut cache: Option<&mut NodeCache>,
    ) {
        let s = &self.settings;
        let split = |me: &Self, w: &mut [f64; 3], acc: &mut Acc, mut cache: Option<&mut NodeCache>| {
            let half = len * 0.5;
            let tm = 0.5 * (ta + tb);
            me.sound(x, half, ta, tm, depth + 1, None, w, acc, cache.as_deref_mut());
            let x2: [CubicB; 3] = std::array::from_fn(|c| x[c].shifted(half));
            me.sound(&x2, half, tm, tb, depth + 1, None, w, acc, cache);
        };
        let (node, cached) = self.node(x, len, ta, tb, depth, ranges, cache.as_deref_mut());
        match node.ik {
            NodeIk::Split => return split(self, w_running, acc, cache),
            NodeIk::Failed { certain } => {
                acc.kin_fail = Some(acc.kin_fail.unwrap_or(false) || certain);
                return;
            }
            NodeIk::Closed { .. } | NodeIk::Robot { .. } => {}
        }
        let NodeEval {
            q,
            w_here,
            eb,
            edb,
            ub,
            qd,
            qdd,
            mut tau,
        } = self.eval_node(&node.ik, Some(w_running));
        acc.evals += 1;
        let tau_max = limits(&self.arm);
        // the mean-value form, once per node where the direct enclosure is loose or above a
        // limit (where a tighter enclosure can save a bisection or decide the verdict)
        let mut mean_value_done = !s.mean_value;
        let mut centre = None;
        let mut tighten = |tau: &mut [Interval; 3]| {
            if !mean_value_done {
                mean_value_done = true;
                if let Some((m, c)) = self.mean_value(x, len, &node.ik, &eb, &edb, &ub) {
                    centre = Some(c);
                    for i in 0..3 {
                        if let Some(t) = tau[i].intersect(m[i]) {
                            tau[i] = t;
                        }
                    }
                }
            }
        };
        // the nominal torque at the midpoint (f64), a point of the torque's range, once per
        // node (kept in the cache for the gain search)
        let mut nominal = None;
        let mut nominal_of = |cache: &mut Option<&mut NodeCache>| -> [f64; 3] {
            *nominal.get_or_insert_with(|| match (cached, cache.as_deref_mut()) {
                (Some(i), Some(c)) => *c.nodes[i]
                    .nominal
                    .get_or_insert_with(|| self.nominal_torque(x, len.centre() * 0.5)),
                (None, Some(c)) if s.evaluator == Evaluator::Closed => {
                    let p = self.nominal_torque(x, len.centre() * 0.5);
                    if let Some(n) = c.nodes.last_mut() {
                        n.nominal = Some(p);
                    }
                    p
                }
                _ => self.nominal_torque(x, len.centre() * 0.5),
            })
        };
        // the overestimation is at most mag(tau) - |tau(point)| for any point of the
        // interval; cheap test on the width first, then against the nominal torque at the
        // midpoint. The split decision sees the direct enclosure alone, so the bisection tree
        // contains the one without the mean-value form and refinement (each leaf's bound is
        // at most its ancestor's there): they can only tighten.
        let tol = |i: usize| s.split_tolerance * tau_max[i];
        let mut loose = false;
        if (depth < s.split_depth || s.mean_value)
            && (0..3).any(|i| !tau[i].is_bounded() || tau[i].width() > tol(i))
        {
            let p = nominal_of(&mut cache);
            loose = (0..3).any(|i| !tau[i].is_bounded() || !(tau[i].mag() - p[i].abs() <= tol(i)));
            if loose && depth < s.split_depth {
                return split(self, w_running, acc, cache);
            }
        }
        // Refinement where the verdict is decided: a leaf above a limit is bisected again
        // (its halves' enclosures are subsets, so this only tightens), unless a point value
        // above the limit shows the motion infeasible in fact, or the budget is spent.
        let over = |tau: &[Interval; 3]| (0..3).any(|i| !(tau[i].is_bounded() && tau[i].mag() <= tau_max[i]));
        // (for either bound kind: the sound bound is reported beside the paper's); where the
        // tracking error alone may make a leaf loose, a loose leaf far below every limit
        // decides nothing and is left as it is (the mean-value form costs several
        // evaluations, and cannot shrink the error's share)
        let near =
            self.mean_value_everywhere || (0..3).any(|i| !(tau[i].mag() <= MEAN_VALUE_BAND * tau_max[i]));
        if (loose && near) || over(&tau) {
            tighten(&mut tau);
        }
        if s.bound_kind == BoundKind::Sound && acc.refine.in_fact.is_none() && over(&tau) {
            let p = nominal_of(&mut cache);
            let fact = (0..3).find(|&i| p[i].abs() > tau_max[i] * (1.0 + IN_FACT_GUARD));
            if let Some(j) = fact {
                acc.refine.in_fact = Some(PointOver {
                    interval: acc.interval,
                    joint: j,
                    t: ta + len.centre() * 0.5,
                    torque: p[j],
                    tau_max: tau_max[j],
                });
            } else if depth >= REFINE_DEPTH {
                acc.refine.depth_reached = true;
            } else if centre.is_some_and(|c: [Interval; 3]| {
                (0..3).any(|i| !(tau[i].mag() <= tau_max[i]) && !(c[i].mag() <= tau_max[i]))
            }) {
                // the enclosure at the midpoint alone, with the tracking-error boxes, is above
                // the limit: the error bound decides there, and bisecting in time cannot close
                // it (a steering test, never a proof)
                acc.refine.error_limited = true;
            } else if acc.refine.left() < 2 {
                acc.refine.budget_spent |= acc.refine.budget > 0;
            } else {
                acc.refine.evaluations += 2;
                return split(self, w_running, acc, cache);
            }
        }
        *w_running = vmax(*w_running, w_here);
        acc.tau = vmax(
            acc.tau,
            tau.map(|t| if t.is_bounded() { t.mag() } else { f64::INFINITY }),
        );
        acc.qd = vmax(acc.qd, qd.map(|v| v.mag()));
        acc.qdd = vmax(acc.qdd, qdd.map(|v| v.mag()));
        acc.e = vmax(acc.e, eb);
        acc.ed = vmax(acc.ed, edb);
        acc.u = vmax(acc.u, ub);
        acc.q2 = Some(acc.q2.map_or(q[1], |h| h.hull(q[1])));
    }

    /// The mean-value enclosure of the torque on the node of length `len` whose Taylor cubics
    /// are `x` ([`crate::mvf`]), with the tracking-error bounds `eb`, `edb`, `ub` of its
    /// direct enclosure, and the enclosure at the midpoint alone (with the same error boxes);
    /// `None` for the robot evaluator or where the midpoint's IK fails.
    fn mean_value(
        &self,
        x: &[CubicB; 3],
        len: Ball,
        ik: &NodeIk,
        eb: &[f64; 3],
        edb: &[f64; 3],
        ub: &[f64; 3],
    ) -> Option<([Interval; 3], [Interval; 3])> {
        let NodeIk::Closed {
            trig,
            xd,
            xdd,
            qd,
            qdd,
            ..
        } = *ik
        else {
            return None;
        };
        let half = len * 0.5;
        let xm: [CubicB; 3] = std::array::from_fn(|c| x[c].shifted(half));
        let pos: [Interval; 3] = std::array::from_fn(|c| xm[c].0[0].to_interval());
        let vel: [Interval; 3] = std::array::from_fn(|c| xm[c].0[1].to_interval());
        let acc: [Interval; 3] = std::array::from_fn(|c| (xm[c].0[2] * 2.0).to_interval());
        let (_, trig_m) = self.closed.ik_trig(&pos, self.arm.q2_min, self.arm.q2_max).ok()?;
        let (qd_m, qdd_m) = self.closed.joint_rates(&trig_m, &vel, &acc);
        let (d_abs, d_rel) = angle_spread(eb);
        let input = crate::mvf::MeanValueInput {
            trig,
            xd,
            xdd,
            xddd: std::array::from_fn(|c| (x[c].0[3] * 6.0).to_interval()),
            qd,
            qdd,
            trig_m,
            qd_m,
            qdd_m,
            // |t - t*| <= len / 2 for the exact midpoint t* (which `half` encloses)
            r: len.to_interval().hi() * 0.5,
        };
        let e = crate::mvf::ErrorBoxes {
            d_abs,
            d_rel,
            edot: *edb,
            u: *ub,
        };
        Some(crate::mvf::mean_value_torque(&self.closed, &input, &e))
    }

    /// The motion-only part of the node on [ta, tb] (whose Taylor cubics are `x`): from the
    /// `cache` when it holds it, else computed (and stored there, closed form only); also
    /// the node's index in the cache when it was a hit.
    #[allow(clippy::too_many_arguments)]
    fn node(
        &self,
        x: &[CubicB; 3],
        len: Ball,
        ta: f64,
        tb: f64,
        depth: u32,
        ranges: Option<([Interval; 3], [Interval; 3])>,
        cache: Option<&mut NodeCache>,
    ) -> (MotionNode, Option<usize>) {
        let closed = self.settings.evaluator == Evaluator::Closed;
        let key = (ta.to_bits(), tb.to_bits());
        match cache {
            Some(c) if closed => match c.map.get(&key).copied() {
                Some(i) => (c.nodes[i], Some(i)),
                None => {
                    let n = self.motion_node(x, len, depth, ranges);
                    c.map.insert(key, c.nodes.len());
                    c.nodes.push(n);
                    c.meta.push((tb, depth));
                    (n, None)
                }
            },
            _ => (self.motion_node(x, len, depth, ranges), None),
        }
    }

    /// The local bound d_bar |row_i of M^-1| on |w_i| over the q box `q` widened by the
    /// global |e| bound (at most the global one).
    #[inline(always)]
    fn w_local(&self, q: &[Interval; 3]) -> [f64; 3] {
        let (e0, _, _) = self.e_global;
        let rows = self
            .constants
            .m_inv_rows_over(q[1] + sym(e0[1]), q[2] + sym(e0[2]));
        std::array::from_fn(|i| mul_up(self.settings.d_bar, rows[i]).min(self.w_global[i]))
    }

    /// A lower bound of the running max of the local |w| bound that any full check of the
    /// cached motion (with these settings) has reached at time `t0`: the max of the local
    /// bound over the cached nodes that end by `t0` and lie at or below the split depth with
    /// their IK proven. Each such node is a leaf of every full check's bisection or inside
    /// one (whose box, and so whose local bound, is at least the node's), so the max over
    /// any of them is at most the full check's running max. Zero without local constants.
    pub(crate) fn w_floor(&self, cache: &NodeCache, t0: f64) -> [f64; 3] {
        if !self.settings.local_constants {
            return self.w_global;
        }
        let mut w = [0.0f64; 3];
        for (node, &(tb, depth)) in cache.nodes.iter().zip(&cache.meta) {
            if let (true, NodeIk::Closed { q, .. } | NodeIk::Robot { q, .. }) =
                (tb <= t0 && depth >= self.settings.split_depth, node.ik)
            {
                w = vmax(w, self.w_local(&q));
            }
        }
        w
    }

    /// The torque enclosure of a node whose IK succeeded (`ik` is `Closed` or `Robot`), with
    /// the tracking-error boxes of the local |w| bound: the max of its own and `w_running`,
    /// the running max over the leaves before it (`None`: its own alone).
    // inlined, as w_local and nominal_at: as calls they cost the plain query 0.6 % more
    // instructions
    #[inline(always)]
    fn eval_node(&self, ik: &NodeIk, w_running: Option<&[f64; 3]>) -> NodeEval {
        let s = &self.settings;
        let (q, trig, xd, xdd, jq) = match *ik {
            NodeIk::Closed {
                q,
                trig,
                xd,
                xdd,
                qd,
                qdd,
            } => (q, Some(trig), xd, xdd, Some((qd, qdd))),
            NodeIk::Robot { q, xd, xdd } => (q, None, xd, xdd, None),
            NodeIk::Split | NodeIk::Failed { .. } => unreachable!("eval_node needs a proven IK"),
        };
        let (w_here, w) = if s.local_constants {
            let wl = self.w_local(&q);
            match w_running {
                Some(run) => (wl, vmax(*run, wl)),
                None => (wl, wl),
            }
        } else {
            (self.w_global, self.w_global)
        };
        let (eb, edb, ub) = tracking_bounds(&self.error_gains, &w);
        let (qd, qdd, tau) = match (trig, jq) {
            (Some(tr), Some((qd, qdd))) => {
                let (da, dr) = angle_spread(&eb);
                let qda: [Interval; 3] = std::array::from_fn(|i| qd[i] + sym(edb[i]));
                let qdda: [Interval; 3] = std::array::from_fn(|i| qdd[i] + sym(ub[i]));
                (
                    qd,
                    qdd,
                    self.closed
                        .inverse_dynamics_box(&tr.widened(&da, &dr), &qda, &qdda),
                )
            }
            _ => {
                let jac = self.arm.jacobian(&q);
                let qd = solve3(&jac, &xd);
                let qdd = self.arm.inverse_acceleration(&q, &qd, &xdd);
                let qa: [Interval; 3] = std::array::from_fn(|i| q[i] + sym(eb[i]));
                let qda: [Interval; 3] = std::array::from_fn(|i| qd[i] + sym(edb[i]));
                let qdda: [Interval; 3] = std::array::from_fn(|i| qdd[i] + sym(ub[i]));
                (qd, qdd, self.arm.inverse_dynamics(&qa, &qda, &qdda))
            }
        };
        NodeEval {
            q,
            w_here,
            eb,
            edb,
            ub,
            qd,
            qdd,
            tau,
        }
    }

    /// What a node of the bisection tree needs that depends on the motion only (not on the
    /// gains): the interval IK of its task box (or that it failed), the task-space rate
    /// ranges and, in closed form, the joint rates qdot_d = J^-1 xdot_d and
    /// qddot_d = J^-1 (xddot_d - Jdot qdot_d).
    fn motion_node(
        &self,
        x: &[CubicB; 3],
        len: Ball,
        depth: u32,
        ranges: Option<([Interval; 3], [Interval; 3])>,
    ) -> MotionNode {
        let s = &self.settings;
        let xbox: [Interval; 3] = std::array::from_fn(|c| x[c].bernstein_hull(len));
        let ik = match s.evaluator {
            Evaluator::Closed => self
                .closed
                .ik_trig(&xbox, self.arm.q2_min, self.arm.q2_max)
                .map(|(q, tr)| (q, Some(tr))),
            Evaluator::Robot => task_box_ik(&self.arm, &xbox, true).map(|q| (q, None)),
        };
        let node = |ik| MotionNode { ik, nominal: None };
        let (q, trig) = match ik {
            Ok(v) => v,
            Err(_) if depth < s.kinematic_depth => return node(NodeIk::Split),
            Err(_) => {
                let mid = len.centre() * 0.5;
                let xm: [f64; 3] = std::array::from_fn(|c| x[c].eval_centre(mid)[0]);
                let certain = self.arm.inverse_kinematics(&xm).is_err();
                return node(NodeIk::Failed { certain });
            }
        };
        let (xd, xdd) = match ranges {
            Some(r) => r,
            None => (
                std::array::from_fn(|c| x[c].velocity_range(len)),
                std::array::from_fn(|c| x[c].acceleration_range(len)),
            ),
        };
        match trig {
            Some(tr) => {
                let (qd, qdd) = self.closed.joint_rates(&tr, &xd, &xdd);
                node(NodeIk::Closed {
                    q,
                    trig: tr,
                    xd,
                    xdd,
                    qd,
                    qdd,
                })
            }
            None => node(NodeIk::Robot { q, xd, xdd }),
        }
    }

    /// The commanded torque without disturbance (e = 0, u = 0) at offset `s` of the cubics
    /// `x` (f64, midpoints of their coefficients): a point of the torque's range, used only to
    /// decide where to split. NaN where IK fails.
    fn nominal_torque(&self, x: &[CubicB; 3], s: f64) -> [f64; 3] {
        let e: [[f64; 3]; 3] = std::array::from_fn(|c| x[c].eval_centre(s));
        self.nominal_at(
            &[e[0][0], e[1][0], e[2][0]],
            &[e[0][1], e[1][1], e[2][1]],
            &[e[0][2], e[1][2], e[2][2]],
        )
    }

    /// The undisturbed commanded torque (the inverse dynamics) at task position `pos`,
    /// velocity `vel` and acceleration `acc` (f64); NaN where IK fails.
    #[inline(always)]
    fn nominal_at(&self, pos: &[f64; 3], vel: &[f64; 3], acc: &[f64; 3]) -> [f64; 3] {
        let Ok(q) = self.arm.inverse_kinematics_branch(pos) else {
            return [f64::NAN; 3];
        };
        let tr = Trig::from_q(&q);
        let cf = &self.closed;
        let qd = cf.inverse_jacobian(&tr, vel);
        let om = Planar3::absolute_angles(&qd);
        let jd = cf.jdot_qdot(&tr, &om);
        let qdd = cf.inverse_jacobian(&tr, &std::array::from_fn(|i| acc[i] - jd[i]));
        cf.inverse_dynamics(&tr, &qd, &qdd)
    }

    /// Verdicts and binding intervals of both bound kinds.
    fn verdict(&self, report: &mut Report) {
        let tau_max = limits(&self.arm);
        let min_limit = tau_max.iter().fold(f64::INFINITY, |m, v| m.min(*v));
        let min_joint = (0..3).fold(0, |b, i| if tau_max[i] < tau_max[b] { i } else { b });
        let mut sound = KindVerdict {
            feasible: true,
            binding: None,
            max_bound: [0.0; 3],
        };
        let mut paper = KindVerdict {
            feasible: true,
            binding: None,
            max_bound: [0.0; 3],
        };
        let mut kin: Option<(usize, bool)> = None;
        let better =
            |b: &Option<Binding>, rel: f64| b.is_none_or(|b| rel < b.relative_margin || rel.is_nan());
        for (n, ir) in report.intervals.iter().enumerate() {
            if !ir.kinematic_ok && kin.is_none_or(|(_, certain)| !certain && ir.workspace_violated) {
                kin = Some((n, ir.workspace_violated));
            }
            for i in 0..3 {
                sound.max_bound[i] = sound.max_bound[i].max(ir.tau_sound[i]);
                let rel = ir.relative_margin[i];
                if better(&sound.binding, rel) {
                    sound.binding = Some(Binding {
                        interval: n,
                        joint: i,
                        t0: ir.t0,
                        t1: ir.t1,
                        bound: ir.tau_sound[i],
                        tau_max: tau_max[i],
                        margin: ir.margin[i],
                        relative_margin: rel,
                    });
                }
                paper.max_bound[i] = paper.max_bound[i].max(ir.tau_paper);
            }
            let rel = (min_limit - ir.tau_paper) / min_limit;
            if better(&paper.binding, rel) {
                paper.binding = Some(Binding {
                    interval: n,
                    joint: min_joint,
                    t0: ir.t0,
                    t1: ir.t1,
                    bound: ir.tau_paper,
                    tau_max: min_limit,
                    margin: min_limit - ir.tau_paper,
                    relative_margin: rel,
                });
            }
        }
        let kinematic_ok = kin.is_none();
        sound.feasible = kinematic_ok && sound.binding.is_some_and(|b| b.relative_margin >= 0.0);
        paper.feasible = kinematic_ok && paper.binding.is_some_and(|b| b.relative_margin >= 0.0);
        let decide = match self.settings.bound_kind {
            BoundKind::Sound => &sound,
            BoundKind::Paper => &paper,
        };
        report.verdict = match (kin, decide.feasible, decide.binding) {
            (Some((interval, certain)), _, _) => Verdict::Workspace { interval, certain },
            (None, true, _) => Verdict::Feasible,
            (None, false, Some(b)) => Verdict::TorqueLimit {
                interval: b.interval,
                joint: b.joint,
            },
            (None, false, None) => Verdict::TorqueLimit {
                interval: 0,
                joint: 0,
            },
        };
        report.feasible = report.verdict == Verdict::Feasible;
        report.kinematic_ok = kinematic_ok;
        report.sound = sound;
        report.paper = paper;
    }
}
