//! When the check fails: the paper's fallbacks (§V, end: gain tuning (37), more segments,
//! another stored trajectory), then retiming (beyond the paper, only when allowed), and the
//! verdict "the motion must not be started" when all of them fail.
//!
//! One entry point, [`run_fallbacks`]: the library's entries, the chosen one, the goal, the
//! base [`Settings`] and a [`FallbackPlan`]; it returns a serialisable [`FallbackOutcome`]
//! that names the step that rescued the motion and its parameters (gains, K, entry, t_h), or
//! every step tried with the best margin it reached.
//!
//! # The steps
//!
//! * [`FallbackStep::Gains`] — the minimax problem (37) over kp in a box
//!   [kp_min, kp_max] per joint, critically damped (kv = 2 sqrt(kp)), solved by
//!   [`tune_gains`]. **Objective**: max over intervals and joints of tau_i,bound / tau_max,i,
//!   not the paper's max_i tau_i,bound. With motors of 35 / 15 / 1.5 N m the absolute max is
//!   joint 1's or 2's (several N m) while the joint that binds is joint 3 (about half of its
//!   1.5 N m): minimising the absolute max would trade joint 3's margin for Newton metres
//!   of joint 1 that are far from their limit. The ratio is what the constraint
//!   tau_i,bound <= tau_max,i measures, the constraint holds exactly when the ratio objective
//!   is <= 1, and with equal limits the two objectives coincide. So (37) with the ratio is the
//!   unconstrained minimax over the box; the step succeeds when its optimum is <= 1 (the check
//!   passes).
//! * [`FallbackStep::Segments`] — K doubled (K0, 2 K0, 4 K0, ..., then the cap itself if
//!   doubling overshoots it) until the check passes or K reaches [`FallbackPlan::max_segments`]
//!   (default 256).
//! * [`FallbackStep::OtherTrajectory`] — the other solved entries in order of the selection
//!   metric ([`rank_entries`], nearest first, at most [`FallbackPlan::max_entries`], default
//!   8), each retargeted to the same boundary states and motion time and checked.
//! * [`FallbackStep::Retime`] — the smallest stretch s in (1, s_max] of the motion time
//!   (t_h -> s t_h, docs/method.md §4: the stored trajectory's time is rescaled and the deformation
//!   meets the goal's boundary states exactly; the goal's velocities are the task and are
//!   never scaled) that makes the check pass; see [`RetimeSearch`].
//!
//! # How the steps compose
//!
//! Every step starts from the base query (the chosen entry, the base K, the goal's t_h) and
//! varies its own parameter only, with one exception: the gains found by the gain step (when
//! it ran earlier in the plan) are used by every later step. The gains cost nothing at check
//! time and the minimax optimum is, by construction, no worse than the search's start (the
//! base kp clamped into the box, critically damped) at the base K. K is not carried: its best
//! value is the cap, and a check costs time in proportion to the grid (K = 256 is about six
//! times K = 16), which would multiply the cost of the other entries and of the retiming
//! scan. The accepted parameters are always reported in full ([`Attempt`]): a motion rescued
//! after the gain step must run with the accepted gains.
//!
//! # Pruning (sound)
//!
//! The sound bound encloses the commanded torque for every disturbance with
//! |tau_d| <= d_bar, the zero disturbance included, and then e = 0: the torque is exactly the
//! inverse dynamics of the desired motion. So if that undisturbed torque exceeds a limit at a
//! sampled instant ([`undisturbed_peak`]), no gains and no segment count can make the sound
//! check pass, and [`FallbackPlan::prune`] (default on) skips those two steps (only another
//! trajectory or another motion time changes the motion). Likewise the workspace proof does
//! not depend on the gains, and a point of the motion found outside the workspace cannot be
//! proven inside by more segments. Skipped steps say why.
//!
//! # What the minimax (37) does on planar3 (tests/fallback.rs)
//!
//! Under the sound bound the objective falls monotonically as kp grows along
//! kp = lambda x paper: joint 3 binds, and its feedback amplitude |u_3| does not depend on kp
//! while |e_3| shrinks, so the search ends at kp_max. Under the paper's (32)/(34) there is a
//! real but tiny trade-off with an interior optimum. `tests/fallback.rs` asserts both on the
//! `shipped-gains` scenario of `configs/scenarios.toml`; the values it measured are in
//! docs/BENCHMARKS.md ("Online query").
//!
//! # Refined base check, plain attempts
//!
//! The base check is the query's own check, with the mean-value form and the verdict-driven
//! refinement of [`Settings`] (issue 13): a motion the refinement proves is never handed to
//! the fallbacks, and one it finds infeasible in fact (an undisturbed point torque above a
//! limit) skips the gains and segments steps. Every later attempt, and the gain search, runs
//! the plain check (`mean_value(false)`, `refine_budget(0)`): its screen is a lower bound of
//! that check only, and a plain pass implies a pass of the refined check (whose bisection tree
//! contains the plain one and only tightens its leaves), so the CLI's re-check of an accepted
//! attempt passes.
//!
//! # Early exit: failed attempts stop at their first failure
//!
//! Only the verdict of an attempt matters until one passes, so every attempt after the base
//! check is an early-exit check ([`Checker::prove`]): it screens the intervals where the
//! previous attempt of the step (and the base check) failed, then the two with the largest
//! undisturbed torque at their midpoint, with a lower bound of the full check's bound
//! (a "fails" it finds there is one of the full check), and then checks the grid in time
//! order up to its first failing interval. An attempt that passes has proven every interval
//! in that pass, and its report is the full check's, bit for bit: a "feasible" never comes
//! from anything else. A failed attempt therefore knows only where it failed
//! ([`Attempt::first_failure`], [`Attempt::full_check`] false): its margin is that
//! failure's, an upper bound of its smallest one. The base check and the accepted attempt
//! are full checks.
//!
//! The gain search needs the objective max_{n,i} tau_i,bound / tau_max,i of (37) at the
//! points it moves to, but of a trial point only whether it beats the current one: a screen
//! of the best point's worst intervals gives a lower bound of the trial's objective, and
//! when that is at least the point to beat, at least the best so far and above 1, the trial
//! is settled without the full check ([`pattern_search_below`]; same path, same optimum).
//!
//! # Cost
//!
//! A check costs in proportion to the superimposed grid and the bisection its failures need.
//! The gain step spends about 16 checks under the sound bound (about 50 under the paper's),
//! the segments step four (K = 32 ... 256), each other entry one, the retiming scan
//! [`RetimeSearch::grid`] plus about nine for the bisection. `benches/fallback.rs` measures
//! the worst case, the `shipped-none` scenario (every step tried, none passes, nothing
//! pruned: 37 checks); its figures, and those before the early exit, are in
//! docs/BENCHMARKS.md ("Online query").

use crate::check::{BoundKind, Checker, FirstFailure, NodeCache, Proof, Report, SCREEN_GUARD, Settings};
use crate::constants::WorkspaceConstants;
use crate::error::DeformError;
use crate::grid::{GridInterval, SuperimposedGrid};
use crate::lte::{Deformed, Goal, retarget};
use crate::poly::Ball;
use crate::select::{EntryMetric, rank_entries};
use crate::stored::StoredTrajectory;
use crate::tracking::Gains;
use library::Entry;
use robot::Planar3;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// One fallback (the paper's three of §V, then retiming).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FallbackStep {
    /// Gain tuning, the minimax problem (37) ([`tune_gains`]).
    Gains,
    /// More deformation segments K.
    Segments,
    /// Another stored trajectory of the library.
    OtherTrajectory,
    /// A longer motion time (beyond the paper; only when allowed).
    Retime,
}

impl FallbackStep {
    /// Every step, in the default order.
    pub const ALL: [FallbackStep; 4] = [
        FallbackStep::Gains,
        FallbackStep::Segments,
        FallbackStep::OtherTrajectory,
        FallbackStep::Retime,
    ];

