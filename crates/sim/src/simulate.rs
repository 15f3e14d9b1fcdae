//! Fixed-step RK4 integration of the closed loop, its record and the per-interval torque
//! maxima the bound checker compares against.

use crate::controller::{Gains, torque_from_parts};
use crate::disturbance::{Disturbance, SimSetup, StepState};
use crate::reference::Reference;
use robot::{Mat3, Planar3, Vec3, solve3};
use std::fmt;

/// The largest RK4 step accepted (docs/method.md §4: step <= 1 ms).
pub const MAX_STEP: f64 = 1e-3;
/// The default RK4 step (s).
pub const DEFAULT_STEP: f64 = 5e-4;

/// Why a simulation could not run or was stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum SimError {
    /// The requested step is not a positive finite number.
    InvalidStep {
        /// The requested step (s).
        dt: f64,
    },
    /// The requested step exceeds [`MAX_STEP`].
    StepTooLarge {
        /// The requested step (s).
        dt: f64,
        /// The largest accepted step (s).
        max: f64,
    },
    /// The reference's duration is not a positive finite number.
    InvalidDuration {
        /// The duration the reference reported (s).
        duration: f64,
    },
    /// A gain is not positive and finite.
    InvalidGains(Gains),
    /// The n-joint simulator's plant, reference and gains disagree on the number of joints,
    /// or a gain is not positive and finite.
    JointCount {
        /// Joints of the plant.
        plant: usize,
        /// Joints of the reference.
        reference: usize,
        /// Number of kp gains.
        kp: usize,
        /// Number of kv gains.
        kv: usize,
    },
    /// The reference or the tracking error became NaN or infinite.
    NonFinite {
        /// Time at which it was seen (s).
        t: f64,
        /// Which quantity.
        what: &'static str,
    },
    /// A disturbance model broke its own bound (a bug in the model, never accepted).
    DisturbanceOutOfBound {
        /// Step start time (s).
        t: f64,
        /// Joint (0-based).
        joint: usize,
        /// The torque it returned.
        value: f64,
        /// Its declared bound d_bar.
        bound: f64,
    },
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::InvalidStep { dt } => write!(f, "RK4 step {dt} s is not a positive finite number"),
            SimError::StepTooLarge { dt, max } => write!(f, "RK4 step {dt} s exceeds the maximum {max} s"),
            SimError::InvalidDuration { duration } => {
                write!(
                    f,
                    "reference duration {duration} s is not a positive finite number"
                )
            }
            SimError::InvalidGains(g) => write!(
                f,
                "gains must be positive and finite, got kp {:?}, kv {:?}",
                g.kp, g.kv
            ),
            SimError::JointCount {
                plant,
                reference,
                kp,
                kv,
            } => write!(
                f,
                "the plant has {plant} joints, the reference {reference}, the gains {kp} kp and {kv} kv (all must match, gains positive and finite)"
            ),
            SimError::NonFinite { t, what } => write!(f, "{what} is not finite at t = {t:.6} s"),
            SimError::DisturbanceOutOfBound {
                t,
                joint,
                value,
                bound,
            } => write!(
                f,
                "disturbance model returned {value} N m on joint {} at t = {t:.6} s, beyond its bound {bound} N m",
                joint + 1
            ),
        }
    }
}

impl std::error::Error for SimError {}

/// Everything recorded at every step point t_k = k dt, k = 0..=n (dt = duration / n).
///
/// All quantities at index k are those of the integrated state at t_k, so `tau[k]` is the
/// torque the controller commands at t_k exactly. `tau_d[k]` is the disturbance held over
/// `[t_k, t_k+1)`; the last entry repeats the previous one (nothing is applied after the end).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record {
    /// The RK4 step used (s).
    pub dt: f64,
    /// Sample times t_k (s).
    pub t: Vec<f64>,
    /// Joint angles q.
    pub q: Vec<Vec3<f64>>,
    /// Joint velocities qdot.
    pub qdot: Vec<Vec3<f64>>,
    /// Tracking errors e = q_d - q.
    pub e: Vec<Vec3<f64>>,
    /// Tracking error rates edot = qdot_d - qdot.
    pub edot: Vec<Vec3<f64>>,
    /// Commanded torques tau.
    pub tau: Vec<Vec3<f64>>,
    /// Disturbance torques tau_d.
    pub tau_d: Vec<Vec3<f64>>,
}

/// Per-joint max |x_i| over a list of 3-vectors.
fn max_abs(v: &[Vec3<f64>]) -> Vec3<f64> {
    v.iter()
        .fold([0.0; 3], |m, x| std::array::from_fn(|i| m[i].max(x[i].abs())))
}

