//! The soundness campaign (issue 6 item 3): many random retargets around a library's solved
//! entries, each simulated in closed loop under bounded disturbances, against every torque
//! bound the checker reports.
//!
//! For each retarget and each d_bar the campaign
//!
//! 1. deforms the entry to the goal and checks it twice: with local constants (the default
//!    [`deform::Settings`]) and with global ones (`local_constants(false)`); both share the
//!    superimposed grid ([`deform::Report::grid_knots`]);
//! 2. simulates the closed loop (RK4, [`Config::dt`]) tracking the deformed joint trajectory
//!    ([`DeformedReference`]) under a reduced disturbance set aimed at that retarget's weak
//!    spots ([`reduced_set`], see there for why these models), and on every
//!    [`Config::full_every`]-th retarget also under the full standard set plus one worst-case
//!    torque model per interval and joint ([`full_set`]);
//! 3. takes per grid interval and joint the simulated max |tau_i| over all models plus an
//!    interpolation slack as margin ([`sim::interval_maxima`]: half-open intervals, because the
//!    torque jumps at optimal nodes), and compares it with four bounds ([`BoundKind`]): the
//!    paper's scalar (34), the paper's per-joint form, and the sound per-joint bound with
//!    global and with local constants.
//!
//! A sound bound below a simulated torque is a bug in the checker: [`Violation`] keeps the
//! whole case. The paper's bounds are only counted (docs/method.md §5: (32) is not a valid amplitude
//! bound). Tightness is bound / simulated on the binding joint (the joint with the smallest
//! relative margin under that bound, max over intervals on both sides) and on the binding
//! interval.
//!
//! The campaign is deterministic for a seed, whatever the thread count: goals are drawn
//! sequentially, and each retarget's random disturbances take a seed drawn with its goal.

#![warn(missing_docs)]
// Index loops mirror the (interval, joint) subscripts of the reports.
#![allow(clippy::needless_range_loop)]
// `!(a <= b)` is deliberate: NaN counts as a violation.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod joint;

use deform::{
    Checker, DeformError, Deformed, Goal, JointSampler, Report, Settings, StoredTrajectory,
    WorkspaceConstants,
};
use library::{Entry, EntryStatus, IntervalSummary, OcpProblem, SolveRecord, Trajectory};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use robot::{Planar3, Vec3};
use serde::Serialize;
use sim::{
    At, DisturbanceModel, DisturbanceSet, NamedDisturbance, RandomBangBang, Reference, SignFeedback, Signal,
    Target, WorstCase,
};
use std::fmt;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// The deformed trajectory in joint space as a simulator reference: what the controller
/// tracks (q_d, qdot_d, qddot_d from [`JointSampler`]).
pub struct DeformedReference<'a> {
    sampler: JointSampler<'a>,
}

impl<'a> DeformedReference<'a> {
    /// The reference of `deformed` on `arm`.
    pub fn new(arm: &Planar3, deformed: &Deformed<'a>) -> Self {
        Self {
            sampler: JointSampler::new(arm, deformed),
        }
    }
}

impl Reference for DeformedReference<'_> {
    fn duration(&self) -> f64 {
        self.sampler.duration()
    }
    fn sample(&self, t: f64) -> (Vec3<f64>, Vec3<f64>, Vec3<f64>) {
        self.sampler.sample(t)
    }
}

/// How goals are drawn around an entry: every component of the end state moves by a uniform
/// amount in [-a, a]; with some probability the start state and the motion time move too.
/// Velocities are perturbed around the entry's time-scaled boundary velocities (what the
/// deformation would keep), so the amplitudes mean the same at every t_h.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Perturbation {
    /// End position x, y (m).
    pub end_position: f64,
    /// End angle phi (rad).
    pub end_angle: f64,
    /// End velocity xdot, ydot (m/s).
    pub end_velocity: f64,
    /// End angular velocity phidot (rad/s).
    pub end_angular_velocity: f64,
    /// Probability that the start state moves too.
    pub start_probability: f64,
    /// Start position x, y (m).
    pub start_position: f64,
    /// Start angle (rad).
    pub start_angle: f64,
    /// Start velocity xdot, ydot (m/s) and phidot (rad/s).
    pub start_velocity: f64,
    /// Probability that the motion time moves.
    pub time_probability: f64,
    /// t_h = tf * factor with the factor uniform in this range.
    pub time_factor: (f64, f64),
}

impl Default for Perturbation {
    fn default() -> Self {
        Self {
            end_position: 0.03,
            end_angle: 0.1,
            end_velocity: 0.15,
            end_angular_velocity: 0.15,
            start_probability: 0.25,
            start_position: 0.01,
            start_angle: 0.05,
            start_velocity: 0.05,
            time_probability: 0.5,
            time_factor: (0.9, 1.2),
        }
    }
}

/// Settings of a campaign.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Config {
    /// Retargets to evaluate (goals that fail are redrawn and counted).
    pub retargets: usize,
    /// Seed of the goal and disturbance draws.
    pub seed: u64,
    /// Disturbance bounds d_bar (N m); every retarget runs at each.
    pub d_bars: Vec<f64>,
    /// Worker threads (0: rayon's default).
    pub jobs: usize,
    /// How goals are drawn.
    pub perturbation: Perturbation,
    /// Every `full_every`-th retarget (0: none) also runs the full set ([`full_set`]) at each
    /// d_bar > 0.
    pub full_every: usize,
    /// RK4 step (s).
    pub dt: f64,
    /// Per joint, how many intervals with the smallest gap (sound local bound minus the
    /// undisturbed simulated torque) get their own worst-case model.
    pub aim_per_joint: usize,
    /// Give up after `retargets * max_attempts_factor` draws.
    pub max_attempts_factor: usize,
    /// The checkers' split depth and tolerance ([`Settings::split`]; default the checker's).
    pub split: (u32, f64),
    /// The checkers' refinement budget ([`Settings::refine_budget`]; default the checker's).
    pub refine_budget: u32,
    /// Print progress to stderr.
    pub progress: bool,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            retargets: 1000,
            seed: 1,
            d_bars: vec![0.01, 0.0],
            jobs: 0,
            perturbation: Perturbation::default(),
            full_every: 10,
            dt: sim::DEFAULT_STEP,
            aim_per_joint: 2,
            max_attempts_factor: 50,
            split: {
                let d = Settings::default();
                (d.split_depth, d.split_tolerance)
            },
            refine_budget: Settings::default().refine_budget,
            progress: false,
        }
    }
}

/// Why a campaign cannot run.
#[derive(Debug)]
pub enum CampaignError {
    /// No entry of the library has a usable trajectory.
    NoEntries,
    /// A setting is out of range.
    BadConfig(String),
    /// Too many goals were skipped to reach the requested count.
    TooManySkips {
        /// Retargets found.
        found: usize,
        /// Draws made.
        attempts: usize,
    },
    /// A checker could not be built.
    Deform(DeformError),
    /// The thread pool could not be built.
    ThreadPool(String),
}

impl fmt::Display for CampaignError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CampaignError::NoEntries => {
                f.write_str("the library has no solved entry with a usable trajectory")
            }
            CampaignError::BadConfig(m) => write!(f, "bad campaign setting: {m}"),
            CampaignError::TooManySkips { found, attempts } => write!(
                f,
                "only {found} usable goals in {attempts} draws; reduce the perturbation"
            ),
            CampaignError::Deform(e) => write!(f, "{e}"),
            CampaignError::ThreadPool(m) => write!(f, "thread pool: {m}"),
        }
    }
}

