//! A serial chain of revolute and prismatic joints, Pinocchio style: a constant [`Model`], a
//! preallocated [`Data`] workspace, and the rigid-body algorithms as free functions named as in
//! Featherstone's *Rigid Body Dynamics Algorithms* (RBDA) and Pinocchio, generic over
//! [`Scalar`] with the number of joints a runtime value.
//!
//! The dynamics follow the paper's (1): `tau = M(q) qddot + C(q, qdot) qdot + G(q) + F(qdot)`.
//! [`rnea`] returns the rigid-body part with the armature, `M(q) qddot + C qdot + G` (as
//! Pinocchio's `rnea` with `model.armature` set); the friction `F` is separate ([`friction`]),
//! and [`inverse_dynamics`] adds it. [`aba`] inverts [`rnea`] (friction excluded likewise).
//!
//! Bodies are the child links of the moving joints, each with every link fixed (or locked)
//! below it merged in; their frames are those links' URDF frames. Every slice argument has
//! [`Model::nq`] entries; another length is a caller's bug and panics.
//!
//! ```
//! use robot::chain::{self, Data, Chain};
//! # fn main() -> Result<(), robot::chain::ChainError> {
//! let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/panda.toml");
//! let model = Chain::from_file(&path)?.model;
//! let mut data = Data::<f64>::new(&model); // allocated once; the algorithms allocate nothing
//! let q = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];
//! chain::gravity(&model, &mut data, &q);
//! let holding = data.tau.clone(); // G(q)
//! chain::aba(&model, &mut data, &q, &[0.0; 7], &holding);
//! assert!(data.qdd.iter().all(|a| a.abs() < 1e-9)); // G(q) holds the arm still
//! # Ok(())
//! # }
//! ```

mod algorithms;
mod ik;
mod urdf;

pub use algorithms::{
    aba, coriolis, crba, forward_kinematics, friction, gravity, inverse_dynamics, jacobian, jdot_qdot,
    nonlinear_effects, rnea,
};
pub use ik::{
    ChainIkError, IkSettings, inverse_kinematics, joint_velocity, pose_error, pose_from_xyz_rpy,
    rotation_vector,
};
pub use urdf::{Chain, ChainError, TrackingGains};

use crate::Scalar;
use crate::spatial::{Force, Inertia, M6, Motion, Transform, V3};

/// The kind of a moving joint (fixed joints are merged into their parent body).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis, limited.
    Revolute,
    /// Rotation about the axis, unlimited.
    Continuous,
    /// Translation along the axis.
    Prismatic,
}

impl JointKind {
    /// The URDF name of the kind.
    pub fn name(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
        }
    }
}

/// One moving joint and the body it carries (body i is the child of joint i).
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Joint name from the URDF.
    pub name: String,
    /// Revolute, continuous or prismatic.
    pub kind: JointKind,
    /// Unit axis in the joint frame.
    pub axis: V3<f64>,
    /// Parent body (`None`: the base).
    pub parent: Option<usize>,
    /// Fixed placement `X_T` from the parent body frame to this joint's frame at q = 0
    /// (RBDA §4.2, the tree transform).
    pub x_tree: Transform<f64>,
    /// Spatial inertia of the body (with every fixed-joint descendant merged in), in the
    /// joint frame.
    pub inertia: Inertia<f64>,
    /// Motion subspace S (RBDA Table 4.1): (axis, 0) for a rotation, (0, axis) for a translation.
    pub s: Motion<f64>,
    /// Position limits q_min, q_max (rad or m; infinite for a continuous joint).
    pub q_min: f64,
    /// Upper position limit.
    pub q_max: f64,
    /// Velocity limit v_max (rad/s or m/s; infinite when not given).
    pub v_max: f64,
    /// Effort limit tau_max (N m or N; infinite when not given).
    pub tau_max: f64,
    /// Armature (reflected rotor inertia) added to M_ii.
    pub armature: f64,
    /// Viscous friction b (F = b qdot + k_c tanh(qdot / v_s)).
    pub viscous: f64,
    /// Coulomb friction k_c.
    pub coulomb: f64,
    /// Velocity scale v_s of the smooth Coulomb term k_c tanh(qdot / v_s).
    pub friction_smoothing: f64,
}

/// A serial chain's constants: joints base first, the tip placement and gravity.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// Robot name.
    pub name: String,
    /// The moving joints, parents before children.
    pub joints: Vec<Joint>,
    /// Gravity acceleration in the base frame (m/s^2), e.g. (0, 0, -9.81).
    pub gravity: V3<f64>,
    /// The body the tip frame is fixed to (`None`: the base).
    pub tip_parent: Option<usize>,
    /// Fixed placement from that body's frame to the tip frame.
    pub x_tip: Transform<f64>,
    /// Name of the base link.
    pub base_link: String,
    /// Name of the tip link.
    pub tip_link: String,
}

