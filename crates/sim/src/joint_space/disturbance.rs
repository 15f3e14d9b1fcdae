//! The disturbance set of [`crate::disturbance`] for n joints: the same models, the same
//! names and the same seeds, with per-joint state sized by the plant at reset. See that
//! module for why each model is in the set; what changes here is only that vectors are slices
//! of n and the dynamics come from a [`Plant`].

use super::plant::Plant;
use super::reference::JointReference;
use crate::controller::ErrorDynamics;
use crate::disturbance::{At, SignFeedback, Signal, Target, sgn};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot::chain::TrackingGains;

/// What a disturbance may look at when the simulation starts.
pub struct JointSimSetup<'a> {
    /// The robot (true dynamics = the model).
    pub plant: &'a mut dyn Plant,
    /// The tracked reference.
    pub reference: &'a dyn JointReference,
    /// The controller gains.
    pub gains: &'a TrackingGains,
    /// The RK4 step actually used (s).
    pub dt: f64,
    /// The simulated duration (s).
    pub duration: f64,
}

/// What a disturbance may look at when it picks the torque for one step (slices of n).
#[derive(Debug, Clone, Copy)]
pub struct JointStepState<'a> {
    /// Step start time (s); the torque returned is held over [t, t + dt).
    pub t: f64,
    /// Step length (s).
    pub dt: f64,
    /// Measured joint positions at t.
    pub q: &'a [f64],
    /// Measured joint velocities at t.
    pub qdot: &'a [f64],
    /// Tracking error e = q_d - q at t.
    pub e: &'a [f64],
    /// Tracking error rate edot = qdot_d - qdot at t.
    pub edot: &'a [f64],
    /// Commanded torque at t (independent of tau_d, so known when tau_d is chosen).
    pub tau: &'a [f64],
    /// Mass matrix M(q) at t, row-major n x n (empty unless the model
    /// [`JointDisturbance::needs_mass`]).
    pub mass: &'a [f64],
}