impl Record {
    fn with_capacity(n: usize, dt: f64) -> Self {
        Self {
            dt,
            t: Vec::with_capacity(n),
            q: Vec::with_capacity(n),
            qdot: Vec::with_capacity(n),
            e: Vec::with_capacity(n),
            edot: Vec::with_capacity(n),
            tau: Vec::with_capacity(n),
            tau_d: Vec::with_capacity(n),
        }
    }

    /// Number of samples (steps + 1).
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Per-joint max |e_i| over the record.
    pub fn max_abs_error(&self) -> Vec3<f64> {
        max_abs(&self.e)
    }

    /// Per-joint max |edot_i| over the record.
    pub fn max_abs_error_rate(&self) -> Vec3<f64> {
        max_abs(&self.edot)
    }

    /// Per-joint max |tau_i| over the record.
    pub fn max_abs_torque(&self) -> Vec3<f64> {
        max_abs(&self.tau)
    }

    /// Per-joint max |tau_d,i| over the record.
    pub fn max_abs_disturbance(&self) -> Vec3<f64> {
        max_abs(&self.tau_d)
    }
}

/// One evaluation of the closed loop at an RK4 stage, on the error state (e, edot).
///
/// The measured state is q = q_d - e, qdot = qdot_d - edot; the controller commands tau
/// from it and the plant, the full model M(q) qddot + N(q, qdot) = tau + tau_d, gives qddot,
/// so e'' = qddot_d - qddot. M and N are shared by the controller and the plant (the same
/// model, evaluated once).
struct Stage {
    q: Vec3<f64>,
    qdot: Vec3<f64>,
    qddot_d: Vec3<f64>,
    tau: Vec3<f64>,
    m: Mat3<f64>,
    n: Vec3<f64>,
}

impl Stage {
    /// Evaluates the controller at time `t` on the error state (e, edot).
    fn new(
        arm: &Planar3,
        gains: &Gains,
        reference: &dyn Reference,
        t: f64,
        e: &Vec3<f64>,
        edot: &Vec3<f64>,
    ) -> Result<Self, SimError> {
        let (q_d, qdot_d, qddot_d) = reference.sample(t);
        if !(q_d.iter().chain(&qdot_d).chain(&qddot_d).all(|v| v.is_finite())) {
            return Err(SimError::NonFinite {
                t,
                what: "reference sample",
            });
        }
        let q: Vec3<f64> = std::array::from_fn(|i| q_d[i] - e[i]);
        let qdot: Vec3<f64> = std::array::from_fn(|i| qdot_d[i] - edot[i]);
        let m = arm.mass_matrix(&q);
        let n = arm.bias_torque(&q, &qdot);
        let tau = torque_from_parts(gains, &m, &n, &qddot_d, e, edot);
        Ok(Self {
            q,
            qdot,
            qddot_d,
            tau,
            m,
            n,
        })
    }

    /// e'' = qddot_d - qddot with the plant's qddot = M^-1 (tau + tau_d - N).
    fn eddot(&self, tau_d: &Vec3<f64>) -> Vec3<f64> {
        let rhs: Vec3<f64> = std::array::from_fn(|i| self.tau[i] + tau_d[i] - self.n[i]);
        let qddot = solve3(&self.m, &rhs);
        std::array::from_fn(|i| self.qddot_d[i] - qddot[i])
    }
}

/// a + s b for 3-vectors.
fn axpy(a: &Vec3<f64>, s: f64, b: &Vec3<f64>) -> Vec3<f64> {
    std::array::from_fn(|i| a[i] + s * b[i])
}

