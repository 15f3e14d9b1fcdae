//! The soundness campaign on any arm (issue 12 §4): random retargets of a joint library's
//! entries (end-state perturbations within the limits, motion times around tf, drawn with a
//! seeded ChaCha RNG), each checked by [`deform::JointChecker`] and simulated in closed loop
//! ([`sim::joint_space`]) under the n-joint disturbance set; every simulated commanded torque
//! must lie in its interval's sound enclosure [torque_lo, torque_hi] and every simulated
//! |e_i|, |edot_i| within the check's tracking bound.
//!
//! The simulate-versus-bound comparison is [`simulate_models`] + [`violations`], in one place
//! for the campaign and for `deform --simulate` on a joint library ([`simulate_check`]).

use collocation::{CostKind, JointProblem, JointState, JointTrajectory};
use deform::{DeformError, JointChecker, JointDeformed, JointGoal, JointReport, JointSettings, JointStored};
use library::{EntryStatus, JointEntry, SolveRecord};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use robot::Chain;
use serde::Serialize;
use sim::joint_space::{
    ChainPlant, JointDisturbanceModel, JointDisturbanceSet, JointNamedDisturbance, JointRandomBangBang,
    JointReference, JointWorstCase, joint_interval_extremes, joint_interval_maxima, simulate_joint,
};
use sim::{At, SignFeedback, Signal, Target};
use std::time::Instant;

/// A deformed joint-space motion as the simulator's reference (what the controller tracks).
pub struct DeformedJointReference<'a, 'b>(pub &'b JointDeformed<'a>);

impl JointReference for DeformedJointReference<'_, '_> {
    fn dof(&self) -> usize {
        self.0.dof()
    }
    fn duration(&self) -> f64 {
        self.0.motion_time()
    }
    fn sample(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        self.0.sample(t, q, qd, qdd)
    }
}

/// The grid of a report: knots t0 of every interval and the last t1; the stored piece of each.
pub fn grid(report: &JointReport) -> (Vec<f64>, Vec<usize>) {
    let mut knots: Vec<f64> = report.intervals.iter().map(|i| i.t0).collect();
    knots.extend(report.intervals.last().map(|i| i.t1));
    (knots, report.intervals.iter().map(|i| i.piece).collect())
}

/// Everything a group of simulations shows against one report's grid.
#[derive(Debug, Clone, Serialize)]
pub struct JointComparison {
    /// Per interval and joint the largest simulated |tau_i| (with the model), through sim's
    /// shared fold.
    #[serde(skip)]
    pub maxima: sim::IntervalMaxima<Vec<f64>>,
    /// Per interval and joint the smallest simulated signed torque over every model.
    pub lo: Vec<Vec<f64>>,
    /// Per interval and joint the largest.
    pub hi: Vec<Vec<f64>>,
    /// Per interval and joint the largest interpolation slack of any model (N m).
    pub slack: Vec<Vec<f64>>,
    /// Per joint the largest simulated |e_i| and |edot_i|.
    pub e: Vec<f64>,
    /// See `e`.
    pub edot: Vec<f64>,
    /// Per joint the largest |tau_i|, |q_i| beyond its limits (0 inside) and |qdot_i|
    /// over v_max, over every model: the simulation's own feasibility.
    pub peak_torque: Vec<f64>,
    /// Largest excursion of a measured q beyond [q_min, q_max] (rad, 0 when inside).
    pub position_excursion: f64,
    /// Largest measured |qdot_i| / v_max_i.
    pub velocity_ratio: f64,
    /// Largest excursion of the desired q_d = q + e beyond its limits (rad), at the step points.
    pub desired_position_excursion: f64,
    /// Largest desired |qdot_d,i| / v_max_i at the step points.
    pub desired_velocity_ratio: f64,
    /// Simulations run.
    pub simulations: usize,
    /// Models whose simulation failed, with the reason (each is a failure of the campaign).
    pub failures: Vec<String>,
}

impl JointComparison {
    /// No simulation yet over `intervals` grid intervals of `n` joints.
    pub fn new(intervals: usize, n: usize) -> Self {
        Self {
            maxima: sim::IntervalMaxima::with_dof(intervals, n),
            lo: vec![vec![f64::INFINITY; n]; intervals],
            hi: vec![vec![f64::NEG_INFINITY; n]; intervals],
            slack: vec![vec![0.0; n]; intervals],
            e: vec![0.0; n],
            edot: vec![0.0; n],
            peak_torque: vec![0.0; n],
            position_excursion: 0.0,
            velocity_ratio: 0.0,
            desired_position_excursion: 0.0,
            desired_velocity_ratio: 0.0,
            simulations: 0,
            failures: Vec::new(),
        }
    }

    /// What the check claims, in simulation: every commanded |tau_i| <= tau_max under every
    /// model, and the desired motion within its position and velocity limits. (The measured
    /// state is the desired one minus the tracking error; the check bounds that error but does
    /// not hold the measured state to the limits: see [`JointComparison::measured_within_limits`].)
    pub fn within_limits(&self, chain: &Chain) -> bool {
        self.failures.is_empty()
            && self.desired_position_excursion <= 0.0
            && self.desired_velocity_ratio <= 1.0
            && self.torque_within_limits(chain)
    }

    /// The measured state stays within the position and velocity limits too.
    pub fn measured_within_limits(&self) -> bool {
        self.position_excursion <= 0.0 && self.velocity_ratio <= 1.0
    }

    fn torque_within_limits(&self, chain: &Chain) -> bool {
        self.peak_torque
            .iter()
            .zip(&chain.model.joints)
            .all(|(t, j)| *t <= j.tau_max)
    }
}

