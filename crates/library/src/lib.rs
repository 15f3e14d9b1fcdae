//! The trajectory library: the entries the offline stage bakes and the online stage deforms.
//!
//! [`types`] holds the data; [`format`](mod@format) is the one file format (header, checksummed index,
//! per-entry checksummed payloads, bincode), kept in one module so that a format change
//! stays small. [`LibraryFile`] reads one entry without decoding the others.

pub mod format;
pub mod joint;
pub mod robot_file;
pub mod types;

pub use collocation::{
    BoundaryState, CostKind, JointProblem, JointState, JointTrajectory, OcpProblem, Trajectory,
};
pub use format::{LibraryError, LibraryFile, file_version, read, read_for_robot, write};
pub use joint::{JointEntry, JointLibrary};
pub use robot_file::{RobotFile, RobotFileError, RobotOf};
pub use types::*;

use serde::{Deserialize, Serialize};

/// A trajectory library: the robot it was baked for and its entries, in batch order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Library {
    /// Robot name.
    pub robot_name: String,
    /// [`robot::Planar3::fingerprint`] of the robot the entries were baked for.
    pub robot_fingerprint: [u8; 32],
    /// The entries.
    pub entries: Vec<Entry>,
    /// The robot's workspace constants, computed once at bake time (absent: the reader
    /// computes them).
    pub constants: Option<WorkspaceConstants>,
    /// The robot file the entries were baked from, carried so that the library alone
    /// rebuilds its robot (absent in libraries of format version 3 and older).
    pub robot: Option<RobotFile>,
}

/// A name from a file or a flag as a terminal line shows it: control characters (newlines,
/// ANSI escapes, NUL) and the backslash escaped as in Rust (`\n`, `\u{1b}`, `\\`), every other
/// character as it is, so a crafted name can neither forge lines nor drive the terminal.
pub fn shown(name: &str) -> String {
    let mut s = String::with_capacity(name.len());
    for c in name.chars() {
        if c.is_control() || c == '\\' {
            s.extend(c.escape_debug());
        } else {
            s.push(c);
        }
    }
    s
}
