//! Retargeting by Laplacian Trajectory Editing with hard boundary constraints (paper §IV,
//! docs/method.md §4): time scaling, then translation + Bernstein cubic.
//!
//! # The closed form
//!
//! LTE keeps the discrete Laplacian (the second difference) of the path and meets the new
//! boundary states exactly: with x_d = x_s + delta it minimises sum |L delta|^2 subject to
//! hard constraints on delta's end values and end slopes. Its continuous limit is
//! min int_0^t_h |delta''(t)|^2 dt subject to delta(0), delta'(0), delta(t_h), delta'(t_h)
//! given, whose Euler-Lagrange equation is delta'''' = 0: delta is the cubic matching the
//! four boundary deltas, a translation by dp0 plus the Bernstein cubic (8) with control points
//! a0 = dp0, a1 = dp0 + dv0 t_h/3, a2 = dp1 - dv1 t_h/3, a3 = dp1 per component. The test
//! `tests/lte.rs` solves the discrete KKT system and shows it converge to this cubic.
//!
//! # The reference this module defines
//!
//! With r = tf / t_h and the scaled node times tau_j = t_j t_h / tf (floats, tau_N = t_h), the
//! deformed position on [tau_j, tau_j+1] is x_d(t) = p_j(r (t - tau_j)) + delta(t), p_j the
//! stored Hermite piece j (paper (6)-(7)) and delta the cubic above, all with the f64
//! coefficients computed here. [`Deformed::sample`] evaluates exactly this function (to
//! rounding) and every bound of the checker encloses it soundly.

use crate::error::{Boundary, DeformError};
use crate::poly::{Coef, Cubic, CubicT};
use crate::stored::StoredTrajectory;
use library::BoundaryState;
use robot::Planar3;

/// New boundary conditions of a query (the paper's x_i, x_f, xdot_i, xdot_f and t_h, Fig. 2).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Goal {
    /// New start state (x, y, phi, xdot, ydot, phidot); `None` keeps the (time-scaled) start of
    /// the stored trajectory.
    pub start: Option<BoundaryState>,
    /// New end state; `None` keeps the (time-scaled) end of the stored trajectory.
    pub end: Option<BoundaryState>,
    /// Motion time t_h (s); `None` keeps tf.
    pub motion_time: Option<f64>,
}

impl Goal {
    /// A goal that moves only the end state.
    pub fn to_end(end: BoundaryState) -> Self {
        Self {
            start: None,
            end: Some(end),
            motion_time: None,
        }
    }

    /// Sets a new start state.
    pub fn with_start(mut self, start: BoundaryState) -> Self {
        self.start = Some(start);
        self
    }

    /// Sets a new end state.
    pub fn with_end(mut self, end: BoundaryState) -> Self {
        self.end = Some(end);
        self
    }

    /// Sets the motion time t_h.
    pub fn with_motion_time(mut self, t_h: f64) -> Self {
        self.motion_time = Some(t_h);
        self
    }
}

/// A deformed trajectory x_d = x_s + delta (see the docs of the `lte` module): the stored trajectory
/// scaled to the motion time t_h, plus the minimum-acceleration-deviation cubic delta.
///
/// Cheap to build (no allocation); borrows the stored trajectory.
#[derive(Debug, Clone, Copy)]
pub struct Deformed<'a> {
    pub(crate) stored: &'a StoredTrajectory,
    /// Motion time t_h.
    pub(crate) t_h: f64,
    /// Time-scale factor r = tf / t_h (velocities times r, accelerations times r^2).
    pub(crate) r: f64,
    /// Node scale t_h / tf.
    pub(crate) node_scale: f64,
    /// delta per component in Taylor form about t = 0.
    pub(crate) delta: [Cubic; 3],
    /// Bernstein control points a0..a3 of delta on [0, t_h] per component (paper (8)).
    pub(crate) control_points: [[f64; 4]; 3],
    /// The start and end states the deformation meets.
    pub(crate) start: BoundaryState,
    pub(crate) end: BoundaryState,
}

/// Checks that every component of a state is finite.
fn finite_state(which: Boundary, state: &BoundaryState) -> Result<(), DeformError> {
    if state.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(DeformError::GoalNotFinite { which, state: *state })
    }
}

/// Proves a boundary pose reachable and inside the workspace (point IK, docs/method.md §1).
fn reachable(arm: &Planar3, which: Boundary, state: &BoundaryState) -> Result<(), DeformError> {
    let pose = [state[0], state[1], state[2]];
    arm.inverse_kinematics(&pose)
        .map(|_| ())
        .map_err(|source| DeformError::GoalOutsideWorkspace { which, pose, source })
}