    /// The step's name on a command line and in JSON: `gains`, `segments`,
    /// `other-trajectory`, `retime`.
    pub fn name(self) -> &'static str {
        match self {
            FallbackStep::Gains => "gains",
            FallbackStep::Segments => "segments",
            FallbackStep::OtherTrajectory => "other-trajectory",
            FallbackStep::Retime => "retime",
        }
    }

    /// Whether the step goes beyond the paper (retiming changes the task's motion time, which
    /// the paper keeps fixed).
    pub fn beyond_paper(self) -> bool {
        self == FallbackStep::Retime
    }
}

impl std::fmt::Display for FallbackStep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for FallbackStep {
    type Err = PlanError;
    fn from_str(s: &str) -> Result<Self, PlanError> {
        FallbackStep::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| PlanError::UnknownStep(s.to_string()))
    }
}

/// Why a list of fallback steps is refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PlanError {
    /// A name that is no step.
    #[error("unknown fallback `{0}`: the steps are gains, segments, other-trajectory, retime (or none)")]
    UnknownStep(String),
    /// A step named twice.
    #[error("the fallback `{0}` is listed twice")]
    Duplicate(FallbackStep),
    /// `none` together with steps.
    #[error("`none` cannot be combined with other fallbacks")]
    NoneWithSteps,
    /// Retiming listed without being allowed.
    #[error(
        "`retime` changes the motion time, which is beyond the paper; it runs only when allowed (--allow-retime)"
    )]
    RetimeNotAllowed,
    /// An empty list (use `none`).
    #[error("the list of fallbacks is empty; give `none` for no fallbacks")]
    Empty,
}

/// The box and the tolerance of the gain search (37).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GainSearch {
    /// kp_min per joint (1/s^2); default a quarter of the paper's gains.
    pub kp_min: [f64; 3],
    /// kp_max per joint (1/s^2); default four times the paper's gains.
    pub kp_max: [f64; 3],
    /// The pattern search stops when its step in ln kp falls below this (default 0.1: the
    /// optimum is located to about 10 % in kp per joint; see [`tune_gains`] for what that
    /// costs and buys).
    pub tolerance: f64,
    /// Largest number of checks the search may spend (default 64).
    pub max_checks: usize,
}

impl Default for GainSearch {
    fn default() -> Self {
        Self::around(&Gains::PAPER.kp, 0.25, 4.0)
    }
}

impl GainSearch {
    /// The box [lo kp, hi kp] around `kp`, default tolerance and budget.
    pub fn around(kp: &[f64; 3], lo: f64, hi: f64) -> Self {
        Self {
            kp_min: kp.map(|k| lo * k),
            kp_max: kp.map(|k| hi * k),
            tolerance: 0.1,
            max_checks: 64,
        }
    }

    fn validate(&self) -> Result<(), DeformError> {
        let bad = |name, value: f64, problem| Err(DeformError::BadSetting { name, value, problem });
        for i in 0..3 {
            let (a, b) = (self.kp_min[i], self.kp_max[i]);
            if !(a.is_finite() && a > 0.0) {
                return bad("kp_min", a, "must be a finite number > 0");
            }
            if !(b.is_finite() && b >= a) {
                return bad("kp_max", b, "must be finite and >= kp_min");
            }
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return bad("gain tolerance", self.tolerance, "must be a finite number > 0");
        }
        if self.max_checks == 0 {
            return bad("gain max_checks", 0.0, "must be >= 1");
        }
        Ok(())
    }
}

/// How the retiming step searches the stretch s of the motion time.
///
/// Feasibility need not be monotone in s: a longer motion lowers the stored part's
/// accelerations (by 1/s^2) and velocities (1/s), but the goal's end velocity is the task and
/// is not scaled, so the deformation's velocity change grows as the stored end velocity
/// shrinks, and where velocity terms (Coriolis, friction) dominate the bound stretching helps
/// little or hurts. Hence a scan first: s_k = 1 + (s_max - 1) k / grid, k = 1..grid, stopping
/// at the first passing s_k; then bisection between s_{k-1} (failing) and s_k (passing) down
/// to a relative width `tolerance`, returning the passing end. The result passes and a
/// failing s lies within `tolerance` (relative) below it; a passing window narrower than the
/// grid step below s_{k-1} would be missed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RetimeSearch {
    /// s_max (default 3: at most three times the motion time).
    pub max_stretch: f64,
    /// Scan points (default 8: steps of 0.25 for s_max = 3).
    pub grid: usize,
    /// Relative width of the final bracket (default 1e-3).
    pub tolerance: f64,
}

impl Default for RetimeSearch {
    fn default() -> Self {
        Self {
            max_stretch: 3.0,
            grid: 8,
            tolerance: 1e-3,
        }
    }
}

/// Which fallbacks run, in which order, with which limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FallbackPlan {
    /// The steps in order (default: gains, segments, other-trajectory, the paper's order).
    pub steps: Vec<FallbackStep>,
    /// The gain search.
    pub gains: GainSearch,
    /// Cap on K for the segments step (default 256).
    pub max_segments: usize,
    /// At most this many other entries are tried (default 8).
    pub max_entries: usize,
    /// The distance that ranks the other entries (default: [`crate::nearest_entry`]'s).
    pub metric: EntryMetric,
    /// The retiming search.
    pub retime: RetimeSearch,
    /// Skip the gain and segment steps when the undisturbed torque already exceeds a limit
    /// (sound; see the docs of the `fallback` module).
    pub prune: bool,
    /// Instants sampled for the undisturbed torque (default 200).
    pub peak_samples: usize,
}

impl Default for FallbackPlan {
    fn default() -> Self {
        Self::paper()
    }
}

impl FallbackPlan {
    /// The paper's three fallbacks in its order: gains, segments, other trajectory.
    pub fn paper() -> Self {
        Self {
            steps: vec![
                FallbackStep::Gains,
                FallbackStep::Segments,
                FallbackStep::OtherTrajectory,
            ],
            gains: GainSearch::default(),
            max_segments: 256,
            max_entries: 8,
            metric: EntryMetric::default(),
            retime: RetimeSearch::default(),
            prune: true,
            peak_samples: 200,
        }
    }

    /// No fallback: a failed check is final.
    pub fn none() -> Self {
        Self {
            steps: Vec::new(),
            ..Self::paper()
        }
    }

    /// These steps, in this order, with the default limits.
    pub fn with_steps(steps: &[FallbackStep]) -> Self {
        Self {
            steps: steps.to_vec(),
            ..Self::paper()
        }
    }

    /// Allows retiming (appended last when not listed) or forbids it (removed).
    pub fn allow_retime(mut self, allow: bool) -> Self {
        let listed = self.steps.contains(&FallbackStep::Retime);
        if allow && !listed {
            self.steps.push(FallbackStep::Retime);
        } else if !allow {
            self.steps.retain(|s| *s != FallbackStep::Retime);
        }
        self
    }

    /// Parses a comma-separated list of step names (`gains,segments,other-trajectory,retime`,
    /// or `none`); order is kept, duplicates are refused.
    pub fn parse_steps(list: &str) -> Result<Vec<FallbackStep>, PlanError> {
        let names: Vec<&str> = list.split(',').map(str::trim).collect();
        if names.iter().all(|n| n.is_empty()) {
            return Err(PlanError::Empty);
        }
        if names.contains(&"none") {
            return if names.len() == 1 {
                Ok(Vec::new())
            } else {
                Err(PlanError::NoneWithSteps)
            };
        }
        let mut steps = Vec::new();
        for n in names {
            let s: FallbackStep = n.parse()?;
            if steps.contains(&s) {
                return Err(PlanError::Duplicate(s));
            }
            steps.push(s);
        }
        Ok(steps)
    }

