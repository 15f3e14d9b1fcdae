//! Fixed-step RK4 of the closed loop on n joints (the integrator of [`crate::simulate()`], line
//! for line), its record and the per-interval torque maxima.

use super::disturbance::{JointDisturbance, JointDisturbanceSet, JointSimSetup, JointStepState};
use super::plant::Plant;
use super::reference::JointReference;
use crate::simulate::{MAX_STEP, SimError};
use robot::chain::TrackingGains;

/// The largest RK4 step the n-joint simulator accepts (issue 12: step <= 0.5 ms).
pub const JOINT_MAX_STEP: f64 = 5e-4;

/// Everything recorded at every step point t_k = k dt, k = 0..=steps, node-major (`dof`
/// values per sample): as [`crate::Record`], with `tau[k]` the torque commanded at t_k and
/// `tau_d[k]` the disturbance held over [t_k, t_k+1) (the last repeats the previous).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointRecord {
    /// Number of joints n.
    pub dof: usize,
    /// The RK4 step used (s).
    pub dt: f64,
    /// Sample times t_k (s).
    pub t: Vec<f64>,
    /// Joint positions q.
    pub q: Vec<f64>,
    /// Joint velocities qdot.
    pub qdot: Vec<f64>,
    /// Tracking errors e = q_d - q.
    pub e: Vec<f64>,
    /// Tracking error rates edot = qdot_d - qdot.
    pub edot: Vec<f64>,
    /// Commanded torques tau.
    pub tau: Vec<f64>,
    /// Disturbance torques tau_d.
    pub tau_d: Vec<f64>,
}

fn max_abs(v: &[f64], dof: usize) -> Vec<f64> {
    let mut m = vec![0.0f64; dof];
    for row in v.chunks_exact(dof.max(1)) {
        for (a, b) in m.iter_mut().zip(row) {
            *a = a.max(b.abs());
        }
    }
    m
}

impl JointRecord {
    fn with_capacity(samples: usize, dof: usize, dt: f64) -> Self {
        let v = || Vec::with_capacity(samples * dof);
        Self {
            dof,
            dt,
            t: Vec::with_capacity(samples),
            q: v(),
            qdot: v(),
            e: v(),
            edot: v(),
            tau: v(),
            tau_d: v(),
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

    /// Sample `k` of a node-major field (e.g. `rec.at(&rec.tau, k)`).
    pub fn at<'a>(&self, field: &'a [f64], k: usize) -> &'a [f64] {
        &field[k * self.dof..(k + 1) * self.dof]
    }

    /// Per-joint max |e_i| over the record.
    pub fn max_abs_error(&self) -> Vec<f64> {
        max_abs(&self.e, self.dof)
    }

    /// Per-joint max |edot_i| over the record.
    pub fn max_abs_error_rate(&self) -> Vec<f64> {
        max_abs(&self.edot, self.dof)
    }

    /// Per-joint max |tau_i| over the record.
    pub fn max_abs_torque(&self) -> Vec<f64> {
        max_abs(&self.tau, self.dof)
    }

    /// Per-joint max |tau_d,i| over the record.
    pub fn max_abs_disturbance(&self) -> Vec<f64> {
        max_abs(&self.tau_d, self.dof)
    }
}

/// The gains a simulation accepts: n of each, positive and finite.
fn gains_valid(g: &TrackingGains, n: usize) -> bool {
    g.kp.len() == n && g.kv.len() == n && g.kp.iter().chain(&g.kv).all(|v| v.is_finite() && *v > 0.0)
}

/// The buffers of one closed-loop evaluation (all n, allocated once per simulation).
struct Stage {
    q_d: Vec<f64>,
    qd_d: Vec<f64>,
    qdd_d: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    a: Vec<f64>,
    tau: Vec<f64>,
    qdd: Vec<f64>,
}

impl Stage {
    fn new(n: usize) -> Self {
        let z = || vec![0.0; n];
        Self {
            q_d: z(),
            qd_d: z(),
            qdd_d: z(),
            q: z(),
            qd: z(),
            a: z(),
            tau: z(),
            qdd: z(),
        }
    }

