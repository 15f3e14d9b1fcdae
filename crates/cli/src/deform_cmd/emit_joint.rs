//! `--emit` on a joint-space library (issues 12 and 14): the deformed motion sampled at
//! `--rate` for a controller, with the conditions of its guarantee in the file itself. Three
//! formats by extension:
//!
//! - `.csv`: `#` comment lines with the metadata, then `t` and per joint `q_<name>`,
//!   `qd_<name>`, `qdd_<name>`, `tau_<name>`;
//! - `.json`: `{"metadata": {...}, "joint_names": [...], "samples": [{"t", "q", "qd", "qdd",
//!   "tau"}, ...]}`;
//! - `.yaml`: the shape of ROS's `trajectory_msgs/JointTrajectory` (`joint_names`, `points` with
//!   `positions`, `velocities`, `accelerations`, `effort`, `time_from_start: {sec, nanosec}`),
//!   the metadata as `#` comments and a `metadata` mapping beside it, so that a ROS user loads
//!   it without code. Names are written as JSON strings, which YAML reads as double-quoted
//!   scalars, so no name can break the document.
//!
//! The metadata: schema version, robot and its fingerprint, the library file and the BLAKE3 of
//! its bytes, the entry, the joint names, the tracking gains, d_bar, K, the refinement budget,
//! the motion time, the verdict (an object with its `kind`) and its line, the per-joint torque margins, and that the motion ends
//! at the goal's velocity (a controller must not assume rest). `tau` is the feed-forward torque,
//! the chain's inverse dynamics of (q, qdot, qddot) with friction. Rows stream into a
//! temporary file renamed onto the path (constant memory); the row count is capped before any
//! work by [`super::emit::SampleTimes`].

use super::emit::SampleTimes;
use crate::common::{CliError, csv_field, hex, num, shown, write_atomic_with};
use deform::{JointDeformed, JointReport};
use robot::Chain;
use serde_json::json;
use std::io::Write;
use std::path::Path;

/// The layout's version; bumped when a field changes meaning or goes away.
pub const EMIT_SCHEMA_VERSION: u32 = 2;

/// The three formats, by the file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Comment lines, a header, a row per sample.
    Csv,
    /// One JSON document.
    Json,
    /// ROS `trajectory_msgs/JointTrajectory` as YAML.
    Yaml,
}

impl Format {
    /// The format of `path`, or the one-line error naming the extensions.
    pub fn of(path: &Path) -> Result<Self, CliError> {
        match path.extension().and_then(|e| e.to_str()) {
            Some("csv") => Ok(Format::Csv),
            Some("json") => Ok(Format::Json),
            Some("yaml" | "yml") => Ok(Format::Yaml),
            _ => Err(CliError::input(format!(
                "--emit {}: give a file name ending in .csv, .json or .yaml (ROS trajectory_msgs/JointTrajectory)",
                shown(&path.display().to_string())
            ))),
        }
    }
}

/// What the file says of the guarantee it comes with.
pub struct Meta<'a> {
    /// The chain.
    pub chain: &'a Chain,
    /// The library file (shown) and the BLAKE3 of its bytes.
    pub library: String,
    /// BLAKE3 of the library file's bytes, hex.
    pub library_hash: String,
    /// The entry deformed.
    pub entry: &'a str,
    /// The check's report.
    pub report: &'a JointReport,
    /// Written although the motion is not proven feasible (--force).
    pub forced: bool,
}

impl Meta<'_> {
    fn json(&self, rate: f64, rows: usize) -> serde_json::Value {
        let r = self.report;
        let margins: Vec<serde_json::Value> = (0..r.joint_names.len())
            .map(|j| {
                json!(
                    r.binding_per_joint
                        .get(j)
                        .copied()
                        .flatten()
                        .map(|b| b.relative_margin)
                )
            })
            .collect();
        json!({
            "schema_version": EMIT_SCHEMA_VERSION,
            "robot": self.chain.model.name,
            "robot_fingerprint": hex(&self.chain.fingerprint()),
            "library": self.library,
            "library_blake3": self.library_hash,
            "entry": self.entry,
            "joint_names": r.joint_names,
            "gains": {"kp": self.chain.gains.kp, "kv": self.chain.gains.kv},
            "d_bar": r.d_bar,
            "segments": r.segments,
            "motion_time": r.motion_time,
            "rate_hz": rate,
            "rows": rows,
            "feasible": r.feasible,
            "forced": self.forced,
            "verdict": r.verdict,
            "verdict_line": query::joint::verdict_line(r),
            "torque_margin_per_joint": margins,
            "units": {"t": "s", "q": "rad (revolute), m (prismatic)", "qd": "per s", "qdd": "per s^2",
                      "tau": "N m (revolute), N (prismatic)"},
            "notes": notes(),
        })
    }
}

/// The notes every emitted file carries (both modes): what the motion and its torque are, and
/// what the guarantee holds for.
pub fn notes() -> serde_json::Value {
    json!([
        "the motion ends at the goal's velocity, which need not be rest",
        "tau is the feed-forward torque: the robot's inverse dynamics of (q, qd, qdd), friction included",
        "the guarantee holds for these gains, d_bar and grid only; with --force it does not hold at all",
    ])
}