/// A disturbance model on n joints: the simulator calls [`JointDisturbance::reset`] once,
/// then [`JointDisturbance::torque`] at every step start.
pub trait JointDisturbance {
    /// The amplitude bound d_bar: |tau_d,i| <= d_bar always (the simulator checks it).
    fn bound(&self) -> f64;
    /// Prepares a run (sizes per-joint state, reseeds, precomputes schedules).
    fn reset(&mut self, _setup: &mut JointSimSetup<'_>) {}
    /// Whether [`JointDisturbance::torque`] reads `state.mass` (when not, the simulator skips
    /// the CRBA at every step; its slice is then empty).
    fn needs_mass(&self) -> bool {
        true
    }
    /// Writes the torque held over [state.t, state.t + state.dt) into `out` (n values);
    /// `plant` is the simulated robot, for models that need M^-1.
    fn torque(&mut self, state: &JointStepState<'_>, plant: &mut dyn Plant, out: &mut [f64]);
}

/// Row `i` of M^-1 (M symmetric) into `row`, `unit` a scratch of n.
fn minv_row(plant: &mut dyn Plant, m: &[f64], i: usize, unit: &mut [f64], row: &mut [f64]) {
    unit.fill(0.0);
    unit[i] = 1.0;
    plant.solve_mass(m, unit, row);
}

/// Seeded random bang-bang per joint, as [`crate::RandomBangBang`]: Poisson switches between
/// +-d_bar from a random sign, the draws made joint by joint in the same order.
#[derive(Debug, Clone)]
pub struct JointRandomBangBang {
    d_bar: f64,
    seed: u64,
    mean_dwell: f64,
    rng: ChaCha8Rng,
    sign: Vec<f64>,
    next_switch: Vec<f64>,
}

impl JointRandomBangBang {
    /// Bang-bang of amplitude `d_bar`, mean dwell time `mean_dwell` seconds, from `seed`.
    pub fn new(d_bar: f64, mean_dwell: f64, seed: u64) -> Self {
        Self {
            d_bar,
            seed,
            mean_dwell,
            rng: ChaCha8Rng::seed_from_u64(seed),
            sign: Vec::new(),
            next_switch: Vec::new(),
        }
    }

    fn dwell(&mut self) -> f64 {
        let u: f64 = self.rng.random();
        -self.mean_dwell * (1.0 - u).ln()
    }
}

impl JointDisturbance for JointRandomBangBang {
    fn bound(&self) -> f64 {
        self.d_bar
    }
    fn reset(&mut self, setup: &mut JointSimSetup<'_>) {
        let n = setup.plant.dof();
        self.rng = ChaCha8Rng::seed_from_u64(self.seed);
        self.sign.resize(n, 1.0);
        self.next_switch.resize(n, 0.0);
        for i in 0..n {
            self.sign[i] = if self.rng.random_bool(0.5) { 1.0 } else { -1.0 };
            self.next_switch[i] = self.dwell();
        }
    }
    fn needs_mass(&self) -> bool {
        false
    }
    fn torque(&mut self, state: &JointStepState<'_>, _plant: &mut dyn Plant, out: &mut [f64]) {
        for i in 0..self.sign.len() {
            while state.t >= self.next_switch[i] {
                self.sign[i] = -self.sign[i];
                let d = self.dwell();
                self.next_switch[i] += d;
            }
            out[i] = self.sign[i] * self.d_bar;
        }
    }
}

impl JointDisturbance for SignFeedback {
    fn bound(&self) -> f64 {
        self.d_bar
    }
    fn needs_mass(&self) -> bool {
        false
    }
    fn torque(&mut self, state: &JointStepState<'_>, _plant: &mut dyn Plant, out: &mut [f64]) {
        let s = match self.signal {
            Signal::Torque => state.tau,
            Signal::Error => state.e,
            Signal::ErrorRate => state.edot,
        };
        for (o, &v) in out.iter_mut().zip(s) {
            *o = self.polarity * self.d_bar * sgn(v);
        }
    }
}

/// The target time of `at` for `joint` (as [`At`] documents), the nominal torque from the
/// plant's inverse dynamics at the step points.
fn resolve(at: At, setup: &mut JointSimSetup<'_>, joint: usize) -> f64 {
    match at {
        At::Seconds(t) => t,
        At::Fraction(f) => f * setup.duration,
        At::NominalPeak { from, to } => {
            let n = setup.plant.dof();
            let (mut q, mut qd, mut qdd, mut tau) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let (a, b) = (from.max(0.0), to.min(setup.duration));
            let k0 = (a / setup.dt).ceil() as usize;
            let k1 = (b / setup.dt).floor() as usize;
            let mut best = (f64::NEG_INFINITY, a);
            for k in k0..=k1.max(k0) {
                let t = (k as f64 * setup.dt).min(setup.duration);
                setup.reference.sample(t, &mut q, &mut qd, &mut qdd);
                setup.plant.inverse_dynamics(&q, &qd, &qdd, &mut tau);
                let v = tau[joint].abs();
                if v > best.0 {
                    best = (v, t);
                }
            }
            best.1
        }
    }
}

/// The time-reversed-kernel worst case of [`crate::WorstCase`] for one joint of n: the error
/// targets from the kernel sign and the sign pattern of M^-1's row, the torque target from
/// the inverse dynamics linearised at the reference's state at T (M, Dq, Dv rows and M^-1,
/// central differences of step 1e-6).
#[derive(Debug, Clone, PartialEq)]
pub struct JointWorstCase {
    d_bar: f64,
    target: Target,
    joint: usize,
    at: At,
    polarity: f64,
    t_star: f64,
    dyn_: Vec<ErrorDynamics>,
    /// Row `joint` of M, Dq and Dv at T (Target::Torque).
    rows: [Vec<f64>; 3],
    /// M^-1 at T, row-major (Target::Torque).
    minv: Vec<f64>,
    /// Scratch: c_k, a unit vector and an M^-1 row.
    c: Vec<f64>,
    unit: Vec<f64>,
    row: Vec<f64>,
}

impl JointWorstCase {
    /// Worst case for `target` of `joint` (0-based, checked at reset) at time `at`;
    /// `polarity` as [`crate::WorstCase::new`].
    pub fn new(d_bar: f64, target: Target, joint: usize, at: At, polarity: f64) -> Self {
        Self {
            d_bar,
            target,
            joint,
            at,
            polarity: sgn(polarity),
            t_star: 0.0,
            dyn_: Vec::new(),
            rows: [Vec::new(), Vec::new(), Vec::new()],
            minv: Vec::new(),
            c: Vec::new(),
            unit: Vec::new(),
            row: Vec::new(),
        }
    }

    /// The resolved target time T (valid after a reset).
    pub fn target_time(&self) -> f64 {
        self.t_star
    }

    /// The joint this model attacks.
    pub fn joint(&self) -> usize {
        self.joint
    }

    fn kernel(&self, lag: f64) -> f64 {
        let lag = lag.max(1e-12);
        let d = &self.dyn_[self.joint];
        match self.target {
            Target::Error => d.e_impulse(lag),
            Target::ErrorRate => d.edot_impulse(lag),
            Target::Feedback => d.u_impulse(lag),
            Target::Torque => 0.0,
        }
    }
}

impl JointDisturbance for JointWorstCase {
    fn bound(&self) -> f64 {
        self.d_bar
    }

    fn reset(&mut self, setup: &mut JointSimSetup<'_>) {
        let n = setup.plant.dof();
        assert!(
            self.joint < n,
            "joint index {} out of range for {n} joints",
            self.joint
        );
        self.t_star = resolve(self.at, setup, self.joint);
        self.dyn_ = (0..n)
            .map(|k| ErrorDynamics::new(setup.gains.kp[k], setup.gains.kv[k]))
            .collect();
        self.c.resize(n, 0.0);
        self.unit.resize(n, 0.0);
        self.row.resize(n, 0.0);
        if self.target == Target::Torque {
            let t = self.t_star.clamp(0.0, setup.duration);
            let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            setup.reference.sample(t, &mut q, &mut qd, &mut qdd);
            let mut m = vec![0.0; n * n];
            setup.plant.mass_matrix(&q, &mut m);
            let mut tau_nom = vec![0.0; n];
            setup.plant.inverse_dynamics(&q, &qd, &qdd, &mut tau_nom);
            let i = self.joint;
            self.polarity = sgn(tau_nom[i]);
            self.minv.resize(n * n, 0.0);
            for k in 0..n {
                minv_row(setup.plant, &m, k, &mut self.unit, &mut self.row);
                self.minv[k * n..(k + 1) * n].copy_from_slice(&self.row);
            }
            let step = 1e-6;
            let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
            let mut partial = |k: usize, in_velocity: bool| {
                let (mut qp, mut qm, mut vp, mut vm) = (q.clone(), q.clone(), qd.clone(), qd.clone());
                if in_velocity {
                    vp[k] += step;
                    vm[k] -= step;
                } else {
                    qp[k] += step;
                    qm[k] -= step;
                }
                setup.plant.inverse_dynamics(&qp, &vp, &qdd, &mut fp);
                setup.plant.inverse_dynamics(&qm, &vm, &qdd, &mut fm);
                (fp[i] - fm[i]) / (2.0 * step)
            };
            let dq: Vec<f64> = (0..n).map(|k| partial(k, false)).collect();
            let dv: Vec<f64> = (0..n).map(|k| partial(k, true)).collect();
            self.rows = [m[i * n..(i + 1) * n].to_vec(), dq, dv];
        }
    }

    fn needs_mass(&self) -> bool {
        // the torque target precomputed M^-1 at T in reset
        self.target != Target::Torque
    }

    fn torque(&mut self, state: &JointStepState<'_>, plant: &mut dyn Plant, out: &mut [f64]) {
        let n = out.len();
        let lag = self.t_star - (state.t + 0.5 * state.dt);
        let p = self.polarity * self.d_bar;
        if self.target == Target::Torque {
            let lag = lag.max(1e-12);
            let [m, dq, dv] = &self.rows;
            for k in 0..n {
                let d = &self.dyn_[k];
                self.c[k] = m[k] * d.u_impulse(lag) - dq[k] * d.e_impulse(lag) - dv[k] * d.edot_impulse(lag);
            }
            for (j, o) in out.iter_mut().enumerate() {
                let kij: f64 = (0..n).map(|k| self.c[k] * self.minv[k * n + j]).sum();
                *o = -p * sgn(kij);
            }
        } else {
            let s = -sgn(self.kernel(lag));
            minv_row(plant, state.mass, self.joint, &mut self.unit, &mut self.row);
            for (o, &r) in out.iter_mut().zip(&self.row) {
                *o = p * s * sgn(r);
            }
        }
    }
}

/// The n-joint disturbance models as one enum (cloneable, so a set can be run many times).
#[derive(Debug, Clone)]
pub enum JointDisturbanceModel {
    /// No disturbance.
    None,
    /// A constant torque (n values); its bound is its largest component.
    Constant(Vec<f64>),
    /// Seeded random bang-bang.
    Random(JointRandomBangBang),
    /// Bang-bang following the sign of a measured signal.
    Feedback(SignFeedback),
    /// Time-reversed-kernel worst case.
    WorstCase(JointWorstCase),
}

impl JointDisturbance for JointDisturbanceModel {
    fn bound(&self) -> f64 {
        match self {
            Self::None => 0.0,
            Self::Constant(c) => c.iter().fold(0.0, |m: f64, v| m.max(v.abs())),
            Self::Random(d) => d.bound(),
            Self::Feedback(d) => JointDisturbance::bound(d),
            Self::WorstCase(d) => d.bound(),
        }
    }

    fn reset(&mut self, setup: &mut JointSimSetup<'_>) {
        match self {
            Self::None | Self::Constant(_) | Self::Feedback(_) => {}
            Self::Random(d) => d.reset(setup),
            Self::WorstCase(d) => d.reset(setup),
        }
    }

    fn needs_mass(&self) -> bool {
        match self {
            Self::None | Self::Constant(_) => false,
            Self::Random(d) => d.needs_mass(),
            Self::Feedback(d) => JointDisturbance::needs_mass(d),
            Self::WorstCase(d) => d.needs_mass(),
        }
    }

    fn torque(&mut self, state: &JointStepState<'_>, plant: &mut dyn Plant, out: &mut [f64]) {
        match self {
            Self::None => out.fill(0.0),
            Self::Constant(c) => out.copy_from_slice(c),
            Self::Random(d) => d.torque(state, plant, out),
            Self::Feedback(d) => JointDisturbance::torque(d, state, plant, out),
            Self::WorstCase(d) => d.torque(state, plant, out),
        }
    }
}

/// A model with a human-readable name.
#[derive(Debug, Clone)]
pub struct JointNamedDisturbance {
    /// Short name, e.g. `const(+,-,+,+,-,+,+)` or `worst-tau[j2]@0.50T`.
    pub name: String,
    /// The model.
    pub model: JointDisturbanceModel,
}

/// A list of named n-joint disturbance models sharing one bound d_bar.
#[derive(Debug, Clone)]
pub struct JointDisturbanceSet {
    /// The common amplitude bound.
    pub d_bar: f64,
    /// Number of joints the models are built for.
    pub dof: usize,
    /// The models.
    pub entries: Vec<JointNamedDisturbance>,
}

/// As [`crate::DisturbanceSet::standard`]'s constants.
const FEEDBACK_TIMES: [f64; 4] = [0.25, 0.5, 0.75, 1.0];
const ERROR_TIMES: [f64; 2] = [0.5, 1.0];
const DWELLS: [f64; 4] = [0.002, 0.01, 0.05, 0.2];

impl JointDisturbanceSet {
    fn empty(d_bar: f64, dof: usize) -> Self {
        Self {
            d_bar,
            dof,
            entries: Vec::new(),
        }
    }

    /// planar3's standard set ([`crate::DisturbanceSet::standard`]) for `dof` joints, in the
    /// same order with the same names and seeds: `none`, the 2^n constant corners, 4 random
    /// bang-bangs, the 6 sign feedbacks, `worst-tau`/`worst-u` per joint at 0.25..1 T,
    /// `worst-tau[jN]@peak`, `worst-e`/`worst-edot` per joint at 0.5 T and T.
    pub fn standard(d_bar: f64, seed: u64, dof: usize) -> Self {
        let mut set = Self::constant_corners(d_bar, dof);
        set.entries.insert(
            0,
            JointNamedDisturbance {
                name: "none".into(),
                model: JointDisturbanceModel::None,
            },
        );
        for (k, &dwell) in DWELLS.iter().enumerate() {
            let s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(k as u64);
            set.push(
                format!("random(dwell={:.0}ms,#{k})", dwell * 1e3),
                JointDisturbanceModel::Random(JointRandomBangBang::new(d_bar, dwell, s)),
            );
        }
        for (signal, label) in [
            (Signal::Torque, "tau"),
            (Signal::Error, "e"),
            (Signal::ErrorRate, "edot"),
        ] {
            for (polarity, pre) in [(1.0, ""), (-1.0, "-")] {
                set.push(
                    format!("{pre}sign({label})"),
                    JointDisturbanceModel::Feedback(SignFeedback {
                        d_bar,
                        signal,
                        polarity,
                    }),
                );
            }
        }
        let feedback = Self::worst_case(
            d_bar,
            dof,
            &FEEDBACK_TIMES.map(At::Fraction),
            &[Target::Torque, Target::Feedback],
        );
        set.entries.extend(feedback.entries);
        let peak = At::NominalPeak {
            from: 0.0,
            to: f64::INFINITY,
        };
        set.entries
            .extend(Self::worst_case(d_bar, dof, &[peak], &[Target::Torque]).entries);
        let error = Self::worst_case(
            d_bar,
            dof,
            &ERROR_TIMES.map(At::Fraction),
            &[Target::Error, Target::ErrorRate],
        );
        set.entries.extend(error.entries);
        set
    }

    /// The 2^n constant disturbances with every sign combination of +-d_bar (joint 1 the
    /// lowest bit, as planar3's).
    pub fn constant_corners(d_bar: f64, dof: usize) -> Self {
        let mut set = Self::empty(d_bar, dof);
        for mask in 0..(1u64 << dof) {
            let s: Vec<f64> = (0..dof)
                .map(|i| if mask >> i & 1 == 0 { 1.0 } else { -1.0 })
                .collect();
            let signs: Vec<&str> = s.iter().map(|&v| if v > 0.0 { "+" } else { "-" }).collect();
            set.push(
                format!("const({})", signs.join(",")),
                JointDisturbanceModel::Constant(s.iter().map(|v| v * d_bar).collect()),
            );
        }
        set
    }

    /// Worst-case models for every joint, target in `targets` and time in `times`.
    pub fn worst_case(d_bar: f64, dof: usize, times: &[At], targets: &[Target]) -> Self {
        let mut set = Self::empty(d_bar, dof);
        for &target in targets {
            let label = match target {
                Target::Error => "e",
                Target::ErrorRate => "edot",
                Target::Feedback => "u",
                Target::Torque => "tau",
            };
            for joint in 0..dof {
                for &at in times {
                    set.push(
                        format!("worst-{label}[j{}]@{}", joint + 1, at.label()),
                        JointDisturbanceModel::WorstCase(JointWorstCase::new(d_bar, target, joint, at, 1.0)),
                    );
                }
            }
        }
        set
    }

    /// One torque-targeted worst case per joint and per interval of the check grid `knots`,
    /// aimed at the nominal torque's peak inside it (`worst-tau[jN]@peak[a,b]`).
    pub fn worst_torque_per_interval(d_bar: f64, dof: usize, knots: &[f64]) -> Self {
        let times: Vec<At> = knots
            .windows(2)
            .map(|w| At::NominalPeak { from: w[0], to: w[1] })
            .collect();
        Self::worst_case(d_bar, dof, &times, &[Target::Torque])
    }

    /// Appends a model.
    pub fn push(&mut self, name: String, model: JointDisturbanceModel) {
        self.entries.push(JointNamedDisturbance { name, model });
    }

    /// Number of models.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True when the set holds no model.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}