/// One model's run, reduced to what the comparison keeps (records are dropped at once: a
/// full set is hundreds of models).
struct Run {
    name: String,
    max: Vec<Vec<f64>>,
    slack: Vec<Vec<f64>>,
    lo: Vec<Vec<f64>>,
    hi: Vec<Vec<f64>>,
    e: Vec<f64>,
    edot: Vec<f64>,
    tau: Vec<f64>,
    excursion: f64,
    velocity_ratio: f64,
    desired_excursion: f64,
    desired_velocity_ratio: f64,
}

fn nan_max(m: &mut f64, v: f64) {
    if !(v <= *m) {
        *m = v;
    }
}

fn nan_min(m: &mut f64, v: f64) {
    if !(v >= *m) {
        *m = v;
    }
}

fn run_one(
    chain: &Chain,
    reference: &(dyn JointReference + Sync),
    knots: &[f64],
    pieces: &[usize],
    model: &JointNamedDisturbance,
    dt: f64,
) -> Result<Run, String> {
    let mut plant = ChainPlant::new(&chain.model);
    let mut m = model.model.clone();
    let rec = simulate_joint(&mut plant, reference, &chain.gains, &mut m, dt)
        .map_err(|e| format!("{}: {e}", model.name))?;
    let (max, slack) = joint_interval_maxima(&mut plant, &chain.gains, reference, &rec, knots, pieces);
    let (lo, hi) = joint_interval_extremes(&mut plant, &chain.gains, reference, &rec, knots);
    let n = rec.dof;
    let (mut excursion, mut velocity_ratio) = (0.0f64, 0.0f64);
    let (mut desired_excursion, mut desired_velocity_ratio) = (0.0f64, 0.0f64);
    for k in 0..rec.len() {
        for (i, j) in chain.model.joints.iter().enumerate() {
            let (q, qd) = (rec.at(&rec.q, k)[i], rec.at(&rec.qdot, k)[i]);
            nan_max(&mut excursion, (j.q_min - q).max(q - j.q_max).max(0.0));
            nan_max(&mut velocity_ratio, qd.abs() / j.v_max);
            // q_d = q + e, qdot_d = qdot + edot
            let (q_d, qd_d) = (q + rec.at(&rec.e, k)[i], qd + rec.at(&rec.edot, k)[i]);
            nan_max(
                &mut desired_excursion,
                (j.q_min - q_d).max(q_d - j.q_max).max(0.0),
            );
            nan_max(&mut desired_velocity_ratio, qd_d.abs() / j.v_max);
        }
    }
    debug_assert_eq!(n, chain.dof());
    Ok(Run {
        name: model.name.clone(),
        max,
        slack,
        lo,
        hi,
        e: rec.max_abs_error(),
        edot: rec.max_abs_error_rate(),
        tau: rec.max_abs_torque(),
        excursion,
        velocity_ratio,
        desired_excursion,
        desired_velocity_ratio,
    })
}

/// Simulates every model on `reference` (in parallel, folded in the models' order, so the
/// result does not depend on the thread count) and folds them into one comparison on the
/// grid `knots` (`pieces[n]` the stored piece of interval n).
pub fn simulate_models(
    chain: &Chain,
    reference: &(dyn JointReference + Sync),
    knots: &[f64],
    pieces: &[usize],
    models: &[JointNamedDisturbance],
    dt: f64,
    into: Option<JointComparison>,
) -> JointComparison {
    let n = chain.dof();
    let mut c = into.unwrap_or_else(|| JointComparison::new(knots.len().saturating_sub(1), n));
    // A chunk of models at a time, each run folded as soon as its chunk ends: a run keeps
    // four K x n tables, and `deform --simulate` runs n K + 20 models, so collecting every run
    // first grew as K^2 (gigabytes at K = 4096); a chunk keeps memory at a few runs.
    let chunk = 4 * rayon::current_num_threads().max(1);
    for models in models.chunks(chunk) {
        let runs: Vec<Result<Run, String>> = models
            .par_iter()
            .map(|m| run_one(chain, reference, knots, pieces, m, dt))
            .collect();
        fold_runs(&mut c, runs, n);
    }
    c
}

/// Folds the runs of one chunk into `c`, in the models' order.
fn fold_runs(c: &mut JointComparison, runs: Vec<Result<Run, String>>, n: usize) {
    for r in runs {
        c.simulations += 1;
        match r {
            Ok(r) => {
                c.maxima.add(&r.name, &r.max, &r.slack);
                for iv in 0..r.lo.len() {
                    for i in 0..n {
                        nan_min(&mut c.lo[iv][i], r.lo[iv][i]);
                        nan_max(&mut c.hi[iv][i], r.hi[iv][i]);
                        nan_max(&mut c.slack[iv][i], r.slack[iv][i]);
                    }
                }
                for i in 0..n {
                    nan_max(&mut c.e[i], r.e[i]);
                    nan_max(&mut c.edot[i], r.edot[i]);
                    nan_max(&mut c.peak_torque[i], r.tau[i]);
                }
                nan_max(&mut c.position_excursion, r.excursion);
                nan_max(&mut c.velocity_ratio, r.velocity_ratio);
                nan_max(&mut c.desired_position_excursion, r.desired_excursion);
                nan_max(&mut c.desired_velocity_ratio, r.desired_velocity_ratio);
            }
            Err(e) => c.failures.push(e),
        }
    }
}

/// What a violation is of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Bound {
    /// Simulated torque above torque_hi.
    TorqueHi,
    /// Simulated torque below torque_lo.
    TorqueLo,
    /// Simulated |e_i| above e_max_i.
    Error,
    /// Simulated |edot_i| above edot_max_i.
    ErrorRate,
}