    /// The plan of a command line: `list` as `--fallbacks LIST|none` (`None`: the paper's
    /// default), `allow_retime` as `--allow-retime`. Retiming runs only when allowed: listed
    /// without the allowance it is an error; allowed but not listed it is appended last
    /// (also after `none`, which then means "no paper fallback, only retiming").
    pub fn from_cli(list: Option<&str>, allow_retime: bool) -> Result<Self, PlanError> {
        let plan = match list {
            None => Self::paper(),
            Some(l) => Self::with_steps(&Self::parse_steps(l)?),
        };
        if plan.steps.contains(&FallbackStep::Retime) && !allow_retime {
            return Err(PlanError::RetimeNotAllowed);
        }
        Ok(plan.allow_retime(allow_retime))
    }

    fn validate(&self) -> Result<(), DeformError> {
        let bad = |name, value: f64, problem| Err(DeformError::BadSetting { name, value, problem });
        self.gains.validate()?;
        if self.max_segments == 0 || self.max_segments > 1 << 16 {
            return bad("max_segments", self.max_segments as f64, "must lie in 1..=65536");
        }
        let r = &self.retime;
        if !(r.max_stretch.is_finite() && r.max_stretch >= 1.0) {
            return bad("max_stretch", r.max_stretch, "must be a finite number >= 1");
        }
        if r.grid == 0 {
            return bad("retime grid", 0.0, "must be >= 1");
        }
        if !(r.tolerance.is_finite() && r.tolerance > 0.0) {
            return bad("retime tolerance", r.tolerance, "must be a finite number > 0");
        }
        Ok(())
    }
}

/// One check's parameters and result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Attempt {
    /// Library index of the entry deformed.
    pub entry: usize,
    /// Its name.
    pub entry_name: String,
    /// PD gains.
    pub gains: Gains,
    /// K.
    pub segments: usize,
    /// Motion time t_h (s).
    pub motion_time: f64,
    /// t_h over the goal's motion time (1 unless retimed).
    pub stretch: f64,
    /// Whether the check passed (always from a full check: every interval proven).
    pub feasible: bool,
    /// Whether this was a full check. A failed fallback attempt is an early-exit check
    /// ([`Checker::prove`]) that stopped at the first failure it found (and a gain-search
    /// point may stop once it cannot beat the best point, see [`tune_gains`]); then
    /// `relative_margin`, `binding_joint` and `kinematic_ok` describe that failure only.
    pub full_check: bool,
    /// Full check: the deciding bound's smallest relative margin
    /// ([`Report::deciding_margin`]; minus infinity, serialised as null, when the workspace
    /// proof failed). Otherwise the margin of the failure found: an upper bound of the
    /// smallest one.
    pub relative_margin: f64,
    /// The joint (0-based) of that margin (`None` for a workspace failure found early).
    pub binding_joint: Option<usize>,
    /// Full check: q2 proven inside the workspace on every interval. Otherwise false only
    /// when the failure found is the workspace's.
    pub kinematic_ok: bool,
    /// Where an early-exit check stopped (`None` for a full check).
    pub first_failure: Option<FirstFailure>,
}

/// What became of a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StepStatus {
    /// Its best check passed: the motion may be started with [`StepRecord::best`].
    Rescued,
    /// It ran and no check passed.
    Failed,
    /// It did not run (see [`StepRecord::notes`]).
    Skipped,
}

/// One step of the plan as it ran.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepRecord {
    /// The step.
    pub step: FallbackStep,
    /// Rescued, failed or skipped.
    pub status: StepStatus,
    /// The passing attempt when rescued, else the one with the largest margin (for attempts
    /// that stopped at a first failure, the margin of that failure, an upper bound of their
    /// smallest one: so "largest" is among those figures, see [`Attempt::full_check`]).
    pub best: Option<Attempt>,
    /// Every check of the step in the order run (for the gain step: every pattern-search
    /// point).
    pub tried: Vec<Attempt>,
    /// Checks run by the step.
    pub checks: usize,
    /// Why skipped, entries that could not be prepared, and the like.
    pub notes: Vec<String>,
}

/// The largest undisturbed torque of a deformed motion relative to the limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Peak {
    /// max over the samples and joints of |tau_i(t)| / tau_max,i with e = 0.
    pub ratio: f64,
    /// Its joint (0-based).
    pub joint: usize,
    /// Its instant (s).
    pub t: f64,
}

/// The answer of [`run_fallbacks`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FallbackOutcome {
    /// Whether a check passed (the base query's or a fallback's): false means the motion must
    /// not be started.
    pub feasible: bool,
    /// The goal with every boundary state and the motion time made explicit (resolved on the
    /// chosen entry), the same task for every entry and stretch.
    pub goal: Goal,
    /// Which bound kind decided.
    pub decided_by: BoundKind,
    /// The base query.
    pub base: Attempt,
    /// The base deformation's undisturbed torque peak, computed when the base check fails
    /// (`None` when it passed or IK failed at every sample); a lower bound on the sound
    /// objective of the gain search.
    pub undisturbed: Option<Peak>,
    /// The step that rescued the motion (`None` if the base passed or nothing did).
    pub rescued_by: Option<FallbackStep>,
    /// The passing parameters (the base's or the rescuing step's).
    pub accepted: Option<Attempt>,
    /// The steps in the order run; after a rescue the remaining steps are not listed.
    pub steps: Vec<StepRecord>,
    /// Checks run in total, the base one included.
    pub checks: usize,
    /// The accepted check's full report (not serialised: print it as any report).
    #[serde(skip)]
    pub report: Option<Report>,
}

impl FallbackOutcome {
    /// True when no check passed: the paper's "the robot motion should be terminated".
    pub fn must_not_start(&self) -> bool {
        !self.feasible
    }

    /// One line: what passed with which parameters, or that nothing did and each step's
    /// best margin (marked "at most" when it comes from an attempt that stopped at its first
    /// failure).
    pub fn summary(&self) -> String {
        let pct = |m: f64| {
            if m.is_finite() {
                format!("{:+.2} %", 100.0 * m)
            } else {
                "no proof (workspace)".into()
            }
        };
        match (&self.accepted, self.rescued_by) {
            (Some(a), None) => format!("feasible as queried (margin {})", pct(a.relative_margin)),
            (Some(a), Some(s)) => format!(
                "rescued by {s}: entry {} `{}`, K = {}, kp = [{:.1}, {:.1}, {:.1}], t_h = {:.4} s (margin {})",
                a.entry,
                a.entry_name,
                a.segments,
                a.gains.kp[0],
                a.gains.kp[1],
                a.gains.kp[2],
                a.motion_time,
                pct(a.relative_margin)
            ),
            (None, _) => {
                let mut s = format!(
                    "infeasible: the motion must not be started (base margin {}",
                    pct(self.base.relative_margin)
                );
                for st in &self.steps {
                    match (&st.best, st.status) {
                        (_, StepStatus::Skipped) => s += &format!("; {}: skipped", st.step),
                        (Some(b), _) if b.full_check => {
                            s += &format!("; {}: best {}", st.step, pct(b.relative_margin))
                        }
                        // an early exit's margin is that of the failure it found: an upper
                        // bound of the attempt's smallest margin
                        (Some(b), _) => {
                            s += &format!(
                                "; {}: best at most {} (first failure found)",
                                st.step,
                                pct(b.relative_margin)
                            )
                        }
                        (None, _) => s += &format!("; {}: nothing to try", st.step),
                    }
                }
                s + ")"
            }
        }
    }
}

