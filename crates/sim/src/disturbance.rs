//! Bounded disturbance torques tau_d with |tau_d,i| <= d_bar at every instant.
//!
//! The simulator asks a [`Disturbance`] for one torque per RK4 step, at the step start, and
//! holds it constant over the whole step: the applied tau_d(t) is then piecewise constant,
//! so the bound holds at every instant, not just at samples, and RK4 never integrates
//! across a jump.
//!
//! Which disturbance pushes the commanded torque up? The closed loop gives
//! e'' + kv e' + kp e = -w with w = M^-1 tau_d, hence u = kv e' + kp e = -(h * w) with h the
//! impulse response of (kv s + kp)/(s^2 + kv s + kp), and tau - tau_nominal ~= M u
//! = -M (h * M^-1 tau_d). At low frequency h * w -> w, so tau -> tau_nominal - tau_d: the
//! controller cancels the disturbance and |tau_i| grows when tau_d,i has the sign opposite to
//! tau_i. h changes sign once (critical damping: h(s) = a e^{-a s}(2 - a s), a = sqrt(kp)),
//! so the worst bang-bang for tau_i(T) is the time-reversed kernel sign, which beats any
//! constant by the factor int|h| = 1 + 2/e^2 ~= 1.27 ([`Target::Torque`]). Near rest the
//! commanded friction F(qdot_d - edot) adds a term of slope k_c / 0.1 in edot that is as
//! large as M u; [`WorstCase`] linearises the whole inverse dynamics to account for it.

use crate::controller::{ErrorDynamics, Gains};
use crate::reference::Reference;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot::{Mat3, Planar3, Vec3, solve3};

/// What a disturbance may look at when the simulation starts.
pub struct SimSetup<'a> {
    /// The robot (true dynamics = the model).
    pub arm: &'a Planar3,
    /// The tracked reference.
    pub reference: &'a dyn Reference,
    /// The controller gains.
    pub gains: &'a Gains,
    /// The RK4 step actually used (s).
    pub dt: f64,
    /// The simulated duration (s).
    pub duration: f64,
}

/// What a disturbance may look at when it picks the torque for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepState {
    /// Step start time (s); the torque returned is held over [t, t + dt).
    pub t: f64,
    /// Step length (s).
    pub dt: f64,
    /// Measured joint angles at t.
    pub q: Vec3<f64>,
    /// Measured joint velocities at t.
    pub qdot: Vec3<f64>,
    /// Tracking error e = q_d - q at t.
    pub e: Vec3<f64>,
    /// Tracking error rate edot = qdot_d - qdot at t.
    pub edot: Vec3<f64>,
    /// Commanded torque at t. It does not depend on tau_d (the controller never sees it),
    /// so the current value, not the previous step's, is known when tau_d is chosen.
    pub tau: Vec3<f64>,
    /// Mass matrix M(q) at t (w = M^-1 tau_d is what drives the error).
    pub mass: Mat3<f64>,
}