/// A simulated value outside a sound bound: a bug of the bound.
#[derive(Debug, Clone, Serialize)]
pub struct JointViolation {
    /// Which bound.
    pub bound: Bound,
    /// Grid interval (torque bounds; 0 for the tracking bounds, which cover the whole motion).
    pub interval: usize,
    /// Joint (0-based).
    pub joint: usize,
    /// The bound's value.
    pub limit: f64,
    /// The simulated value.
    pub simulated: f64,
    /// The interpolation slack allowed on top (torques).
    pub slack: f64,
    /// True when the sampled value itself is outside (not only with the slack).
    pub strict: bool,
}

/// The tracking bound's tolerance for RK4's own error (as the planar3 campaign's).
fn over(sim: f64, bound: f64) -> bool {
    !(sim <= bound * (1.0 + 1e-9) + 1e-12)
}

/// Every (interval, joint) where the simulation leaves the report's enclosure
/// [torque_lo, torque_hi] by more than the interpolation slack, and every joint whose
/// simulated |e| or |edot| exceeds the tracking bound. NaN counts as outside.
pub fn violations(report: &JointReport, c: &JointComparison) -> Vec<JointViolation> {
    let mut out = Vec::new();
    // Both sides through sim's one comparison (`exceedances`, NaN never passes): the upper
    // end against max tau + slack, the lower end negated against -(min tau - slack).
    let neg = |v: &[f64]| -> Vec<f64> { v.iter().map(|x| -x).collect() };
    let hi_b: Vec<&[f64]> = report
        .intervals
        .iter()
        .map(|iv| iv.torque_hi.as_slice())
        .collect();
    let lo_b: Vec<Vec<f64>> = report.intervals.iter().map(|iv| neg(&iv.torque_lo)).collect();
    let cell = |a: &[f64], b: &[f64], sign: f64| -> Vec<f64> {
        a.iter().zip(b).map(|(x, s)| sign * x + s).collect()
    };
    let hi_s: Vec<Vec<f64>> = c.hi.iter().zip(&c.slack).map(|(h, s)| cell(h, s, 1.0)).collect();
    let lo_s: Vec<Vec<f64>> = c.lo.iter().zip(&c.slack).map(|(l, s)| cell(l, s, -1.0)).collect();
    for (n, i) in sim::exceedances(&hi_b, &hi_s) {
        let (limit, simulated) = (report.intervals[n].torque_hi[i], c.hi[n][i]);
        out.push(JointViolation {
            bound: Bound::TorqueHi,
            interval: n,
            joint: i,
            limit,
            simulated,
            slack: c.slack[n][i],
            strict: !(simulated <= limit),
        });
    }
    for (n, i) in sim::exceedances(&lo_b, &lo_s) {
        let (limit, simulated) = (report.intervals[n].torque_lo[i], c.lo[n][i]);
        out.push(JointViolation {
            bound: Bound::TorqueLo,
            interval: n,
            joint: i,
            limit,
            simulated,
            slack: c.slack[n][i],
            strict: !(simulated >= limit),
        });
    }
    let tr = &report.tracking;
    // Without a closed fixed point the report has no tracking bound to compare: the checker
    // then leaves every torque enclosure infinite (whatever the verdict names first).
    let bounded = !matches!(report.verdict, deform::JointVerdict::TrackingUnbounded)
        && report
            .intervals
            .iter()
            .any(|iv| iv.torque_hi.iter().chain(&iv.torque_lo).any(|v| v.is_finite()));
    for i in 0..if bounded { tr.e_max.len() } else { 0 } {
        for (bound, sim, b) in [
            (Bound::Error, c.e[i], tr.e_max[i]),
            (Bound::ErrorRate, c.edot[i], tr.edot_max[i]),
        ] {
            if over(sim, b) {
                out.push(JointViolation {
                    bound,
                    interval: 0,
                    joint: i,
                    limit: b,
                    simulated: sim,
                    slack: 0.0,
                    strict: true,
                });
            }
        }
    }
    out
}

/// Seed of the random models of [`simulate_check`] (as planar3's `deform --simulate`).
pub const SIMULATE_SEED: u64 = 20_240_601;

/// `deform --simulate` on a joint library: the full standard set for n joints plus one
/// torque-targeted worst case per interval and joint (only `none` at d_bar = 0), against
/// the report of `deformed`. Returns the comparison and its violations.
pub fn simulate_check(
    chain: &Chain,
    deformed: &JointDeformed<'_>,
    report: &JointReport,
    dt: f64,
) -> (JointComparison, Vec<JointViolation>) {
    let (knots, pieces) = grid(report);
    let n = chain.dof();
    let models = if report.d_bar == 0.0 {
        vec![none()]
    } else {
        let mut s = JointDisturbanceSet::standard(report.d_bar, SIMULATE_SEED, n);
        s.entries
            .extend(JointDisturbanceSet::worst_torque_per_interval(report.d_bar, n, &knots).entries);
        s.entries
    };
    let reference = DeformedJointReference(deformed);
    let c = simulate_models(chain, &reference, &knots, &pieces, &models, dt, None);
    let v = violations(report, &c);
    (c, v)
}

fn none() -> JointNamedDisturbance {
    JointNamedDisturbance {
        name: "none".into(),
        model: JointDisturbanceModel::None,
    }
}

