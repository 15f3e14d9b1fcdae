//! A joint-space library entry prepared for deformation: the piecewise-cubic Hermite q_o
//! through the nodes (q_j, qdot_j) of every joint (docs/method.md §4 in joint space, the
//! paper's (6)-(7)), and the chain's limits the goals are checked against.

use crate::error::DeformError;
use crate::poly::Cubic;
use collocation::JointState;
use library::{EntryStatus, JointEntry};

/// A stored joint-space trajectory: per interval j and joint i the Hermite cubic in Taylor
/// form about t_j (seconds); its derivatives are the stored velocity and acceleration
/// (quadratic and linear per interval). Built once per entry; every query borrows it.
#[derive(Debug, Clone, PartialEq)]
pub struct JointStored {
    /// Entry name.
    pub(crate) name: String,
    /// Number of joints n.
    pub(crate) dof: usize,
    /// Node times t_0 = 0 < ... < t_N = tf.
    pub(crate) t: Vec<f64>,
    /// Hermite pieces, interval-major: piece j of joint i at `j * dof + i`.
    pub(crate) pieces: Vec<Cubic>,
    /// Start state (q_0, qdot_0).
    pub(crate) start: JointState,
    /// End state (q_N, qdot_N).
    pub(crate) end: JointState,
    /// The chain's position limits q_min, q_max and velocity limits v_max per joint (goals
    /// are refused outside them).
    pub(crate) q_min: Vec<f64>,
    pub(crate) q_max: Vec<f64>,
    pub(crate) v_max: Vec<f64>,
    /// The joints' names, base first.
    pub(crate) joint_names: Vec<String>,
}

impl JointStored {
    /// Prepares `entry` (baked for `chain`) for deformation. Errors: a failed entry, one
    /// without a trajectory, a trajectory of another number of joints or malformed (node
    /// times not increasing from 0, non-finite values).
    pub fn from_entry(entry: &JointEntry, chain: &robot::Chain) -> Result<JointStored, DeformError> {
        if let EntryStatus::Failed { reason } = &entry.status {
            return Err(DeformError::FailedEntry {
                name: entry.name.clone(),
                reason: reason.clone(),
            });
        }
        let traj = entry
            .trajectory
            .as_ref()
            .ok_or_else(|| DeformError::FailedEntry {
                name: entry.name.clone(),
                reason: "it holds no trajectory".into(),
            })?;
        let n = chain.dof();
        if traj.dof != n {
            return Err(DeformError::BadTrajectory(format!(
                "the entry `{}` has {} joints, the robot {n}",
                entry.name, traj.dof
            )));
        }
        if !traj.is_well_formed() || traj.t[0] != 0.0 {
            return Err(DeformError::BadTrajectory(format!(
                "the entry `{}` is malformed (array lengths, node times increasing from 0, finite values)",
                entry.name
            )));
        }
        let nodes = traj.nodes();
        let mut pieces = Vec::with_capacity((nodes - 1) * n);
        for j in 0..nodes - 1 {
            let h = traj.t[j + 1] - traj.t[j];
            let (q0, v0, q1, v1) = (traj.q_at(j), traj.qd_at(j), traj.q_at(j + 1), traj.qd_at(j + 1));
            for i in 0..n {
                pieces.push(Cubic::hermite(q0[i], v0[i], q1[i], v1[i], h));
            }
        }
        let state = |j: usize| JointState {
            q: traj.q_at(j).to_vec(),
            qd: traj.qd_at(j).to_vec(),
        };
        let joints = &chain.model.joints;
        Ok(JointStored {
            name: entry.name.clone(),
            dof: n,
            t: traj.t.clone(),
            pieces,
            start: state(0),
            end: state(nodes - 1),
            q_min: joints.iter().map(|j| j.q_min).collect(),
            q_max: joints.iter().map(|j| j.q_max).collect(),
            v_max: joints.iter().map(|j| j.v_max).collect(),
            joint_names: chain.joint_names(),
        })
    }

    /// Entry name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The joints' names, base first.
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// Number of joints n.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Motion time tf.
    pub fn tf(&self) -> f64 {
        self.t[self.t.len() - 1]
    }

    /// Number of intervals N.
    pub fn intervals(&self) -> usize {
        self.t.len() - 1
    }

    /// Node times t_0..t_N.
    pub fn node_times(&self) -> &[f64] {
        &self.t
    }

    /// The stored start state.
    pub fn start(&self) -> &JointState {
        &self.start
    }

    /// The stored end state.
    pub fn end(&self) -> &JointState {
        &self.end
    }

    /// The Hermite piece of joint i on interval j (Taylor form about t_j).
    pub fn piece(&self, j: usize, i: usize) -> &Cubic {
        &self.pieces[j * self.dof + i]
    }

    /// (q_o, qdot_o, qddot_o) of the stored Hermite at time t (clamped to [0, tf]) into the
    /// three slices of n entries each.
    pub fn sample(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        let t = t.clamp(0.0, self.tf());
        let n = self.intervals();
        let j = self.t[1..n].partition_point(|&tj| tj <= t);
        let s = t - self.t[j];
        for i in 0..self.dof {
            let e = self.piece(j, i).eval(s);
            (q[i], qd[i], qdd[i]) = (e[0], e[1], e[2]);
        }
    }
}
