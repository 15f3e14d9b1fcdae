//! The optimal control problem in joint space, for any serial chain (`robot::chain`):
//! state (q, qdot), control tau, qddot = M(q)^-1 (tau - C qdot - G - F) (the paper's (1)),
//! transcribed by the same Hermite-Simpson form (5)-(7) as the task-space problem.
//!
//! This module holds the problem and trajectory data: what a bake spec parses into, what a
//! joint-space library entry stores and what the online stage deforms. The arrays are flat
//! (node-major, `dof` values per node), so that the online path reads them without
//! allocating.
//!
//! [`JointCollocation`] is the NLP itself (an [`sqp::Nlp`]), [`JointSolution`] its result.
//!
//! ```no_run
//! use collocation::joint::{JointCollocation, JointProblem};
//! use robot::Chain;
//! use sqp::SqpSettings;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let panda = Chain::from_file("robots/panda.toml".as_ref())?;
//! let nlp = JointCollocation::new(&panda, JointProblem::panda_reach())?;
//! let sol = nlp.solve(SqpSettings::default())?;
//! assert!(sol.is_solved(1e-8));
//! println!("J = {}, {} iterations", sol.residuals.objective, sol.sqp.stats.iterations);
//! # Ok(())
//! # }
//! ```

mod kernel;
mod nlp;
mod solution;

pub use kernel::MAX_JOINT_DOF;
pub use nlp::JointCollocation;
pub use solution::{JointResiduals, JointSolution};

use crate::problem::{CostKind, DEFAULT_INTERVALS, ProblemError};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// A joint-space boundary state: positions q (n) and velocities qdot (n).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Joint positions (rad or m).
    pub q: Vec<f64>,
    /// Joint velocities (rad/s or m/s).
    pub qd: Vec<f64>,
}

impl JointState {
    /// A state at rest at `q`.
    pub fn at_rest(q: Vec<f64>) -> Self {
        let qd = vec![0.0; q.len()];
        JointState { q, qd }
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.q.len()
    }
}

/// The joint-space optimal control problem: boundary states, motion time, running cost
/// (|tau - G(q)|^2 by default, |tau|^2 as an option) and grid size. The limits (torque,
/// position, velocity at every node) are the robot's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointProblem {
    /// Start state at t = 0.
    pub start: JointState,
    /// End state at t = tf.
    pub end: JointState,
    /// Motion time tf (s).
    pub tf: f64,
    /// Running cost L.
    pub cost: CostKind,
    /// Number of collocation intervals N (uniform grid, h = tf / N).
    pub intervals: usize,
}

impl JointProblem {
    /// The reference motion `panda-reach` of docs/method.md §6 (for robots/panda.toml): tf = 0.8 s
    /// from rest at q0 = (0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4) to q = (1.0, -0.35, 0, -2.2, 0,
    /// 1.9, pi/4) moving at qdot = (1.2, 0.6, 0, 0.6, 0, 0, 0), effort above gravity, N = 40.
    pub fn panda_reach() -> Self {
        JointProblem {
            start: JointState::at_rest(vec![
                0.0,
                -FRAC_PI_4,
                0.0,
                -3.0 * FRAC_PI_4,
                0.0,
                FRAC_PI_2,
                FRAC_PI_4,
            ]),
            end: JointState {
                q: vec![1.0, -0.35, 0.0, -2.2, 0.0, 1.9, FRAC_PI_4],
                qd: vec![1.2, 0.6, 0.0, 0.6, 0.0, 0.0, 0.0],
            },
            tf: 0.8,
            cost: CostKind::EffortAboveGravity,
            intervals: DEFAULT_INTERVALS,
        }
    }