/// The reduced set of one retarget at d_bar > 0, as planar3's [`crate::reduced_set`]:
/// `sign(tau)`, `-sign(tau)`, two seeded random bang-bangs (10 and 50 ms dwell), the
/// torque-targeted worst case per joint at its nominal peak, and one aimed at each
/// `(joint, interval)` of `targets` (the torque bound's weak spots).
pub fn reduced_set(
    d_bar: f64,
    dof: usize,
    seed: u64,
    knots: &[f64],
    targets: &[(usize, usize)],
) -> Vec<JointNamedDisturbance> {
    let mut set = Vec::new();
    for (polarity, name) in [(1.0, "sign(tau)"), (-1.0, "-sign(tau)")] {
        set.push(JointNamedDisturbance {
            name: name.into(),
            model: JointDisturbanceModel::Feedback(SignFeedback {
                d_bar,
                signal: Signal::Torque,
                polarity,
            }),
        });
    }
    for (k, dwell) in [0.01, 0.05].into_iter().enumerate() {
        set.push(JointNamedDisturbance {
            name: format!("random(dwell={:.0}ms)", dwell * 1e3),
            model: JointDisturbanceModel::Random(JointRandomBangBang::new(
                d_bar,
                dwell,
                seed.wrapping_add(k as u64),
            )),
        });
    }
    let worst = |joint: usize, at: At, label: String| JointNamedDisturbance {
        name: format!("worst-tau[j{}]@{label}", joint + 1),
        model: JointDisturbanceModel::WorstCase(JointWorstCase::new(d_bar, Target::Torque, joint, at, 1.0)),
    };
    for j in 0..dof {
        set.push(worst(
            j,
            At::NominalPeak {
                from: 0.0,
                to: f64::INFINITY,
            },
            "peak".into(),
        ));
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

/// Which (joint, interval) cells get an aimed worst case: per joint the binding interval
/// (largest |bound|) and the `per_joint` intervals with the smallest gap between the
/// enclosure and the undisturbed torque (on the side the undisturbed torque is nearer).
pub fn aim_targets(report: &JointReport, nominal: &JointComparison, per_joint: usize) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    let n = report.tau_max.len();
    let ivs = &report.intervals;
    for j in 0..n {
        let mag = |k: usize| ivs[k].torque_hi[j].abs().max(ivs[k].torque_lo[j].abs());
        if let Some(k) = (0..ivs.len()).max_by(|&a, &b| mag(a).total_cmp(&mag(b))) {
            out.push((j, k));
        }
        let gap =
            |k: usize| (ivs[k].torque_hi[j] - nominal.hi[k][j]).min(nominal.lo[k][j] - ivs[k].torque_lo[j]);
        let mut by_gap: Vec<usize> = (0..ivs.len()).collect();
        by_gap.sort_by(|&a, &b| gap(a).total_cmp(&gap(b)));
        for &k in by_gap.iter().take(per_joint) {
            if !out.contains(&(j, k)) {
                out.push((j, k));
            }
        }
    }
    out
}

/// How goals are drawn around an entry (all amplitudes uniform in [-a, a] per joint).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointPerturbation {
    /// End position (rad or m).
    pub end_position: f64,
    /// End velocity, around the entry's time-scaled end velocity (rad/s).
    pub end_velocity: f64,
    /// Probability that the start state moves too.
    pub start_probability: f64,
    /// Start position (rad).
    pub start_position: f64,
    /// Start velocity (rad/s), around the time-scaled start velocity.
    pub start_velocity: f64,
    /// Probability that the motion time moves.
    pub time_probability: f64,
    /// t_h = tf * factor, the factor uniform in this range.
    pub time_factor: (f64, f64),
}

impl Default for JointPerturbation {
    fn default() -> Self {
        Self {
            end_position: 0.15,
            end_velocity: 0.2,
            start_probability: 0.25,
            start_position: 0.05,
            start_velocity: 0.05,
            time_probability: 0.5,
            time_factor: (0.9, 1.2),
        }
    }
}

/// Settings of a joint-space campaign.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointConfig {
    /// Retargets to evaluate.
    pub retargets: usize,
    /// Seed of the goal and disturbance draws.
    pub seed: u64,
    /// Disturbance bounds d_bar (N m); every retarget runs at each.
    pub d_bars: Vec<f64>,
    /// How goals are drawn.
    pub perturbation: JointPerturbation,
    /// Every `full_every`-th retarget (0: none) also runs the full set at each d_bar > 0.
    pub full_every: usize,
    /// RK4 step (s), at most [`sim::joint_space::JOINT_MAX_STEP`].
    pub dt: f64,
    /// Aimed worst cases per joint beyond the binding interval ([`aim_targets`]).
    pub aim_per_joint: usize,
    /// The checker's segments K.
    pub segments: usize,
    /// Give up after `retargets * max_attempts_factor` draws.
    pub max_attempts_factor: usize,
    /// Print progress to stderr.
    pub progress: bool,
}

impl Default for JointConfig {
    fn default() -> Self {
        Self {
            retargets: 1000,
            seed: 1,
            d_bars: vec![0.0],
            perturbation: JointPerturbation::default(),
            full_every: 50,
            dt: sim::DEFAULT_STEP,
            aim_per_joint: 1,
            segments: 16,
            max_attempts_factor: 50,
            progress: false,
        }
    }
}

/// One drawn retarget.
#[derive(Debug, Clone, Serialize)]
pub struct JointCase {
    /// Position in the campaign.
    pub index: usize,
    /// Entry it deforms.
    pub entry: String,
    /// The goal's start (when moved), end and motion time.
    pub start: Option<JointState>,
    /// End state.
    pub end: JointState,
    /// t_h when moved.
    pub motion_time: Option<f64>,
    /// Seed of its random disturbances.
    pub sim_seed: u64,
    #[serde(skip)]
    entry_index: usize,
}

impl JointCase {
    fn goal(&self) -> JointGoal {
        JointGoal {
            start: self.start.clone(),
            end: Some(self.end.clone()),
            motion_time: self.motion_time,
        }
    }
}