/// The result of the gain search (37).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GainTuning {
    /// The optimum found (critically damped).
    pub gains: Gains,
    /// Its objective max_{n,i} tau_i,bound / tau_max,i (= 1 - relative margin).
    pub objective: f64,
    /// The objective at the start point (the base kp clamped into the box).
    pub start_objective: f64,
    /// Whether the check passes at the optimum (objective <= 1 with the workspace proven).
    pub feasible: bool,
    /// Checks run.
    pub checks: usize,
    /// The pattern step (in ln kp) when the search stopped (< tolerance unless the budget ran
    /// out).
    pub final_step: f64,
    /// Every point evaluated, in order.
    pub trace: Vec<GainPoint>,
    /// The report at the optimum.
    #[serde(skip)]
    pub report: Report,
}

/// One point of the gain search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GainPoint {
    /// kp (kv = 2 sqrt(kp)).
    pub kp: [f64; 3],
    /// The objective there.
    pub objective: f64,
    /// Whether the check passes there.
    pub feasible: bool,
    /// The joint of the deciding bound's smallest margin (of the failure found when the
    /// evaluation stopped early).
    pub binding_joint: Option<usize>,
    /// Whether the objective is the full check's; false when the evaluation stopped once a
    /// lower bound of it could not beat the best point (then `objective` is that lower
    /// bound, above 1: the point is infeasible for certain).
    pub full_check: bool,
    /// Where a stopped evaluation found its lower bound.
    pub first_failure: Option<FirstFailure>,
}

/// Critically damped gains kv = 2 sqrt(kp).
pub fn critically_damped(kp: [f64; 3]) -> Gains {
    Gains {
        kp,
        kv: kp.map(|k| 2.0 * k.sqrt()),
    }
}

/// The objective of (37) from a report: 1 - [`Report::deciding_margin`], i.e.
/// max_{n,i} tau_i,bound / tau_max,i for the sound bound (the paper scalar over the smallest
/// limit for [`BoundKind::Paper`]); +infinity when the workspace proof failed.
pub fn minimax_objective(report: &Report) -> f64 {
    1.0 - report.deciding_margin()
}

/// Minimises `f` over the box [lo, hi] by the Hooke-Jeeves pattern search: an exploratory
/// sweep tries x_i + step, else x_i - step, for each coordinate in turn (keeping every
/// improvement; trials clipped to the box, a trial that does not move is skipped); after a
/// successful sweep a pattern move jumps along the total displacement (x + (x - x_old),
/// clipped) and explores from there, repeating while that improves; after an unsuccessful
/// sweep the step is halved. Stops when the step is below `tol` or after `max_evals`
/// evaluations (the start point included; a point is never evaluated twice). Returns
/// (x, f(x), evaluations, final step).
///
/// Derivative-free, deterministic and indifferent to the kinks of a max. The coordinate
/// directions are the box's own, so a vertex of the box (where the sound gain objective has
/// its optimum) is reached exactly, and the pattern move follows valleys that run oblique
/// to the axes (a kink of a max where several joints' terms tie), where a plain coordinate
/// search only zig-zags. A local method: it stops at a point where no coordinate step of the
/// final size decreases f.
pub fn pattern_search(
    mut f: impl FnMut(&[f64; 3]) -> f64,
    x0: [f64; 3],
    lo: [f64; 3],
    hi: [f64; 3],
    step0: f64,
    tol: f64,
    max_evals: usize,
) -> ([f64; 3], f64, usize, f64) {
    pattern_search_below(|x, _| (f(x), true), x0, lo, hi, step0, tol, max_evals)
}

/// The memoised evaluation inside [`pattern_search_below`]: (point, what is needed, count).
type Eval<'a> = dyn FnMut(&[f64; 3], Option<f64>, &mut usize) -> Option<f64> + 'a;

/// [`pattern_search`] with evaluations that may stop early: `f(x, below)` returns
/// `(v, exact)`. With `below = None` it must return `(f(x), true)`; with `Some(c)` the
/// search only needs to know whether f(x) < c, and `f` may return `(v, false)` with
/// c <= v <= f(x) (a lower bound, enough to say "not below c"). Every value the search
/// moves to or compares against as a reference is exact (a point it revisits with a lower
/// bound that does not settle the new question is evaluated again, not counted twice), so
/// the path, the result and the count are those of [`pattern_search`] on the exact f.
pub fn pattern_search_below(
    mut f: impl FnMut(&[f64; 3], Option<f64>) -> (f64, bool),
    x0: [f64; 3],
    lo: [f64; 3],
    hi: [f64; 3],
    step0: f64,
    tol: f64,
    max_evals: usize,
) -> ([f64; 3], f64, usize, f64) {
    let clamp = |x: [f64; 3]| -> [f64; 3] { std::array::from_fn(|i| x[i].clamp(lo[i], hi[i])) };
    // strict decrease beyond rounding: equal values (plateaus of the max) do not count
    let below = |b: f64| b - 1e-12 * b.abs().max(1e-300);
    let better = |a: f64, b: f64| a < below(b);
    // every value is remembered (exact or a lower bound): sweeps and pattern moves revisit
    // points; `need` is None for an exact value, Some(c) when "is it below c" is enough
    let mut seen: Vec<([f64; 3], f64, bool)> = Vec::new();
    let mut evals = 0;
    let mut eval = |x: &[f64; 3], need: Option<f64>, evals: &mut usize| -> Option<f64> {
        let settled = |v: f64, exact: bool| exact || need.is_some_and(|c| !(v < c));
        if let Some(k) = seen.iter().position(|(p, _, _)| p == x) {
            let (_, v, exact) = seen[k];
            if settled(v, exact) {
                return Some(v);
            }
            let (v, exact) = f(x, need);
            debug_assert!(settled(v, exact));
            seen[k] = (*x, v, exact);
            return Some(v);
        }
        if *evals >= max_evals {
            return None;
        }
        let (v, exact) = f(x, need);
        debug_assert!(settled(v, exact));
        *evals += 1;
        seen.push((*x, v, exact));
        Some(v)
    };
    // one exploratory sweep about (x, fx); None when the budget ran out
    let explore = |x: [f64; 3], fx: f64, step: f64, evals: &mut usize, eval: &mut Eval<'_>| {
        let (mut x, mut fx) = (x, fx);
        for i in 0..3 {
            for sign in [1.0, -1.0] {
                let mut t = x;
                t[i] = (x[i] + sign * step).clamp(lo[i], hi[i]);
                if t[i] == x[i] {
                    continue;
                }
                // a trial only has to be compared with fx (exact: the start, an accepted
                // trial or a pattern point)
                let Some(ft) = eval(&t, Some(below(fx)), evals) else {
                    return (x, fx, true);
                };
                if better(ft, fx) {
                    (x, fx) = (t, ft);
                    break;
                }
            }
        }
        (x, fx, false)
    };
    let mut x = clamp(x0);
    let mut fx = eval(&x, None, &mut evals).expect("max_evals >= 1");
    let mut step = step0;
    let mut out_of_budget = false;
    while step >= tol && !out_of_budget {
        let (xn, fnew, stop) = explore(x, fx, step, &mut evals, &mut eval);
        out_of_budget = stop;
        if !better(fnew, fx) {
            step *= 0.5;
            continue;
        }
        let (mut base, mut fbase) = (x, fx);
        let (mut xc, mut fc) = (xn, fnew);
        // pattern moves along the displacement while they pay
        while !out_of_budget {
            let p = clamp(std::array::from_fn(|i| 2.0 * xc[i] - base[i]));
            (base, fbase) = (xc, fc);
            let Some(fp) = eval(&p, None, &mut evals) else {
                out_of_budget = true;
                break;
            };
            let (xt, ft, stop) = explore(p, fp, step, &mut evals, &mut eval);
            out_of_budget = stop;
            if better(ft, fbase) {
                (xc, fc) = (xt, ft);
            } else {
                break;
            }
        }
        (x, fx) = (base, fbase);
    }
    (x, fx, evals, step)
}