/// Simulates the closed loop of docs/method.md §2 over [0, reference.duration()] with fixed-step RK4.
///
/// The robot starts on the reference (e(0) = edot(0) = 0). The integrated state is the error
/// (e, edot), with q = q_d - e and the plant's full model giving e'' = qddot_d - qddot (see
/// the loop for why). The step used is
/// duration / ceil(duration / dt) <= dt, so the record ends exactly at the duration; `dt`
/// itself must be positive and at most [`MAX_STEP`]. The disturbance is reset once, then
/// queried at each step start with the state there and held constant over the step (see
/// [`crate::disturbance`]); the simulator rejects any value beyond its declared bound.
pub fn simulate(
    arm: &Planar3,
    reference: &dyn Reference,
    gains: &Gains,
    disturbance: &mut dyn Disturbance,
    dt: f64,
) -> Result<Record, SimError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SimError::InvalidStep { dt });
    }
    if dt > MAX_STEP {
        return Err(SimError::StepTooLarge { dt, max: MAX_STEP });
    }
    if !gains.is_valid() {
        return Err(SimError::InvalidGains(*gains));
    }
    let duration = reference.duration();
    if !(duration.is_finite() && duration > 0.0) {
        return Err(SimError::InvalidDuration { duration });
    }
    // The 1e-9 keeps an exact multiple (1 s / 0.5 ms) from gaining a step to rounding.
    let steps = ((duration / dt) * (1.0 - 1e-9)).ceil().max(1.0) as usize;
    let h = duration / steps as f64;
    disturbance.reset(&SimSetup {
        arm,
        reference,
        gains,
        dt: h,
        duration,
    });
    let bound = disturbance.bound();

    let mut rec = Record::with_capacity(steps + 1, h);
    // Integrate the error state rather than q: q_d is then exact at every stage and RK4's
    // truncation error scales with the disturbance response, not with the reference motion
    // (with tau_d = 0 the error stays at rounding level). The plant is still the full model.
    let (mut e, mut edot): (Vec3<f64>, Vec3<f64>) = ([0.0; 3], [0.0; 3]);
    let mut tau_d = [0.0; 3];
    for k in 0..=steps {
        let t = if k == steps { duration } else { k as f64 * h };
        if !(e.iter().chain(&edot).all(|v| v.is_finite())) {
            return Err(SimError::NonFinite {
                t,
                what: "tracking error",
            });
        }
        // Stage 1 gives the commanded torque at the step point, which is what is recorded;
        // the torque does not depend on tau_d, so it is known before tau_d is chosen.
        let s1 = Stage::new(arm, gains, reference, t, &e, &edot)?;
        if k < steps {
            let state = StepState {
                t,
                dt: h,
                q: s1.q,
                qdot: s1.qdot,
                e,
                edot,
                tau: s1.tau,
                mass: s1.m,
            };
            tau_d = disturbance.torque(&state);
            for (joint, &value) in tau_d.iter().enumerate() {
                if value.is_nan() || value.abs() > bound {
                    return Err(SimError::DisturbanceOutOfBound {
                        t,
                        joint,
                        value,
                        bound,
                    });
                }
            }
        }
        rec.t.push(t);
        rec.q.push(s1.q);
        rec.qdot.push(s1.qdot);
        rec.e.push(e);
        rec.edot.push(edot);
        rec.tau.push(s1.tau);
        rec.tau_d.push(tau_d);
        if k == steps {
            break;
        }
        // Classic RK4 on (e, edot) with tau_d frozen over the step.
        let (v1, a1) = (edot, s1.eddot(&tau_d));
        let (e2, v2) = (axpy(&e, 0.5 * h, &v1), axpy(&edot, 0.5 * h, &a1));
        let a2 = Stage::new(arm, gains, reference, t + 0.5 * h, &e2, &v2)?.eddot(&tau_d);
        let (e3, v3) = (axpy(&e, 0.5 * h, &v2), axpy(&edot, 0.5 * h, &a2));
        let a3 = Stage::new(arm, gains, reference, t + 0.5 * h, &e3, &v3)?.eddot(&tau_d);
        let (e4, v4) = (axpy(&e, h, &v3), axpy(&edot, h, &a3));
        let a4 = Stage::new(arm, gains, reference, t + h, &e4, &v4)?.eddot(&tau_d);
        e = std::array::from_fn(|i| e[i] + h / 6.0 * (v1[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]));
        edot = std::array::from_fn(|i| edot[i] + h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]));
    }
    Ok(rec)
}

impl crate::DisturbanceSet {
    /// Simulates every model of the set (each on a fresh clone) and returns the records
    /// named after their models, in the set's order; stops at the first error.
    pub fn simulate_all(
        &self,
        arm: &Planar3,
        reference: &dyn Reference,
        gains: &Gains,
        dt: f64,
    ) -> Result<Vec<(String, Record)>, SimError> {
        self.entries
            .iter()
            .map(|d| {
                let mut model = d.model.clone();
                simulate(arm, reference, gains, &mut model, dt).map(|r| (d.name.clone(), r))
            })
            .collect()
    }
}