/// One retarget at one d_bar.
#[derive(Debug, Clone, Serialize)]
pub struct JointOutcome {
    /// Retarget index.
    pub index: usize,
    /// d_bar (N m).
    pub d_bar: f64,
    /// The check proved it feasible.
    pub feasible: bool,
    /// The verdict in words (Debug form).
    pub verdict: String,
    /// In simulation, under every model run: commanded torque within its limits and the desired
    /// motion within its position and velocity limits ([`JointComparison::within_limits`]).
    pub sim_feasible: bool,
    /// The measured state also stayed within the position and velocity limits.
    pub measured_within_limits: bool,
    /// Largest measured |qdot_i| / v_max_i and position excursion (rad), over every model.
    pub measured_velocity_ratio: f64,
    /// See `measured_velocity_ratio`.
    pub measured_position_excursion: f64,
    /// The binding joint (smallest relative margin of the bound; 0-based).
    pub binding_joint: usize,
    /// max |bound| / max simulated |tau| on the binding joint, over the whole motion.
    pub ratio: f64,
    /// Simulations run.
    pub simulations: usize,
    /// Wall time of the check (s).
    pub check_seconds: f64,
    /// Violations of a sound bound (each a bug).
    pub violations: Vec<JointViolation>,
    /// Simulation failures.
    pub failures: Vec<String>,
    /// Check failure (the report could not be made).
    pub check_error: Option<String>,
}

/// Nearest-rank quantiles of a list.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Spread {
    /// Smallest.
    pub min: f64,
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest.
    pub max: f64,
}

impl Spread {
    fn of(v: &[f64]) -> Self {
        let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        s.sort_by(f64::total_cmp);
        if s.is_empty() {
            return Self {
                min: f64::NAN,
                median: f64::NAN,
                p95: f64::NAN,
                max: f64::NAN,
            };
        }
        let rank = |p: f64| s[((p * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1];
        Self {
            min: s[0],
            median: rank(0.5),
            p95: rank(0.95),
            max: s[s.len() - 1],
        }
    }
}

/// The summary of one d_bar.
#[derive(Debug, Clone, Serialize)]
pub struct JointSummary {
    /// d_bar (N m).
    pub d_bar: f64,
    /// Retargets.
    pub retargets: usize,
    /// Simulations run.
    pub simulations: usize,
    /// Violations of the sound torque enclosure (with the interpolation slack).
    pub torque_violations: usize,
    /// Of those, outside without the slack.
    pub torque_violations_strict: usize,
    /// Violations of the tracking bound.
    pub tracking_violations: usize,
    /// Simulation or check failures.
    pub failures: usize,
    /// Proven feasible by the check.
    pub proven: usize,
    /// Within every limit in simulation.
    pub sim_feasible: usize,
    /// Proven feasible and sim-feasible.
    pub proven_and_sim_feasible: usize,
    /// Proven feasible but a simulation left a limit (a wrong "feasible": must be 0).
    pub wrong_feasible: usize,
    /// Proven feasible and sim-feasible, but the measured state (desired minus the bounded
    /// error) left a position or velocity limit: what the check does not claim, counted.
    pub proven_measured_outside: usize,
    /// bound / simulated on the binding joint.
    pub ratio: Spread,
    /// Check wall time (ms).
    pub check_ms: Spread,
}

/// A whole campaign.
#[derive(Debug, Clone, Serialize)]
pub struct JointCampaignResult {
    /// Robot name.
    pub robot: String,
    /// Joint names.
    pub joint_names: Vec<String>,
    /// Settings.
    pub config: JointConfig,
    /// Entries usable.
    pub entries: usize,
    /// Retargets evaluated.
    pub retargets: usize,
    /// Draws made (rejected goals redrawn).
    pub attempts: usize,
    /// Per d_bar.
    pub summaries: Vec<JointSummary>,
    /// Every violation of a sound bound with its case.
    pub violations: Vec<(JointCase, JointOutcome)>,
    /// Wall time (s).
    pub seconds: f64,
}

fn sym(rng: &mut ChaCha8Rng, a: f64) -> f64 {
    if a > 0.0 { rng.random_range(-a..=a) } else { 0.0 }
}

/// Draws one goal around `stored`, or None when it leaves a limit (position with a 1 %
/// range margin, velocity) or does not retarget.
fn draw_goal(
    rng: &mut ChaCha8Rng,
    stored: &JointStored,
    chain: &Chain,
    p: &JointPerturbation,
) -> Option<(Option<JointState>, JointState, Option<f64>)> {
    let tf = stored.tf();
    let t_h = if rng.random_bool(p.time_probability) {
        Some(tf * rng.random_range(p.time_factor.0..=p.time_factor.1))
    } else {
        None
    };
    let scale = tf / t_h.unwrap_or(tf);
    let mut ok = true;
    let mut state = |base: &JointState, dq: f64, dv: f64, rng: &mut ChaCha8Rng| {
        let mut s = JointState {
            q: Vec::with_capacity(base.q.len()),
            qd: Vec::with_capacity(base.q.len()),
        };
        for (i, j) in chain.model.joints.iter().enumerate() {
            let q = base.q[i] + sym(rng, dq);
            let v = base.qd[i] * scale + sym(rng, dv);
            let margin = 0.01 * (j.q_max - j.q_min).min(10.0);
            ok &= q >= j.q_min + margin && q <= j.q_max - margin && v.abs() <= j.v_max;
            s.q.push(q);
            s.qd.push(v);
        }
        s
    };
    let end = state(stored.end(), p.end_position, p.end_velocity, rng);
    let start = rng
        .random_bool(p.start_probability)
        .then(|| state(stored.start(), p.start_position, p.start_velocity, rng));
    ok.then_some((start, end, t_h))
}

/// A library of smooth hand-made entries (not optimal solutions) for a chain, for tests and
/// for a campaign before a baked library exists: per end state of `ends` and motion time of
/// `tfs`, the quintic per joint from `start` at rest to (q1, qd1) with zero end acceleration,
/// sampled at `intervals` + 1 uniform nodes with tau = ID(q, qdot, qddot) there.
pub fn hand_made_entries(
    chain: &Chain,
    start: &[f64],
    ends: &[JointState],
    tfs: &[f64],
    intervals: usize,
) -> Vec<JointEntry> {
    let n = chain.dof();
    let mut data = robot::chain::Data::<f64>::new(&chain.model);
    let z = vec![0.0; n];
    let mut out = Vec::new();
    for (e, end) in ends.iter().enumerate() {
        for &tf in tfs {
            let quintic = sim::joint_space::JointQuintic::new([start, &z, &z], [&end.q, &end.qd, &z], tf);
            let mut traj = JointTrajectory {
                dof: n,
                t: Vec::new(),
                q: Vec::new(),
                qd: Vec::new(),
                qdd: Vec::new(),
                tau: Vec::new(),
            };
            let (mut q, mut qd, mut qdd) = (z.clone(), z.clone(), z.clone());
            for j in 0..=intervals {
                let t = if j == intervals {
                    tf
                } else {
                    tf * j as f64 / intervals as f64
                };
                quintic.sample(t, &mut q, &mut qd, &mut qdd);
                robot::chain::inverse_dynamics(&chain.model, &mut data, &q, &qd, &qdd);
                traj.t.push(t);
                traj.q.extend(&q);
                traj.qd.extend(&qd);
                traj.qdd.extend(&qdd);
                traj.tau.extend(&data.tau);
            }
            out.push(JointEntry {
                name: format!("quintic-{e}-tf{tf:.2}"),
                problem: JointProblem {
                    start: JointState::at_rest(start.to_vec()),
                    end: end.clone(),
                    tf,
                    cost: CostKind::EffortAboveGravity,
                    intervals,
                },
                problem_hash: [0; 32],
                status: EntryStatus::Solved,
                solve: SolveRecord {
                    status: "hand-made quintic (not an optimal solution)".into(),
                    sqp_iterations: 0,
                    qp_iterations: 0,
                    objective: 0.0,
                    max_defect: 0.0,
                    kkt_residual: 0.0,
                },
                trajectory: Some(traj),
            });
        }
    }
    out
}

/// Why a joint campaign cannot run.
#[derive(Debug, thiserror::Error)]
pub enum JointCampaignError {
    /// No entry is usable for the chain.
    #[error("no entry of the library is solved with a trajectory of {0} joints")]
    NoEntries(usize),
    /// An entry does not load.
    #[error("entry `{name}`: {source}")]
    Entry {
        /// Entry name.
        name: String,
        /// Why.
        source: DeformError,
    },
    /// The checker refuses the chain or settings.
    #[error("checker: {0}")]
    Checker(DeformError),
    /// A setting is out of range.
    #[error("{0}")]
    BadConfig(String),
    /// Too many goals left a limit or did not retarget.
    #[error(
        "found {found} retargets in {attempts} draws; widen the limits' margins or shrink the perturbation"
    )]
    TooManySkips {
        /// Found.
        found: usize,
        /// Draws.
        attempts: usize,
    },
}