impl std::error::Error for CampaignError {}

impl From<DeformError> for CampaignError {
    fn from(e: DeformError) -> Self {
        CampaignError::Deform(e)
    }
}

/// One drawn retarget.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Case {
    /// Position in the campaign (0-based).
    pub index: usize,
    /// Index of the entry among the usable ones.
    pub entry_index: usize,
    /// The entry's name.
    pub entry: String,
    /// The goal.
    pub goal: Goal,
    /// Seed of this retarget's random disturbances.
    pub sim_seed: u64,
}

/// The torque bounds compared with the simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum BoundKind {
    /// The paper's scalar (34) (`tau_paper`), against every joint.
    PaperScalar,
    /// The paper-style bound per joint with the row constants (`tau_paper_joint`).
    PaperJoint,
    /// The sound per-joint bound with global constants (`local_constants(false)`).
    SoundGlobal,
    /// The sound per-joint bound with local constants (the default, the verdict's bound).
    SoundLocal,
    /// The same without the mean-value form and the refinement (`mean_value(false)`,
    /// `refine_budget(0)`): the default before issue 13, for the before/after figures.
    SoundPlain,
}

impl BoundKind {
    /// Every kind, in table order.
    pub const ALL: [BoundKind; 5] = [
        BoundKind::PaperScalar,
        BoundKind::PaperJoint,
        BoundKind::SoundGlobal,
        BoundKind::SoundLocal,
        BoundKind::SoundPlain,
    ];

    /// Table label.
    pub fn label(self) -> &'static str {
        match self {
            BoundKind::PaperScalar => "paper scalar (34)",
            BoundKind::PaperJoint => "paper per joint (34)",
            BoundKind::SoundGlobal => "sound per joint, global constants",
            BoundKind::SoundLocal => "sound per joint, local constants (default)",
            BoundKind::SoundPlain => {
                "sound per joint, local, plain (no mean-value form, no refinement: before)"
            }
        }
    }

    /// A sound kind's violation is a bug; a paper kind's is a known fault (docs/method.md §5).
    pub fn is_sound(self) -> bool {
        matches!(
            self,
            BoundKind::SoundGlobal | BoundKind::SoundLocal | BoundKind::SoundPlain
        )
    }

    /// Per grid interval and joint, this kind's bound from the local, global and plain reports.
    fn bounds(self, local: &Report, global: &Report, plain: &Report) -> Vec<[f64; 3]> {
        let pick =
            |r: &Report, f: &dyn Fn(&deform::IntervalReport) -> [f64; 3]| r.intervals.iter().map(f).collect();
        match self {
            BoundKind::PaperScalar => pick(local, &|i| [i.tau_paper; 3]),
            BoundKind::PaperJoint => pick(local, &|i| i.tau_paper_joint),
            BoundKind::SoundGlobal => pick(global, &|i| i.tau_sound),
            BoundKind::SoundLocal => pick(local, &|i| i.tau_sound),
            BoundKind::SoundPlain => pick(plain, &|i| i.tau_sound),
        }
    }
}

/// A simulated torque above a bound: the whole case, to reproduce it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Violation {
    /// Which bound.
    pub kind: BoundKind,
    /// The retarget.
    pub case: Case,
    /// d_bar (N m).
    pub d_bar: f64,
    /// The disturbance model that reached the maximum.
    pub disturbance: String,
    /// Grid interval index.
    pub interval: usize,
    /// Interval start (s).
    pub t0: f64,
    /// Interval end (s).
    pub t1: f64,
    /// Joint (0-based).
    pub joint: usize,
    /// The bound (N m).
    pub bound: f64,
    /// Simulated max |tau_joint| on the interval (N m).
    pub simulated: f64,
    /// The interpolation slack added as margin (N m).
    pub slack: f64,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let g = &self.case.goal;
        write!(
            f,
            "VIOLATION of {}: retarget #{} (entry `{}`), goal start {:?}, end {:?}, t_h {:?}; d_bar {} N m, \
             disturbance `{}` (random seed {}); interval {} [{:.6}, {:.6}] s, joint {}: bound {:.9} N m < \
             simulated {:.9} N m (+ slack {:.3e})",
            self.kind.label(),
            self.case.index,
            self.case.entry,
            g.start,
            g.end,
            g.motion_time,
            self.d_bar,
            self.disturbance,
            self.case.sim_seed,
            self.interval,
            self.t0,
            self.t1,
            self.joint + 1,
            self.bound,
            self.simulated,
            self.slack
        )
    }
}

/// One bound kind on one retarget at one d_bar, against one group of simulations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct KindOutcome {
    /// The binding joint (smallest relative margin, over all intervals).
    pub binding_joint: usize,
    /// The interval where that margin is smallest.
    pub binding_interval: usize,
    /// max over intervals of the bound / max over intervals of the simulated torque, on the
    /// binding joint.
    pub ratio_joint: f64,
    /// bound / simulated on the binding interval and joint.
    pub ratio_interval: f64,
    /// Every bound within its limit (kinematics are proven for every campaign retarget).
    pub feasible: bool,
    /// (interval, joint) cells with simulated + slack > bound.
    pub violations: usize,
    /// (interval, joint) cells with simulated > bound.
    pub violations_strict: usize,
}

/// One retarget at one d_bar.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DbarOutcome {
    /// d_bar (N m).
    pub d_bar: f64,
    /// Models of the reduced set run (including `none`).
    pub reduced_models: usize,
    /// Interval inverse-dynamics evaluations of the local check (its cost).
    pub evaluations: u32,
    /// Of those, the evaluations its refinement spent.
    pub refine_evaluations: u32,
    /// Wall time of the local check of the deformed motion, in process (s).
    pub query_seconds: f64,
    /// The same for the plain check ([`BoundKind::SoundPlain`]).
    pub plain_query_seconds: f64,
    /// The local check's verdict was undecided within its budget ([`Report::undecided`]).
    pub undecided: bool,
    /// The local check found the motion infeasible in fact ([`Report::infeasible_in_fact`]).
    pub in_fact: bool,
    /// The simulated margin: min over joints of (tau_max,i - the largest simulated |tau_i|
    /// over every model run and every interval) / tau_max,i.
    pub simulated_margin: f64,
    /// Simulations run (reduced and, on the subset, full).
    pub simulations: usize,
    /// Per [`BoundKind::ALL`], against the reduced set (violations: against every model).
    pub kinds: Vec<KindOutcome>,
    /// On the full-set subset: per kind, against the full set only.
    pub full: Option<Vec<KindOutcome>>,
    /// On the subset: on the sound local bound's binding joint, the reduced set's max
    /// simulated torque / the full set's.
    pub reduced_over_full: Option<f64>,
    /// Simulated |e| or |edot| above the report's sound tracking bounds (model names).
    pub tracking_violations: Vec<String>,
    /// Simulations that failed (a kinematically proven motion should never fail).
    pub failures: Vec<String>,
    /// Cells where the closed-interval measurement (`sim::max_abs_torque_per_interval` +
    /// `sim::interpolation_slack`) exceeds the sound local bound: not a bound violation
    /// (see [`sim::interval_maxima`]), kept to show what that measurement would claim.
    pub closed_interval_exceedances: usize,
}

