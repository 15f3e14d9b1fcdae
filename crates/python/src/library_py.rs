//! `Library`: an open trajectory library of either kind (planar3 task space or a serial
//! chain's joint space, told apart by the file's magic bytes), its entries' outlines and any
//! entry's nodes as numpy arrays.

use crate::{bad_input, to_py};
use library::{EntryStatus, JointLibrary, LibraryFile, SolveRecord};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyAny;
use std::path::{Path, PathBuf};

/// The two kinds of library file.
pub(crate) enum Kind {
    /// planar3, task space: the header and index read, entries read on demand.
    Task(Box<LibraryFile>),
    /// A serial chain, joint space: the whole file read.
    Joint(JointLibrary),
}

/// A trajectory library file, opened by `Library.open(path)`.
#[pyclass(module = "lte_motion", frozen)]
pub struct Library {
    pub(crate) path: PathBuf,
    pub(crate) kind: Kind,
}

/// One entry's outline: what the library's index says of it (no trajectory read).
#[pyclass(module = "lte_motion", frozen, get_all)]
pub struct EntryInfo {
    /// 0-based index in the library.
    index: usize,
    /// Name from the bake spec.
    name: String,
    /// `"solved"` or `"failed"`.
    status: String,
    /// Why it failed (`None` when solved).
    reason: Option<String>,
    /// Objective value J of the solution.
    objective: f64,
    /// The problem it solves, as `ocp-bake info --json` shows it (a dict).
    problem: Py<PyAny>,
}

#[pymethods]
impl EntryInfo {
    fn __repr__(&self) -> String {
        format!(
            "EntryInfo(index={}, name={:?}, status={:?}, objective={})",
            self.index, self.name, self.status, self.objective
        )
    }
}

/// One entry's nodes: the node times and, per node, the state and torques as numpy arrays
/// of shape (N + 1, n). A planar3 entry has the task-space state `x`, `xd`, `xdd` (x, y, phi
/// and derivatives), a joint-space one `q`, `qd`, `qdd`; the other three are `None`, as are
/// all arrays of an entry that failed to solve.
#[pyclass(module = "lte_motion", frozen, get_all)]
pub struct Entry {
    /// 0-based index in the library.
    index: usize,
    /// Name.
    name: String,
    /// `"solved"` or `"failed"`.
    status: String,
    /// Node times t_j (s), shape (N + 1,).
    t: Option<Py<PyArray1<f64>>>,
    /// Task-space positions (x, y, phi) (planar3), shape (N + 1, 3).
    x: Option<Py<PyArray2<f64>>>,
    /// Task-space velocities.
    xd: Option<Py<PyArray2<f64>>>,
    /// Task-space accelerations.
    xdd: Option<Py<PyArray2<f64>>>,
    /// Joint positions (joint space), shape (N + 1, dof).
    q: Option<Py<PyArray2<f64>>>,
    /// Joint velocities.
    qd: Option<Py<PyArray2<f64>>>,
    /// Joint accelerations.
    qdd: Option<Py<PyArray2<f64>>>,
    /// Joint torques u_j (N m), shape (N + 1, n).
    tau: Option<Py<PyArray2<f64>>>,
}

#[pymethods]
impl Entry {
    fn __repr__(&self) -> String {
        format!(
            "Entry(index={}, name={:?}, status={:?})",
            self.index, self.name, self.status
        )
    }
}

/// A flat row-major buffer as a numpy array of `cols` columns.
pub(crate) fn matrix(py: Python<'_>, flat: Vec<f64>, cols: usize) -> PyResult<Py<PyArray2<f64>>> {
    let rows = flat.len().checked_div(cols).unwrap_or(0);
    Ok(PyArray1::from_vec(py, flat).reshape([rows, cols])?.unbind())
}

/// Rows of three as a (rows, 3) array.
pub(crate) fn rows3(py: Python<'_>, rows: &[[f64; 3]]) -> PyResult<Py<PyArray2<f64>>> {
    matrix(py, rows.iter().flatten().copied().collect(), 3)
}

/// A vector as a 1-d array.
pub(crate) fn vector(py: Python<'_>, v: Vec<f64>) -> Py<PyArray1<f64>> {
    PyArray1::from_vec(py, v).unbind()
}

fn status_words(status: &EntryStatus) -> (String, Option<String>) {
    match status {
        EntryStatus::Solved => ("solved".into(), None),
        EntryStatus::Failed { reason } => ("failed".into(), Some(reason.clone())),
    }
}

fn outline_info(
    py: Python<'_>,
    index: usize,
    name: &str,
    status: &EntryStatus,
    solve: &SolveRecord,
    problem: &impl serde::Serialize,
) -> PyResult<EntryInfo> {
    let (status, reason) = status_words(status);
    Ok(EntryInfo {
        index,
        name: name.to_string(),
        status,
        reason,
        objective: solve.objective,
        problem: to_py(py, problem)?.unbind(),
    })
}

impl Library {
    /// Opens `path` as the kind its magic bytes say.
    pub(crate) fn open_path(path: &Path) -> PyResult<Self> {
        let kind = if library::format::joint::is_joint_library_file(path) {
            Kind::Joint(library::format::joint::read(path).map_err(|e| bad_input(e.to_string()))?)
        } else {
            Kind::Task(Box::new(
                LibraryFile::open(path).map_err(|e| bad_input(e.to_string()))?,
            ))
        };
        Ok(Self {
            path: path.to_path_buf(),
            kind,
        })
    }

    fn names(&self) -> Vec<&str> {
        match &self.kind {
            Kind::Task(l) => l.outlines().map(|o| o.name.as_str()).collect(),
            Kind::Joint(l) => l.entries.iter().map(|e| e.name.as_str()).collect(),
        }
    }

