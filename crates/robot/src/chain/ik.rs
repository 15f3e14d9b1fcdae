//! From the tip to the joints: damped least-squares inverse kinematics to a tip pose
//! ([`inverse_kinematics`]) and the joint velocity of a tip twist ([`joint_velocity`]).
//!
//! The pose error is `e = (p_target - p, log(R_target R^T))`: the position error and the
//! rotation vector (axis times angle, base frame) of the rotation that takes the current
//! orientation to the target's, both in the coordinates of the geometric Jacobian
//! ([`jacobian`]: linear, angular, base frame). Each iteration takes the damped least-squares
//! step `dq = J^T (J J^T + lambda^2 I)^-1 e` (Wampler; Buss, "Introduction to inverse
//! kinematics with Jacobian transpose, pseudoinverse and damped least squares methods", 2004),
//! the damping scaled by min(1, |e|) so that it fades out near the answer (as Sugihara's
//! Levenberg-Marquardt IK, 2011),
//! shortened to a largest joint step, and clamps q to the position limits, so that every
//! iterate and the answer lie within them; a target that needs a joint beyond its limits is
//! not reached and is refused.

use super::{Data, Model, Pose, jacobian};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Rotation3, Vector6};

/// Why [`inverse_kinematics`] or [`joint_velocity`] gave no answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ChainIkError {
    /// The seed or the state has the wrong number of joints.
    #[error("the {what} has {found} joints, the robot {dof}; give one value per joint")]
    WrongDof {
        /// "seed", "q".
        what: &'static str,
        /// Values given.
        found: usize,
        /// The robot's joints.
        dof: usize,
    },
    /// An input is NaN or infinite.
    #[error("the {0} is not finite")]
    NonFinite(&'static str),
    /// The iteration did not reach the pose.
    #[error(
        "IK did not reach the tip pose in {iterations} iterations (position error {position_error:.3e} m, \
         orientation error {orientation_error:.3e} rad): the pose is out of reach or needs a joint beyond \
         its limits; choose a reachable pose or another seed"
    )]
    NotConverged {
        /// Iterations taken.
        iterations: usize,
        /// Remaining position error |p_target - p| (m).
        position_error: f64,
        /// Remaining orientation error |log(R_target R^T)| (rad).
        orientation_error: f64,
    },
    /// J is too close to singular for a joint velocity.
    #[error(
        "the tip Jacobian is near-singular at this q (smallest singular value {sigma_min:.3e} < {threshold:.1e}): \
         the tip twist has no well-defined joint velocity there; move the goal away from the singularity"
    )]
    Singular {
        /// Smallest singular value of J.
        sigma_min: f64,
        /// The threshold it fell below.
        threshold: f64,
    },
    /// The twist has a part the chain cannot produce at q (fewer than 6 joints).
    #[error(
        "the tip twist is not reachable at this q: J qdot misses it by {residual:.3e} (the chain moves in fewer \
         than 6 directions); give a twist the arm can produce"
    )]
    TwistUnreachable {
        /// |J qdot - twist| of the least-squares qdot.
        residual: f64,
    },
}

/// Settings of [`inverse_kinematics`] and [`joint_velocity`]: `IkSettings::default()` and the
/// chainable setters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSettings {
    /// Iteration limit.
    pub max_iter: usize,
    /// Position tolerance (m) on |p_target - p|.
    pub tol_position: f64,
    /// Orientation tolerance (rad) on |log(R_target R^T)|.
    pub tol_orientation: f64,
    /// Damping lambda of the least-squares step (m or rad), at an error |e| >= 1; it is
    /// scaled by sqrt(|e|) below.
    pub damping: f64,
    /// Largest change of one joint per iteration (rad or m).
    pub max_step: f64,
    /// [`joint_velocity`] refuses a J whose smallest singular value is below this.
    pub sigma_min: f64,
    /// [`joint_velocity`] refuses a twist missed by more than this times (1 + |twist|).
    pub twist_tol: f64,
}

impl Default for IkSettings {
    fn default() -> Self {
        IkSettings {
            max_iter: 200,
            tol_position: 1e-10,
            tol_orientation: 1e-10,
            damping: 1e-3,
            max_step: 0.3,
            sigma_min: 1e-3,
            twist_tol: 1e-9,
        }
    }
}