/// Runs the campaign on `entries` of `chain`.
pub fn run_joint(
    chain: &Chain,
    entries: &[JointEntry],
    cfg: &JointConfig,
) -> Result<JointCampaignResult, JointCampaignError> {
    let started = Instant::now();
    let n = chain.dof();
    if !(cfg.dt > 0.0 && cfg.dt <= sim::joint_space::JOINT_MAX_STEP) {
        return Err(JointCampaignError::BadConfig(format!(
            "RK4 step {} s must be in (0, {}] s",
            cfg.dt,
            sim::joint_space::JOINT_MAX_STEP
        )));
    }
    if cfg.d_bars.iter().any(|d| !(d.is_finite() && *d >= 0.0)) {
        return Err(JointCampaignError::BadConfig(format!(
            "d_bar {:?} must be finite and >= 0",
            cfg.d_bars
        )));
    }
    let stored: Vec<JointStored> = entries
        .iter()
        .filter(|e| e.is_usable(n))
        .map(|e| {
            JointStored::from_entry(e, chain).map_err(|source| JointCampaignError::Entry {
                name: e.name.clone(),
                source,
            })
        })
        .collect::<Result<_, _>>()?;
    if stored.is_empty() {
        return Err(JointCampaignError::NoEntries(n));
    }
    // goals are drawn sequentially, so the campaign is the same for a seed at any thread count
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut cases = Vec::with_capacity(cfg.retargets);
    let mut attempts = 0;
    while cases.len() < cfg.retargets {
        attempts += 1;
        if attempts > cfg.retargets.max(1) * cfg.max_attempts_factor {
            return Err(JointCampaignError::TooManySkips {
                found: cases.len(),
                attempts,
            });
        }
        let k = rng.random_range(0..stored.len());
        let sim_seed: u64 = rng.random();
        let Some((start, end, motion_time)) = draw_goal(&mut rng, &stored[k], chain, &cfg.perturbation)
        else {
            continue;
        };
        let case = JointCase {
            index: cases.len(),
            entry: stored[k].name().to_string(),
            start,
            end,
            motion_time,
            sim_seed,
            entry_index: k,
        };
        if deform::joint_retarget(&stored[k], &case.goal()).is_ok() {
            cases.push(case);
        }
    }
    let checkers: Vec<(f64, JointChecker)> = cfg
        .d_bars
        .iter()
        .map(|&d| {
            JointChecker::new(chain, JointSettings::default().segments(cfg.segments).d_bar(d))
                .map(|c| (d, c))
                .map_err(JointCampaignError::Checker)
        })
        .collect::<Result<_, _>>()?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let outcomes: Vec<Vec<JointOutcome>> = cases
        .par_iter()
        .map(|case| {
            let o: Vec<JointOutcome> = checkers
                .iter()
                .map(|(d_bar, checker)| {
                    evaluate(chain, &stored[case.entry_index], case, *d_bar, checker, cfg)
                })
                .collect();
            let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if cfg.progress && (k.is_multiple_of(50) || k == cases.len()) {
                eprintln!(
                    "{k}/{} retargets ({:.0} s)",
                    cases.len(),
                    started.elapsed().as_secs_f64()
                );
            }
            o
        })
        .collect();
    let summaries = (0..checkers.len())
        .map(|k| summarize(cfg.d_bars[k], outcomes.iter().map(|o| &o[k])))
        .collect();
    let mut violations = Vec::new();
    for (case, outs) in cases.iter().zip(&outcomes) {
        for o in outs {
            let wrong = o.feasible && !o.sim_feasible;
            if wrong || !o.violations.is_empty() || !o.failures.is_empty() || o.check_error.is_some() {
                violations.push((case.clone(), o.clone()));
            }
        }
    }
    Ok(JointCampaignResult {
        robot: chain.model.name.clone(),
        joint_names: chain.joint_names(),
        config: cfg.clone(),
        entries: stored.len(),
        retargets: cases.len(),
        attempts,
        summaries,
        violations,
        seconds: started.elapsed().as_secs_f64(),
    })
}