/// Everything about one retarget.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RetargetOutcome {
    /// The retarget.
    pub case: Case,
    /// Motion time t_h (s).
    pub motion_time: f64,
    /// Grid intervals.
    pub intervals: usize,
    /// One per d_bar of the config.
    pub per_d_bar: Vec<DbarOutcome>,
    /// Violations of any bound (paper kinds: at most a few per retarget).
    pub violations: Vec<Violation>,
}

/// Goals drawn but not evaluated.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Skipped {
    /// Retargeting refused the goal (a boundary pose outside the workspace).
    pub deform_error: usize,
    /// The checker could not prove the deformed motion inside the workspace (Workspace
    /// verdict; its torque bound is infinite there, so nothing to test).
    pub workspace: usize,
    /// Of those, how many have a sampled point outside the workspace (certainly infeasible;
    /// the rest failed the proof at the bisection depth).
    pub workspace_certain: usize,
    /// Library entries without a usable trajectory.
    pub unusable_entries: usize,
}

/// Nearest-rank quantiles of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quantiles {
    /// Sample size.
    pub n: usize,
    /// Smallest value.
    pub min: f64,
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest value.
    pub max: f64,
}

impl Quantiles {
    /// Quantiles of `v` (NaN-free sort by total order; all NaN for an empty sample).
    pub fn of(v: &[f64]) -> Self {
        let s = sorted(v);
        let q = |p: f64| nearest_rank(&s, p);
        Self {
            n: s.len(),
            min: q(0.0),
            median: q(0.5),
            p95: q(0.95),
            max: q(1.0),
        }
    }
}

/// `v` sorted by total order (so a NaN cannot disorder the sample).
fn sorted(v: &[f64]) -> Vec<f64> {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s
}

/// The nearest-rank `p`-quantile of a sorted sample (NaN for an empty one): the one rule
/// [`Quantiles`] and [`TimeQuantiles`] share.
fn nearest_rank(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        f64::NAN
    } else {
        sorted[((sorted.len() - 1) as f64 * p).round() as usize]
    }
}

/// One bound kind over the campaign at one d_bar.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KindSummary {
    /// The kind.
    pub kind: BoundKind,
    /// (retarget, interval, joint) cells with simulated + slack > bound.
    pub violations: usize,
    /// Cells with simulated > bound.
    pub violations_strict: usize,
    /// Retargets with at least one violation.
    pub retargets_violated: usize,
    /// Retargets this bound calls feasible.
    pub feasible: usize,
    /// bound / simulated on the binding joint.
    pub ratio_joint: Quantiles,
    /// bound / simulated on the binding interval.
    pub ratio_interval: Quantiles,
}

/// The default check's power at one simulated margin m: of the retargets whose simulated
/// worst torque is at most (1 - m) tau_max on every joint, how many it proves feasible.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Power {
    /// The margin m (fraction of tau_max).
    pub margin: f64,
    /// Retargets with a simulated margin of at least m.
    pub eligible: usize,
    /// Of those, proven feasible by the local (default) check.
    pub proven: usize,
    /// Of those, undecided within the refinement budget.
    pub undecided: usize,
}

impl Power {
    /// proven / eligible (NaN when none is eligible).
    pub fn fraction(&self) -> f64 {
        self.proven as f64 / self.eligible as f64
    }
}

/// The simulated margins the power is reported at (issue 13).
pub const POWER_MARGINS: [f64; 3] = [0.10, 0.05, 0.02];

/// Quantiles of the in-process query time (s), nearest rank.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TimeQuantiles {
    /// Sample size.
    pub n: usize,
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

impl TimeQuantiles {
    /// Of `v` (NaN for an empty sample).
    pub fn of(v: &[f64]) -> Self {
        let s = sorted(v);
        let q = |p: f64| nearest_rank(&s, p);
        Self {
            n: s.len(),
            median: q(0.5),
            p95: q(0.95),
            p99: q(0.99),
            max: q(1.0),
        }
    }
}

/// The full-set subset at one d_bar.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FullSummary {
    /// Retargets of the subset.
    pub retargets: usize,
    /// Full-set simulations.
    pub simulations: usize,
    /// Per kind, against the full set only (violations: against every model run).
    pub kinds: Vec<KindSummary>,
    /// Reduced set's max / full set's max on the sound local binding joint.
    pub reduced_over_full: Quantiles,
}

/// The campaign at one d_bar.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DbarSummary {
    /// d_bar (N m).
    pub d_bar: f64,
    /// Simulations run.
    pub simulations: usize,
    /// Mean reduced-set size per retarget.
    pub reduced_models_mean: f64,
    /// Mean interval evaluations per local check.
    pub evaluations_mean: f64,
    /// Mean evaluations the local check's refinement spent.
    pub refine_evaluations_mean: f64,
    /// The local check's power at each of [`POWER_MARGINS`].
    pub power: Vec<Power>,
    /// The plain check's ([`BoundKind::SoundPlain`], before issue 13).
    pub power_plain: Vec<Power>,
    /// Local checks undecided within budget / infeasible in fact.
    pub undecided: usize,
    /// Local checks that found the motion infeasible in fact.
    pub in_fact: usize,
    /// In-process time of every local check.
    pub query_time: TimeQuantiles,
    /// Of the decided ones (proven feasible or infeasible in fact).
    pub query_time_decided: TimeQuantiles,
    /// In-process time of every plain check.
    pub query_time_plain: TimeQuantiles,
    /// Per [`BoundKind::ALL`].
    pub kinds: Vec<KindSummary>,
    /// The full-set subset, if any.
    pub full: Option<FullSummary>,
    /// Simulated tracking errors above the sound tracking bounds.
    pub tracking_violations: usize,
    /// Failed simulations.
    pub failures: usize,
    /// Cells where the closed-interval measurement exceeds the sound local bound
    /// ([`DbarOutcome::closed_interval_exceedances`]).
    pub closed_interval_exceedances: usize,
}

/// The campaign's answer.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CampaignResult {
    /// The settings.
    pub config: Config,
    /// Usable entries.
    pub entries: usize,
    /// Retargets evaluated.
    pub retargets: usize,
    /// Goals drawn in all.
    pub attempts: usize,
    /// Goals and entries skipped.
    pub skipped: Skipped,
    /// Simulations run in all.
    pub simulations: usize,
    /// Wall time of the whole campaign (s).
    pub wall_seconds: f64,
    /// Worker threads used.
    pub threads: usize,
    /// One per d_bar.
    pub summaries: Vec<DbarSummary>,
    /// Every violation of a sound bound (must be empty), then the paper kinds' (capped per
    /// retarget).
    pub violations: Vec<Violation>,
    /// Per retarget.
    pub outcomes: Vec<RetargetOutcome>,
}

impl CampaignResult {
    /// Violations of the sound bounds (bugs).
    pub fn sound_violations(&self) -> impl Iterator<Item = &Violation> {
        self.violations.iter().filter(|v| v.kind.is_sound())
    }
}

/// A library entry from a solved trajectory: the offline summaries computed here, the
/// solver record marked as given. For a campaign on a trajectory that is not in a file.
pub fn entry_from_trajectory(
    arm: &Planar3,
    name: &str,
    problem: OcpProblem,
    trajectory: Trajectory,
    solve: SolveRecord,
) -> Result<Entry, DeformError> {
    let intervals: Vec<IntervalSummary> = deform::summarize_intervals(arm, &trajectory)?;
    Ok(Entry {
        name: name.to_string(),
        problem,
        problem_hash: [0; 32],
        status: EntryStatus::Solved,
        solve,
        trajectory: Some(trajectory),
        intervals,
        optimality: library::Optimality::default(),
    })
}