/// Solves the minimax problem (37) for one deformed motion: minimise
/// max_{n,i} tau_i,bound / tau_max,i over kp in [kp_min, kp_max] (per joint), kv = 2 sqrt(kp),
/// by [`pattern_search`] in ln kp from the base kp (clamped into the box) with an initial step
/// of half the widest ln range (from the paper's gains in the default box, one step reaches
/// kp_max or kp_min) down to [`GainSearch::tolerance`]. Each evaluation is one check with the
/// base settings and other gains (the deformation is computed once), the plain check
/// (without the mean-value form and the refinement, [`Settings::mean_value`],
/// [`Settings::refine_budget`]): its screened lower bounds cut trials, and a plain pass
/// implies a pass of the refined check.
///
/// What the two bound kinds make of it: under the sound bound the feedback's amplitude gain
/// (1 + 2/e^2 for critical damping) does not depend on kp while |e| = |w|/kp and
/// |edot| = 2|w|/(e sqrt(kp)) shrink, so the torque enclosure shrinks as kp grows and the
/// optimum sits at kp_max (up to the bisection heuristic); under the paper's (32),
/// kp |e| + kv |edot| grows like kp^(1/4) while |edot| shrinks like kp^(-1/4): a real
/// trade-off with an interior optimum.
pub fn tune_gains(
    arm: &Planar3,
    constants: &Arc<WorkspaceConstants>,
    deformed: &Deformed<'_>,
    settings: &Settings,
    search: &GainSearch,
) -> Result<GainTuning, DeformError> {
    search.validate()?;
    let lo: [f64; 3] = search.kp_min.map(f64::ln);
    let hi: [f64; 3] = search.kp_max.map(f64::ln);
    let kp0: [f64; 3] =
        std::array::from_fn(|i| settings.gains.kp[i].clamp(search.kp_min[i], search.kp_max[i]));
    let x0: [f64; 3] = kp0.map(f64::ln);
    // back from ln kp, exactly at the box's ends and at the start (exp(ln k) need not be k)
    let to_kp = |x: &[f64; 3]| -> [f64; 3] {
        std::array::from_fn(|i| {
            if x[i] >= hi[i] {
                search.kp_max[i]
            } else if x[i] <= lo[i] {
                search.kp_min[i]
            } else if x[i] == x0[i] {
                kp0[i]
            } else {
                x[i].exp()
            }
        })
    };
    let step0 = 0.5 * (0..3).map(|i| hi[i] - lo[i]).fold(0.0, f64::max);
    let mut trace: Vec<GainPoint> = Vec::new();
    let mut best: Option<(f64, [f64; 3], Report)> = None;
    let mut report = Report::default();
    let mut error = None;
    // every check is of the same motion with other gains: the motion-only part of each
    // node is computed once
    let mut cache = NodeCache::default();
    // every point's grid is the same (the motion and K do not change)
    let grid: Vec<GridInterval> = SuperimposedGrid::new(deformed, settings.segments).collect();
    let rp = deformed.r_powers::<Ball>();
    // where the best point's objective is largest: screened first at a trial point
    let mut suspects: Vec<usize> = Vec::new();
    let f = |x: &[f64; 3], below: Option<f64>| -> (f64, bool) {
        let kp = to_kp(x);
        // the plain check (no refinement, no mean-value form): the screen's lower bound and
        // the cut hold for it only
        let s = settings
            .clone()
            .gains(critically_damped(kp))
            .refine_budget(0)
            .mean_value(false);
        let c = match Checker::new(arm, s, constants.clone()) {
            Ok(c) => c,
            Err(e) => {
                error.get_or_insert(e);
                return (f64::INFINITY, true);
            }
        };
        // The lower-bound cut: when the search only asks "is f below c", a screen of the
        // best point's worst intervals whose lower bound of the objective is at least c,
        // at least the best so far (so it cannot be the optimum) and above 1 (so the point
        // is infeasible for certain) answers it without the full check.
        if let (Some(cut), Some((b, _, _)), BoundKind::Sound) = (below, &best, settings.bound_kind) {
            let t = cut.max(*b).max(1.0);
            let tau_max = arm.tau_max;
            for &n in &suspects {
                let floor = c.w_floor(&cache, grid[n].t0);
                let sc = c.screen_interval(
                    deformed,
                    &grid[n],
                    &rp,
                    t + 2.0 * SCREEN_GUARD,
                    floor,
                    Some(&mut cache),
                );
                if sc.kin_fail {
                    continue;
                }
                let rel: [f64; 3] = std::array::from_fn(|i| (tau_max[i] - sc.tau[i]) / tau_max[i]);
                let j = (0..3).fold(0, |b, i| if rel[i] < rel[b] { i } else { b });
                let lb = (1.0 - rel[j]) - SCREEN_GUARD;
                if lb >= t && lb > 1.0 {
                    trace.push(GainPoint {
                        kp,
                        objective: lb,
                        feasible: false,
                        binding_joint: Some(j),
                        full_check: false,
                        first_failure: Some(FirstFailure {
                            interval: n,
                            t0: grid[n].t0,
                            t1: grid[n].t1,
                            joint: Some(j),
                            bound: sc.tau[j],
                            tau_max: tau_max[j],
                            relative_margin: rel[j],
                            screened: true,
                        }),
                    });
                    return (lb, false);
                }
            }
        }
        c.check_deformed_cached(deformed, &mut report, Some(&mut cache));
        let v = minimax_objective(&report);
        trace.push(GainPoint {
            kp,
            objective: v,
            feasible: report.feasible,
            binding_joint: report.deciding().binding.map(|b| b.joint),
            full_check: true,
            first_failure: None,
        });
        // the optimum is the best point evaluated (ties: the first)
        if best.as_ref().is_none_or(|(b, _, _)| v < *b) {
            best = Some((v, kp, report.clone()));
            let mut worst: Vec<(f64, usize)> = report
                .intervals
                .iter()
                .enumerate()
                .map(|(n, ir)| (ir.relative_margin.iter().fold(f64::INFINITY, |m, r| m.min(*r)), n))
                .collect();
            worst.sort_by(|a, b| a.0.total_cmp(&b.0));
            suspects = worst.into_iter().take(2).map(|(_, n)| n).collect();
        }
        (v, true)
    };
    let (_, _, evals, step) = pattern_search_below(
        f,
        x0,
        lo,
        hi,
        step0.max(search.tolerance),
        search.tolerance,
        search.max_checks,
    );
    if let Some(e) = error {
        return Err(e);
    }
    let (objective, kp, report) = best.expect("the start point is evaluated");
    Ok(GainTuning {
        gains: critically_damped(kp),
        objective,
        start_objective: trace[0].objective,
        feasible: report.feasible,
        checks: evals,
        final_step: step,
        trace,
        report,
    })
}

/// The largest |tau_i(t)| / tau_max,i of the undisturbed motion (e = 0: the inverse dynamics
/// of q_d, qdot_d, qddot_d) at `samples` + 1 equally spaced instants of [0, t_h]. Instants
/// where IK fails are skipped (the workspace proof covers them); `None` if all fail.
///
/// Every sound torque bound is at least this on the interval holding the instant (the zero
/// disturbance is one of those it covers), so a ratio above 1 proves that no gains and no
/// segment count can make the sound check pass.
pub fn undisturbed_peak(arm: &Planar3, deformed: &Deformed<'_>, samples: usize) -> Option<Peak> {
    let n = samples.max(1);
    let t_h = deformed.motion_time();
    let mut peak: Option<Peak> = None;
    for k in 0..=n {
        let t = if k == n { t_h } else { t_h * k as f64 / n as f64 };
        let (x, xd, xdd) = deformed.sample(t);
        let Ok(q) = arm.inverse_kinematics_branch(&x) else {
            continue;
        };
        let qd = arm.inverse_velocity(&q, &xd);
        let qdd = arm.inverse_acceleration(&q, &qd, &xdd);
        let tau = arm.inverse_dynamics(&q, &qd, &qdd);
        for i in 0..3 {
            let r = tau[i].abs() / arm.tau_max[i];
            if r.is_finite() && peak.is_none_or(|p| r > p.ratio) {
                peak = Some(Peak {
                    ratio: r,
                    joint: i,
                    t,
                });
            }
        }
    }
    peak
}