impl IkSettings {
    /// Sets [`max_iter`](IkSettings::max_iter).
    #[must_use]
    pub fn max_iter(mut self, v: usize) -> Self {
        self.max_iter = v;
        self
    }
    /// Sets [`tol_position`](IkSettings::tol_position).
    #[must_use]
    pub fn tol_position(mut self, v: f64) -> Self {
        self.tol_position = v;
        self
    }
    /// Sets [`tol_orientation`](IkSettings::tol_orientation).
    #[must_use]
    pub fn tol_orientation(mut self, v: f64) -> Self {
        self.tol_orientation = v;
        self
    }
    /// Sets [`damping`](IkSettings::damping).
    #[must_use]
    pub fn damping(mut self, v: f64) -> Self {
        self.damping = v;
        self
    }
    /// Sets [`max_step`](IkSettings::max_step).
    #[must_use]
    pub fn max_step(mut self, v: f64) -> Self {
        self.max_step = v;
        self
    }
    /// Sets [`sigma_min`](IkSettings::sigma_min).
    #[must_use]
    pub fn sigma_min(mut self, v: f64) -> Self {
        self.sigma_min = v;
        self
    }
    /// Sets [`twist_tol`](IkSettings::twist_tol).
    #[must_use]
    pub fn twist_tol(mut self, v: f64) -> Self {
        self.twist_tol = v;
        self
    }
}

/// The pose with origin `xyz` and orientation `R = Rz(yaw) Ry(pitch) Rx(roll)` (URDF's
/// roll-pitch-yaw convention), as `--goal-pose x,y,z,roll,pitch,yaw` reads.
pub fn pose_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Pose<f64> {
    let r = Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]);
    let m = r.matrix();
    Pose {
        rotation: std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)])),
        translation: xyz,
    }
}

fn matrix3(r: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| r[i][j])
}

/// The rotation vector (axis times angle in [0, pi]) of a rotation matrix: `atan2` of the
/// skew part's norm (sin theta) and the trace's (cos theta), accurate at small angles, where
/// `acos` of the trace loses half the digits; near pi the axis comes from the symmetric part.
pub fn rotation_vector(r: &Matrix3<f64>) -> [f64; 3] {
    let s = [
        0.5 * (r[(2, 1)] - r[(1, 2)]),
        0.5 * (r[(0, 2)] - r[(2, 0)]),
        0.5 * (r[(1, 0)] - r[(0, 1)]),
    ];
    let sin = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
    let cos = 0.5 * (r.trace() - 1.0);
    let theta = sin.atan2(cos);
    if sin > 1e-6 || cos > 0.0 {
        // theta / sin -> 1 as theta -> 0
        let k = if sin > 0.0 { theta / sin } else { 1.0 };
        return s.map(|v| k * v);
    }
    // theta near pi: R + I = 2 a a^T (+ O(sin)), a from its largest column, signed as s
    let b = r + Matrix3::identity();
    let c = (0..3)
        .max_by(|&i, &j| b[(i, i)].total_cmp(&b[(j, j)]))
        .unwrap_or(0);
    let col = b.column(c);
    let norm = col.norm();
    let mut a = [col[0] / norm, col[1] / norm, col[2] / norm];
    if a[0] * s[0] + a[1] * s[1] + a[2] * s[2] < 0.0 {
        a = a.map(|v| -v);
    }
    a.map(|v| v * theta)
}

/// The pose error `(p_target - p, log(R_target R^T))` of the current tip pose.
pub fn pose_error(target: &Pose<f64>, current: &Pose<f64>) -> [f64; 6] {
    let dr = matrix3(&target.rotation) * matrix3(&current.rotation).transpose();
    let w = rotation_vector(&dr);
    let (p, c) = (&target.translation, &current.translation);
    [p[0] - c[0], p[1] - c[1], p[2] - c[2], w[0], w[1], w[2]]
}

fn check_q(model: &Model, q: &[f64], what: &'static str) -> Result<(), ChainIkError> {
    if q.len() != model.nq() {
        return Err(ChainIkError::WrongDof {
            what,
            found: q.len(),
            dof: model.nq(),
        });
    }
    if !q.iter().all(|v| v.is_finite()) {
        return Err(ChainIkError::NonFinite(what));
    }
    Ok(())
}

fn clamp_to_limits(model: &Model, q: &mut [f64]) {
    for (qi, jt) in q.iter_mut().zip(&model.joints) {
        *qi = qi.clamp(jt.q_min, jt.q_max);
    }
}

