//! `--json`: [`query::Document`], the header fields and the deform crate's [`deform::Report`]
//! flattened beside them, with the CLI's outputs (schema: docs/outputs.md, "`deform --json`: the document").

use super::config::DeformConfig;
use super::emit::Emitted;
use super::query::Query;
use super::simulate::Simulation;
use crate::common::CliError;
use serde::Serialize;
use serde_json::json;

pub use query::SCHEMA_VERSION;

/// The parts only the CLI produces, flattened into [`query::Document`] between the exit code
/// and the fallbacks' record.
#[derive(Serialize)]
struct Outputs<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    simulation: Option<serde_json::Value>,
    #[serde(skip_serializing_if = "Option::is_none")]
    emit: Option<&'a Emitted>,
    #[serde(skip_serializing_if = "Option::is_none")]
    plot: Option<String>,
}

/// The pretty-printed document.
pub fn document(
    q: &Query<'_>,
    sim: Option<&Simulation>,
    sim_skipped: Option<&str>,
    emitted: Option<&Emitted>,
    fallback: Option<&deform::FallbackOutcome>,
    cfg: &DeformConfig,
    exit_code: i32,
) -> Result<String, CliError> {
    let err = |e: serde_json::Error| CliError::internal(format!("JSON encoding failed: {e}"));
    let simulation = match (sim, sim_skipped) {
        (Some(s), _) => Some(serde_json::to_value(s).map_err(err)?),
        (None, Some(why)) => Some(json!({ "skipped": why })),
        (None, None) => None,
    };
    let outputs = Outputs {
        simulation,
        emit: emitted,
        plot: cfg.plot.as_ref().map(|p| p.display().to_string()),
    };
    Ok(query::Document::new(&q.header, q.report(), fallback, exit_code, outputs).to_json()?)
}