/// Linear interpolation of the recorded torque at time `t` inside the record's span.
fn torque_at(record: &Record, t: f64) -> Vec3<f64> {
    let k = record.t.partition_point(|&s| s <= t);
    if k == 0 {
        return record.tau[0];
    }
    if k >= record.len() {
        return record.tau[record.len() - 1];
    }
    let (t0, t1) = (record.t[k - 1], record.t[k]);
    let s = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
    std::array::from_fn(|i| record.tau[k - 1][i] + s * (record.tau[k][i] - record.tau[k - 1][i]))
}

/// Per-joint max |tau_i| over each interval `[knots[j], knots[j+1]]` of a time grid.
///
/// Takes every recorded sample inside the interval plus the linear interpolation of the
/// record at both ends (knots rarely fall on step points). The commanded torque is
/// continuous and smooth inside each step, so this sampled maximum under-estimates the
/// true one by at most dt^2/8 max|tau''|; [`interpolation_slack`] estimates that amount.
/// Intervals are clipped to the record's span; one entirely outside it gives NaN, which
/// fails any `<=` comparison against a bound. Returns knots.len() - 1 entries.
pub fn max_abs_torque_per_interval(record: &Record, grid_knots: &[f64]) -> Vec<Vec3<f64>> {
    let mut out = Vec::with_capacity(grid_knots.len().saturating_sub(1));
    if record.is_empty() {
        out.resize(grid_knots.len().saturating_sub(1), [f64::NAN; 3]);
        return out;
    }
    let (t_first, t_last) = (record.t[0], record.t[record.len() - 1]);
    for w in grid_knots.windows(2) {
        let (a, b) = (w[0].min(w[1]).max(t_first), w[0].max(w[1]).min(t_last));
        if a > b {
            out.push([f64::NAN; 3]);
            continue;
        }
        let (ta, tb) = (torque_at(record, a), torque_at(record, b));
        let mut m: Vec3<f64> = std::array::from_fn(|i| ta[i].abs().max(tb[i].abs()));
        let lo = record.t.partition_point(|&s| s < a);
        let hi = record.t.partition_point(|&s| s <= b);
        for tau in &record.tau[lo..hi] {
            for i in 0..3 {
                m[i] = m[i].max(tau[i].abs());
            }
        }
        out.push(m);
    }
    out
}

/// Estimate of how much [`max_abs_torque_per_interval`] can miss between samples, per joint:
/// max |tau_k+1 - 2 tau_k + tau_k-1| / 8 over the record (the second difference is
/// ~ dt^2 tau'', and linear interpolation errs by at most dt^2/8 |tau''|). An estimate, not a
/// proof: tau'' jumps where the disturbance switches.
pub fn interpolation_slack(record: &Record) -> Vec3<f64> {
    let mut s = [0.0f64; 3];
    for w in record.tau.windows(3) {
        for i in 0..3 {
            s[i] = s[i].max((w[2][i] - 2.0 * w[1][i] + w[0][i]).abs() / 8.0);
        }
    }
    s
}