    /// The reference motion `ur5-reach` of docs/method.md §6 (for robots/ur5.toml): tf = 0.8 s from
    /// rest at q0 = (0, -pi/2, pi/2, -pi/2, -pi/2, 0) to q = (1.2, -1.1, 1.1, -1.5, -pi/2, 0)
    /// moving at qdot = (1.8, 0.6, -0.6, 0, 0, 0), effort above gravity, N = 40.
    pub fn ur5_reach() -> Self {
        JointProblem {
            start: JointState::at_rest(vec![0.0, -FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, -FRAC_PI_2, 0.0]),
            end: JointState {
                q: vec![1.2, -1.1, 1.1, -1.5, -PI / 2.0, 0.0],
                qd: vec![1.8, 0.6, -0.6, 0.0, 0.0, 0.0],
            },
            tf: 0.8,
            cost: CostKind::EffortAboveGravity,
            intervals: DEFAULT_INTERVALS,
        }
    }

    /// The same problem on another grid.
    #[must_use]
    pub fn with_intervals(mut self, n: usize) -> Self {
        self.intervals = n;
        self
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.start.dof()
    }

    /// Checks the data before an NLP is built on it: N >= 1, tf finite and positive, both
    /// states finite and of `dof` joints.
    pub fn validate(&self, dof: usize) -> Result<(), ProblemError> {
        if self.intervals == 0 {
            return Err(ProblemError::NoIntervals(self.intervals));
        }
        if !(self.tf.is_finite() && self.tf > 0.0) {
            return Err(ProblemError::BadTime(self.tf));
        }
        for (which, s) in [("start", &self.start), ("end", &self.end)] {
            if s.q.len() != dof || s.qd.len() != dof {
                return Err(ProblemError::WrongDof {
                    which,
                    found: s.q.len().max(s.qd.len()),
                    dof,
                });
            }
            if !s.q.iter().chain(&s.qd).all(|v| v.is_finite()) {
                return Err(ProblemError::NonFiniteState(which));
            }
        }
        Ok(())
    }
}

/// A joint-space trajectory at the collocation nodes: what a joint-space library entry
/// stores of its solution. Arrays are node-major: node j's joint i is at `j * dof + i`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectory {
    /// Number of joints n.
    pub dof: usize,
    /// Node times t_j = j h, j = 0..=N.
    pub t: Vec<f64>,
    /// Joint positions q_j.
    pub q: Vec<f64>,
    /// Joint velocities qdot_j.
    pub qd: Vec<f64>,
    /// Joint accelerations from the dynamics at the nodes, qddot_j = M^-1 (u_j - C qdot_j - G - F).
    pub qdd: Vec<f64>,
    /// Joint torques u_j.
    pub tau: Vec<f64>,
}

impl JointTrajectory {
    /// Number of nodes N + 1.
    pub fn nodes(&self) -> usize {
        self.t.len()
    }

    /// q at node j.
    pub fn q_at(&self, j: usize) -> &[f64] {
        &self.q[j * self.dof..(j + 1) * self.dof]
    }

    /// qdot at node j.
    pub fn qd_at(&self, j: usize) -> &[f64] {
        &self.qd[j * self.dof..(j + 1) * self.dof]
    }

    /// qddot at node j.
    pub fn qdd_at(&self, j: usize) -> &[f64] {
        &self.qdd[j * self.dof..(j + 1) * self.dof]
    }

    /// tau at node j.
    pub fn tau_at(&self, j: usize) -> &[f64] {
        &self.tau[j * self.dof..(j + 1) * self.dof]
    }

    /// Are the arrays consistent (every array `nodes * dof` long, times increasing, values
    /// finite)? A library reader refuses an entry that is not.
    pub fn is_well_formed(&self) -> bool {
        let len = self.t.len() * self.dof;
        self.dof > 0
            && self.t.len() >= 2
            && [&self.q, &self.qd, &self.qdd, &self.tau]
                .iter()
                .all(|a| a.len() == len)
            && self.t.windows(2).all(|w| w[1] > w[0])
            && self
                .t
                .iter()
                .chain(&self.q)
                .chain(&self.qd)
                .chain(&self.qdd)
                .chain(&self.tau)
                .all(|v| v.is_finite())
    }
}