/// A disturbance model: the simulator calls [`Disturbance::reset`] once, then
/// [`Disturbance::torque`] at every step start.
pub trait Disturbance {
    /// The amplitude bound d_bar this model promises: |tau_d,i| <= d_bar always. The
    /// simulator checks every returned torque against it.
    fn bound(&self) -> f64;
    /// Prepares a run (reseeds random models, precomputes worst-case schedules).
    fn reset(&mut self, _setup: &SimSetup<'_>) {}
    /// The torque held over [state.t, state.t + state.dt).
    fn torque(&mut self, state: &StepState) -> Vec3<f64>;
}

/// +1 for x >= 0, -1 otherwise: a bang-bang never idles at zero, so |tau_d,i| = d_bar.
pub(crate) fn sgn(x: f64) -> f64 {
    if x >= 0.0 { 1.0 } else { -1.0 }
}

/// Row `i` of M^-1 (M is symmetric, so it is the solution of M x = unit_i).
fn minv_row(m: &Mat3<f64>, i: usize) -> Vec3<f64> {
    let mut unit = [0.0; 3];
    unit[i] = 1.0;
    solve3(m, &unit)
}

/// Seeded random bang-bang: each joint flips between +d_bar and -d_bar at random times
/// (exponentially distributed dwell times, so switches form a Poisson process), starting
/// from a random sign. Switch times are continuous, but a switch takes effect at the first
/// step start at or after it (the torque is held over each step).
#[derive(Debug, Clone)]
pub struct RandomBangBang {
    d_bar: f64,
    seed: u64,
    mean_dwell: f64,
    rng: ChaCha8Rng,
    sign: Vec3<f64>,
    next_switch: Vec3<f64>,
}

impl RandomBangBang {
    /// Bang-bang of amplitude `d_bar`, mean dwell time `mean_dwell` seconds, from `seed`.
    pub fn new(d_bar: f64, mean_dwell: f64, seed: u64) -> Self {
        let mut s = Self {
            d_bar,
            seed,
            mean_dwell,
            rng: ChaCha8Rng::seed_from_u64(seed),
            sign: [1.0; 3],
            next_switch: [0.0; 3],
        };
        s.restart();
        s
    }

    /// Exponential dwell time by inversion (1 - U in (0, 1], so the log is finite).
    fn dwell(&mut self) -> f64 {
        let u: f64 = self.rng.random();
        -self.mean_dwell * (1.0 - u).ln()
    }

    fn restart(&mut self) {
        self.rng = ChaCha8Rng::seed_from_u64(self.seed);
        for i in 0..3 {
            self.sign[i] = if self.rng.random_bool(0.5) { 1.0 } else { -1.0 };
            self.next_switch[i] = self.dwell();
        }
    }
}

impl Disturbance for RandomBangBang {
    fn bound(&self) -> f64 {
        self.d_bar
    }
    fn reset(&mut self, _setup: &SimSetup<'_>) {
        self.restart();
    }
    fn torque(&mut self, state: &StepState) -> Vec3<f64> {
        for i in 0..3 {
            while state.t >= self.next_switch[i] {
                self.sign[i] = -self.sign[i];
                let d = self.dwell();
                self.next_switch[i] += d;
            }
        }
        self.sign.map(|s| s * self.d_bar)
    }
}

/// The measured signal a state-feedback disturbance takes its sign from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// The commanded torque tau_i.
    Torque,
    /// The tracking error e_i.
    Error,
    /// The tracking error rate edot_i.
    ErrorRate,
}

/// State feedback bang-bang d_i = polarity * d_bar * sign(signal_i), signal taken at the
/// step start. `polarity = -1` with [`Signal::Torque`] opposes the commanded torque, which
/// the controller answers by commanding more (it cancels tau_d at low frequency).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignFeedback {
    /// Amplitude d_bar.
    pub d_bar: f64,
    /// Which signal's sign is followed.
    pub signal: Signal,
    /// +1 (signed) or -1 (anti-signed).
    pub polarity: f64,
}

impl Disturbance for SignFeedback {
    fn bound(&self) -> f64 {
        self.d_bar
    }
    fn torque(&mut self, state: &StepState) -> Vec3<f64> {
        let s = match self.signal {
            Signal::Torque => state.tau,
            Signal::Error => state.e,
            Signal::ErrorRate => state.edot,
        };
        s.map(|v| self.polarity * self.d_bar * sgn(v))
    }
}

/// The quantity a [`WorstCase`] disturbance maximises at its target time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// The tracking error e_i(T) (kernel g, docs/method.md §5's bound |w|/kp).
    Error,
    /// The error rate edot_i(T) (kernel g', docs/method.md §5's bound 2|w|/(e sqrt(kp))).
    ErrorRate,
    /// The PD feedback u_i(T) = kv edot_i + kp e_i (kernel h).
    Feedback,
    /// The commanded torque deviation tau_i(T) - tau_nominal,i(T) ~= (M u)_i, pushed towards
    /// the sign of the nominal torque so that |tau_i(T)| grows.
    Torque,
}

