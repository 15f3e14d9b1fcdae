//! Laplacian Trajectory Editing in joint space (paper §IV, docs/method.md §4 per joint):
//! q_d(t) = q_o(t tf / t_h) + D(t), D per joint the cubic meeting the boundary position and
//! velocity deltas (the same closed form as [`crate::retarget`]'s, whose module docs derive
//! it).
//!
//! # The reference this module defines
//!
//! With r = tf / t_h and the scaled node times tau_j = t_j t_h / tf, on [tau_j, tau_j+1]
//! q_d,i(t) = p_ji(r (t - tau_j)) + D_i(t), p_ji the stored Hermite piece and D_i the cubic,
//! all with the f64 coefficients computed here. [`JointDeformed::sample`] evaluates this
//! function (to rounding) and every bound of the [`crate::JointChecker`] encloses it soundly.

use super::stored::JointStored;
use crate::error::{Boundary, DeformError};
use crate::poly::{Coef, Cubic, CubicT};
use collocation::JointState;

/// New boundary conditions of a joint-space query: start and end joint states (q, qdot) and
/// the motion time t_h; `None` keeps the stored (time-scaled) state, resp. tf.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct JointGoal {
    /// New start state; `None` keeps the stored start (velocities times tf / t_h).
    pub start: Option<JointState>,
    /// New end state; `None` keeps the stored end (velocities times tf / t_h).
    pub end: Option<JointState>,
    /// Motion time t_h (s); `None` keeps tf.
    pub motion_time: Option<f64>,
}

impl JointGoal {
    /// A goal that moves only the end state.
    pub fn to_end(end: JointState) -> Self {
        Self {
            start: None,
            end: Some(end),
            motion_time: None,
        }
    }

    /// Sets a new start state.
    pub fn with_start(mut self, start: JointState) -> Self {
        self.start = Some(start);
        self
    }

    /// Sets the motion time t_h.
    pub fn with_motion_time(mut self, t_h: f64) -> Self {
        self.motion_time = Some(t_h);
        self
    }
}

/// A deformed joint-space trajectory q_d = q_o(t tf / t_h) + D(t) (see the
/// docs of the `joint_space::lte` module). Borrows the stored trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct JointDeformed<'a> {
    pub(crate) stored: &'a JointStored,
    /// Motion time t_h.
    pub(crate) t_h: f64,
    /// r = tf / t_h.
    pub(crate) r: f64,
    /// t_h / tf.
    pub(crate) node_scale: f64,
    /// D per joint, Taylor form about t = 0.
    pub(crate) delta: Vec<Cubic>,
    pub(crate) start: JointState,
    pub(crate) end: JointState,
}

/// Refuses a boundary state of the wrong size, with a non-finite value, or outside the
/// chain's position or velocity limits.
fn admissible(stored: &JointStored, which: Boundary, s: &JointState) -> Result<(), DeformError> {
    let n = stored.dof;
    if s.q.len() != n || s.qd.len() != n {
        return Err(DeformError::JointStateSize {
            which,
            q: s.q.len(),
            qd: s.qd.len(),
            dof: n,
        });
    }
    for i in 0..n {
        let (q, v) = (s.q[i], s.qd[i]);
        if !(q.is_finite() && v.is_finite()) {
            return Err(DeformError::JointStateNotFinite {
                which,
                joint: stored.joint_names[i].clone(),
            });
        }
        if !(q >= stored.q_min[i] && q <= stored.q_max[i]) {
            return Err(DeformError::JointStateOutsideLimits {
                which,
                joint: stored.joint_names[i].clone(),
                quantity: "position",
                value: q,
                lo: stored.q_min[i],
                hi: stored.q_max[i],
            });
        }
        if !(v.abs() <= stored.v_max[i]) {
            return Err(DeformError::JointStateOutsideLimits {
                which,
                joint: stored.joint_names[i].clone(),
                quantity: "velocity",
                value: v,
                lo: -stored.v_max[i],
                hi: stored.v_max[i],
            });
        }
    }
    Ok(())
}

/// Retargets `stored` to `goal` (paper §IV in joint space): scales time to t_h, then adds
/// per joint the cubic that meets the new boundary positions and velocities exactly.
///
/// Errors: t_h not a finite number > 0, a goal state of the wrong size, non-finite or
/// outside the chain's position or velocity limits. Whether the motion *between* the
/// boundaries stays within the limits is the checker's verdict, not an error.
pub fn joint_retarget<'a>(
    stored: &'a JointStored,
    goal: &JointGoal,
) -> Result<JointDeformed<'a>, DeformError> {
    let mut d = JointDeformed {
        stored,
        t_h: stored.tf(),
        r: 1.0,
        node_scale: 1.0,
        delta: Vec::with_capacity(stored.dof),
        start: stored.start.clone(),
        end: stored.end.clone(),
    };
    d.retarget(goal)?;
    Ok(d)
}