/// A CSV's metadata: one `# key: value` comment line per field of `doc` (value as JSON).
pub fn csv_comments(w: &mut dyn Write, doc: &serde_json::Value) -> std::io::Result<()> {
    for (k, v) in doc.as_object().expect("an object") {
        writeln!(w, "# {k}: {v}")?;
    }
    Ok(())
}

/// The head of a ROS `trajectory_msgs/JointTrajectory` YAML: the notes as comments, the
/// metadata as a mapping, the header, the joint names and the `points:` key.
pub fn yaml_head(w: &mut dyn Write, doc: &serde_json::Value, names: &[String]) -> std::io::Result<()> {
    writeln!(
        w,
        "# deform --emit: ROS trajectory_msgs/JointTrajectory (schema_version {EMIT_SCHEMA_VERSION})"
    )?;
    for note in doc["notes"].as_array().into_iter().flatten() {
        writeln!(w, "# {}", note.as_str().unwrap_or_default())?;
    }
    writeln!(w, "metadata: {doc}")?;
    writeln!(w, "header:\n  frame_id: \"\"")?;
    writeln!(w, "joint_names: {}", json!(names))?;
    writeln!(w, "points:")
}

/// One point of the YAML: positions, velocities, accelerations, effort and `time_from_start`
/// as ROS splits it (whole seconds and nanoseconds).
pub fn yaml_point(
    w: &mut dyn Write,
    t: f64,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    tau: &[f64],
) -> std::io::Result<()> {
    let ns = (t * 1e9).round() as u64;
    writeln!(w, "  - positions: {}", list(q))?;
    writeln!(w, "    velocities: {}", list(qd))?;
    writeln!(w, "    accelerations: {}", list(qdd))?;
    writeln!(w, "    effort: {}", list(tau))?;
    writeln!(
        w,
        "    time_from_start: {{sec: {}, nanosec: {}}}",
        ns / 1_000_000_000,
        ns % 1_000_000_000
    )
}

fn list(v: &[f64]) -> String {
    format!("[{}]", v.iter().map(|&x| num(x)).collect::<Vec<_>>().join(", "))
}

/// Samples the deformed motion and writes the file; returns the number of rows.
pub fn write(
    path: &Path,
    format: Format,
    rate: f64,
    deformed: &JointDeformed<'_>,
    meta: &Meta<'_>,
) -> Result<usize, CliError> {
    let r = meta.report;
    let times = SampleTimes::new(r.motion_time, rate)?;
    let chain = meta.chain;
    let n = chain.dof();
    let names = &r.joint_names;
    let doc = meta.json(rate, times.len());
    let mut data = robot::chain::Data::<f64>::new(&chain.model);
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut bad = None;
    let result = write_atomic_with(path, |f| {
        let mut w = std::io::BufWriter::new(f);
        match format {
            Format::Csv => {
                csv_comments(&mut w, &doc)?;
                let mut header = vec!["t".to_string()];
                for p in ["q", "qd", "qdd", "tau"] {
                    header.extend(names.iter().map(|j| format!("{p}_{j}")));
                }
                // names are the URDF's; a comma or quote in one is quoted (RFC 4180)
                let cells: Vec<String> = header.iter().map(|h| csv_field(h)).collect();
                writeln!(w, "{}", cells.join(","))?;
            }
            Format::Json => {
                writeln!(w, "{{\n  \"metadata\": {doc},")?;
                writeln!(w, "  \"joint_names\": {},", json!(names))?;
                write!(w, "  \"samples\": [")?;
            }
            Format::Yaml => yaml_head(&mut w, &doc, names)?,
        }
        for k in 0..times.len() {
            let t = times.at(k);
            deformed.sample(t, &mut q, &mut qd, &mut qdd);
            robot::chain::inverse_dynamics(&chain.model, &mut data, &q, &qd, &qdd);
            let tau = &data.tau;
            if let Some(v) = q
                .iter()
                .chain(&qd)
                .chain(&qdd)
                .chain(tau.iter())
                .find(|v| !v.is_finite())
            {
                bad = Some((t, *v));
                return Err(std::io::Error::other("a sample is not finite"));
            }
            match format {
                Format::Csv => {
                    write!(w, "{}", num(t))?;
                    for &x in q.iter().chain(&qd).chain(&qdd).chain(tau.iter()) {
                        write!(w, ",{}", num(x))?;
                    }
                    writeln!(w)?;
                }
                Format::Json => {
                    write!(
                        w,
                        "{}\n    {{\"t\": {}, \"q\": {}, \"qd\": {}, \"qdd\": {}, \"tau\": {}}}",
                        if k == 0 { "" } else { "," },
                        num(t),
                        list(&q),
                        list(&qd),
                        list(&qdd),
                        list(tau)
                    )?;
                }
                Format::Yaml => yaml_point(&mut w, t, &q, &qd, &qdd, tau)?,
            }
        }
        if format == Format::Json {
            writeln!(w, "\n  ]\n}}")?;
        }
        w.flush()
    });
    if let Some((t, v)) = bad {
        return Err(CliError::internal(format!(
            "--emit: the sample at t = {t} s is not finite ({v}); nothing was written"
        )));
    }
    result.map_err(|e| {
        CliError::input(format!(
            "--emit {}: cannot write the file ({e}); nothing was written; check the folder and its free space",
            shown(&path.display().to_string())
        ))
    })?;
    Ok(times.len())
}