/// Damped least-squares IK: a q within the position limits whose tip pose is `target` to
/// the settings' tolerances, iterated from `seed` (clamped into the limits first). Fills
/// `data` with the FK and Jacobian of the returned q.
pub fn inverse_kinematics(
    model: &Model,
    data: &mut Data<f64>,
    target: &Pose<f64>,
    seed: &[f64],
    settings: &IkSettings,
) -> Result<Vec<f64>, ChainIkError> {
    check_q(model, seed, "seed")?;
    let finite_target = target
        .translation
        .iter()
        .chain(target.rotation.iter().flatten())
        .all(|v| v.is_finite());
    if !finite_target {
        return Err(ChainIkError::NonFinite("target pose"));
    }
    let mut q = seed.to_vec();
    clamp_to_limits(model, &mut q);
    let lambda2 = settings.damping * settings.damping;
    let mut errors = (f64::INFINITY, f64::INFINITY);
    for it in 0..=settings.max_iter {
        jacobian(model, data, &q);
        let e = pose_error(target, &data.tip_pose);
        let ep = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
        let eo = (e[3] * e[3] + e[4] * e[4] + e[5] * e[5]).sqrt();
        errors = (ep, eo);
        if ep <= settings.tol_position && eo <= settings.tol_orientation {
            return Ok(q);
        }
        if it == settings.max_iter {
            break;
        }
        // (J J^T + lambda^2 I) x = e, dq = J^T x, with the damping faded out as the error
        // vanishes (lambda^2 |e| below |e| = 1), so that the last steps are Gauss-Newton's
        // and converge fast even where J is nearly singular at the answer
        let fade = (ep * ep + eo * eo).sqrt().min(1.0);
        let mut a = Matrix6::<f64>::identity() * (lambda2 * fade);
        for col in &data.j {
            let v = Vector6::from_column_slice(col);
            a += v * v.transpose();
        }
        let Some(chol) = a.cholesky() else { break };
        let x = chol.solve(&Vector6::from_column_slice(&e));
        let mut dq: Vec<f64> = data
            .j
            .iter()
            .map(|col| (0..6).map(|r| col[r] * x[r]).sum())
            .collect();
        let largest = dq.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        if largest > settings.max_step {
            let s = settings.max_step / largest;
            dq.iter_mut().for_each(|d| *d *= s);
        }
        for (qi, d) in q.iter_mut().zip(&dq) {
            *qi += d;
        }
        clamp_to_limits(model, &mut q);
    }
    Err(ChainIkError::NotConverged {
        iterations: settings.max_iter,
        position_error: errors.0,
        orientation_error: errors.1,
    })
}

/// The joint velocity that moves the tip with `twist` (linear, angular, base frame, as the
/// geometric Jacobian) at `q`: the least-squares, minimum-norm `qdot = J^+ twist`. Refuses a J
/// whose smallest singular value (of min(6, n)) is below `settings.sigma_min`, and a twist the
/// chain cannot produce (a chain of fewer than 6 joints). Fills `data` with the FK and
/// Jacobian at q.
pub fn joint_velocity(
    model: &Model,
    data: &mut Data<f64>,
    q: &[f64],
    twist: &[f64; 6],
    settings: &IkSettings,
) -> Result<Vec<f64>, ChainIkError> {
    check_q(model, q, "q")?;
    if !twist.iter().all(|v| v.is_finite()) {
        return Err(ChainIkError::NonFinite("tip twist"));
    }
    jacobian(model, data, q);
    let n = model.nq();
    let j = DMatrix::from_fn(6, n, |r, c| data.j[c][r]);
    let svd = j.clone().svd(true, true);
    let sigma_min = svd.singular_values.iter().fold(f64::INFINITY, |m, s| m.min(*s));
    if sigma_min.is_nan() || sigma_min < settings.sigma_min {
        return Err(ChainIkError::Singular {
            sigma_min,
            threshold: settings.sigma_min,
        });
    }
    let t = DVector::from_column_slice(twist);
    // all singular values are above the threshold, so the pseudo-inverse keeps them all
    let qd = svd.solve(&t, 0.0).map_err(|_| ChainIkError::Singular {
        sigma_min,
        threshold: settings.sigma_min,
    })?;
    let residual = (&j * &qd - &t).norm();
    if residual > settings.twist_tol * (1.0 + t.norm()) {
        return Err(ChainIkError::TwistUnreachable { residual });
    }
    Ok(qd.iter().copied().collect())
}
