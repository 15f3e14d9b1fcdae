//! Joint-space libraries: entries baked for a serial chain (`robot::chain`), n joints with
//! their names. The problem and trajectory are `collocation`'s joint-space types, stored as
//! they are; the file format is [`format::joint`](crate::format::joint).

use crate::types::{EntryStatus, SolveRecord};
use collocation::{JointProblem, JointTrajectory};
use serde::{Deserialize, Serialize};

/// One baked joint-space motion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointEntry {
    /// Entry name from the bake spec.
    pub name: String,
    /// The problem this entry solves.
    pub problem: JointProblem,
    /// BLAKE3 of the robot, the problem and every solver setting (what resume, merge and
    /// check match on).
    pub problem_hash: [u8; 32],
    /// Solved, or failed with its reason.
    pub status: EntryStatus,
    /// The solver's record.
    pub solve: SolveRecord,
    /// The node trajectory (present when solved).
    pub trajectory: Option<JointTrajectory>,
}

impl JointEntry {
    /// Is this entry solved with a well-formed trajectory of `dof` joints (what the online
    /// stage may deform)?
    pub fn is_usable(&self, dof: usize) -> bool {
        matches!(self.status, EntryStatus::Solved)
            && self
                .trajectory
                .as_ref()
                .is_some_and(|t| t.dof == dof && t.is_well_formed())
    }
}

/// A joint-space library: the robot it was baked for and its entries, in batch order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointLibrary {
    /// Robot name.
    pub robot_name: String,
    /// [`robot::chain::Chain::fingerprint`] of the robot the entries were baked for.
    pub robot_fingerprint: [u8; 32],
    /// The joints' names, base first.
    pub joint_names: Vec<String>,
    /// The entries.
    pub entries: Vec<JointEntry>,
    /// The robot file (overlay and URDF) the entries were baked from, carried so that the
    /// library alone rebuilds its chain (absent in joint format version 1).
    pub robot: Option<crate::RobotFile>,
}

impl JointLibrary {
    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.joint_names.len()
    }

    /// What the library says of its robot; `path` names it in messages.
    pub fn robot_of<'a>(&'a self, path: &'a str) -> crate::RobotOf<'a> {
        crate::RobotOf {
            library: path,
            version: if self.robot.is_some() {
                crate::format::joint::JOINT_FORMAT_VERSION
            } else {
                1
            },
            name: &self.robot_name,
            fingerprint: &self.robot_fingerprint,
            carried: self.robot.as_ref(),
        }
    }
}
