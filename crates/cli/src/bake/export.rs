//! `ocp-bake export LIB [--entry NAME|INDEX] [--format json|csv] [-o FILE]`: the library's
//! entries in a neutral, documented format for Python, MATLAB or a spreadsheet (issue 14
//! item 5): each entry's problem, status and objective, and its nodes (times, states, torques).
//! Both library kinds: a planar3 library stores the tip's task-space state (x, y, phi and its
//! first two derivatives) and the joint torques per node; a joint-space library the joint
//! positions, velocities, accelerations and torques, named after the robot's joints.
//!
//! The JSON is one document (`schema_version`, `kind`, the robot, the column names, then the
//! entries with their nodes as arrays of rows); the CSV one row per node of every entry with a
//! trajectory, after `#` comment lines that carry the same metadata. Both are streamed entry by
//! entry into a temporary file renamed onto `-o` (or printed), so memory stays at one entry.
//! Numbers are printed in the shortest form that reads back to the same f64.

use crate::common::{
    CliError, EXIT_OK, csv_field, entry_index, hex, num, refuse_same_file, shown, write_atomic_with,
};
use clap::{Args, ValueEnum};
use library::format::joint as jformat;
use library::{EntryStatus, JointLibrary, LibraryFile};
use serde_json::json;
use std::io::Write;
use std::path::PathBuf;

/// The version of the export's layout; bumped when a field changes meaning or goes away.
pub const EXPORT_SCHEMA_VERSION: u32 = 1;

/// Output format of `ocp-bake export`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExportFormat {
    /// One JSON document.
    Json,
    /// One row per node, `#` comment lines first.
    Csv,
}

/// Flags of `ocp-bake export`.
#[derive(Debug, Args)]
#[command(after_help = "\
Examples:
  ocp-bake export trajectories/paper.lib --format json -o paper.json
  ocp-bake export trajectories/panda.lib --entry 0 --format csv -o reach.csv

JSON: {schema_version, kind (\"task-space\" or \"joint\"), library, robot, robot_fingerprint,
columns: {state, torque} (names and units), entries: [{index, name, status, reason, objective,
problem, nodes: {t: [...], state: [[...]], velocity, acceleration, torque} or null}]}.
CSV: entry,index,node,t, then the state, velocity, acceleration and torque columns; the
metadata as # lines. A failed entry has no nodes (JSON null, no CSV rows).")]
pub struct ExportArgs {
    /// Library file (planar3 or joint-space).
    #[arg(value_name = "LIB")]
    pub library: PathBuf,
    /// Export only this entry: its name, or its index as `ocp-bake info LIB` lists them
    /// (0-based) [default: every entry].
    #[arg(long, value_name = "NAME|INDEX")]
    pub entry: Option<String>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = ExportFormat::Json)]
    pub format: ExportFormat,
    /// Output file, written through a temporary file and a rename [default: stdout].
    #[arg(short = 'o', long = "out", value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// One entry as the export sees it, whatever the library kind.
struct Row<'a> {
    index: usize,
    name: &'a str,
    status: &'a EntryStatus,
    objective: f64,
    problem: serde_json::Value,
    /// Per node: t, then the state, velocity, acceleration and torque rows.
    nodes: Option<Nodes>,
}

struct Nodes {
    t: Vec<f64>,
    state: Vec<Vec<f64>>,
    velocity: Vec<Vec<f64>>,
    acceleration: Vec<Vec<f64>>,
    torque: Vec<Vec<f64>>,
}

/// What the columns are, per library kind: the names of the state, velocity, acceleration and
/// torque values of a node, the same in the JSON's `columns` and the CSV's header.
struct Columns {
    kind: &'static str,
    robot: String,
    fingerprint: [u8; 32],
    state: Vec<String>,
    velocity: Vec<String>,
    acceleration: Vec<String>,
    torque: Vec<String>,
    state_units: &'static str,
}

impl Columns {
    fn json(&self) -> serde_json::Value {
        json!({
            "state": self.state,
            "velocity": self.velocity,
            "acceleration": self.acceleration,
            "torque": self.torque,
            "units": {
                "t": "s",
                "state": self.state_units,
                "velocity, acceleration": "the state's units per s, per s^2",
                "torque": "N m (revolute), N (prismatic)",
            },
        })
    }
}

/// Writes the whole export into the writer it is given (a file, or stdout).
type Sink = dyn FnMut(&mut dyn Write) -> std::io::Result<()>;