    /// The controller at time `t` on the error state (e, edot): the measured state, the
    /// commanded acceleration a = qddot_d + kv edot + kp e and the torque.
    fn command(
        &mut self,
        plant: &mut dyn Plant,
        gains: &TrackingGains,
        reference: &dyn JointReference,
        t: f64,
        e: &[f64],
        edot: &[f64],
    ) -> Result<(), SimError> {
        reference.sample(t, &mut self.q_d, &mut self.qd_d, &mut self.qdd_d);
        if !(self
            .q_d
            .iter()
            .chain(&self.qd_d)
            .chain(&self.qdd_d)
            .all(|v| v.is_finite()))
        {
            return Err(SimError::NonFinite {
                t,
                what: "reference sample",
            });
        }
        for i in 0..e.len() {
            self.q[i] = self.q_d[i] - e[i];
            self.qd[i] = self.qd_d[i] - edot[i];
            let u = gains.kv[i] * edot[i] + gains.kp[i] * e[i];
            self.a[i] = self.qdd_d[i] + u;
        }
        plant.commanded_torque(&self.q, &self.qd, &self.a, &mut self.tau);
        Ok(())
    }

    /// e'' = qddot_d - qddot into `out`, the plant's qddot from tau + tau_d.
    fn eddot(&mut self, plant: &mut dyn Plant, tau_d: &[f64], out: &mut [f64]) {
        plant.forward_dynamics(&self.q, &self.qd, &self.tau, tau_d, &mut self.qdd);
        for i in 0..out.len() {
            out[i] = self.qdd_d[i] - self.qdd[i];
        }
    }
}

/// `out = a + s b`.
fn axpy(out: &mut [f64], a: &[f64], s: f64, b: &[f64]) {
    for i in 0..out.len() {
        out[i] = a[i] + s * b[i];
    }
}

/// Simulates computed torque + PD on the measured state (docs/method.md §2) for any plant:
/// tau = M(q)(qddot_d + kv edot + kp e) + C qdot + G + F, the plant
/// qddot = FD(q, qdot, tau + tau_d), over [0, reference.duration()] with fixed-step RK4 on the
/// error state, exactly as [`crate::simulate()`] (see there for the step rule and why the error
/// state is integrated). `dt` must be positive and at most [`JOINT_MAX_STEP`]; planar3 keeps
/// its own [`MAX_STEP`] through [`crate::simulate()`]. Nothing allocates inside the step loop:
/// the record is reserved up front and every stage buffer is allocated once.
pub fn simulate_joint(
    plant: &mut dyn Plant,
    reference: &dyn JointReference,
    gains: &TrackingGains,
    disturbance: &mut dyn JointDisturbance,
    dt: f64,
) -> Result<JointRecord, SimError> {
    simulate_joint_with_max(plant, reference, gains, disturbance, dt, JOINT_MAX_STEP)
}