    /// The index `key` (a name or an index) names.
    fn index_of(&self, key: &Bound<'_, PyAny>) -> PyResult<usize> {
        let names = self.names();
        if let Ok(name) = key.extract::<String>() {
            return names.iter().position(|n| *n == name).ok_or_else(|| {
                bad_input(format!(
                    "no entry is named `{}` in {}; Library.entries lists them",
                    query::shown(&name),
                    self.path.display()
                ))
            });
        }
        let i: i64 = key
            .extract()
            .map_err(|_| bad_input("entry: give an entry name (str) or a 0-based index (int)"))?;
        usize::try_from(i).ok().filter(|&i| i < names.len()).ok_or_else(|| {
            bad_input(format!(
                "entry {i}: the library has {} entries (indices 0..={}); give an index in range or a name",
                names.len(),
                names.len().saturating_sub(1)
            ))
        })
    }
}

#[pymethods]
impl Library {
    /// Opens a library file of either kind: reads and verifies its header and index (a
    /// planar3 library reads an entry's trajectory only when asked for; a joint-space one is
    /// read whole). Raises `BadInput` with the CLI's message for a missing, damaged or
    /// foreign file.
    #[staticmethod]
    fn open(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        py.allow_threads(|| Self::open_path(&path))
    }

    /// The file as given.
    #[getter]
    fn path(&self) -> String {
        self.path.display().to_string()
    }

    /// `"planar3"` (task space) or `"joint"` (a serial chain, joint space).
    #[getter]
    fn kind(&self) -> &'static str {
        match self.kind {
            Kind::Task(_) => "planar3",
            Kind::Joint(_) => "joint",
        }
    }

    /// The name of the robot the library was baked for.
    #[getter]
    fn robot(&self) -> String {
        match &self.kind {
            Kind::Task(l) => l.robot_name().to_string(),
            Kind::Joint(l) => l.robot_name.clone(),
        }
    }

    /// The robot's fingerprint (BLAKE3 of every constant), hex.
    #[getter]
    fn robot_fingerprint(&self) -> String {
        let fp = match &self.kind {
            Kind::Task(l) => l.robot_fingerprint(),
            Kind::Joint(l) => &l.robot_fingerprint,
        };
        fp.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// Number of joints (3 for planar3).
    #[getter]
    fn dof(&self) -> usize {
        match &self.kind {
            Kind::Task(_) => 3,
            Kind::Joint(l) => l.dof(),
        }
    }

    /// The joints' names, base first (a joint-space library; `None` for planar3, whose
    /// library stores none).
    #[getter]
    fn joint_names(&self) -> Option<Vec<String>> {
        match &self.kind {
            Kind::Task(_) => None,
            Kind::Joint(l) => Some(l.joint_names.clone()),
        }
    }

    /// Every entry's outline, in library order.
    #[getter]
    fn entries(&self, py: Python<'_>) -> PyResult<Vec<EntryInfo>> {
        match &self.kind {
            Kind::Task(l) => l
                .outlines()
                .enumerate()
                .map(|(i, o)| outline_info(py, i, &o.name, &o.status, &o.solve, &o.problem))
                .collect(),
            Kind::Joint(l) => l
                .entries
                .iter()
                .enumerate()
                .map(|(i, e)| outline_info(py, i, &e.name, &e.status, &e.solve, &e.problem))
                .collect(),
        }
    }

    /// One entry, by name (str) or 0-based index (int), with its nodes as numpy arrays.
    /// Raises `BadInput` when no entry has that name or index, or its payload is damaged.
    fn entry(&self, py: Python<'_>, key: &Bound<'_, PyAny>) -> PyResult<Entry> {
        let index = self.index_of(key)?;
        let none = || -> Option<Py<PyArray2<f64>>> { None };
        match &self.kind {
            Kind::Task(l) => {
                let e = py
                    .allow_threads(|| l.entry(index))
                    .map_err(|e| bad_input(e.to_string()))?;
                let (status, _) = status_words(&e.status);
                let tr = e.trajectory.as_ref();
                let arr =
                    |f: fn(&library::Trajectory) -> &Vec<[f64; 3]>| tr.map(|t| rows3(py, f(t))).transpose();
                Ok(Entry {
                    index,
                    name: e.name.clone(),
                    status,
                    t: tr.map(|t| vector(py, t.t.clone())),
                    x: arr(|t| &t.x)?,
                    xd: arr(|t| &t.xd)?,
                    xdd: arr(|t| &t.xdd)?,
                    q: none(),
                    qd: none(),
                    qdd: none(),
                    tau: arr(|t| &t.tau)?,
                })
            }
            Kind::Joint(l) => {
                let e = &l.entries[index];
                let (status, _) = status_words(&e.status);
                let tr = e.trajectory.as_ref();
                let arr = |f: fn(&library::JointTrajectory) -> &Vec<f64>| {
                    tr.map(|t| matrix(py, f(t).clone(), t.dof)).transpose()
                };
                Ok(Entry {
                    index,
                    name: e.name.clone(),
                    status,
                    t: tr.map(|t| vector(py, t.t.clone())),
                    x: none(),
                    xd: none(),
                    xdd: none(),
                    q: arr(|t| &t.q)?,
                    qd: arr(|t| &t.qd)?,
                    qdd: arr(|t| &t.qdd)?,
                    tau: arr(|t| &t.tau)?,
                })
            }
        }
    }

    fn __len__(&self) -> usize {
        self.names().len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Library(path={:?}, kind={:?}, robot={:?}, entries={})",
            self.path.display().to_string(),
            self.kind(),
            self.robot(),
            self.__len__()
        )
    }
}