/// Retargets `stored` to `goal` (paper §IV, docs/method.md §4): scales time to t_h, then adds the cubic
/// delta that meets the new boundary states exactly (the LTE closed form, see the
/// docs of the `lte` module).
///
/// Errors: a non-finite goal, t_h <= 0 or not finite, a boundary pose that inverse kinematics
/// cannot reach inside the workspace. Whether the motion *between* the boundaries stays in the
/// workspace is the checker's verdict, not an error.
pub fn retarget<'a>(
    arm: &Planar3,
    stored: &'a StoredTrajectory,
    goal: &Goal,
) -> Result<Deformed<'a>, DeformError> {
    let tf = stored.tf();
    let t_h = goal.motion_time.unwrap_or(tf);
    if !(t_h.is_finite() && t_h > 0.0) {
        return Err(DeformError::InvalidMotionTime(t_h));
    }
    let r = tf / t_h;
    let node_scale = t_h / tf;
    let n = stored.intervals();
    if (n >= 2 && !(stored.t[n - 1] * node_scale < t_h)) || !(r.is_finite() && node_scale > 0.0) {
        return Err(DeformError::InvalidMotionTime(t_h));
    }
    let scaled = |s: &BoundaryState| -> BoundaryState { [s[0], s[1], s[2], s[3] * r, s[4] * r, s[5] * r] };
    let (s0, s1) = (scaled(&stored.start), scaled(&stored.end));
    let start = goal.start.unwrap_or(s0);
    let end = goal.end.unwrap_or(s1);
    finite_state(Boundary::Start, &start)?;
    finite_state(Boundary::End, &end)?;
    reachable(arm, Boundary::Start, &start)?;
    reachable(arm, Boundary::End, &end)?;
    let mut delta = [Cubic::default(); 3];
    let mut control_points = [[0.0; 4]; 3];
    for c in 0..3 {
        let (dp0, dv0) = (start[c] - s0[c], start[c + 3] - s0[c + 3]);
        let (dp1, dv1) = (end[c] - s1[c], end[c + 3] - s1[c + 3]);
        delta[c] = Cubic::hermite(dp0, dv0, dp1, dv1, t_h);
        control_points[c] = [dp0, dp0 + dv0 * t_h / 3.0, dp1 - dv1 * t_h / 3.0, dp1];
    }
    Ok(Deformed {
        stored,
        t_h,
        r,
        node_scale,
        delta,
        control_points,
        start,
        end,
    })
}

impl<'a> Deformed<'a> {
    /// Motion time t_h (s).
    pub fn motion_time(&self) -> f64 {
        self.t_h
    }

    /// Time-scale factor r = tf / t_h.
    pub fn time_scale(&self) -> f64 {
        self.r
    }

    /// The stored trajectory this deforms.
    pub fn stored(&self) -> &'a StoredTrajectory {
        self.stored
    }

    /// The start state the deformation meets.
    pub fn start(&self) -> BoundaryState {
        self.start
    }

    /// The end state the deformation meets.
    pub fn end(&self) -> BoundaryState {
        self.end
    }

    /// Bernstein control points a0..a3 of the deviation delta on [0, t_h], per component
    /// (x, y, phi) (paper (8), (17)).
    pub fn control_points(&self) -> [[f64; 4]; 3] {
        self.control_points
    }

    /// The deviation delta per component in Taylor form about t = 0.
    pub fn deviation(&self) -> [Cubic; 3] {
        self.delta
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

    /// Index j of the stored piece that holds time t (clamped into [0, N-1]).
    #[inline]
    pub fn piece_at(&self, t: f64) -> usize {
        let n = self.stored.intervals();
        let s = self.node_scale;
        self.stored.t[1..n].partition_point(|&tj| tj * s <= t)
    }

    /// (x_d, xdot_d, xddot_d) in task space at time t, clamped to [0, t_h].
    pub fn sample(&self, t: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let t = t.clamp(0.0, self.t_h);
        let j = self.piece_at(t);
        let sigma = self.r * (t - self.node_time(j));
        let (r, r2) = (self.r, self.r * self.r);
        let mut x = [0.0; 3];
        let mut v = [0.0; 3];
        let mut a = [0.0; 3];
        for c in 0..3 {
            let p = self.stored.pieces[j][c].eval(sigma);
            let d = self.delta[c].eval(t);
            x[c] = p[0] + d[0];
            v[c] = r * p[1] + d[1];
            a[c] = r2 * p[2] + d[2];
        }
        (x, v, a)
    }

    /// (x_s, xdot_s, xddot_s): the time-scaled stored trajectory alone, at time t.
    pub fn sample_scaled(&self, t: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let t = t.clamp(0.0, self.t_h);
        let j = self.piece_at(t);
        let sigma = self.r * (t - self.node_time(j));
        let e: [[f64; 3]; 3] = std::array::from_fn(|c| self.stored.pieces[j][c].eval(sigma));
        (
            std::array::from_fn(|c| e[c][0]),
            std::array::from_fn(|c| self.r * e[c][1]),
            std::array::from_fn(|c| self.r * self.r * e[c][2]),
        )
    }

    /// Powers 1, r, r^2, r^3 as enclosures.
    #[inline]
    pub(crate) fn r_powers<T: Coef>(&self) -> [T; 4] {
        let r = T::exact(self.r);
        [T::exact(1.0), r, r.square(), r.square() * r]
    }

    /// The scaled stored part and the deviation on [t0, ...] inside piece j, each as enclosure
    /// cubics in Taylor form about t0 (seconds of the deformed time). Their sum is x_d.
    #[inline]
    pub(crate) fn parts_about<T: Coef>(
        &self,
        j: usize,
        t0: f64,
        rp: &[T; 4],
    ) -> ([CubicT<T>; 3], [CubicT<T>; 3]) {
        let sigma0 = T::exact(self.r) * (T::exact(t0) - T::exact(self.node_time(j)));
        let t0i = T::exact(t0);
        let stored = std::array::from_fn(|c| {
            CubicT::from_cubic(&self.stored.pieces[j][c])
                .shifted(sigma0)
                .time_scaled(rp)
        });
        let delta = std::array::from_fn(|c| CubicT::from_cubic(&self.delta[c]).shifted(t0i));
        (stored, delta)
    }
}