/// A rescue: the passing attempt and its report.
type Rescue = Option<(Attempt, Report)>;

/// The state of one [`run_fallbacks`]: the query resolved on the chosen entry, and what the
/// steps carry forward (the gains).
struct Runner<'a> {
    arm: &'a Planar3,
    entries: &'a [Entry],
    constants: Arc<WorkspaceConstants>,
    settings: &'a Settings,
    plan: &'a FallbackPlan,
    /// The chosen entry and its deformation for the goal.
    chosen: usize,
    stored: &'a StoredTrajectory,
    deformed: Deformed<'a>,
    /// The goal with every boundary state and t_h explicit.
    goal: Goal,
    /// The gains later steps use (the base's until the gain step ran).
    gains: Gains,
    /// Why gains and K cannot help, when the sound pruning applies.
    hopeless: Option<String>,
    /// The base check's workspace proof failed / a sampled point is outside it.
    kinematic_failed: bool,
    certain_workspace: bool,
    checks: usize,
    /// Where the base check fails worst (fractions of t_h): screened first in every attempt.
    base_hints: Vec<f64>,
}

impl Runner<'_> {
    /// One check of `stored` (library entry `entry`) with these gains, K and stretch of t_h:
    /// the early-exit check ([`Checker::prove`]) looking first at the instants `hints`
    /// (fractions of t_h) and then where the base check failed. Only the verdict of a failed
    /// attempt matters, so it stops at the first failure found; a passing one has proven
    /// every interval and its report is the full check's.
    fn attempt(
        &mut self,
        entry: usize,
        stored: &StoredTrajectory,
        gains: Gains,
        segments: usize,
        stretch: f64,
        hints: &[f64],
    ) -> Result<(Attempt, Report), DeformError> {
        let t_h = self.goal.motion_time.expect("resolved") * stretch;
        let goal = self.goal.with_motion_time(t_h);
        // the plain check (no refinement, no mean-value form), so that the screen can stop a
        // failed attempt early (it bounds the plain check's bound from below, not the refined
        // one's); a plain pass implies a refined one (see `Checker::sound`: the refined
        // tree contains the plain one and only tightens its leaves)
        let s = self
            .settings
            .clone()
            .gains(gains)
            .segments(segments)
            .refine_budget(0)
            .mean_value(false);
        let checker = Checker::new(self.arm, s, self.constants.clone())?;
        let d = checker.retarget(stored, &goal)?;
        let all: Vec<f64> = hints.iter().chain(&self.base_hints).copied().collect();
        let mut report = Report::default();
        let proof = checker.prove(&d, &all, &mut report);
        self.checks += 1;
        let mut a = self.record(entry, &report, gains, segments, stretch);
        if let Proof::Fails(f) = proof {
            a.full_check = false;
            a.feasible = false;
            a.relative_margin = f.relative_margin;
            a.binding_joint = f.joint;
            a.kinematic_ok = f.joint.is_some();
            a.first_failure = Some(f);
        }
        Ok((a, report))
    }

    /// The attempt of a full check's report.
    fn record(&self, entry: usize, report: &Report, gains: Gains, segments: usize, stretch: f64) -> Attempt {
        Attempt {
            entry,
            entry_name: self.entries[entry].name.clone(),
            gains,
            segments,
            motion_time: report.motion_time,
            stretch,
            feasible: report.feasible,
            full_check: true,
            relative_margin: report.deciding_margin(),
            binding_joint: report.deciding().binding.map(|b| b.joint),
            kinematic_ok: report.kinematic_ok,
            first_failure: None,
        }
    }

    /// Runs one step of the plan.
    fn step(&mut self, step: FallbackStep) -> Result<(StepRecord, Rescue), DeformError> {
        match step {
            FallbackStep::Gains => self.gains_step(),
            FallbackStep::Segments => self.segments_step(),
            FallbackStep::OtherTrajectory => self.other_step(),
            FallbackStep::Retime => self.retime_step(),
        }
    }

    /// (37) on the chosen entry at the base K; its optimum's gains carry forward.
    fn gains_step(&mut self) -> Result<(StepRecord, Rescue), DeformError> {
        let step = FallbackStep::Gains;
        if let Some(why) = &self.hopeless {
            return Ok((skipped(step, why.clone()), None));
        }
        if self.kinematic_failed {
            let why = "the workspace proof failed: the gains do not change the motion's path";
            return Ok((skipped(step, why.into()), None));
        }
        let k0 = self.settings.segments;
        let s = self.settings.clone().gains(self.gains);
        let t = tune_gains(self.arm, &self.constants, &self.deformed, &s, &self.plan.gains)?;
        self.checks += t.checks;
        let tried: Vec<Attempt> = t
            .trace
            .iter()
            .map(|p| Attempt {
                entry: self.chosen,
                entry_name: self.entries[self.chosen].name.clone(),
                gains: critically_damped(p.kp),
                segments: k0,
                motion_time: self.deformed.motion_time(),
                stretch: 1.0,
                feasible: p.feasible,
                full_check: p.full_check,
                relative_margin: 1.0 - p.objective,
                binding_joint: p.binding_joint,
                kinematic_ok: true,
                first_failure: p.first_failure,
            })
            .collect();
        let best = self.record(self.chosen, &t.report, t.gains, k0, 1.0);
        self.gains = t.gains;
        let mut notes = vec![format!(
            "minimax (37) by pattern search in ln kp: objective {:.6} -> {:.6} in {} checks (final step {:.3})",
            t.start_objective, t.objective, t.checks, t.final_step
        )];
        if !t.feasible {
            notes.push("the optimum does not pass; later steps use its gains".into());
        }
        let rescued = best.feasible;
        let rec = StepRecord {
            step,
            status: if rescued {
                StepStatus::Rescued
            } else {
                StepStatus::Failed
            },
            best: Some(best.clone()),
            tried,
            checks: t.checks,
            notes,
        };
        Ok((rec, rescued.then_some((best, t.report))))
    }

    /// K doubled up to the cap, on the chosen entry with the current gains.
    fn segments_step(&mut self) -> Result<(StepRecord, Rescue), DeformError> {
        let step = FallbackStep::Segments;
        let (k0, cap) = (self.settings.segments, self.plan.max_segments);
        if let Some(why) = &self.hopeless {
            return Ok((skipped(step, why.clone()), None));
        }
        if self.certain_workspace {
            let why = "a point of the motion is outside the workspace: no segment count can prove it";
            return Ok((skipped(step, why.into()), None));
        }
        if k0 >= cap {
            return Ok((
                skipped(step, format!("K = {k0} is already at the cap {cap}")),
                None,
            ));
        }
        let before = self.checks;
        let mut tried = Vec::new();
        let mut k = k0;
        let mut hints = Vec::new();
        while k < cap {
            k = (2 * k).min(cap);
            let (a, r) = self.attempt(self.chosen, self.stored, self.gains, k, 1.0, &hints)?;
            hints = failure_hint(&a);
            tried.push(a.clone());
            if a.feasible {
                return Ok((
                    step_record(step, tried, self.checks - before, Vec::new()),
                    Some((a, r)),
                ));
            }
        }
        Ok((step_record(step, tried, self.checks - before, Vec::new()), None))
    }

    /// The next entries by the selection metric, at the base K with the current gains.
    fn other_step(&mut self) -> Result<(StepRecord, Rescue), DeformError> {
        let step = FallbackStep::OtherTrajectory;
        let (end, start) = (
            self.goal.end.expect("resolved"),
            self.goal.start.expect("resolved"),
        );
        let others: Vec<usize> = rank_entries(self.entries, &end, Some(&start), &self.plan.metric)
            .into_iter()
            .map(|(i, _)| i)
            .filter(|i| *i != self.chosen)
            .take(self.plan.max_entries)
            .collect();
        if others.is_empty() {
            return Ok((
                skipped(step, "the library holds no other solved entry".into()),
                None,
            ));
        }
        let k0 = self.settings.segments;
        let before = self.checks;
        let mut tried = Vec::new();
        let mut notes = Vec::new();
        let mut hints = Vec::new();
        for i in others {
            let name = &self.entries[i].name;
            // a malformed entry is noted, not fatal: the others may still rescue
            let stored = match StoredTrajectory::from_entry(&self.entries[i]) {
                Ok(s) => s,
                Err(e) => {
                    notes.push(format!("entry {i} `{name}` skipped: {e}"));
                    continue;
                }
            };
            match self.attempt(i, &stored, self.gains, k0, 1.0, &hints) {
                Ok((a, r)) => {
                    hints = failure_hint(&a);
                    tried.push(a.clone());
                    if a.feasible {
                        return Ok((
                            step_record(step, tried, self.checks - before, notes),
                            Some((a, r)),
                        ));
                    }
                }
                Err(e) => notes.push(format!("entry {i} `{}` skipped: {e}", self.entries[i].name)),
            }
        }
        Ok((step_record(step, tried, self.checks - before, notes), None))
    }

    /// The smallest passing stretch of t_h: scan, then bisection ([`RetimeSearch`]).
    fn retime_step(&mut self) -> Result<(StepRecord, Rescue), DeformError> {
        let step = FallbackStep::Retime;
        let rs = self.plan.retime.clone();
        if !(rs.max_stretch > 1.0) {
            return Ok((skipped(step, "the largest stretch is 1".into()), None));
        }
        let k0 = self.settings.segments;
        let before = self.checks;
        let mut tried = Vec::new();
        // s = 1 is the base query (with the current gains it failed too, or the gain step
        // would have rescued it)
        let mut lo = 1.0;
        let mut found = None;
        let mut hints = Vec::new();
        for k in 1..=rs.grid {
            let s = 1.0 + (rs.max_stretch - 1.0) * k as f64 / rs.grid as f64;
            let (a, r) = self.attempt(self.chosen, self.stored, self.gains, k0, s, &hints)?;
            hints = failure_hint(&a);
            tried.push(a.clone());
            if a.feasible {
                found = Some((a, r));
                break;
            }
            lo = s;
        }
        let Some((mut a, mut r)) = found else {
            return Ok((step_record(step, tried, self.checks - before, Vec::new()), None));
        };
        let mut hi = a.stretch;
        while hi - lo > rs.tolerance * lo {
            let mid = 0.5 * (lo + hi);
            let (m, mr) = self.attempt(self.chosen, self.stored, self.gains, k0, mid, &hints)?;
            if !m.feasible {
                hints = failure_hint(&m);
            }
            tried.push(m.clone());
            if m.feasible {
                hi = mid;
                (a, r) = (m, mr);
            } else {
                lo = mid;
            }
        }
        let notes = vec![format!(
            "smallest passing stretch {hi:.5} (t_h = {:.5} s); {lo:.5} fails",
            a.motion_time
        )];
        let mut rec = step_record(step, tried, self.checks - before, notes);
        // the passing end of the final bracket, not the scan's first pass
        rec.best = Some(a.clone());
        Ok((rec, Some((a, r))))
    }
}

