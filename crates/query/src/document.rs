//! The `deform --json` document: the header objects, the deform crate's [`Report`] flattened
//! beside them, the verdict line and the exit code, then the caller's outputs and the
//! fallbacks' record.

use crate::header::Header;
use deform::{FallbackOutcome, Report};
use serde::Serialize;

/// Version of the document's layout; bumped on any incompatible change (2: `verdict` an
/// object with a `kind`, `joint_names` at the top).
pub const SCHEMA_VERSION: u32 = 2;

/// planar3's joint names, as the text report names them (the paper's 1-based numbering):
/// every `joint` index of the document is 0-based into them.
pub const PLANAR3_JOINT_NAMES: [&str; 3] = ["joint 1", "joint 2", "joint 3"];

/// The document. `O` holds what only some callers produce (the CLI's simulation, emitted
/// file, plot), flattened between the exit code and the fallbacks; [`NoOutputs`] when none.
#[derive(Debug, Serialize)]
pub struct Document<'a, O: Serialize> {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// [`PLANAR3_JOINT_NAMES`].
    pub joint_names: [&'static str; 3],
    /// Robot, library, entry, query, deformation, grid.
    #[serde(flatten)]
    pub header: &'a Header,
    /// The check's report and verdict.
    #[serde(flatten)]
    pub report: &'a Report,
    /// [`crate::verdict_line`].
    pub verdict_line: String,
    /// The exit code `deform` ends with.
    pub exit_code: i32,
    /// The caller's extra parts.
    #[serde(flatten)]
    pub outputs: O,
    /// What the fallbacks did, when they ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fallback: Option<&'a FallbackOutcome>,
}

/// No extra parts: a query without simulation, emitted file or plot.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct NoOutputs {}

impl<'a, O: Serialize> Document<'a, O> {
    /// The document of a query described by `header`, checked into `report`.
    pub fn new(
        header: &'a Header,
        report: &'a Report,
        fallback: Option<&'a FallbackOutcome>,
        exit_code: i32,
        outputs: O,
    ) -> Self {
        Self {
            schema_version: SCHEMA_VERSION,
            joint_names: PLANAR3_JOINT_NAMES,
            header,
            report,
            verdict_line: crate::verdict_line(report, header),
            exit_code,
            outputs,
            fallback,
        }
    }

    /// The pretty-printed JSON (what `deform --json` prints, without the final newline).
    pub fn to_json(&self) -> Result<String, crate::QueryError> {
        serde_json::to_string_pretty(self)
            .map_err(|e| crate::QueryError::internal(format!("JSON encoding failed: {e}")))
    }
}