/// An entry prepared for deformation.
struct Prepared {
    name: String,
    stored: StoredTrajectory,
}

/// The usable (solved, well-formed) entries and how many were not.
fn prepare(entries: &[Entry]) -> (Vec<Prepared>, usize) {
    let mut out = Vec::new();
    let mut bad = 0;
    for e in entries {
        let solved = matches!(e.status, EntryStatus::Solved);
        match StoredTrajectory::from_entry(e) {
            Ok(stored) if solved => out.push(Prepared {
                name: e.name.clone(),
                stored,
            }),
            _ => bad += 1,
        }
    }
    (out, bad)
}

/// Uniform in [-a, a] (inclusive, so a = 0 is allowed).
fn sym(rng: &mut ChaCha8Rng, a: f64) -> f64 {
    rng.random_range(-a..=a)
}

/// A goal around `stored` (see [`Perturbation`]).
fn draw_goal(rng: &mut ChaCha8Rng, stored: &StoredTrajectory, p: &Perturbation) -> Goal {
    let move_start = rng.random_bool(p.start_probability);
    let move_time = rng.random_bool(p.time_probability);
    let tf = stored.tf();
    let t_h = if move_time {
        tf * rng.random_range(p.time_factor.0..=p.time_factor.1)
    } else {
        tf
    };
    let r = tf / t_h;
    let (s, e) = (stored.start(), stored.end());
    let end = [
        e[0] + sym(rng, p.end_position),
        e[1] + sym(rng, p.end_position),
        e[2] + sym(rng, p.end_angle),
        r * e[3] + sym(rng, p.end_velocity),
        r * e[4] + sym(rng, p.end_velocity),
        r * e[5] + sym(rng, p.end_angular_velocity),
    ];
    let mut goal = Goal::to_end(end);
    if move_start {
        goal = goal.with_start([
            s[0] + sym(rng, p.start_position),
            s[1] + sym(rng, p.start_position),
            s[2] + sym(rng, p.start_angle),
            r * s[3] + sym(rng, p.start_velocity),
            r * s[4] + sym(rng, p.start_velocity),
            r * s[5] + sym(rng, p.start_velocity),
        ]);
    }
    if move_time {
        goal = goal.with_motion_time(t_h);
    }
    goal
}

/// Draws `cfg.retargets` goals whose deformation the checker proves inside the workspace.
fn draw_cases(
    entries: &[Prepared],
    checker: &Checker,
    cfg: &Config,
    skipped: &mut Skipped,
) -> Result<(Vec<Case>, usize), CampaignError> {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let max_attempts = cfg
        .retargets
        .saturating_mul(cfg.max_attempts_factor.max(1))
        .max(1);
    let mut cases = Vec::with_capacity(cfg.retargets);
    let mut attempts = 0;
    let mut report = Report::default();
    while cases.len() < cfg.retargets {
        if attempts >= max_attempts {
            return Err(CampaignError::TooManySkips {
                found: cases.len(),
                attempts,
            });
        }
        attempts += 1;
        let entry_index = rng.random_range(0..entries.len());
        let goal = draw_goal(&mut rng, &entries[entry_index].stored, &cfg.perturbation);
        let sim_seed: u64 = rng.random();
        match checker.check_into(&entries[entry_index].stored, &goal, &mut report) {
            Err(_) => skipped.deform_error += 1,
            Ok(()) if !report.kinematic_ok => {
                skipped.workspace += 1;
                if matches!(report.verdict, deform::Verdict::Workspace { certain: true, .. }) {
                    skipped.workspace_certain += 1;
                }
            }
            Ok(()) => cases.push(Case {
                index: cases.len(),
                entry_index,
                entry: entries[entry_index].name.clone(),
                goal,
                sim_seed,
            }),
        }
    }
    Ok((cases, attempts))
}

/// Per grid interval and joint, the largest simulated |tau_i| over a group of models (sim's
/// [`sim::IntervalMaxima`], the same fold `deform --simulate` uses), and what else the
/// campaign records of the group.
#[derive(Debug, Clone)]
struct Worst {
    maxima: sim::IntervalMaxima,
    /// The closed-interval measurement (`sim::max_abs_torque_per_interval` +
    /// `sim::interpolation_slack`), for the record only.
    closed: Vec<[f64; 3]>,
    simulations: usize,
    tracking_violations: Vec<String>,
    failures: Vec<String>,
}

/// `!(v <= m)`-style max, so NaN sticks.
fn nan_max(m: &mut f64, v: f64) {
    if !(v <= *m) {
        *m = v;
    }
}

impl Worst {
    fn new(intervals: usize) -> Self {
        Self {
            maxima: sim::IntervalMaxima::new(intervals),
            closed: vec![[0.0; 3]; intervals],
            simulations: 0,
            tracking_violations: Vec::new(),
            failures: Vec::new(),
        }
    }

    /// Folds one model's per-interval maxima in.
    fn add(&mut self, name: &str, max: &[[f64; 3]], slack: &[[f64; 3]], closed: &[[f64; 3]]) {
        self.maxima.add(name, max, slack);
        for (c, v) in self.closed.iter_mut().zip(closed) {
            for i in 0..3 {
                nan_max(&mut c[i], v[i]);
            }
        }
    }

    /// The cellwise max of two groups (names re-indexed).
    fn union(&self, other: &Worst) -> Worst {
        let mut u = self.clone();
        u.maxima = self.maxima.union(&other.maxima);
        u.simulations += other.simulations;
        u.tracking_violations
            .extend(other.tracking_violations.iter().cloned());
        u.failures.extend(other.failures.iter().cloned());
        for (c, v) in u.closed.iter_mut().zip(&other.closed) {
            for i in 0..3 {
                nan_max(&mut c[i], v[i]);
            }
        }
        u
    }
}

/// Simulates every model of `models` and folds it into `worst`, checking the tracking error
/// against the report's sound bounds on the way.
fn run_models(
    arm: &Planar3,
    reference: &DeformedReference<'_>,
    models: &[NamedDisturbance],
    dt: f64,
    report: &Report,
    worst: &mut Worst,
) {
    let knots = report.grid_knots();
    let pieces: Vec<usize> = report.intervals.iter().map(|i| i.piece).collect();
    for m in models {
        let mut model = m.model.clone();
        worst.simulations += 1;
        match sim::simulate(arm, reference, &sim::Gains::PAPER, &mut model, dt) {
            Ok(rec) => {
                let (e, ed) = (rec.max_abs_error(), rec.max_abs_error_rate());
                let tr = &report.tracking;
                // the same relative slack as the deform crate's own soundness test: RK4 error
                let over = (0..3).any(|i| {
                    !(e[i] <= tr.e[i] * (1.0 + 1e-9) + 1e-12) || !(ed[i] <= tr.edot[i] * (1.0 + 1e-9) + 1e-12)
                });
                if over {
                    worst.tracking_violations.push(format!(
                        "{}: |e| {e:?} vs bound {:?}, |edot| {ed:?} vs bound {:?}",
                        m.name, tr.e, tr.edot
                    ));
                }
                let (max, slack) =
                    sim::interval_maxima(arm, &sim::Gains::PAPER, reference, &rec, &knots, &pieces);
                let cs = sim::interpolation_slack(&rec);
                let closed: Vec<[f64; 3]> = sim::max_abs_torque_per_interval(&rec, &knots)
                    .iter()
                    .map(|p| std::array::from_fn(|i| p[i] + cs[i]))
                    .collect();
                worst.add(&m.name, &max, &slack, &closed);
            }
            Err(err) => worst.failures.push(format!("{}: {err}", m.name)),
        }
    }
}

