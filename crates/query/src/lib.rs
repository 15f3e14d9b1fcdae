//! One `deform` query as its outputs see it (planar3, and [`joint`] space), shared by the `deform` binary and the
//! Python bindings so that both say the same thing from the same code:
//!
//! * [`open_session`] — a [`deform::Session`] on a robot and a library, with the boundary
//!   poses checked against the robot and the library refused when it has nothing to deform;
//! * [`answer`] — one [`deform::Request`] answered and described: the [`Header`] facts (entry,
//!   distance, deformation size, grid), a report whose bounds overflowed refused;
//! * [`Document`] — the `deform --json` document (schema: docs/outputs.md, "`deform --json`: the
//!   document"), [`verdict_line`] its verdict in words;
//! * [`QueryError`] — the one-line messages for bad input and internal faults, with their
//!   [`ErrorKind`] (an infeasible motion is an answer, not an error);
//! * [`SampleTimes`] — the rule by which the motion is sampled at a fixed rate;
//! * [`joint`] — the same for a joint-space library (any serial chain): the entry selection,
//!   the tip-pose goal, the verdict line and the joint-space `--json` document.
//!
//! The messages name the `deform` flags (`--goal`, `--time`, ...): the bindings' arguments
//! have the same names without the dashes.

#![warn(missing_docs)]
// `!(a <= b)` is deliberate: it is true for NaN, so a NaN never passes a check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod document;
mod errors;
mod header;
pub mod joint;
mod samples;
mod verdict;

pub use document::{Document, NoOutputs, PLANAR3_JOINT_NAMES, SCHEMA_VERSION};
pub use errors::{deform_error, pose_message, session_error};
pub use header::{
    DEFAULT_ROBOT, DeformationInfo, EntryInfo, GridInfo, Header, LibraryInfo, QueryInfo, RobotInfo, answer,
    check_poses, entry_index, load_library, load_robot, open_library, open_session, refuse_overflow,
    refuse_overflowing_goal, select_entry,
};
pub use samples::{MAX_EMIT_BYTES, MAX_EMIT_ROWS, MAX_ROW_BYTES, SampleTimes};
pub use verdict::{joint_label, kind_name, verdict_line};

use std::fmt;

/// `deform`'s exit code for a feasible motion.
pub const EXIT_FEASIBLE: i32 = 0;
/// `deform`'s exit code for a motion not proven feasible (and for a check that failed).
pub const EXIT_INFEASIBLE: i32 = 3;

/// What kind of fault an error is: the user's input (exit code 2) or the program's (1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// Bad input: flags, robot or library file, goal; the message names the fix.
    Input,
    /// An internal fault: a bug, or an environment fault the input cannot fix.
    Internal,
}

/// A query that has no answer: one line that names the problem and the fix, and its kind.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct QueryError {
    /// Input or internal.
    pub kind: ErrorKind,
    /// One line.
    pub message: String,
}

impl QueryError {
    /// Bad input.
    pub fn input(message: impl Into<String>) -> Self {
        Self {
            kind: ErrorKind::Input,
            message: message.into(),
        }
    }

    /// An internal fault.
    pub fn internal(message: impl Into<String>) -> Self {
        Self {
            kind: ErrorKind::Internal,
            message: message.into(),
        }
    }
}

impl fmt::Display for QueryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for QueryError {}

pub use library::shown;

/// Formats a number a user gave as short as it reads back (`1.2`, `0.0001`), switching to
/// scientific form when it is huge or tiny (`1e300`, not 301 digits).
pub fn fmt_given(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-4..1e6).contains(&a) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Formats a number for tables: fixed with `prec` decimals, or scientific when tiny or huge.
pub fn fmt_num(v: f64, prec: usize) -> String {
    let a = v.abs();
    if v != 0.0 && (a < 10f64.powi(-(prec as i32)) || a >= 1e6) {
        format!("{v:.prec$e}")
    } else {
        format!("{v:.prec$}")
    }
}

/// `deform`'s exit code for `report` when nothing else (a simulated violation) decides it.
pub fn exit_code(report: &deform::Report) -> i32 {
    if report.feasible {
        EXIT_FEASIBLE
    } else {
        EXIT_INFEASIBLE
    }
}
