//! Desired joint trajectories of n joints.

use crate::reference::Reference;

/// A desired joint trajectory q_d(t) of [`JointReference::dof`] joints with its first two
/// time derivatives, on [0, duration], written into caller-owned slices (no allocation per
/// sample: the simulator samples it four times per RK4 step).
///
/// As for [`Reference`], a sample that cannot be produced should be non-finite: the simulator
/// then stops with [`crate::SimError::NonFinite`].
pub trait JointReference {
    /// Number of joints n.
    fn dof(&self) -> usize;
    /// Length of the motion in seconds; the simulation covers exactly [0, duration].
    fn duration(&self) -> f64;
    /// Writes (q_d, qdot_d, qddot_d) at time `t`, each of n.
    fn sample(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]);
}

impl<R: JointReference + ?Sized> JointReference for &R {
    fn dof(&self) -> usize {
        (**self).dof()
    }
    fn duration(&self) -> f64 {
        (**self).duration()
    }
    fn sample(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        (**self).sample(t, q, qd, qdd)
    }
}

/// A planar3 [`Reference`] (3-vectors) seen as a [`JointReference`] of 3 joints.
#[derive(Debug, Clone)]
pub struct Fixed3<R>(pub R);

impl<R: Reference> JointReference for Fixed3<R> {
    fn dof(&self) -> usize {
        3
    }
    fn duration(&self) -> f64 {
        self.0.duration()
    }
    fn sample(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        let (a, b, c) = self.0.sample(t);
        q.copy_from_slice(&a);
        qd.copy_from_slice(&b);
        qdd.copy_from_slice(&c);
    }
}

/// A rest-to-rest or boundary-matching quintic per joint (the simplest dynamically consistent
/// reference for tests and examples): q_d,i(t) = sum_k c_ik t^k.
#[derive(Debug, Clone, PartialEq)]
pub struct JointQuintic {
    duration: f64,
    /// `coeffs[i]` are joint i's six coefficients of t^0..t^5.
    coeffs: Vec<[f64; 6]>,
}

impl JointQuintic {
    /// The quintic meeting (q, qdot, qddot) = `start` at t = 0 and `end` at t = duration,
    /// each slice of n.
    pub fn new(start: [&[f64]; 3], end: [&[f64]; 3], duration: f64) -> Self {
        let t = duration;
        let coeffs = (0..start[0].len())
            .map(|i| {
                let (q0, v0, a0) = (start[0][i], start[1][i], start[2][i]);
                let (q1, v1, a1) = (end[0][i], end[1][i], end[2][i]);
                let dq = q1 - q0;
                [
                    q0,
                    v0,
                    a0 / 2.0,
                    (20.0 * dq - (8.0 * v1 + 12.0 * v0) * t - (3.0 * a0 - a1) * t * t) / (2.0 * t.powi(3)),
                    (-30.0 * dq + (14.0 * v1 + 16.0 * v0) * t + (3.0 * a0 - 2.0 * a1) * t * t)
                        / (2.0 * t.powi(4)),
                    (12.0 * dq - 6.0 * (v1 + v0) * t - (a0 - a1) * t * t) / (2.0 * t.powi(5)),
                ]
            })
            .collect();
        Self { duration, coeffs }
    }

    /// Rest-to-rest from `q0` to `q1`.
    pub fn rest_to_rest(q0: &[f64], q1: &[f64], duration: f64) -> Self {
        let z = vec![0.0; q0.len()];
        Self::new([q0, &z, &z], [q1, &z, &z], duration)
    }
}

impl JointReference for JointQuintic {
    fn dof(&self) -> usize {
        self.coeffs.len()
    }
    fn duration(&self) -> f64 {
        self.duration
    }
    fn sample(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        for (i, c) in self.coeffs.iter().enumerate() {
            let (mut p, mut dp, mut ddp) = (0.0, 0.0, 0.0);
            for &ck in c.iter().rev() {
                ddp = ddp * t + 2.0 * dp;
                dp = dp * t + p;
                p = p * t + ck;
            }
            (q[i], qd[i], qdd[i]) = (p, dp, ddp);
        }
    }
}