fn evaluate(
    chain: &Chain,
    stored: &JointStored,
    case: &JointCase,
    d_bar: f64,
    checker: &JointChecker,
    cfg: &JointConfig,
) -> JointOutcome {
    let mut out = JointOutcome {
        index: case.index,
        d_bar,
        feasible: false,
        verdict: String::new(),
        sim_feasible: false,
        measured_within_limits: false,
        measured_velocity_ratio: f64::NAN,
        measured_position_excursion: f64::NAN,
        binding_joint: 0,
        ratio: f64::NAN,
        simulations: 0,
        check_seconds: 0.0,
        violations: Vec::new(),
        failures: Vec::new(),
        check_error: None,
    };
    let d = match checker.retarget(stored, &case.goal()) {
        Ok(d) => d,
        Err(e) => {
            out.check_error = Some(e.to_string());
            return out;
        }
    };
    let t0 = Instant::now();
    let report = match checker.check_deformed(&d) {
        Ok(r) => r,
        Err(e) => {
            out.check_error = Some(e.to_string());
            return out;
        }
    };
    out.check_seconds = t0.elapsed().as_secs_f64();
    out.feasible = report.feasible;
    out.verdict = format!("{:?}", report.verdict);
    let (knots, pieces) = grid(&report);
    let reference = DeformedJointReference(&d);
    let mut c = simulate_models(chain, &reference, &knots, &pieces, &[none()], cfg.dt, None);
    if d_bar > 0.0 && !report.intervals.is_empty() {
        let targets = aim_targets(&report, &c, cfg.aim_per_joint);
        let set = reduced_set(d_bar, chain.dof(), case.sim_seed, &knots, &targets);
        c = simulate_models(chain, &reference, &knots, &pieces, &set, cfg.dt, Some(c));
        if cfg.full_every > 0 && case.index.is_multiple_of(cfg.full_every) {
            let mut s = JointDisturbanceSet::standard(d_bar, case.sim_seed, chain.dof());
            s.entries
                .extend(JointDisturbanceSet::worst_torque_per_interval(d_bar, chain.dof(), &knots).entries);
            c = simulate_models(chain, &reference, &knots, &pieces, &s.entries, cfg.dt, Some(c));
        }
    }
    out.simulations = c.simulations;
    out.sim_feasible = c.within_limits(chain);
    out.measured_within_limits = c.measured_within_limits();
    out.measured_velocity_ratio = c.velocity_ratio;
    out.measured_position_excursion = c.position_excursion;
    out.failures = c.failures.clone();
    // an unbounded tracking error leaves no torque bound to compare (the verdict says so)
    if !report.intervals.is_empty()
        && report
            .intervals
            .iter()
            .all(|iv| iv.torque_hi.len() == chain.dof())
    {
        out.violations = violations(&report, &c);
    }
    let bj = report.binding.map(|b| b.joint).unwrap_or(0);
    out.binding_joint = bj;
    let bound = report
        .intervals
        .iter()
        .map(|iv| {
            iv.torque_hi
                .get(bj)
                .copied()
                .unwrap_or(f64::NAN)
                .abs()
                .max(iv.torque_lo.get(bj).copied().unwrap_or(f64::NAN).abs())
        })
        .fold(0.0f64, f64::max);
    out.ratio = bound / c.peak_torque[bj];
    out
}

