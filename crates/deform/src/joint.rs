//! The deformed motion in joint space (Fig. 2's IK, IVK and IAK blocks; paper (9), (12)):
//! what the controller tracks.

use crate::lte::Deformed;
use robot::Planar3;
use std::f64::consts::TAU;

/// Samples q_d, qdot_d, qddot_d of a deformed trajectory: q_d = IK(x_d) on the elbow branch,
/// qdot_d = J^-1 xdot_d (9), qddot_d = J^-1 (xddot_d - Jdot qdot_d) (12).
///
/// Point IK returns q1 in (-pi, pi]; where the wrist crosses the negative x axis that would
/// jump by 2 pi, so the sampler keeps q1 continuous (and q3 = phi - q1 - q2 with it) by
/// choosing the turn nearest to a precomputed, unwrapped profile of q1 (built once here, the
/// only allocation). Where IK fails the sample is NaN.
#[derive(Debug, Clone)]
pub struct JointSampler<'a> {
    deformed: Deformed<'a>,
    arm: Planar3,
    step: f64,
    q1_ref: Vec<f64>,
}

impl<'a> JointSampler<'a> {
    /// A sampler for `deformed` on `arm`.
    pub fn new(arm: &Planar3, deformed: &Deformed<'a>) -> Self {
        let t_h = deformed.motion_time();
        let n = ((t_h / 0.002).ceil() as usize).max(64);
        let step = t_h / n as f64;
        let mut q1_ref = Vec::with_capacity(n + 1);
        let mut prev: Option<f64> = None;
        for k in 0..=n {
            let (x, _, _) = deformed.sample(k as f64 * step);
            let q1 = arm
                .inverse_kinematics_branch(&x)
                .map(|q| q[0])
                .unwrap_or(f64::NAN);
            let q1 = match prev {
                Some(p) if q1.is_finite() && p.is_finite() => q1 + TAU * ((p - q1) / TAU).round(),
                _ => q1,
            };
            if q1.is_finite() {
                prev = Some(q1);
            }
            q1_ref.push(q1);
        }
        Self {
            deformed: *deformed,
            arm: arm.clone(),
            step,
            q1_ref,
        }
    }

    /// Motion time t_h.
    pub fn duration(&self) -> f64 {
        self.deformed.motion_time()
    }

    /// The deformed task-space trajectory.
    pub fn deformed(&self) -> &Deformed<'a> {
        &self.deformed
    }

    /// (q_d, qdot_d, qddot_d) at time t (clamped to [0, t_h]); NaN where IK fails.
    pub fn sample(&self, t: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let (x, xd, xdd) = self.deformed.sample(t);
        let Ok(mut q) = self.arm.inverse_kinematics_branch(&x) else {
            return ([f64::NAN; 3], [f64::NAN; 3], [f64::NAN; 3]);
        };
        let k = ((t.clamp(0.0, self.duration()) / self.step).round() as usize).min(self.q1_ref.len() - 1);
        let r = self.q1_ref[k];
        if r.is_finite() {
            let turns = ((r - q[0]) / TAU).round();
            q[0] += TAU * turns;
            q[2] -= TAU * turns;
        }
        let qd = self.arm.inverse_velocity(&q, &xd);
        let qdd = self.arm.inverse_acceleration(&q, &qd, &xdd);
        (q, qd, qdd)
    }
}