/// Runs `ocp-bake export`.
pub fn run(args: &ExportArgs) -> Result<i32, CliError> {
    let inputs = [("LIB", args.library.as_path())];
    super::guard::input_files(&inputs)?;
    if let Some(out) = &args.out {
        refuse_same_file(&[("-o", out)], &inputs)?;
    }
    let shown_lib = shown(&args.library.display().to_string());
    let mut sink: Box<Sink>;
    if jformat::is_joint_library_file(&args.library) {
        let lib = jformat::read(&args.library).map_err(|e| CliError::input(e.to_string()))?;
        let picks = picks(
            &lib.entries.iter().map(|e| e.name.as_str()).collect::<Vec<_>>(),
            args,
            &shown_lib,
        )?;
        let columns = joint_columns(&lib);
        let lib_path = args.library.display().to_string();
        let format = args.format;
        sink = Box::new(move |w| {
            let rows = picks.iter().map(|&i| Ok(joint_row(&lib, i)));
            write_export(w, format, &lib_path, &columns, rows)
        });
    } else {
        let lib = LibraryFile::open(&args.library).map_err(|e| CliError::input(e.to_string()))?;
        let names: Vec<&str> = lib.outlines().map(|o| o.name.as_str()).collect();
        let picks = picks(&names, args, &shown_lib)?;
        let names = |suffix: &str| ["x", "y", "phi"].iter().map(|s| format!("{s}{suffix}")).collect();
        let columns = Columns {
            kind: "task-space",
            robot: lib.robot_name().to_string(),
            fingerprint: *lib.robot_fingerprint(),
            state: names(""),
            velocity: names("d"),
            acceleration: names("dd"),
            torque: (1..=3).map(|j| format!("tau{j}")).collect(),
            state_units: "m, m, rad (the tip's position and orientation in the plane)",
        };
        let lib_path = args.library.display().to_string();
        let format = args.format;
        sink = Box::new(move |w| {
            // one entry read (and checked) at a time
            let entries = picks.iter().map(|&i| {
                lib.entry(i)
                    .map(|e| (i, e))
                    .map_err(|e| std::io::Error::other(e.to_string()))
            });
            write_task_entries(w, format, &lib_path, &columns, entries)
        });
    }
    match &args.out {
        Some(out) => {
            write_atomic_with(out, |f| {
                let mut w = std::io::BufWriter::new(f);
                sink(&mut w)?;
                w.flush()
            })
            .map_err(|e| {
                if e.kind() == std::io::ErrorKind::Other {
                    CliError::input(format!("{e}; nothing was written"))
                } else {
                    CliError::input(format!(
                        "-o {}: cannot write the export ({e}); nothing was written; check the folder and its free space",
                        shown(&out.display().to_string())
                    ))
                }
            })?;
        }
        None => {
            let mut out = std::io::BufWriter::new(std::io::stdout().lock());
            sink(&mut out).and_then(|()| out.flush()).map_err(|e| {
                // a damaged entry surfaces as `Other`; anything else is stdout's
                if e.kind() == std::io::ErrorKind::Other {
                    CliError::input(e.to_string())
                } else {
                    CliError::internal(format!("cannot write the export to stdout ({e}), so it is lost"))
                }
            })?;
        }
    }
    Ok(EXIT_OK)
}

/// The indices to export: every entry, or the one `--entry` names.
fn picks(names: &[&str], args: &ExportArgs, shown_lib: &str) -> Result<Vec<usize>, CliError> {
    match &args.entry {
        None => Ok((0..names.len()).collect()),
        Some(e) => Ok(vec![entry_index(names, e, shown_lib)?]),
    }
}

fn joint_columns(lib: &JointLibrary) -> Columns {
    let names = |prefix: &str| lib.joint_names.iter().map(|j| format!("{prefix}_{j}")).collect();
    Columns {
        kind: "joint",
        robot: lib.robot_name.clone(),
        fingerprint: lib.robot_fingerprint,
        state: names("q"),
        velocity: names("qd"),
        acceleration: names("qdd"),
        torque: names("tau"),
        state_units: "rad (revolute), m (prismatic), per joint",
    }
}

fn joint_row(lib: &JointLibrary, i: usize) -> Row<'_> {
    let e = &lib.entries[i];
    let p = &e.problem;
    let nodes = e.trajectory.as_ref().map(|t| {
        // node-major flat arrays: one row of dof values per node
        let rows = |v: &[f64]| v.chunks(t.dof.max(1)).map(<[f64]>::to_vec).collect::<Vec<_>>();
        Nodes {
            t: t.t.clone(),
            state: rows(&t.q),
            velocity: rows(&t.qd),
            acceleration: rows(&t.qdd),
            torque: rows(&t.tau),
        }
    });
    Row {
        index: i,
        name: &e.name,
        status: &e.status,
        objective: e.solve.objective,
        problem: json!({
            "start": { "q": p.start.q, "qd": p.start.qd },
            "end": { "q": p.end.q, "qd": p.end.qd },
            "tf": p.tf, "cost": p.cost.name(), "intervals": p.intervals,
        }),
        nodes,
    }
}

fn task_row(i: usize, e: &library::Entry) -> Row<'_> {
    let p = &e.problem;
    let nodes = e.trajectory.as_ref().map(|t| {
        let rows = |v: &[[f64; 3]]| v.iter().map(|r| r.to_vec()).collect::<Vec<_>>();
        Nodes {
            t: t.t.clone(),
            state: rows(&t.x),
            velocity: rows(&t.xd),
            acceleration: rows(&t.xdd),
            torque: rows(&t.tau),
        }
    });
    Row {
        index: i,
        name: &e.name,
        status: &e.status,
        objective: e.solve.objective,
        problem: json!({
            "start": p.start, "end": p.end, "tf": p.tf, "cost": p.cost.name(),
            "intervals": p.intervals, "time_weight": p.time_weight,
        }),
        nodes,
    }
}