fn summarize<'a>(d_bar: f64, outs: impl Iterator<Item = &'a JointOutcome>) -> JointSummary {
    let outs: Vec<&JointOutcome> = outs.collect();
    let count = |f: &dyn Fn(&JointOutcome) -> bool| outs.iter().filter(|o| f(o)).count();
    let torque = |o: &JointOutcome, strict: bool| {
        o.violations
            .iter()
            .filter(|v| matches!(v.bound, Bound::TorqueHi | Bound::TorqueLo) && (v.strict || !strict))
            .count()
    };
    let ratios: Vec<f64> = outs
        .iter()
        .filter(|o| o.check_error.is_none())
        .map(|o| o.ratio)
        .collect();
    let ms: Vec<f64> = outs.iter().map(|o| o.check_seconds * 1e3).collect();
    JointSummary {
        d_bar,
        retargets: outs.len(),
        simulations: outs.iter().map(|o| o.simulations).sum(),
        torque_violations: outs.iter().map(|o| torque(o, false)).sum(),
        torque_violations_strict: outs.iter().map(|o| torque(o, true)).sum(),
        tracking_violations: outs
            .iter()
            .map(|o| {
                o.violations
                    .iter()
                    .filter(|v| matches!(v.bound, Bound::Error | Bound::ErrorRate))
                    .count()
            })
            .sum(),
        failures: count(&|o| !o.failures.is_empty() || o.check_error.is_some()),
        proven: count(&|o| o.feasible),
        sim_feasible: count(&|o| o.sim_feasible),
        proven_and_sim_feasible: count(&|o| o.feasible && o.sim_feasible),
        wrong_feasible: count(&|o| o.feasible && !o.sim_feasible),
        proven_measured_outside: count(&|o| o.feasible && o.sim_feasible && !o.measured_within_limits),
        ratio: Spread::of(&ratios),
        check_ms: Spread::of(&ms),
    }
}

impl JointCampaignResult {
    /// Violations of a sound bound, simulation failures and check failures, summed over d_bar.
    pub fn bad(&self) -> usize {
        self.summaries
            .iter()
            .map(|s| s.torque_violations + s.tracking_violations + s.failures + s.wrong_feasible)
            .sum()
    }
}

fn num(v: f64) -> String {
    if v.is_nan() {
        "n/a".into()
    } else {
        format!("{v:.3}")
    }
}

/// The campaign as a markdown section (one table row per d_bar).
pub fn joint_markdown(r: &JointCampaignResult, library: &str) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "### {} ({} joints)\n\nLibrary: {library} ({} usable entries). {} retargets ({} draws), seed {}, K = {}, RK4 step {} ms, full set on every {}th retarget; {:.0} s.\n\n",
        r.robot,
        r.joint_names.len(),
        r.entries,
        r.retargets,
        r.attempts,
        r.config.seed,
        r.config.segments,
        r.config.dt * 1e3,
        r.config.full_every,
        r.seconds
    ));
    s.push_str("| d_bar (N m) | simulations | torque violations (strict) | tracking violations | failures | proven feasible | sim-feasible | proven / sim-feasible | wrong feasible | proven, measured state beyond a q/qdot limit | bound / sim, binding joint: median (p95, max) | check ms median (p95) |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for d in &r.summaries {
        let frac = if d.sim_feasible > 0 {
            format!(
                "{} / {} = {:.3}",
                d.proven_and_sim_feasible,
                d.sim_feasible,
                d.proven_and_sim_feasible as f64 / d.sim_feasible as f64
            )
        } else {
            "n/a (none sim-feasible)".into()
        };
        s.push_str(&format!(
            "| {} | {} | {} ({}) | {} | {} | {} | {} | {frac} | {} | {} | {} ({}, {}) | {} ({}) |\n",
            d.d_bar,
            d.simulations,
            d.torque_violations,
            d.torque_violations_strict,
            d.tracking_violations,
            d.failures,
            d.proven,
            d.sim_feasible,
            d.wrong_feasible,
            d.proven_measured_outside,
            num(d.ratio.median),
            num(d.ratio.p95),
            num(d.ratio.max),
            num(d.check_ms.median),
            num(d.check_ms.p95),
        ));
    }
    s
}

/// A hand-made library around the reference motion of the shipped arms (docs/method.md §6:
/// `panda-reach`, `ur5-reach`), for a campaign before a baked library exists: quintics from the
/// reference start at rest to a 3 x 3 grid of end positions around the reference end (the
/// first joint and a second large joint moved by -0.2, 0, +0.2 rad), with the reference end
/// velocity, at tf 0.7, 0.8 and 0.9 s (27 entries, N = 40). `None` for other arms.
pub fn reference_entries(chain: &Chain) -> Option<Vec<JointEntry>> {
    use std::f64::consts::PI;
    let (start, end_q, end_qd, moved): (Vec<f64>, Vec<f64>, Vec<f64>, [usize; 2]) =
        match chain.model.name.as_str() {
            "panda" => (
                vec![0.0, -PI / 4.0, 0.0, -3.0 * PI / 4.0, 0.0, PI / 2.0, PI / 4.0],
                vec![1.0, -0.35, 0.0, -2.2, 0.0, 1.9, PI / 4.0],
                vec![1.2, 0.6, 0.0, 0.6, 0.0, 0.0, 0.0],
                [0, 3],
            ),
            "ur5" => (
                vec![0.0, -PI / 2.0, PI / 2.0, -PI / 2.0, -PI / 2.0, 0.0],
                vec![1.2, -1.1, 1.1, -1.5, -PI / 2.0, 0.0],
                vec![1.8, 0.6, -0.6, 0.0, 0.0, 0.0],
                [0, 1],
            ),
            _ => return None,
        };
    if start.len() != chain.dof() {
        return None;
    }
    let mut ends = Vec::new();
    for a in [-0.2, 0.0, 0.2] {
        for b in [-0.2, 0.0, 0.2] {
            let mut q = end_q.clone();
            q[moved[0]] += a;
            q[moved[1]] += b;
            ends.push(JointState {
                q,
                qd: end_qd.clone(),
            });
        }
    }
    Some(hand_made_entries(chain, &start, &ends, &[0.7, 0.8, 0.9], 40))
}
