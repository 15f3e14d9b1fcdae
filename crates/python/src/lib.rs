//! `lte_motion`: the project from Python. Open a trajectory library (`Library`), deform its
//! entries online with the sound torque check (`Session`, `Report`), bake and check
//! libraries offline (`bake`, `check`: the Python names), with numpy arrays for every series.
//!
//! Nothing here computes: every answer comes from the crates the `deform` and `ocp-bake`
//! binaries call (`deform::Session`, `query` for the header, the JSON document and the
//! messages, `bake` for the batch and the check), so a report's `to_dict()` is the CLI's
//! `deform --json` document. Errors are [`Error`] exceptions with the CLI's one-line message
//! and a `kind` (`BadInput`, `Internal`); an infeasible motion is a report, not an error.

mod bake_py;
mod library_py;
mod session_py;

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

create_exception!(
    lte_motion,
    Error,
    PyException,
    "A call without an answer: `args[0]` is the one-line message (as the CLI prints it), `kind` \
     says whose fault it is (`BadInput` or `Internal`)."
);
create_exception!(
    lte_motion,
    BadInput,
    Error,
    "Bad input (the CLI's exit code 2): an argument, a robot, spec or library file, a goal. The \
     message names the problem and the fix."
);
create_exception!(
    lte_motion,
    InternalError,
    Error,
    "An internal fault (the CLI's exit code 1): a bug, or a fault of the environment."
);

/// The exception of a [`query::QueryError`].
pub(crate) fn query_err(e: query::QueryError) -> PyErr {
    match e.kind {
        query::ErrorKind::Input => BadInput::new_err(e.message),
        query::ErrorKind::Internal => InternalError::new_err(e.message),
    }
}

/// The exception of a [`::bake::BakeError`] (a spec error is bad input, as in `ocp-bake`).
pub(crate) fn bake_err(e: ::bake::BakeError) -> PyErr {
    match e {
        ::bake::BakeError::Spec(m) | ::bake::BakeError::Input(m) => BadInput::new_err(m),
        ::bake::BakeError::Internal(m) => InternalError::new_err(m),
    }
}

/// A bad-input exception.
pub(crate) fn bad_input(message: impl Into<String>) -> PyErr {
    BadInput::new_err(message.into())
}

/// Any serialisable value as the Python object `json.loads` makes of its JSON: the very
/// values the CLI's `--json` output gives a Python reader (non-finite floats as `None`).
pub(crate) fn to_py<'py>(py: Python<'py>, value: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| InternalError::new_err(format!("JSON encoding failed: {e}")))?;
    json_loads(py, &text)
}

/// `json.loads(text)`.
pub(crate) fn json_loads<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// The module.
#[pymodule]
fn lte_motion(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("SCHEMA_VERSION", query::SCHEMA_VERSION)?;
    m.add("Error", py.get_type::<Error>())?;
    m.add("BadInput", py.get_type::<BadInput>())?;
    m.add("InternalError", py.get_type::<InternalError>())?;
    // the kind as an attribute, for `except lte_motion.Error as e: e.kind`
    py.get_type::<Error>().setattr("kind", "Error")?;
    py.get_type::<BadInput>().setattr("kind", "BadInput")?;
    py.get_type::<InternalError>().setattr("kind", "Internal")?;
    m.add_class::<library_py::Library>()?;
    m.add_class::<library_py::EntryInfo>()?;
    m.add_class::<library_py::Entry>()?;
    m.add_class::<session_py::Session>()?;
    m.add_class::<session_py::Report>()?;
    m.add_class::<bake_py::BakeResult>()?;
    m.add_class::<bake_py::CheckResult>()?;
    m.add_function(wrap_pyfunction!(bake_py::bake_library, m)?)?;
    m.add_function(wrap_pyfunction!(bake_py::check_library, m)?)?;
    Ok(())
}