/// When a [`WorstCase`] disturbance aims.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum At {
    /// An absolute time in seconds.
    Seconds(f64),
    /// A fraction of the simulated duration (1.0 = the end).
    Fraction(f64),
    /// Where the nominal torque |ID(q_d, qdot_d, qddot_d)_joint| peaks within [from, to]
    /// seconds (clipped to the motion), scanned at the simulation's step points: the
    /// instant a torque check is most likely to fail. With the knots of a check grid this
    /// aims one model at each interval's peak ([`DisturbanceSet::worst_torque_per_interval`]).
    NominalPeak {
        /// Window start (s).
        from: f64,
        /// Window end (s).
        to: f64,
    },
}

impl At {
    /// The target time for `joint`'s model in the run described by `setup`.
    fn resolve(self, setup: &SimSetup<'_>, joint: usize) -> f64 {
        match self {
            At::Seconds(t) => t,
            At::Fraction(f) => f * setup.duration,
            At::NominalPeak { from, to } => {
                let (a, b) = (from.max(0.0), to.min(setup.duration));
                let k0 = (a / setup.dt).ceil() as usize;
                let k1 = (b / setup.dt).floor() as usize;
                let mut best = (f64::NEG_INFINITY, a);
                for k in k0..=k1.max(k0) {
                    let t = (k as f64 * setup.dt).min(setup.duration);
                    let (q, qd, qdd) = setup.reference.sample(t);
                    let v = setup.arm.inverse_dynamics(&q, &qd, &qdd)[joint].abs();
                    if v > best.0 {
                        best = (v, t);
                    }
                }
                best.1
            }
        }
    }

    /// Short label for model names.
    pub(crate) fn label(self) -> String {
        match self {
            At::Seconds(t) => format!("{t:.3}s"),
            At::Fraction(f) => format!("{f:.2}T"),
            At::NominalPeak { from, to } if from <= 0.0 && to == f64::INFINITY => "peak".into(),
            At::NominalPeak { from, to } => format!("peak[{from:.3},{to:.3}]"),
        }
    }
}

/// Worst-case bang-bang for one joint's target quantity at one time T.
///
/// For the error quantities (exactly linear in w = M(q)^-1 tau_d and decoupled per joint),
/// x_i(T) = -int k(T - s) w_i(s) ds with k = g, g' or h; the maximiser is
/// w_i(s) = -polarity |w_i|max sign(k(T - s)) (a time-reversed kernel sign), and the largest
/// |w_i| comes from tau_d,j = d_bar sign(sigma) sign((M^-1)_ij), with M^-1 at the current
/// state.
///
/// For [`Target::Torque`] the map tau_d -> tau_i is linearised at the reference's state at T:
/// tau = ID(q_d, qdot_d, qddot_d) - Dq e - Dv edot + M u to first order (Dq, Dv the partials
/// of the inverse dynamics in q and qdot; Dv carries the steep Coulomb slope k_c / 0.1 near
/// rest, which can outweigh M u), so delta tau_i(T) ~= -int sum_j K_ij(T - s) tau_d,j(s) ds
/// with K_ij = sum_k (M_ik h_k - Dq_ik g_k - Dv_ik g'_k) (M^-1)_kj, and the maximiser is
/// tau_d,j = -p d_bar sign(K_ij(T - s)), p the sign of the nominal torque at T.
///
/// After T every pattern holds its last value. The schedule is read at each step's
/// midpoint, which places the quantised switch nearest the ideal one.
#[derive(Debug, Clone, PartialEq)]
pub struct WorstCase {
    d_bar: f64,
    target: Target,
    joint: usize,
    at: At,
    polarity: f64,
    // resolved by reset:
    t_star: f64,
    dyn_: [ErrorDynamics; 3],
    /// Target::Torque's row i of M, Dq, Dv at the reference's state at T (index [which][k]).
    rows: [Vec3<f64>; 3],
    /// M^-1 at the reference's state at T.
    minv: Mat3<f64>,
}

