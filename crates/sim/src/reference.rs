//! Desired joint trajectories the simulator tracks.

use robot::Vec3;

/// A desired joint trajectory q_d(t) with its first two time derivatives, on [0, duration].
///
/// The simulator samples it at every RK4 stage (step start, midpoint twice, step end), so it
/// must be cheap and smooth inside [0, duration]. An implementation that cannot produce a
/// value (say inverse kinematics fails on a deformed task-space path) should return
/// non-finite numbers: the simulator then stops with [`crate::SimError::NonFinite`].
pub trait Reference {
    /// Length of the motion in seconds; the simulation covers exactly [0, duration].
    fn duration(&self) -> f64;
    /// (q_d, qdot_d, qddot_d) at time `t`.
    fn sample(&self, t: f64) -> (Vec3<f64>, Vec3<f64>, Vec3<f64>);
}

impl<R: Reference + ?Sized> Reference for &R {
    fn duration(&self) -> f64 {
        (**self).duration()
    }
    fn sample(&self, t: f64) -> (Vec3<f64>, Vec3<f64>, Vec3<f64>) {
        (**self).sample(t)
    }
}

impl<R: Reference + ?Sized> Reference for Box<R> {
    fn duration(&self) -> f64 {
        (**self).duration()
    }
    fn sample(&self, t: f64) -> (Vec3<f64>, Vec3<f64>, Vec3<f64>) {
        (**self).sample(t)
    }
}

/// Adapter turning a closure `t -> (q_d, qdot_d, qddot_d)` into a [`Reference`].
///
/// The closure is trusted to return consistent derivatives; nothing checks them.
#[derive(Debug, Clone)]
pub struct FnReference<F> {
    duration: f64,
    f: F,
}

impl<F> FnReference<F>
where
    F: Fn(f64) -> (Vec3<f64>, Vec3<f64>, Vec3<f64>),
{
    /// Wraps `f` as a reference of length `duration` seconds.
    pub fn new(duration: f64, f: F) -> Self {
        Self { duration, f }
    }
}

impl<F> Reference for FnReference<F>
where
    F: Fn(f64) -> (Vec3<f64>, Vec3<f64>, Vec3<f64>),
{
    fn duration(&self) -> f64 {
        self.duration
    }
    fn sample(&self, t: f64) -> (Vec3<f64>, Vec3<f64>, Vec3<f64>) {
        (self.f)(t)
    }
}

/// A joint-space polynomial reference: q_d,i(t) = sum_k c_ik t^k, with exact derivatives,
/// so it is dynamically consistent by construction (the simplest truth for tests).
#[derive(Debug, Clone, PartialEq)]
pub struct JointPolynomial {
    duration: f64,
    coeffs: [Vec<f64>; 3],
}

impl JointPolynomial {
    /// Polynomial with coefficients `coeffs[i][k]` of t^k for joint i, on [0, duration].
    pub fn new(duration: f64, coeffs: [Vec<f64>; 3]) -> Self {
        Self { duration, coeffs }
    }

    /// Holds the joints at `q` for `duration` seconds (a stationary reference).
    pub fn hold(q: Vec3<f64>, duration: f64) -> Self {
        Self::new(duration, q.map(|v| vec![v]))
    }

    /// Rest-to-rest quintic from `q0` to `q1` (zero velocity and acceleration at both ends).
    pub fn quintic(q0: Vec3<f64>, q1: Vec3<f64>, duration: f64) -> Self {
        Self::quintic_boundary([q0, [0.0; 3], [0.0; 3]], [q1, [0.0; 3], [0.0; 3]], duration)
    }

    /// Quintic meeting position, velocity and acceleration `[q, qdot, qddot]` at t = 0
    /// (`start`) and at t = duration (`end`).
    pub fn quintic_boundary(start: [Vec3<f64>; 3], end: [Vec3<f64>; 3], duration: f64) -> Self {
        let t = duration;
        let coeffs = std::array::from_fn(|i| {
            let (q0, v0, a0) = (start[0][i], start[1][i], start[2][i]);
            let (q1, v1, a1) = (end[0][i], end[1][i], end[2][i]);
            let dq = q1 - q0;
            vec![
                q0,
                v0,
                a0 / 2.0,
                (20.0 * dq - (8.0 * v1 + 12.0 * v0) * t - (3.0 * a0 - a1) * t * t) / (2.0 * t.powi(3)),
                (-30.0 * dq + (14.0 * v1 + 16.0 * v0) * t + (3.0 * a0 - 2.0 * a1) * t * t)
                    / (2.0 * t.powi(4)),
                (12.0 * dq - 6.0 * (v1 + v0) * t - (a0 - a1) * t * t) / (2.0 * t.powi(5)),
            ]
        });
        Self::new(duration, coeffs)
    }

    /// The coefficients, `[joint][power]`.
    pub fn coeffs(&self) -> &[Vec<f64>; 3] {
        &self.coeffs
    }
}

impl Reference for JointPolynomial {
    fn duration(&self) -> f64 {
        self.duration
    }

    fn sample(&self, t: f64) -> (Vec3<f64>, Vec3<f64>, Vec3<f64>) {
        let mut q = [0.0; 3];
        let mut qd = [0.0; 3];
        let mut qdd = [0.0; 3];
        for i in 0..3 {
            // Horner for the value and its first two derivatives in one pass.
            let (mut p, mut dp, mut ddp) = (0.0, 0.0, 0.0);
            for &c in self.coeffs[i].iter().rev() {
                ddp = ddp * t + 2.0 * dp;
                dp = dp * t + p;
                p = p * t + c;
            }
            q[i] = p;
            qd[i] = dp;
            qdd[i] = ddp;
        }
        (q, qd, qdd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quintic_meets_its_boundary_states() {
        let start = [[0.1, 1.0, -0.3], [0.2, -0.1, 0.5], [1.0, 0.0, -2.0]];
        let end = [[0.7, 0.5, 0.4], [-0.4, 0.3, 0.0], [0.5, -1.0, 3.0]];
        let p = JointPolynomial::quintic_boundary(start, end, 0.8);
        let (q0, v0, a0) = p.sample(0.0);
        let (q1, v1, a1) = p.sample(0.8);
        for i in 0..3 {
            for (got, want) in [
                (q0, start[0]),
                (v0, start[1]),
                (a0, start[2]),
                (q1, end[0]),
                (v1, end[1]),
                (a1, end[2]),
            ] {
                assert!((got[i] - want[i]).abs() < 1e-12, "{got:?} vs {want:?}");
            }
        }
    }

    #[test]
    fn polynomial_derivatives_match_finite_differences() {
        let p = JointPolynomial::new(
            1.0,
            [
                vec![0.3, -1.0, 2.0, 0.5],
                vec![1.0, 0.0, 0.0, 0.0, 1.5],
                vec![-0.2, 0.7],
            ],
        );
        let (t, h) = (0.37, 1e-5);
        let (qp, vp, _) = p.sample(t + h);
        let (qm, vm, _) = p.sample(t - h);
        let (_, v, a) = p.sample(t);
        for i in 0..3 {
            assert!(((qp[i] - qm[i]) / (2.0 * h) - v[i]).abs() < 1e-8);
            assert!(((vp[i] - vm[i]) / (2.0 * h) - a[i]).abs() < 1e-7);
        }
    }
}