/// The commanded torque at time `t` of a record made by simulating `reference` with `gains`:
/// the error state (e, edot) interpolated linearly between the step points (both are
/// continuous; e is even C1), the reference sampled at `t` itself, so a `t` just inside a grid
/// interval gives the one-sided limit of the torque there.
pub fn torque_between_steps(
    arm: &Planar3,
    gains: &Gains,
    reference: &dyn Reference,
    rec: &Record,
    t: f64,
) -> Vec3<f64> {
    if rec.len() < 2 {
        return [f64::NAN; 3];
    }
    let k = rec.t.partition_point(|&s| s <= t).clamp(1, rec.len() - 1);
    let (t0, t1) = (rec.t[k - 1], rec.t[k]);
    let s = if t1 > t0 {
        ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let lerp =
        |v: &[Vec3<f64>]| -> Vec3<f64> { std::array::from_fn(|i| v[k - 1][i] + s * (v[k][i] - v[k - 1][i])) };
    let (e, edot) = (lerp(&rec.e), lerp(&rec.edot));
    let (q_d, qd_d, qdd_d) = reference.sample(t);
    let q: Vec3<f64> = std::array::from_fn(|i| q_d[i] - e[i]);
    let qd: Vec3<f64> = std::array::from_fn(|i| qd_d[i] - edot[i]);
    crate::controller::commanded_torque(arm, gains, (&q, &qd), (&q_d, &qd_d, &qdd_d))
}

/// Per grid interval and joint: the simulated max |tau_i| and an estimate of what sampling
/// can miss, measured the way the checker's bounds are stated (paper (20), per interval).
///
/// A deformed optimal trajectory's acceleration jumps at the optimal nodes, and so does the
/// commanded torque; the reference takes the following piece's value at a node, so interval
/// n's bound holds on [t0, t1) (the last one on the closed interval). Hence the max takes the
/// record's samples in [t0, t1) and the torque at both ends as the limit from inside (the
/// reference sampled a millionth of the interval inside, the error state interpolated), never
/// the next piece's value at t1 nor an interpolation across the jump, which
/// [`max_abs_torque_per_interval`] (closed intervals) includes. The slack is
/// [`interpolation_slack`]'s max |second difference| / 8, but over the sample triples inside
/// one optimal piece only (`pieces[n]` is interval n's piece), so a jump does not inflate it.
///
/// `rec` must come from simulating `reference` with `gains`; returns (max, slack), one entry
/// per interval. A reference that cannot be sampled gives NaN, which fails any comparison.
pub fn interval_maxima(
    arm: &Planar3,
    gains: &Gains,
    reference: &dyn Reference,
    rec: &Record,
    knots: &[f64],
    pieces: &[usize],
) -> (Vec<Vec3<f64>>, Vec<Vec3<f64>>) {
    let n_int = knots.len().saturating_sub(1);
    let mut max = vec![[0.0f64; 3]; n_int];
    let mut slack = vec![[0.0f64; 3]; n_int];
    // sample index range of interval n: [t0, t1), the last one [t0, t1]
    let range = |n: usize| {
        let lo = rec.t.partition_point(|&s| s < knots[n]);
        let hi = if n + 1 == n_int {
            rec.t.partition_point(|&s| s <= knots[n + 1])
        } else {
            rec.t.partition_point(|&s| s < knots[n + 1])
        };
        (lo, hi.max(lo))
    };
    for n in 0..n_int {
        let (a, b) = (knots[n], knots[n + 1]);
        let (lo, hi) = range(n);
        let mut m = [0.0f64; 3];
        for tau in &rec.tau[lo..hi] {
            for i in 0..3 {
                m[i] = m[i].max(tau[i].abs());
            }
        }
        let inset = 1e-6 * (b - a);
        for t in [a + inset, b - inset] {
            let tau = torque_between_steps(arm, gains, reference, rec, t);
            for i in 0..3 {
                // NaN (a reference that cannot be sampled) must poison the max
                m[i] = if tau[i].is_nan() {
                    f64::NAN
                } else {
                    m[i].max(tau[i].abs())
                };
            }
        }
        max[n] = m;
    }
    // slack per run of intervals on the same optimal piece
    let mut start = 0;
    while start < n_int {
        let mut end = start;
        while end + 1 < n_int && pieces.get(end + 1) == pieces.get(start) {
            end += 1;
        }
        let (lo, _) = range(start);
        let (_, hi) = range(end);
        let mut sl = [0.0f64; 3];
        if hi >= lo + 3 {
            for w in rec.tau[lo..hi].windows(3) {
                for i in 0..3 {
                    sl[i] = sl[i].max((w[2][i] - 2.0 * w[1][i] + w[0][i]).abs() / 8.0);
                }
            }
        }
        slack[start..=end].fill(sl);
        start = end + 1;
    }
    (max, slack)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record_with(t: Vec<f64>, tau: Vec<Vec3<f64>>) -> Record {
        Record {
            dt: t[1] - t[0],
            tau,
            t,
            ..Default::default()
        }
    }

    #[test]
    fn per_interval_max_includes_interpolated_ends_and_interior_samples() {
        let t = vec![0.0, 1.0, 2.0, 3.0];
        let tau = vec![
            [0.0, -1.0, 5.0],
            [2.0, -4.0, 1.0],
            [-3.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
        ];
        let rec = record_with(t, tau);
        let m = max_abs_torque_per_interval(&rec, &[0.0, 0.5, 1.5, 3.0, 4.0, 5.0]);
        assert_eq!(m.len(), 5);
        // [0, 0.5]: ends (0,-1,5) and (1,-2.5,3).
        assert_eq!(m[0], [1.0, 2.5, 5.0]);
        // [0.5, 1.5]: interior sample t=1 plus ends (1,-2.5,3), (-0.5,-2,1).
        assert_eq!(m[1], [2.0, 4.0, 3.0]);
        // [1.5, 3]: sample t=2, t=3 and end (-0.5,-2,1).
        assert_eq!(m[2], [3.0, 2.0, 1.0]);
        // [3, 4] clipped to the single point t = 3.
        assert_eq!(m[3], [1.0, 0.0, 0.0]);
        assert!(m[4].iter().all(|v| v.is_nan()));
    }
}