/// Where an early-exit attempt failed, as a fraction of its motion time (for the next
/// attempt of the same step to look there first); nothing for a full check.
fn failure_hint(a: &Attempt) -> Vec<f64> {
    a.first_failure
        .iter()
        .map(|f| 0.5 * (f.t0 + f.t1) / a.motion_time)
        .collect()
}

/// The midpoints (fractions of t_h) of the `n` intervals of a full report with the smallest
/// relative margin of the deciding bound, among those that fail it.
fn worst_fractions(report: &Report, n: usize) -> Vec<f64> {
    let t_h = report.motion_time;
    let mut bad: Vec<(f64, f64)> = report
        .intervals
        .iter()
        .filter_map(|ir| {
            let m = match report.decided_by {
                BoundKind::Sound => ir.relative_margin.iter().fold(f64::INFINITY, |m, r| m.min(*r)),
                BoundKind::Paper => f64::NEG_INFINITY,
            };
            let m = if !ir.kinematic_ok || m.is_nan() {
                f64::NEG_INFINITY
            } else {
                m
            };
            (m < 0.0).then_some((m, 0.5 * (ir.t0 + ir.t1) / t_h))
        })
        .collect();
    bad.sort_by(|a, b| a.0.total_cmp(&b.0));
    bad.into_iter().take(n).map(|(_, f)| f).collect()
}

/// A step's record from its attempts: rescued by the first passing one, else failed with the
/// best margin.
fn step_record(step: FallbackStep, tried: Vec<Attempt>, checks: usize, notes: Vec<String>) -> StepRecord {
    let pass = tried.iter().find(|a| a.feasible).cloned();
    let best = pass.clone().or_else(|| {
        tried
            .iter()
            .max_by(|a, b| a.relative_margin.total_cmp(&b.relative_margin))
            .cloned()
    });
    StepRecord {
        step,
        status: if pass.is_some() {
            StepStatus::Rescued
        } else {
            StepStatus::Failed
        },
        best,
        tried,
        checks,
        notes,
    }
}

/// The record of a step that did not run, and why.
fn skipped(step: FallbackStep, why: String) -> StepRecord {
    StepRecord {
        step,
        status: StepStatus::Skipped,
        best: None,
        tried: Vec::new(),
        checks: 0,
        notes: vec![why],
    }
}