impl WorstCase {
    /// Worst case for `target` of `joint` (0-based) at time `at`. `polarity` (+1 or -1) picks
    /// the sign pushed for the error targets; [`Target::Torque`] ignores it and pushes
    /// |tau_joint| up.
    pub fn new(d_bar: f64, target: Target, joint: usize, at: At, polarity: f64) -> Self {
        assert!(joint < 3, "joint index {joint} out of range");
        let g = ErrorDynamics::new(1.0, 2.0);
        Self {
            d_bar,
            target,
            joint,
            at,
            polarity: sgn(polarity),
            t_star: 0.0,
            dyn_: [g; 3],
            rows: [[0.0; 3]; 3],
            minv: [[0.0; 3]; 3],
        }
    }

    /// The resolved target time T (valid after a reset).
    pub fn target_time(&self) -> f64 {
        self.t_star
    }

    /// The kernel of the target, as a function of the lag T - s.
    fn kernel(&self, lag: f64) -> f64 {
        // At lag <= 0 (at or after T) use the kernel's sign just after zero.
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

impl Disturbance for WorstCase {
    fn bound(&self) -> f64 {
        self.d_bar
    }

    fn reset(&mut self, setup: &SimSetup<'_>) {
        self.t_star = self.at.resolve(setup, self.joint);
        self.dyn_ = std::array::from_fn(|k| ErrorDynamics::of(setup.gains, k));
        if self.target == Target::Torque {
            let t = self.t_star.clamp(0.0, setup.duration);
            let (q, qd, qdd) = setup.reference.sample(t);
            let m = setup.arm.mass_matrix(&q);
            let tau_nom = setup.arm.inverse_dynamics(&q, &qd, &qdd);
            let i = self.joint;
            self.polarity = sgn(tau_nom[i]);
            self.minv = std::array::from_fn(|k| minv_row(&m, k));
            // Central differences of the inverse dynamics: the kernel only needs their signs'
            // worth of accuracy, and the step keeps the error at ~1e-10 relative.
            let step = 1e-6;
            let partial = |k: usize, in_velocity: bool| {
                let (mut qp, mut qm, mut vp, mut vm) = (q, q, qd, qd);
                if in_velocity {
                    vp[k] += step;
                    vm[k] -= step;
                } else {
                    qp[k] += step;
                    qm[k] -= step;
                }
                let (fp, fm) = (
                    setup.arm.inverse_dynamics(&qp, &vp, &qdd),
                    setup.arm.inverse_dynamics(&qm, &vm, &qdd),
                );
                (fp[i] - fm[i]) / (2.0 * step)
            };
            self.rows = [
                m[i],
                std::array::from_fn(|k| partial(k, false)),
                std::array::from_fn(|k| partial(k, true)),
            ];
        }
    }

    fn torque(&mut self, state: &StepState) -> Vec3<f64> {
        let lag = self.t_star - (state.t + 0.5 * state.dt);
        let p = self.polarity * self.d_bar;
        if self.target == Target::Torque {
            let lag = lag.max(1e-12);
            let [m, dq, dv] = &self.rows;
            // c_k = M_ik h_k - Dq_ik g_k - Dv_ik g'_k, then K_ij = sum_k c_k (M^-1)_kj.
            let c: Vec3<f64> = std::array::from_fn(|k| {
                let d = &self.dyn_[k];
                m[k] * d.u_impulse(lag) - dq[k] * d.e_impulse(lag) - dv[k] * d.edot_impulse(lag)
            });
            // delta tau_i = -int sum_j K_ij tau_d,j: oppose K's sign to push tau_i towards p.
            std::array::from_fn(|j| {
                let kij: f64 = (0..3).map(|k| c[k] * self.minv[k][j]).sum();
                -p * sgn(kij)
            })
        } else {
            // x_i(T) = -int k w_i: w_i must have the sign of -p k.
            let s = -sgn(self.kernel(lag));
            let row = minv_row(&state.mass, self.joint);
            row.map(|r| p * s * sgn(r))
        }
    }
}

/// The disturbance models as one enum (cloneable, so a set can be run many times).
#[derive(Debug, Clone)]
pub enum DisturbanceModel {
    /// No disturbance.
    None,
    /// A constant torque; its bound is its largest component.
    Constant(Vec3<f64>),
    /// Seeded random bang-bang.
    Random(RandomBangBang),
    /// Bang-bang following the sign of a measured signal.
    Feedback(SignFeedback),
    /// Time-reversed-kernel worst case.
    WorstCase(WorstCase),
}

impl Disturbance for DisturbanceModel {
    fn bound(&self) -> f64 {
        match self {
            DisturbanceModel::None => 0.0,
            DisturbanceModel::Constant(c) => c.iter().fold(0.0, |m: f64, v| m.max(v.abs())),
            DisturbanceModel::Random(d) => d.bound(),
            DisturbanceModel::Feedback(d) => d.bound(),
            DisturbanceModel::WorstCase(d) => d.bound(),
        }
    }

    fn reset(&mut self, setup: &SimSetup<'_>) {
        match self {
            DisturbanceModel::None | DisturbanceModel::Constant(_) => {}
            DisturbanceModel::Random(d) => d.reset(setup),
            DisturbanceModel::Feedback(d) => d.reset(setup),
            DisturbanceModel::WorstCase(d) => d.reset(setup),
        }
    }

    fn torque(&mut self, state: &StepState) -> Vec3<f64> {
        match self {
            DisturbanceModel::None => [0.0; 3],
            DisturbanceModel::Constant(c) => *c,
            DisturbanceModel::Random(d) => d.torque(state),
            DisturbanceModel::Feedback(d) => d.torque(state),
            DisturbanceModel::WorstCase(d) => d.torque(state),
        }
    }
}

/// A model with a human-readable name.
#[derive(Debug, Clone)]
pub struct NamedDisturbance {
    /// Short name, e.g. `const(+,-,+)` or `worst-tau[j2]@0.50T`.
    pub name: String,
    /// The model.
    pub model: DisturbanceModel,
}

/// A list of named disturbance models sharing one bound d_bar.
#[derive(Debug, Clone)]
pub struct DisturbanceSet {
    /// The common amplitude bound.
    pub d_bar: f64,
    /// The models.
    pub entries: Vec<NamedDisturbance>,
}

/// Target times of the worst-case feedback/torque models, as fractions of the duration.
const FEEDBACK_TIMES: [f64; 4] = [0.25, 0.5, 0.75, 1.0];
/// Target times of the worst-case error models (the error kernels forget in ~0.2 s, so two
/// times suffice: mid-motion and the end).
const ERROR_TIMES: [f64; 2] = [0.5, 1.0];
/// Mean dwell times of the random bang-bangs (s): faster and slower than the loop's
/// ~30 ms time constant.
const DWELLS: [f64; 4] = [0.002, 0.01, 0.05, 0.2];

impl DisturbanceSet {
    /// The standard set for amplitude `d_bar`:
    /// - `none`;
    /// - `const(s1,s2,s3)`: the 8 constant corners +-d_bar;
    /// - `random(dwell=..ms,#k)`: 4 seeded random bang-bangs (seeds derived from `seed`);
    /// - `sign(tau)`, `-sign(tau)`, `sign(e)`, `-sign(e)`, `sign(edot)`, `-sign(edot)`;
    /// - `worst-tau[jN]@xT` and `worst-u[jN]@xT` for each joint and x in 0.25, 0.5, 0.75, 1;
    /// - `worst-tau[jN]@peak` for each joint, aimed where its nominal torque peaks;
    /// - `worst-e[jN]@xT` and `worst-edot[jN]@xT` for each joint and x in 0.5, 1.
    pub fn standard(d_bar: f64, seed: u64) -> Self {
        let mut set = Self::constant_corners(d_bar);
        set.entries.insert(
            0,
            NamedDisturbance {
                name: "none".into(),
                model: DisturbanceModel::None,
            },
        );
        for (k, &dwell) in DWELLS.iter().enumerate() {
            let s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(k as u64);
            set.push(
                format!("random(dwell={:.0}ms,#{k})", dwell * 1e3),
                DisturbanceModel::Random(RandomBangBang::new(d_bar, dwell, s)),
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
                    DisturbanceModel::Feedback(SignFeedback {
                        d_bar,
                        signal,
                        polarity,
                    }),
                );
            }
        }
        set.entries.extend(
            Self::worst_case(
                d_bar,
                &FEEDBACK_TIMES.map(At::Fraction),
                &[Target::Torque, Target::Feedback],
            )
            .entries,
        );
        let peak = At::NominalPeak {
            from: 0.0,
            to: f64::INFINITY,
        };
        set.entries
            .extend(Self::worst_case(d_bar, &[peak], &[Target::Torque]).entries);
        set.entries.extend(
            Self::worst_case(
                d_bar,
                &ERROR_TIMES.map(At::Fraction),
                &[Target::Error, Target::ErrorRate],
            )
            .entries,
        );
        set
    }

    /// The 2^3 constant disturbances with every sign combination of +-d_bar.
    pub fn constant_corners(d_bar: f64) -> Self {
        let mut set = Self {
            d_bar,
            entries: Vec::new(),
        };
        for mask in 0..8u32 {
            let s: Vec3<f64> = std::array::from_fn(|i| if mask >> i & 1 == 0 { 1.0 } else { -1.0 });
            let c = |v: f64| if v > 0.0 { '+' } else { '-' };
            set.push(
                format!("const({},{},{})", c(s[0]), c(s[1]), c(s[2])),
                DisturbanceModel::Constant(s.map(|v| v * d_bar)),
            );
        }
        set
    }

    /// Worst-case models for every joint, target in `targets` and time in `times`
    /// (polarity +1; the torque target picks its own).
    pub fn worst_case(d_bar: f64, times: &[At], targets: &[Target]) -> Self {
        let mut set = Self {
            d_bar,
            entries: Vec::new(),
        };
        for &target in targets {
            let label = match target {
                Target::Error => "e",
                Target::ErrorRate => "edot",
                Target::Feedback => "u",
                Target::Torque => "tau",
            };
            for joint in 0..3 {
                for &at in times {
                    set.push(
                        format!("worst-{label}[j{}]@{}", joint + 1, at.label()),
                        DisturbanceModel::WorstCase(WorstCase::new(d_bar, target, joint, at, 1.0)),
                    );
                }
            }
        }
        set
    }

    /// One [`Target::Torque`] model per joint and per interval of the check grid `knots`,
    /// each aimed at the nominal torque's peak inside its interval: the adversary a
    /// per-interval torque bound has to survive. Names: `worst-tau[jN]@peak[a,b]`.
    pub fn worst_torque_per_interval(d_bar: f64, knots: &[f64]) -> Self {
        let times: Vec<At> = knots
            .windows(2)
            .map(|w| At::NominalPeak { from: w[0], to: w[1] })
            .collect();
        Self::worst_case(d_bar, &times, &[Target::Torque])
    }

    /// Appends a model.
    pub fn push(&mut self, name: String, model: DisturbanceModel) {
        self.entries.push(NamedDisturbance { name, model });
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