/// The reduced disturbance set of one retarget at d_bar > 0 (`none` is run before it, and
/// its torques choose the aimed models):
///
/// - `sign(tau)`, `-sign(tau)`: state feedback with and against the commanded torque;
/// - two seeded random bang-bangs (mean dwell 10 ms and 50 ms, around the loop's ~30 ms
///   time constant);
/// - `worst-tau[jN]@peak` per joint: the linearised worst case for |tau_N| where the
///   nominal torque peaks over the whole motion (where the binding-joint maximum is);
/// - `worst-tau[jN]@peak[a,b]` for every `(joint, interval)` of `targets`: the same adversary
///   aimed inside one grid interval (see [`aim_targets`] for which ones).
///
/// The constant corners and the error-targeted models of the standard set are left out: a
/// torque bound is attacked hardest by the torque-targeted worst case, which beats any
/// constant by ~1 + 2/e^2 (sim's disturbance docs); the full-set subset checks that choice.
pub fn reduced_set(
    d_bar: f64,
    seed: u64,
    knots: &[f64],
    targets: &[(usize, usize)],
) -> Vec<NamedDisturbance> {
    let mut set = Vec::new();
    for (polarity, name) in [(1.0, "sign(tau)"), (-1.0, "-sign(tau)")] {
        set.push(NamedDisturbance {
            name: name.into(),
            model: DisturbanceModel::Feedback(SignFeedback {
                d_bar,
                signal: Signal::Torque,
                polarity,
            }),
        });
    }
    for (k, dwell) in [0.01, 0.05].into_iter().enumerate() {
        set.push(NamedDisturbance {
            name: format!("random(dwell={:.0}ms)", dwell * 1e3),
            model: DisturbanceModel::Random(RandomBangBang::new(d_bar, dwell, seed.wrapping_add(k as u64))),
        });
    }
    let worst = |joint: usize, at: At, label: String| NamedDisturbance {
        name: format!("worst-tau[j{}]@{label}", joint + 1),
        model: DisturbanceModel::WorstCase(WorstCase::new(d_bar, Target::Torque, joint, at, 1.0)),
    };
    for j in 0..3 {
        let whole = At::NominalPeak {
            from: 0.0,
            to: f64::INFINITY,
        };
        set.push(worst(j, whole, "peak".into()));
    }
    for &(j, n) in targets {
        let (a, b) = (knots[n], knots[n + 1]);
        set.push(worst(
            j,
            At::NominalPeak { from: a, to: b },
            format!("peak[{a:.4},{b:.4}](#{n})"),
        ));
    }
    set
}

/// The full set of one retarget: sim's standard set plus one worst-case torque model per
/// grid interval and joint ([`DisturbanceSet::worst_torque_per_interval`]).
pub fn full_set(d_bar: f64, seed: u64, knots: &[f64]) -> Vec<NamedDisturbance> {
    let mut set = DisturbanceSet::standard(d_bar, seed).entries;
    set.extend(DisturbanceSet::worst_torque_per_interval(d_bar, knots).entries);
    set
}

/// Which (joint, interval) cells get an aimed worst case: per joint, the binding interval of
/// the local and of the global sound bound (largest bound), the `per_joint` intervals with
/// the smallest gap between the local bound and the undisturbed torque `nominal` (where a
/// disturbance most easily crosses the bound), and the one with the smallest ratio.
pub fn aim_targets(
    local: &[[f64; 3]],
    global: &[[f64; 3]],
    nominal: &[[f64; 3]],
    per_joint: usize,
) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    let mut push = |c: (usize, usize)| {
        if !out.contains(&c) {
            out.push(c);
        }
    };
    let argmax = |b: &[[f64; 3]], j: usize| {
        (0..b.len())
            .max_by(|&x, &y| b[x][j].total_cmp(&b[y][j]))
            .unwrap_or(0)
    };
    for j in 0..3 {
        push((j, argmax(local, j)));
        push((j, argmax(global, j)));
        let mut by_gap: Vec<usize> = (0..local.len()).collect();
        by_gap.sort_by(|&x, &y| (local[x][j] - nominal[x][j]).total_cmp(&(local[y][j] - nominal[y][j])));
        for &n in by_gap.iter().take(per_joint) {
            push((j, n));
        }
        let ratio = |n: usize| local[n][j] / nominal[n][j].max(1e-12);
        if let Some(n) = (0..local.len()).min_by(|&x, &y| ratio(x).total_cmp(&ratio(y))) {
            push((j, n));
        }
    }
    out
}

/// One bound kind against one group of simulations.
fn outcome(
    bounds: &[[f64; 3]],
    sim: &[[f64; 3]],
    with_slack: &[[f64; 3]],
    tau_max: &[f64; 3],
) -> KindOutcome {
    let (mut rel, mut bn, mut bj) = (f64::NEG_INFINITY, 0, 0);
    for (n, b) in bounds.iter().enumerate() {
        for i in 0..3 {
            let r = b[i] / tau_max[i];
            if r > rel || r.is_nan() {
                (rel, bn, bj) = (r, n, i);
            }
        }
    }
    let col_max = |v: &[[f64; 3]], j: usize| v.iter().fold(0.0f64, |m, x| m.max(x[j]));
    let violations = sim::exceedances(bounds, with_slack).count();
    let violations_strict = sim::exceedances(bounds, sim).count();
    KindOutcome {
        binding_joint: bj,
        binding_interval: bn,
        ratio_joint: col_max(bounds, bj) / col_max(sim, bj),
        ratio_interval: bounds[bn][bj] / sim[bn][bj],
        feasible: rel <= 1.0,
        violations,
        violations_strict,
    }
}

/// At most this many violation records of a paper kind per retarget and d_bar (they are
/// expected and would swamp the output; the counts are exact).
const PAPER_CASES: usize = 3;

/// Shared, read-only state of a campaign run.
struct Context<'a> {
    arm: &'a Planar3,
    entries: &'a [Prepared],
    /// Per d_bar: (local, global) checkers.
    checkers: Vec<(f64, Checker, Checker, Checker)>,
    cfg: &'a Config,
}