/// The check of a goal on the library entry `chosen` and, when it fails, the fallbacks of
/// `plan` in order until one passes (paper §V, end, and (37)); see the docs of the `fallback` module.
///
/// `goal` is the query as given: missing boundary states and motion time are taken from the
/// chosen entry (time-scaled) and then held fixed for every entry and stretch, so every check
/// solves the same task. `settings` are the base settings (K, gains, d_bar, bound kind, ...).
/// `constants` are `arm`'s workspace constants (a library's stored ones, or
/// [`crate::constants::compute`]); every attempt's checker shares them.
///
/// Errors are the base query's (a malformed goal or setting, a failed or malformed chosen
/// entry) and an invalid plan; another entry that cannot be prepared is noted and skipped.
pub fn run_fallbacks(
    arm: &Planar3,
    constants: &Arc<WorkspaceConstants>,
    entries: &[Entry],
    chosen: usize,
    goal: &Goal,
    settings: &Settings,
    plan: &FallbackPlan,
) -> Result<FallbackOutcome, DeformError> {
    plan.validate()?;
    let Some(entry) = entries.get(chosen) else {
        return Err(DeformError::BadSetting {
            name: "entry",
            value: chosen as f64,
            problem: "must be an index into the library's entries",
        });
    };
    let stored = StoredTrajectory::from_entry(entry)?;
    let deformed = retarget(arm, &stored, goal)?;
    let resolved = Goal {
        start: Some(deformed.start()),
        end: Some(deformed.end()),
        motion_time: Some(deformed.motion_time()),
    };
    let mut run = Runner {
        arm,
        entries,
        constants: constants.clone(),
        settings,
        plan,
        chosen,
        stored: &stored,
        deformed,
        goal: resolved,
        gains: settings.gains,
        hopeless: None,
        kinematic_failed: false,
        certain_workspace: false,
        checks: 0,
        base_hints: Vec::new(),
    };
    // the base query is a full check: its report is printed, and its failing intervals are
    // where the attempts of every step look first
    let base_report =
        Checker::new(arm, settings.clone(), run.constants.clone())?.check(&stored, &resolved)?;
    run.checks += 1;
    let base = run.record(chosen, &base_report, settings.gains, settings.segments, 1.0);
    run.base_hints = worst_fractions(&base_report, 2);
    let mut out = FallbackOutcome {
        feasible: base.feasible,
        goal: resolved,
        decided_by: settings.bound_kind,
        base: base.clone(),
        undisturbed: None,
        rescued_by: None,
        accepted: None,
        steps: Vec::new(),
        checks: 0,
        report: None,
    };
    if base.feasible {
        out.accepted = Some(base);
        out.report = Some(base_report);
        out.checks = run.checks;
        return Ok(out);
    }
    // sound pruning: the motion itself is beyond a limit, or its path is not in the workspace
    let undisturbed = undisturbed_peak(arm, &run.deformed, plan.peak_samples);
    out.undisturbed = undisturbed;
    run.kinematic_failed = !base_report.kinematic_ok;
    run.certain_workspace = matches!(
        base_report.verdict,
        crate::Verdict::Workspace { certain: true, .. }
    );
    run.hopeless = match undisturbed {
        Some(p) if plan.prune && settings.bound_kind == BoundKind::Sound && p.ratio > 1.0 + 1e-9 => {
            Some(format!(
                "the undisturbed motion needs {:.3} x joint {}'s limit at t = {:.4} s: no gains and no segment count can pass",
                p.ratio,
                p.joint + 1,
                p.t
            ))
        }
        // the refined base check found a point above a limit (between the samples)
        _ => match base_report.refinement.in_fact {
            Some(p) if plan.prune => Some(format!(
                "the undisturbed motion needs {:.3} x joint {}'s limit at t = {:.4} s: no gains and no segment count can pass",
                p.torque.abs() / p.tau_max,
                p.joint + 1,
                p.t
            )),
            _ => None,
        },
    };
    for &step in &plan.steps {
        let (rec, rescue) = run.step(step)?;
        out.steps.push(rec);
        if let Some((a, r)) = rescue {
            out.feasible = true;
            out.rescued_by = Some(step);
            out.accepted = Some(a);
            out.report = Some(r);
            break;
        }
    }
    out.checks = run.checks;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A nonsmooth minimax shaped like the paper-bound gain objective: per interval n,
    /// A_n + B max_i u_i + C_n (max_i v_i)^2 with a feedback term u_i = a_i e^(x_i / 4)
    /// rising and an error-rate term v_i = b_i e^(-x_i / 4) falling in x_i = ln kp_i. Brute
    /// force over a fine grid is the reference.
    #[test]
    fn pattern_search_reaches_the_brute_force_minimax_of_a_gain_shaped_max() {
        let f = |x: &[f64; 3]| {
            let u = (0..3)
                .map(|i| [1.0, 1.3, 0.8][i] * (x[i] / 4.0).exp())
                .fold(0.0, f64::max);
            let v = (0..3)
                .map(|i| [2.0, 1.1, 2.6][i] * (-x[i] / 4.0).exp())
                .fold(0.0, f64::max);
            [(0.5, 0.3), (0.9, 0.1), (0.2, 0.45)]
                .iter()
                .map(|(a, c)| a + 1.0 * u + c * v * v)
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let (lo, hi) = ([-2.0; 3], [2.0; 3]);
        let (x, fx, evals, step) = pattern_search(f, [0.0; 3], lo, hi, 2.0, 1e-3, 500);
        let n = 121;
        let mut grid = f64::INFINITY;
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let g = |m: usize| -2.0 + 4.0 * m as f64 / (n - 1) as f64;
                    grid = grid.min(f(&[g(i), g(j), g(k)]));
                }
            }
        }
        eprintln!("pattern search {fx:.6} at {x:?} in {evals} evaluations (step {step:.1e}); grid {grid:.6}");
        assert!(fx <= grid + 1e-4, "{fx} vs {grid}");
    }

    /// The cut version follows the exact search when every cut returns the loosest lower
    /// bound it may (the threshold itself), and its exact points are the exact values.
    #[test]
    fn pattern_search_below_follows_the_exact_search_with_the_loosest_cuts() {
        let f =
            |x: &[f64; 3]| (x[0] - 0.3).abs() + 2.0 * (x[1] + 0.7).powi(2) + (x[2] * x[0]).abs() + 0.1 * x[2];
        let (lo, hi) = ([-2.0; 3], [2.0; 3]);
        let exact = pattern_search(f, [1.0, 1.0, 1.0], lo, hi, 1.0, 1e-4, 300);
        let mut cuts = 0;
        let cut = pattern_search_below(
            |x, below| match below {
                Some(c) if f(x) >= c => {
                    cuts += 1;
                    (c, false)
                }
                _ => (f(x), true),
            },
            [1.0, 1.0, 1.0],
            lo,
            hi,
            1.0,
            1e-4,
            300,
        );
        assert_eq!(exact, cut);
        assert!(cuts > 10, "{cuts}");
    }

    #[test]
    fn pattern_search_stays_in_the_box_and_finds_a_vertex_of_a_monotone_function() {
        let f = |x: &[f64; 3]| -(x[0] + 2.0 * x[1] + 3.0 * x[2]);
        let (x, fx, evals, _) = pattern_search(f, [0.0; 3], [-1.0; 3], [1.0; 3], 1.0, 0.1, 100);
        assert_eq!(x, [1.0; 3]);
        assert_eq!(fx, -6.0);
        // start, the sweep to the vertex (3), the polls back from it (2: the third is a
        // point of the sweep), then three polls per halving (0.5, 0.25, 0.125)
        assert_eq!(evals, 1 + 3 + 2 + 3 * 3);
    }

    #[test]
    fn plans_from_a_command_line() {
        use FallbackStep::*;
        assert_eq!(
            FallbackPlan::from_cli(None, false).unwrap().steps,
            vec![Gains, Segments, OtherTrajectory]
        );
        assert_eq!(
            FallbackPlan::from_cli(None, true).unwrap().steps,
            vec![Gains, Segments, OtherTrajectory, Retime]
        );
        assert!(
            FallbackPlan::from_cli(Some("none"), false)
                .unwrap()
                .steps
                .is_empty()
        );
        assert_eq!(
            FallbackPlan::from_cli(Some("none"), true).unwrap().steps,
            vec![Retime]
        );
        assert_eq!(
            FallbackPlan::from_cli(Some("other-trajectory, gains"), false)
                .unwrap()
                .steps,
            vec![OtherTrajectory, Gains]
        );
        assert_eq!(
            FallbackPlan::from_cli(Some("retime,segments"), true)
                .unwrap()
                .steps,
            vec![Retime, Segments]
        );
        assert_eq!(
            FallbackPlan::from_cli(Some("retime"), false),
            Err(PlanError::RetimeNotAllowed)
        );
        assert_eq!(
            FallbackPlan::from_cli(Some("gains,gains"), false),
            Err(PlanError::Duplicate(Gains))
        );
        assert_eq!(
            FallbackPlan::from_cli(Some("none,gains"), false),
            Err(PlanError::NoneWithSteps)
        );
        assert_eq!(FallbackPlan::from_cli(Some(""), false), Err(PlanError::Empty));
        assert_eq!(
            FallbackPlan::from_cli(Some("gain"), false),
            Err(PlanError::UnknownStep("gain".into()))
        );
        for s in FallbackStep::ALL {
            assert_eq!(s.name().parse::<FallbackStep>().unwrap(), s);
            assert_eq!(serde_json_name(s), s.name());
        }
        assert!(
            FallbackPlan::paper()
                .allow_retime(true)
                .allow_retime(false)
                .steps
                .len()
                == 3
        );
    }

    /// serde's kebab-case and `name` must agree (the CLI prints one, JSON has the other).
    fn serde_json_name(s: FallbackStep) -> String {
        serde_json::to_string(&s).unwrap().trim_matches('"').to_string()
    }
}