impl<'a> JointDeformed<'a> {
    /// Re-targets this deformation of the same stored trajectory to `goal`, reusing its
    /// buffers (no allocation): [`joint_retarget`] in place. On an error `self` is left
    /// unchanged in its boundary states but must not be sampled.
    pub(crate) fn retarget(&mut self, goal: &JointGoal) -> Result<(), DeformError> {
        let stored = self.stored;
        let tf = stored.tf();
        let t_h = goal.motion_time.unwrap_or(tf);
        if !(t_h.is_finite() && t_h > 0.0) {
            return Err(DeformError::InvalidMotionTime(t_h));
        }
        let (r, node_scale) = (tf / t_h, t_h / tf);
        let n_int = stored.intervals();
        if (n_int >= 2 && !(stored.t[n_int - 1] * node_scale < t_h)) || !(r.is_finite() && node_scale > 0.0) {
            return Err(DeformError::InvalidMotionTime(t_h));
        }
        if let Some(s) = &goal.start {
            admissible(stored, Boundary::Start, s)?;
        }
        if let Some(s) = &goal.end {
            admissible(stored, Boundary::End, s)?;
        }
        let n = stored.dof;
        let fill = |dst: &mut JointState, given: &Option<JointState>, own: &JointState| {
            dst.q.clear();
            dst.qd.clear();
            match given {
                Some(s) => {
                    dst.q.extend_from_slice(&s.q);
                    dst.qd.extend_from_slice(&s.qd);
                }
                None => {
                    dst.q.extend_from_slice(&own.q);
                    dst.qd.extend(own.qd.iter().map(|v| v * r));
                }
            }
        };
        fill(&mut self.start, &goal.start, &stored.start);
        fill(&mut self.end, &goal.end, &stored.end);
        self.delta.clear();
        for i in 0..n {
            let (s0q, s0v) = (stored.start.q[i], stored.start.qd[i] * r);
            let (s1q, s1v) = (stored.end.q[i], stored.end.qd[i] * r);
            let (dp0, dv0) = (self.start.q[i] - s0q, self.start.qd[i] - s0v);
            let (dp1, dv1) = (self.end.q[i] - s1q, self.end.qd[i] - s1v);
            self.delta.push(Cubic::hermite(dp0, dv0, dp1, dv1, t_h));
        }
        self.t_h = t_h;
        self.r = r;
        self.node_scale = node_scale;
        Ok(())
    }

    /// Motion time t_h (s).
    pub fn motion_time(&self) -> f64 {
        self.t_h
    }

    /// Number of joints n.
    pub fn dof(&self) -> usize {
        self.stored.dof
    }

    /// Time-scale factor r = tf / t_h.
    pub fn time_scale(&self) -> f64 {
        self.r
    }

    /// The stored trajectory this deforms.
    pub fn stored(&self) -> &'a JointStored {
        self.stored
    }

    /// The start state the deformation meets.
    pub fn start(&self) -> &JointState {
        &self.start
    }

    /// The end state the deformation meets.
    pub fn end(&self) -> &JointState {
        &self.end
    }

    /// The deviation D per joint in Taylor form about t = 0 (its Bernstein control points
    /// on [0, t_h] are (8)'s a0..a3).
    pub fn deviation(&self) -> &[Cubic] {
        &self.delta
    }

    /// Scaled node time tau_j = t_j t_h / tf (tau_N = t_h exactly).
    #[inline]
    pub fn node_time(&self, j: usize) -> f64 {
        if j >= self.stored.intervals() {
            self.t_h
        } else {
            self.stored.t[j] * self.node_scale
        }
    }

    /// Index j of the stored piece holding time t (clamped into [0, N-1]); at a node, the
    /// following piece.
    #[inline]
    pub fn piece_at(&self, t: f64) -> usize {
        let n = self.stored.intervals();
        let s = self.node_scale;
        self.stored.t[1..n].partition_point(|&tj| tj * s <= t)
    }

    /// (q_d, qdot_d, qddot_d) at time t (clamped to [0, t_h]) into the three slices of n
    /// entries: exactly the function every bound of the checker encloses.
    pub fn sample(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        let t = t.clamp(0.0, self.t_h);
        let j = self.piece_at(t);
        let sigma = self.r * (t - self.node_time(j));
        let (r, r2) = (self.r, self.r * self.r);
        for i in 0..self.stored.dof {
            let p = self.stored.piece(j, i).eval(sigma);
            let d = self.delta[i].eval(t);
            q[i] = p[0] + d[0];
            qd[i] = r * p[1] + d[1];
            qdd[i] = r2 * p[2] + d[2];
        }
    }

    /// Joint i of the deformed motion on piece j as one enclosure cubic in Taylor form about
    /// t0 (seconds): the scaled stored piece shifted to r (t0 - tau_j) plus D shifted to t0,
    /// with `rp` = (1, r, r^2, r^3) enclosed.
    #[inline]
    pub(crate) fn cubic_about<T: Coef>(&self, j: usize, i: usize, t0: f64, rp: &[T; 4]) -> CubicT<T> {
        let sigma0 = T::exact(self.r) * (T::exact(t0) - T::exact(self.node_time(j)));
        CubicT::from_cubic(self.stored.piece(j, i))
            .shifted(sigma0)
            .time_scaled(rp)
            .add(&CubicT::from_cubic(&self.delta[i]).shifted(T::exact(t0)))
    }

    /// Powers 1, r, r^2, r^3 as enclosures.
    #[inline]
    pub(crate) fn r_powers<T: Coef>(&self) -> [T; 4] {
        let r = T::exact(self.r);
        [T::exact(1.0), r, r.square(), r.square() * r]
    }
}