/// Evaluates one retarget at every d_bar.
fn evaluate(ctx: &Context<'_>, case: &Case) -> RetargetOutcome {
    let stored = &ctx.entries[case.entry_index].stored;
    let tau_max = ctx.arm.tau_max;
    let mut out = RetargetOutcome {
        case: case.clone(),
        motion_time: 0.0,
        intervals: 0,
        per_d_bar: Vec::new(),
        violations: Vec::new(),
    };
    for (d_bar, local_c, global_c, plain_c) in &ctx.checkers {
        let d_bar = *d_bar;
        // drawn goals retarget by construction (the draw checked them)
        let d = local_c
            .retarget(stored, &case.goal)
            .expect("a drawn goal retargets");
        let (mut local, mut global) = (Report::default(), Report::default());
        let started = Instant::now();
        local_c.check_deformed(&d, &mut local);
        let query_seconds = started.elapsed().as_secs_f64();
        global_c.check_deformed(&d, &mut global);
        let mut plain = Report::default();
        let started = Instant::now();
        plain_c.check_deformed(&d, &mut plain);
        let plain_query_seconds = started.elapsed().as_secs_f64();
        let knots = local.grid_knots();
        assert_eq!(knots, global.grid_knots(), "both checks share the grid");
        out.motion_time = local.motion_time;
        out.intervals = local.intervals.len();
        let reference = DeformedReference::new(ctx.arm, &d);
        let none = [NamedDisturbance {
            name: "none".into(),
            model: DisturbanceModel::None,
        }];
        let mut reduced = Worst::new(knots.len() - 1);
        run_models(ctx.arm, &reference, &none, ctx.cfg.dt, &local, &mut reduced);
        let bounds: Vec<Vec<[f64; 3]>> = BoundKind::ALL
            .iter()
            .map(|k| k.bounds(&local, &global, &plain))
            .collect();
        // at d_bar = 0 every model is the undisturbed run: `none` is the whole set
        if d_bar > 0.0 {
            let targets = aim_targets(&bounds[3], &bounds[2], &reduced.maxima.max, ctx.cfg.aim_per_joint);
            let set = reduced_set(d_bar, case.sim_seed, &knots, &targets);
            run_models(ctx.arm, &reference, &set, ctx.cfg.dt, &local, &mut reduced);
        }
        let reduced_models = reduced.simulations;
        let full_here =
            d_bar > 0.0 && ctx.cfg.full_every > 0 && case.index.is_multiple_of(ctx.cfg.full_every);
        let full = full_here.then(|| {
            let mut w = Worst::new(knots.len() - 1);
            let set = full_set(d_bar, case.sim_seed, &knots);
            run_models(ctx.arm, &reference, &set, ctx.cfg.dt, &local, &mut w);
            w
        });
        let all = match &full {
            Some(f) => reduced.union(f),
            None => reduced.clone(),
        };
        let mut kinds = Vec::new();
        for (k, kind) in BoundKind::ALL.iter().enumerate() {
            let b = &bounds[k];
            let mut o = outcome(b, &reduced.maxima.max, &reduced.maxima.with_slack, &tau_max);
            // violations count against every model run on this retarget
            let u = outcome(b, &all.maxima.max, &all.maxima.with_slack, &tau_max);
            (o.violations, o.violations_strict) = (u.violations, u.violations_strict);
            kinds.push(o);
            let mut listed = 0;
            let m = &all.maxima;
            for (n, i) in sim::exceedances(b, &m.with_slack) {
                if kind.is_sound() || listed < PAPER_CASES {
                    listed += 1;
                    out.violations.push(Violation {
                        kind: *kind,
                        case: case.clone(),
                        d_bar,
                        disturbance: m.names[m.slack_model[n][i]].clone(),
                        interval: n,
                        t0: knots[n],
                        t1: knots[n + 1],
                        joint: i,
                        bound: b[n][i],
                        simulated: m.max[n][i],
                        slack: m.slack[n][i],
                    });
                }
            }
        }
        let (full_kinds, reduced_over_full) = match &full {
            Some(f) => {
                let ks: Vec<KindOutcome> = bounds
                    .iter()
                    .map(|b| {
                        let mut o = outcome(b, &f.maxima.max, &f.maxima.with_slack, &tau_max);
                        (o.violations, o.violations_strict) = (0, 0);
                        o
                    })
                    .collect();
                let j = kinds[3].binding_joint;
                let col = |v: &[[f64; 3]]| v.iter().fold(0.0f64, |m, x| m.max(x[j]));
                (Some(ks), Some(col(&reduced.maxima.max) / col(&f.maxima.max)))
            }
            None => (None, None),
        };
        let mut tracking_violations = all.tracking_violations.clone();
        tracking_violations.sort();
        tracking_violations.dedup();
        let simulated_margin = (0..3).fold(f64::INFINITY, |m, i| {
            let peak = all.maxima.max.iter().fold(0.0f64, |p, x| p.max(x[i]));
            m.min((tau_max[i] - peak) / tau_max[i])
        });
        out.per_d_bar.push(DbarOutcome {
            d_bar,
            reduced_models,
            evaluations: local.evaluations,
            refine_evaluations: local.refinement.evaluations,
            query_seconds,
            plain_query_seconds,
            undecided: local.undecided(),
            in_fact: local.infeasible_in_fact(),
            simulated_margin,
            simulations: all.simulations,
            kinds,
            full: full_kinds,
            reduced_over_full,
            tracking_violations,
            failures: all.failures.clone(),
            closed_interval_exceedances: sim::exceedances(&bounds[3], &all.closed).count(),
        });
    }
    out
}

/// Folds per-retarget outcomes of one kind into a summary.
fn summarize_kind(kind: BoundKind, outs: &[&KindOutcome]) -> KindSummary {
    KindSummary {
        kind,
        violations: outs.iter().map(|o| o.violations).sum(),
        violations_strict: outs.iter().map(|o| o.violations_strict).sum(),
        retargets_violated: outs.iter().filter(|o| o.violations > 0).count(),
        feasible: outs.iter().filter(|o| o.feasible).count(),
        ratio_joint: Quantiles::of(&outs.iter().map(|o| o.ratio_joint).collect::<Vec<_>>()),
        ratio_interval: Quantiles::of(&outs.iter().map(|o| o.ratio_interval).collect::<Vec<_>>()),
    }
}

/// The power of the sound kind at `kind` ([`BoundKind::ALL`]'s index) at each of
/// [`POWER_MARGINS`] (undecided: the default check's, for that kind only).
fn power(per: &[&DbarOutcome], kind: usize) -> Vec<Power> {
    POWER_MARGINS
        .iter()
        .map(|&m| {
            let el: Vec<&&DbarOutcome> = per.iter().filter(|p| p.simulated_margin >= m).collect();
            Power {
                margin: m,
                eligible: el.len(),
                proven: el.iter().filter(|p| p.kinds[kind].feasible).count(),
                undecided: if kind == 3 {
                    el.iter().filter(|p| p.undecided).count()
                } else {
                    0
                },
            }
        })
        .collect()
}