/// [`simulate_joint`] with another step ceiling (planar3's [`MAX_STEP`] for the bit-identity
/// test against [`crate::simulate()`]).
pub fn simulate_joint_with_max(
    plant: &mut dyn Plant,
    reference: &dyn JointReference,
    gains: &TrackingGains,
    disturbance: &mut dyn JointDisturbance,
    dt: f64,
    max_step: f64,
) -> Result<JointRecord, SimError> {
    let n = plant.dof();
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SimError::InvalidStep { dt });
    }
    if dt > max_step {
        return Err(SimError::StepTooLarge { dt, max: max_step });
    }
    if !gains_valid(gains, n) || reference.dof() != n {
        return Err(SimError::JointCount {
            plant: n,
            reference: reference.dof(),
            kp: gains.kp.len(),
            kv: gains.kv.len(),
        });
    }
    let duration = reference.duration();
    if !(duration.is_finite() && duration > 0.0) {
        return Err(SimError::InvalidDuration { duration });
    }
    let steps = ((duration / dt) * (1.0 - 1e-9)).ceil().max(1.0) as usize;
    let h = duration / steps as f64;
    disturbance.reset(&mut JointSimSetup {
        plant: &mut *plant,
        reference,
        gains,
        dt: h,
        duration,
    });
    let bound = disturbance.bound();
    let needs_mass = disturbance.needs_mass();

    let mut rec = JointRecord::with_capacity(steps + 1, n, h);
    let z = || vec![0.0f64; n];
    let (mut e, mut edot, mut tau_d, mut mass) = (z(), z(), z(), vec![0.0; n * n]);
    let (mut a1, mut a2, mut a3, mut a4) = (z(), z(), z(), z());
    let (mut e2, mut v2, mut e3, mut v3, mut e4, mut v4) = (z(), z(), z(), z(), z(), z());
    let mut s1 = Stage::new(n);
    let mut s = Stage::new(n);
    for k in 0..=steps {
        let t = if k == steps { duration } else { k as f64 * h };
        if !(e.iter().chain(&edot).all(|v| v.is_finite())) {
            return Err(SimError::NonFinite {
                t,
                what: "tracking error",
            });
        }
        s1.command(plant, gains, reference, t, &e, &edot)?;
        if k < steps {
            if needs_mass {
                plant.mass_matrix(&s1.q, &mut mass);
            }
            let state = JointStepState {
                t,
                dt: h,
                q: &s1.q,
                qdot: &s1.qd,
                e: &e,
                edot: &edot,
                tau: &s1.tau,
                mass: if needs_mass { &mass } else { &[] },
            };
            disturbance.torque(&state, plant, &mut tau_d);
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
        rec.q.extend_from_slice(&s1.q);
        rec.qdot.extend_from_slice(&s1.qd);
        rec.e.extend_from_slice(&e);
        rec.edot.extend_from_slice(&edot);
        rec.tau.extend_from_slice(&s1.tau);
        rec.tau_d.extend_from_slice(&tau_d);
        if k == steps {
            break;
        }
        // Classic RK4 on (e, edot) with tau_d frozen over the step.
        s1.eddot(plant, &tau_d, &mut a1);
        axpy(&mut e2, &e, 0.5 * h, &edot);
        axpy(&mut v2, &edot, 0.5 * h, &a1);
        s.command(plant, gains, reference, t + 0.5 * h, &e2, &v2)?;
        s.eddot(plant, &tau_d, &mut a2);
        axpy(&mut e3, &e, 0.5 * h, &v2);
        axpy(&mut v3, &edot, 0.5 * h, &a2);
        s.command(plant, gains, reference, t + 0.5 * h, &e3, &v3)?;
        s.eddot(plant, &tau_d, &mut a3);
        axpy(&mut e4, &e, h, &v3);
        axpy(&mut v4, &edot, h, &a3);
        s.command(plant, gains, reference, t + h, &e4, &v4)?;
        s.eddot(plant, &tau_d, &mut a4);
        for i in 0..n {
            let (v1i, a1i) = (edot[i], a1[i]);
            e[i] += h / 6.0 * (v1i + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            edot[i] += h / 6.0 * (a1i + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        }
    }
    Ok(rec)
}

impl JointDisturbanceSet {
    /// Simulates every model of the set (each on a fresh clone), the records named after
    /// their models, in order; stops at the first error.
    pub fn simulate_all(
        &self,
        plant: &mut dyn Plant,
        reference: &dyn JointReference,
        gains: &TrackingGains,
        dt: f64,
    ) -> Result<Vec<(String, JointRecord)>, SimError> {
        self.entries
            .iter()
            .map(|d| {
                let mut model = d.model.clone();
                simulate_joint(plant, reference, gains, &mut model, dt).map(|r| (d.name.clone(), r))
            })
            .collect()
    }
}

/// The commanded torque at time `t` of a record made by simulating `reference` with `gains`
/// on `plant`, into `tau`: as [`crate::torque_between_steps`], the error state interpolated
/// linearly between step points, the reference sampled at `t` itself.
pub fn joint_torque_between_steps(
    plant: &mut dyn Plant,
    gains: &TrackingGains,
    reference: &dyn JointReference,
    rec: &JointRecord,
    t: f64,
    tau: &mut [f64],
) {
    let n = rec.dof;
    if rec.len() < 2 {
        tau.fill(f64::NAN);
        return;
    }
    let k = rec.t.partition_point(|&s| s <= t).clamp(1, rec.len() - 1);
    let (t0, t1) = (rec.t[k - 1], rec.t[k]);
    let s = if t1 > t0 {
        ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (mut q_d, mut qd_d, mut qdd_d) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    reference.sample(t, &mut q_d, &mut qd_d, &mut qdd_d);
    let (e0, e1) = (rec.at(&rec.e, k - 1), rec.at(&rec.e, k));
    let (v0, v1) = (rec.at(&rec.edot, k - 1), rec.at(&rec.edot, k));
    let mut q = vec![0.0; n];
    let mut qd = vec![0.0; n];
    let mut a = vec![0.0; n];
    for i in 0..n {
        let e = e0[i] + s * (e1[i] - e0[i]);
        let edot = v0[i] + s * (v1[i] - v0[i]);
        q[i] = q_d[i] - e;
        qd[i] = qd_d[i] - edot;
        // e and edot from the measured state, as crate::commanded_torque computes them
        let (e, edot) = (q_d[i] - q[i], qd_d[i] - qd[i]);
        a[i] = qdd_d[i] + (gains.kv[i] * edot + gains.kp[i] * e);
    }
    plant.commanded_torque(&q, &qd, &a, tau);
}

/// Per grid interval and joint: the simulated max |tau_i| and the interpolation slack, as
/// [`crate::interval_maxima`] (half-open intervals [t0, t1), the last closed; both ends as
/// one-sided limits from inside; the slack per run of intervals on one optimal piece,
/// `pieces[n]` interval n's piece). Rows of n; a reference that cannot be sampled gives NaN.
pub fn joint_interval_maxima(
    plant: &mut dyn Plant,
    gains: &TrackingGains,
    reference: &dyn JointReference,
    rec: &JointRecord,
    knots: &[f64],
    pieces: &[usize],
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let n_j = rec.dof;
    let n_int = knots.len().saturating_sub(1);
    let mut max = vec![vec![0.0f64; n_j]; n_int];
    let mut slack = vec![vec![0.0f64; n_j]; n_int];
    let range = |n: usize| {
        let lo = rec.t.partition_point(|&s| s < knots[n]);
        let hi = if n + 1 == n_int {
            rec.t.partition_point(|&s| s <= knots[n + 1])
        } else {
            rec.t.partition_point(|&s| s < knots[n + 1])
        };
        (lo, hi.max(lo))
    };
    let mut tau = vec![0.0; n_j];
    for n in 0..n_int {
        let (a, b) = (knots[n], knots[n + 1]);
        let (lo, hi) = range(n);
        let m = &mut max[n];
        for k in lo..hi {
            for (mi, v) in m.iter_mut().zip(rec.at(&rec.tau, k)) {
                *mi = mi.max(v.abs());
            }
        }
        let inset = 1e-6 * (b - a);
        for t in [a + inset, b - inset] {
            joint_torque_between_steps(plant, gains, reference, rec, t, &mut tau);
            for (mi, v) in m.iter_mut().zip(&tau) {
                *mi = if v.is_nan() { f64::NAN } else { mi.max(v.abs()) };
            }
        }
    }
    let mut start = 0;
    while start < n_int {
        let mut end = start;
        while end + 1 < n_int && pieces.get(end + 1) == pieces.get(start) {
            end += 1;
        }
        let (lo, _) = range(start);
        let (_, hi) = range(end);
        let mut sl = vec![0.0f64; n_j];
        if hi >= lo + 3 {
            for k in lo..hi - 2 {
                let (w0, w1, w2) = (
                    rec.at(&rec.tau, k),
                    rec.at(&rec.tau, k + 1),
                    rec.at(&rec.tau, k + 2),
                );
                for i in 0..n_j {
                    sl[i] = sl[i].max((w2[i] - 2.0 * w1[i] + w0[i]).abs() / 8.0);
                }
            }
        }
        for row in &mut slack[start..=end] {
            row.copy_from_slice(&sl);
        }
        start = end + 1;
    }
    (max, slack)
}

/// The step ceiling of planar3's simulator, re-exported for the bit-identity tests.
pub const PLANAR3_MAX_STEP: f64 = MAX_STEP;

/// Per grid interval and joint, the signed extremes (min, max) of the simulated commanded
/// torque, sampled where [`joint_interval_maxima`] samples (the record's points in [t0, t1),
/// the last interval closed, and both ends as one-sided limits from inside): what a signed
/// enclosure [torque_lo, torque_hi] is compared with. NaN poisons both.
pub fn joint_interval_extremes(
    plant: &mut dyn Plant,
    gains: &TrackingGains,
    reference: &dyn JointReference,
    rec: &JointRecord,
    knots: &[f64],
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let n_j = rec.dof;
    let n_int = knots.len().saturating_sub(1);
    let mut lo = vec![vec![f64::INFINITY; n_j]; n_int];
    let mut hi = vec![vec![f64::NEG_INFINITY; n_j]; n_int];
    let mut tau = vec![0.0; n_j];
    let fold = |l: &mut [f64], h: &mut [f64], v: &[f64]| {
        for i in 0..n_j {
            if v[i].is_nan() || l[i].is_nan() {
                (l[i], h[i]) = (f64::NAN, f64::NAN);
            } else {
                (l[i], h[i]) = (l[i].min(v[i]), h[i].max(v[i]));
            }
        }
    };
    for n in 0..n_int {
        let (a, b) = (knots[n], knots[n + 1]);
        let lo_k = rec.t.partition_point(|&s| s < a);
        let hi_k = if n + 1 == n_int {
            rec.t.partition_point(|&s| s <= b)
        } else {
            rec.t.partition_point(|&s| s < b)
        };
        for k in lo_k..hi_k.max(lo_k) {
            fold(&mut lo[n], &mut hi[n], rec.at(&rec.tau, k));
        }
        let inset = 1e-6 * (b - a);
        for t in [a + inset, b - inset] {
            joint_torque_between_steps(plant, gains, reference, rec, t, &mut tau);
            fold(&mut lo[n], &mut hi[n], &tau);
        }
    }
    (lo, hi)
}