/// The planar3 entries, read one at a time.
fn write_task_entries(
    w: &mut dyn Write,
    format: ExportFormat,
    lib_path: &str,
    columns: &Columns,
    entries: impl Iterator<Item = std::io::Result<(usize, library::Entry)>>,
) -> std::io::Result<()> {
    let mut head = Head::start(w, format, lib_path, columns)?;
    for item in entries {
        let (i, e) = item?;
        head.entry(w, &task_row(i, &e))?;
    }
    head.finish(w)
}

fn write_export<'a>(
    w: &mut dyn Write,
    format: ExportFormat,
    lib_path: &str,
    columns: &Columns,
    rows: impl Iterator<Item = std::io::Result<Row<'a>>>,
) -> std::io::Result<()> {
    let mut head = Head::start(w, format, lib_path, columns)?;
    for row in rows {
        head.entry(w, &row?)?;
    }
    head.finish(w)
}

/// The streaming writer: the document's head, each entry, its end.
struct Head {
    format: ExportFormat,
    first: bool,
}

impl Head {
    fn start(w: &mut dyn Write, format: ExportFormat, lib_path: &str, c: &Columns) -> std::io::Result<Self> {
        match format {
            ExportFormat::Json => {
                writeln!(w, "{{")?;
                writeln!(w, "  \"schema_version\": {EXPORT_SCHEMA_VERSION},")?;
                writeln!(w, "  \"kind\": {},", json!(c.kind))?;
                writeln!(w, "  \"library\": {},", json!(lib_path))?;
                writeln!(w, "  \"robot\": {},", json!(c.robot))?;
                writeln!(w, "  \"robot_fingerprint\": {},", json!(hex(&c.fingerprint)))?;
                writeln!(w, "  \"columns\": {},", c.json())?;
                write!(w, "  \"entries\": [")?;
            }
            ExportFormat::Csv => {
                // the metadata a reader needs, as comment lines (names escaped: one line each)
                writeln!(
                    w,
                    "# ocp-bake export, schema_version {EXPORT_SCHEMA_VERSION}, kind {}",
                    c.kind
                )?;
                writeln!(w, "# library {}", shown(lib_path))?;
                writeln!(
                    w,
                    "# robot {} (fingerprint {})",
                    shown(&c.robot),
                    hex(&c.fingerprint)
                )?;
                writeln!(
                    w,
                    "# units: t s; state {}; velocity and acceleration their rates; torque N m (revolute), N (prismatic)",
                    c.state_units
                )?;
                writeln!(
                    w,
                    "# one row per node; entries without a trajectory (failed) have no rows"
                )?;
                let mut header = vec!["entry".to_string(), "index".into(), "node".into(), "t".into()];
                for names in [&c.state, &c.velocity, &c.acceleration, &c.torque] {
                    header.extend(names.iter().cloned());
                }
                writeln!(
                    w,
                    "{}",
                    header.iter().map(|h| csv_field(h)).collect::<Vec<_>>().join(",")
                )?;
            }
        }
        Ok(Head { format, first: true })
    }

    fn entry(&mut self, w: &mut dyn Write, r: &Row<'_>) -> std::io::Result<()> {
        match self.format {
            ExportFormat::Json => {
                let (status, reason) = match r.status {
                    EntryStatus::Solved => ("solved", None),
                    EntryStatus::Failed { reason } => ("failed", Some(reason.as_str())),
                };
                let nodes = r.nodes.as_ref().map(|n| {
                    json!({
                        "t": n.t, "state": n.state, "velocity": n.velocity,
                        "acceleration": n.acceleration, "torque": n.torque,
                    })
                });
                let doc = json!({
                    "index": r.index, "name": r.name, "status": status, "reason": reason,
                    "objective": r.objective, "problem": r.problem, "nodes": nodes,
                });
                write!(w, "{}\n    {}", if self.first { "" } else { "," }, doc)?;
            }
            ExportFormat::Csv => {
                if let Some(n) = &r.nodes {
                    let name = csv_field(r.name);
                    for k in 0..n.t.len() {
                        write!(w, "{name},{},{k},{}", r.index, num(n.t[k]))?;
                        for v in [&n.state[k], &n.velocity[k], &n.acceleration[k], &n.torque[k]] {
                            for &x in v {
                                write!(w, ",{}", num(x))?;
                            }
                        }
                        writeln!(w)?;
                    }
                }
            }
        }
        self.first = false;
        Ok(())
    }

    fn finish(self, w: &mut dyn Write) -> std::io::Result<()> {
        if self.format == ExportFormat::Json {
            writeln!(w, "\n  ]\n}}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::common::csv_field;

    #[test]
    fn csv_fields_are_quoted_only_when_needed() {
        assert_eq!(csv_field("reach/tf=0.8"), "reach/tf=0.8");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"hi\"\n"), "\"say \"\"hi\"\"\n\"");
    }
}