/// The summary at the `k`-th d_bar.
fn summarize(outcomes: &[RetargetOutcome], k: usize, d_bar: f64) -> DbarSummary {
    let per: Vec<&DbarOutcome> = outcomes.iter().map(|o| &o.per_d_bar[k]).collect();
    let kinds = BoundKind::ALL
        .iter()
        .enumerate()
        .map(|(q, &kind)| summarize_kind(kind, &per.iter().map(|p| &p.kinds[q]).collect::<Vec<_>>()))
        .collect();
    let subset: Vec<&&DbarOutcome> = per.iter().filter(|p| p.full.is_some()).collect();
    let full = (!subset.is_empty()).then(|| FullSummary {
        retargets: subset.len(),
        simulations: subset.iter().map(|p| p.simulations - p.reduced_models).sum(),
        kinds: BoundKind::ALL
            .iter()
            .enumerate()
            .map(|(q, &kind)| {
                let mut s = summarize_kind(
                    kind,
                    &subset
                        .iter()
                        .map(|p| &p.full.as_ref().expect("subset")[q])
                        .collect::<Vec<_>>(),
                );
                // violations of the subset against every model run there
                s.violations = subset.iter().map(|p| p.kinds[q].violations).sum();
                s.violations_strict = subset.iter().map(|p| p.kinds[q].violations_strict).sum();
                s.retargets_violated = subset.iter().filter(|p| p.kinds[q].violations > 0).count();
                s
            })
            .collect(),
        reduced_over_full: Quantiles::of(
            &subset
                .iter()
                .filter_map(|p| p.reduced_over_full)
                .collect::<Vec<_>>(),
        ),
    });
    DbarSummary {
        d_bar,
        simulations: per.iter().map(|p| p.simulations).sum(),
        reduced_models_mean: per.iter().map(|p| p.reduced_models as f64).sum::<f64>()
            / per.len().max(1) as f64,
        evaluations_mean: per.iter().map(|p| p.evaluations as f64).sum::<f64>() / per.len().max(1) as f64,
        refine_evaluations_mean: per.iter().map(|p| p.refine_evaluations as f64).sum::<f64>()
            / per.len().max(1) as f64,
        power: power(&per, 3),
        power_plain: power(&per, 4),
        undecided: per.iter().filter(|p| p.undecided).count(),
        in_fact: per.iter().filter(|p| p.in_fact).count(),
        query_time: TimeQuantiles::of(&per.iter().map(|p| p.query_seconds).collect::<Vec<_>>()),
        query_time_plain: TimeQuantiles::of(&per.iter().map(|p| p.plain_query_seconds).collect::<Vec<_>>()),
        query_time_decided: TimeQuantiles::of(
            &per.iter()
                .filter(|p| p.kinds[3].feasible || p.in_fact)
                .map(|p| p.query_seconds)
                .collect::<Vec<_>>(),
        ),
        kinds,
        full,
        tracking_violations: per.iter().map(|p| p.tracking_violations.len()).sum(),
        failures: per.iter().map(|p| p.failures.len()).sum(),
        closed_interval_exceedances: per.iter().map(|p| p.closed_interval_exceedances).sum(),
    }
}

/// The retargets a campaign with `cfg` evaluates, drawn exactly as [`run`] draws them (the
/// same cases in the same order for a seed) but not simulated: for replaying them elsewhere,
/// e.g. through the `deform` binary (`examples/retargets.rs`). [`Case::entry_index`] counts
/// the usable entries only; [`Case::entry`] names the library entry.
pub fn draw(
    arm: &Planar3,
    constants: &Arc<WorkspaceConstants>,
    entries: &[Entry],
    cfg: &Config,
) -> Result<Vec<Case>, CampaignError> {
    let Some(&d_bar) = cfg.d_bars.first() else {
        return Err(CampaignError::BadConfig("the d_bar list is empty".into()));
    };
    let (prepared, _) = prepare(entries);
    if prepared.is_empty() {
        return Err(CampaignError::NoEntries);
    }
    // the goals are drawn with the first d_bar's local checker, as in `run`
    let base = Settings::default().d_bar(d_bar).split(cfg.split.0, cfg.split.1);
    let checker = Checker::new(arm, base, constants.clone())?;
    let (cases, _) = draw_cases(&prepared, &checker, cfg, &mut Skipped::default())?;
    Ok(cases)
}

/// Runs the campaign on `entries` (failed or malformed ones are skipped and counted), with
/// `arm`'s workspace constants `constants` (a library's stored ones, or computed:
/// [`deform::constants::stored_or_computed`]).
pub fn run(
    arm: &Planar3,
    constants: &Arc<WorkspaceConstants>,
    entries: &[Entry],
    cfg: &Config,
) -> Result<CampaignResult, CampaignError> {
    let start = Instant::now();
    if cfg.d_bars.is_empty() || cfg.d_bars.iter().any(|d| !(d.is_finite() && *d >= 0.0)) {
        return Err(CampaignError::BadConfig(format!(
            "d_bar list {:?}: needs finite values >= 0",
            cfg.d_bars
        )));
    }
    if !(cfg.dt > 0.0 && cfg.dt <= sim::MAX_STEP) {
        return Err(CampaignError::BadConfig(format!(
            "dt = {} s: needs 0 < dt <= {} s",
            cfg.dt,
            sim::MAX_STEP
        )));
    }
    let (prepared, unusable) = prepare(entries);
    if prepared.is_empty() {
        return Err(CampaignError::NoEntries);
    }
    let mut skipped = Skipped {
        unusable_entries: unusable,
        ..Skipped::default()
    };
    let mut checkers = Vec::new();
    for &d_bar in &cfg.d_bars {
        let base = Settings::default()
            .d_bar(d_bar)
            .split(cfg.split.0, cfg.split.1)
            .refine_budget(cfg.refine_budget);
        let local = Checker::new(arm, base.clone(), constants.clone())?;
        let global = Checker::new(arm, base.clone().local_constants(false), constants.clone())?;
        let plain = Checker::new(arm, base.mean_value(false).refine_budget(0), constants.clone())?;
        checkers.push((d_bar, local, global, plain));
    }
    let (cases, attempts) = draw_cases(&prepared, &checkers[0].1, cfg, &mut skipped)?;
    let ctx = Context {
        arm,
        entries: &prepared,
        checkers,
        cfg,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cfg.jobs)
        .build()
        .map_err(|e| CampaignError::ThreadPool(e.to_string()))?;
    let threads = pool.current_num_threads();
    let done = AtomicUsize::new(0);
    let step = (cases.len() / 20).max(1);
    let outcomes: Vec<RetargetOutcome> = pool.install(|| {
        cases
            .par_iter()
            .map(|c| {
                let o = evaluate(&ctx, c);
                let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                if cfg.progress && (k.is_multiple_of(step) || k == cases.len()) {
                    eprintln!(
                        "  {k}/{} retargets, {:.0} s",
                        cases.len(),
                        start.elapsed().as_secs_f64()
                    );
                }
                o
            })
            .collect()
    });
    let summaries: Vec<DbarSummary> = cfg
        .d_bars
        .iter()
        .enumerate()
        .map(|(k, &d)| summarize(&outcomes, k, d))
        .collect();
    let mut violations: Vec<Violation> = outcomes
        .iter()
        .flat_map(|o| o.violations.iter().cloned())
        .collect();
    // sound ones first: they are the bugs
    violations.sort_by_key(|v| !v.kind.is_sound());
    Ok(CampaignResult {
        config: cfg.clone(),
        entries: prepared.len(),
        retargets: cases.len(),
        attempts,
        skipped,
        simulations: summaries.iter().map(|s| s.simulations).sum(),
        wall_seconds: start.elapsed().as_secs_f64(),
        threads,
        summaries,
        violations,
        outcomes,
    })
}

/// A ratio for the table: three decimals, or scientific when huge.
fn num(v: f64) -> String {
    if v.is_finite() && v.abs() >= 1000.0 {
        format!("{v:.2e}")
    } else {
        format!("{v:.3}")
    }
}