impl Model {
    /// Number of joints n (= number of generalised coordinates).
    pub fn nq(&self) -> usize {
        self.joints.len()
    }

    /// The joints' names, base first (what reports, JSON and CSV label columns with).
    pub fn joint_names(&self) -> impl ExactSizeIterator<Item = &str> {
        self.joints.iter().map(|j| j.name.as_str())
    }
}

/// A pose: rotation R from the frame to the base and the frame's origin p in the base.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose<T> {
    /// Rotation, row-major, columns are the frame's axes in base coordinates.
    pub rotation: [[T; 3]; 3],
    /// Origin in base coordinates.
    pub translation: V3<T>,
}

/// The workspace of the algorithms for one [`Model`], allocated once by [`Data::new`] so
/// that the algorithms allocate nothing.
#[derive(Debug, Clone)]
pub struct Data<T> {
    /// `^i X_parent(i)`: parent body to body i at the current q.
    pub x_up: Vec<Transform<T>>,
    /// `^i X_0`: base to body i.
    pub x_base: Vec<Transform<T>>,
    /// Pose of every body frame in the base ([`forward_kinematics`]).
    pub body_pose: Vec<Pose<T>>,
    /// Pose of the tip frame in the base ([`forward_kinematics`]).
    pub tip_pose: Pose<T>,
    /// Body velocities (body coordinates).
    pub v: Vec<Motion<T>>,
    /// Body accelerations (body coordinates).
    pub a: Vec<Motion<T>>,
    /// Body forces (RNEA) or articulated bias forces (ABA).
    pub f: Vec<Force<T>>,
    /// Velocity-product accelerations c_i (ABA).
    pub c: Vec<Motion<T>>,
    /// Composite rigid-body inertias (CRBA).
    pub ic: Vec<Inertia<T>>,
    /// Articulated-body inertias (ABA).
    pub ia: Vec<M6<T>>,
    /// `U_i = IA_i S_i` (ABA).
    pub u: Vec<Force<T>>,
    /// `D_i = S_i^T U_i + armature_i` (ABA).
    pub d: Vec<T>,
    /// `u_i = tau_i - S_i^T p_i` (ABA).
    pub uu: Vec<T>,
    /// Joint torques: [`rnea`], [`gravity`], [`coriolis`], [`nonlinear_effects`], [`friction`].
    pub tau: Vec<T>,
    /// Joint accelerations ([`aba`]).
    pub qdd: Vec<T>,
    /// Joint-space inertia matrix M, row-major n x n ([`crba`]).
    pub m: Vec<T>,
    /// Tip Jacobian, one column per joint: the tip's (linear, angular) velocity in the base
    /// per unit joint rate ([`jacobian`]).
    pub j: Vec<[T; 6]>,
    /// The tip's classical acceleration (linear, angular) at qddot = 0 ([`jdot_qdot`]).
    pub jdot_qdot: [T; 6],
}

impl<T: Scalar + Copy> Data<T> {
    /// Allocates the workspace for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.nq();
        let z = T::cst(0.0);
        let pose = Pose {
            rotation: [[z; 3]; 3],
            translation: [z; 3],
        };
        Data {
            x_up: vec![Transform::identity(); n],
            x_base: vec![Transform::identity(); n],
            body_pose: vec![pose; n],
            tip_pose: pose,
            v: vec![Motion::zero(); n],
            a: vec![Motion::zero(); n],
            f: vec![Force::zero(); n],
            c: vec![Motion::zero(); n],
            ic: vec![Inertia::zero(); n],
            ia: vec![[[z; 6]; 6]; n],
            u: vec![Force::zero(); n],
            d: vec![z; n],
            uu: vec![z; n],
            tau: vec![z; n],
            qdd: vec![z; n],
            m: vec![z; n * n],
            j: vec![[z; 6]; n],
            jdot_qdot: [z; 6],
        }
    }

    /// `M[r][c]` after [`crba`].
    pub fn m_at(&self, r: usize, c: usize) -> T {
        self.m[r * self.tau.len() + c]
    }
}

/// Does the robot file at `path` name a URDF, i.e. is it a chain overlay ([`Chain`])
/// rather than a planar3 file? Decided on the TOML's top-level keys only, so a planar3 file
/// is then read exactly as before; an unreadable or malformed file answers `false` and is
/// reported by the planar3 reader.
pub fn is_chain_file(path: &std::path::Path) -> bool {
    crate::config::read_text(path)
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .is_some_and(|t| t.contains_key("urdf"))
}