/// The campaign as markdown, ready for the README: what ran, then one table row per d_bar and
/// bound. `command` is the command line that reproduces it, `library` names the trajectories.
pub fn markdown(r: &CampaignResult, command: &str, library: &str) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let c = &r.config;
    let p = &c.perturbation;
    let _ = writeln!(s, "Reproduce with `{command}`.\n");
    let _ = writeln!(
        s,
        "- Library: {library}, {} usable entries ({} unusable skipped).",
        r.entries, r.skipped.unusable_entries
    );
    let _ = writeln!(
        s,
        "- Goals (seed {}): end position ±{} m, phi ±{} rad, end velocity ±{} m/s, phidot ±{} rad/s \
         (around the time-scaled entry velocities); start moved with probability {} (±{} m, ±{} rad, ±{} m/s); \
         t_h = tf × U[{}, {}] with probability {}.",
        c.seed,
        p.end_position,
        p.end_angle,
        p.end_velocity,
        p.end_angular_velocity,
        p.start_probability,
        p.start_position,
        p.start_angle,
        p.start_velocity,
        p.time_factor.0,
        p.time_factor.1,
        p.time_probability
    );
    let _ = writeln!(
        s,
        "- {} retargets from {} draws; skipped {} goals that retargeting refused (DeformError: pose outside the \
         workspace) and {} whose deformation the checker could not prove inside the workspace (Workspace verdict, \
         infinite torque bound; {} of them certainly outside).",
        r.retargets, r.attempts, r.skipped.deform_error, r.skipped.workspace, r.skipped.workspace_certain
    );
    let _ = writeln!(
        s,
        "- Every retarget runs at d_bar = {:?} N m. At d_bar > 0 the reduced set per retarget is `none`, \
         `±sign(tau)`, two random bang-bangs (10 and 50 ms mean dwell), `worst-tau[jN]@peak` per joint, and \
         `worst-tau[jN]` aimed inside the binding interval of each joint (local and global sound bound), the {} \
         intervals per joint with the smallest gap bound − undisturbed torque and the one with the smallest ratio. \
         At d_bar = 0 every model is the undisturbed run, so `none` alone. {}",
        c.d_bars,
        c.aim_per_joint,
        if c.full_every == 0 {
            "No retarget runs the full set (`--full-every 0`).".to_string()
        } else {
            format!(
                "Every {}th retarget also runs the full set: sim's standard set (43 models) plus `worst-tau` per \
                 interval and joint.",
                c.full_every
            )
        }
    );
    let _ = writeln!(
        s,
        "- Checker: default settings (K = 16, the paper's gains) with split depth {} and tolerance {} of tau_max, \
         refinement budget {} evaluations.",
        c.split.0, c.split.1, c.refine_budget
    );
    let _ = writeln!(
        s,
        "- {} closed-loop simulations (RK4, dt = {} ms) in {:.0} s wall time on {} threads.",
        r.simulations,
        c.dt * 1e3,
        r.wall_seconds,
        r.threads
    );
    let _ = writeln!(
        s,
        "- Violation: simulated max |tau_i| on a grid interval [t0, t1) (samples inside plus the one-sided \
         limits at both ends: the torque jumps at optimal nodes, where the next interval's bound takes over) + \
         interpolation slack (max |second difference| / 8 within the optimal piece) > the bound there, counted \
         per (retarget, interval, joint); in brackets without the slack. Ratios: bound / simulated worst (reduced \
         set) on the binding joint (smallest relative margin; max over intervals on both sides) and on the binding \
         interval.\n"
    );
    let _ = writeln!(
        s,
        "| d_bar (N m) | bound | violations | retargets violated | feasible | ratio, binding joint: median | p95 | max | ratio, binding interval: median | p95 |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for d in &r.summaries {
        for k in &d.kinds {
            let _ = writeln!(
                s,
                "| {} | {} | {} ({}) | {} | {} / {} | {} | {} | {} | {} | {} |",
                d.d_bar,
                k.kind.label(),
                k.violations,
                k.violations_strict,
                k.retargets_violated,
                k.feasible,
                r.retargets,
                num(k.ratio_joint.median),
                num(k.ratio_joint.p95),
                num(k.ratio_joint.max),
                num(k.ratio_interval.median),
                num(k.ratio_interval.p95)
            );
        }
    }
    let _ = writeln!(s);
    for d in &r.summaries {
        let _ = writeln!(
            s,
            "- d_bar = {}: {} simulations ({:.1} reduced models per retarget), {:.0} interval evaluations per \
             check, tracking-error bound violations {}, failed simulations {}; closed-interval measurement (`sim::max_abs_torque_per_interval` + \
             `interpolation_slack`, which counts the next piece's torque jump at t1) above the sound local bound \
             in {} cells.",
            d.d_bar,
            d.simulations,
            d.reduced_models_mean,
            d.evaluations_mean,
            d.tracking_violations,
            d.failures,
            d.closed_interval_exceedances
        );
    }
    let _ = writeln!(
        s,
        "\nPower of the default check (sound, local constants): of the retargets whose simulated worst torque is \
         at most (1 - m) tau_max on every joint, the fraction it proves feasible; in-process query time of the \
         check (the deformed motion's bounds and verdict, timed in the campaign's worker threads):\n"
    );
    let _ = writeln!(
        s,
        "| d_bar (N m) | check | m = 10 % | m = 5 % | m = 2 % | undecided / in fact | refinement evaluations (mean) | time median (us) | p95 | p99 | max | decided: median | p99 |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let us = |v: f64| format!("{:.0}", v * 1e6);
    for d in &r.summaries {
        let pw = |v: &[Power], k: usize| {
            v.get(k).map_or("-".to_string(), |p| {
                format!("{}/{} ({:.1} %)", p.proven, p.eligible, 100.0 * p.fraction())
            })
        };
        let _ = writeln!(
            s,
            "| {} | default | {} | {} | {} | {} / {} | {:.1} | {} | {} | {} | {} | {} | {} |",
            d.d_bar,
            pw(&d.power, 0),
            pw(&d.power, 1),
            pw(&d.power, 2),
            d.undecided,
            d.in_fact,
            d.refine_evaluations_mean,
            us(d.query_time.median),
            us(d.query_time.p95),
            us(d.query_time.p99),
            us(d.query_time.max),
            us(d.query_time_decided.median),
            us(d.query_time_decided.p99)
        );
        let _ = writeln!(
            s,
            "| {} | plain (before) | {} | {} | {} | - | - | {} | {} | {} | {} | - | - |",
            d.d_bar,
            pw(&d.power_plain, 0),
            pw(&d.power_plain, 1),
            pw(&d.power_plain, 2),
            us(d.query_time_plain.median),
            us(d.query_time_plain.p95),
            us(d.query_time_plain.p99),
            us(d.query_time_plain.max)
        );
    }
    let subsets: Vec<&DbarSummary> = r.summaries.iter().filter(|d| d.full.is_some()).collect();
    if !subsets.is_empty() {
        let _ = writeln!(
            s,
            "\nFull-set subset (ratios against the full set alone; violations against every model run):\n"
        );
        let _ = writeln!(
            s,
            "| d_bar (N m) | bound | retargets | simulations | violations | ratio, binding joint: median | p95 | ratio, binding interval: median | p95 |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
        for d in &subsets {
            let f = d.full.as_ref().expect("filtered");
            for k in &f.kinds {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} ({}) | {} | {} | {} | {} |",
                    d.d_bar,
                    k.kind.label(),
                    f.retargets,
                    f.simulations,
                    k.violations,
                    k.violations_strict,
                    num(k.ratio_joint.median),
                    num(k.ratio_joint.p95),
                    num(k.ratio_interval.median),
                    num(k.ratio_interval.p95)
                );
            }
        }
        let _ = writeln!(s);
        for d in &subsets {
            let q = d.full.as_ref().expect("filtered").reduced_over_full;
            let _ = writeln!(
                s,
                "- d_bar = {}: reduced set's worst / full set's worst on the binding joint: min {:.4}, median {:.4}, \
                 max {:.4} (>= 1: the reduced set found the larger torque).",
                d.d_bar, q.min, q.median, q.max
            );
        }
    }
    s
}

/// The campaign as pretty JSON (everything, including each retarget's outcome).
pub fn to_json(r: &CampaignResult) -> String {
    serde_json::to_string_pretty(r).expect("the result serialises")
}
