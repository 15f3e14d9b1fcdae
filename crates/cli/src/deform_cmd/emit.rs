//! `--emit`: the deformed motion as a joint trajectory a controller can play, sampled at a
//! fixed rate, with the feed-forward torque from inverse dynamics, and the conditions of its
//! guarantee in the file ([`meta`]): CSV with `#` comment lines before the header, JSON with
//! the fields before the samples, or ROS `trajectory_msgs/JointTrajectory` YAML, written by the
//! joint mode's pieces ([`super::emit_joint`]) so that both modes say the same.

use super::config::{EmitConfig, EmitFormat};
use super::emit_joint::{EMIT_SCHEMA_VERSION, csv_comments, notes, yaml_head, yaml_point};
use super::query::Query;
use crate::common::{CliError, hex, shown, write_atomic_with};
use deform::JointSampler;
use robot::Planar3;
use serde::Serialize;
use serde_json::json;
use std::io::Write;

/// One sample of the emitted trajectory.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// Joint angles q_d (rad).
    pub q: [f64; 3],
    /// Joint velocities qdot_d (rad/s).
    pub qdot: [f64; 3],
    /// Joint accelerations qddot_d (rad/s^2).
    pub qddot: [f64; 3],
    /// Feed-forward torque M(q) qddot + C qdot + G + F (N m).
    pub tau: [f64; 3],
}

/// What was written.
#[derive(Debug, Clone, Serialize)]
pub struct Emitted {
    /// The file.
    pub file: String,
    /// CSV or JSON.
    pub format: &'static str,
    /// Sample rate (Hz).
    pub rate: f64,
    /// Rows written.
    pub rows: usize,
    /// Written although the verdict is infeasible (--force).
    pub forced: bool,
}

pub use query::{MAX_EMIT_BYTES, MAX_ROW_BYTES, SampleTimes};

/// One sample of the trajectory at `t`; fails when it is not finite (inverse kinematics fails
/// on the way: the motion leaves the reachable set).
pub fn sample(arm: &Planar3, sampler: &JointSampler<'_>, t: f64) -> Result<Sample, CliError> {
    let (q, qdot, qddot) = sampler.sample(t);
    let tau = arm.inverse_dynamics(&q, &qdot, &qddot);
    let s = Sample {
        t,
        q,
        qdot,
        qddot,
        tau,
    };
    if q.iter()
        .chain(&qdot)
        .chain(&qddot)
        .chain(&tau)
        .all(|v| v.is_finite())
    {
        Ok(s)
    } else {
        Err(CliError {
            code: crate::common::EXIT_INFEASIBLE,
            message: format!(
                "--emit: the deformed motion leaves the reachable set at t = {t:.4} s (inverse kinematics \
                 fails), so there is no joint trajectory to write; change the goal"
            ),
        })
    }
}

/// planar3's joints, base first, as the CSV's columns and the YAML's `joint_names` name them.
pub const JOINT_NAMES: [&str; 3] = ["q1", "q2", "q3"];

/// The conditions of the guarantee an emitted file states (the same fields as the joint mode's,
/// [`super::emit_joint`]): schema version, robot and library fingerprints, entry, joint names,
/// the gains as checked (after a fallback that changed them, those, with `gains_changed`),
/// d_bar, K, the split settings, the verdict, the per-joint margins of the deciding bound,
/// and the notes (the motion ends at the goal's velocity).
pub fn meta(
    q: &Query<'_>,
    requested: &deform::Gains,
    rate: f64,
    forced: bool,
) -> Result<serde_json::Value, CliError> {
    let h = &q.header;
    let r = q.report();
    let lib = &h.library.file;
    let bytes = std::fs::read(lib).map_err(|e| {
        CliError::input(format!(
            "--library {}: cannot read it again to fingerprint it ({e})",
            shown(lib)
        ))
    })?;
    let arm = q.arm();
    let deciding = r.deciding();
    let margin: Vec<f64> = (0..3)
        .map(|j| (arm.tau_max[j] - deciding.max_bound[j]) / arm.tau_max[j])
        .collect();
    let gains = h.query.gains;
    Ok(json!({
        "schema_version": EMIT_SCHEMA_VERSION,
        "robot": h.robot.name,
        "robot_file": q.robot_source,
        "robot_fingerprint": hex(&arm.fingerprint()),
        "library": lib,
        "library_blake3": blake3::hash(&bytes).to_hex().to_string(),
        "entry": h.entry.name,
        "entry_index": h.entry.index,
        "selected_by": h.entry.selected_by,
        "joint_names": JOINT_NAMES,
        "start": h.query.start,
        "end": h.query.end,
        "gains": {"kp": gains.kp, "kv": gains.kv},
        "gains_changed": gains.kp != requested.kp || gains.kv != requested.kv,
        "gains_requested": {"kp": requested.kp, "kv": requested.kv},
        "d_bar": h.query.d_bar,
        "segments": h.query.segments,
        "split": {"depth": h.query.split_depth, "tolerance": h.query.split_tolerance},
        "refine_budget": h.query.refine_budget,
        "bound": query::kind_name(r.decided_by),
        "motion_time": h.query.motion_time,
        "rate_hz": rate,
        "feasible": r.feasible,
        "forced": forced,
        "verdict": r.verdict,
        "verdict_line": query::verdict_line(r, h),
        "tau_max": arm.tau_max,
        "torque_bound_per_joint": deciding.max_bound,
        "torque_margin_per_joint": margin,
        "units": {"t": "s", "q": "rad", "qdot": "rad/s", "qddot": "rad/s^2", "tau": "N m"},
        "tau_note": "feed-forward torque: inverse dynamics M(q) qddot + C(q, qdot) qdot + G(q) + F(qdot) on the desired motion",
        "notes": notes(),
    }))
}

/// Why a streamed write stopped: the sampler's refusal, or the file system's.
enum StreamError {
    Sample(CliError),
    Io(std::io::Error),
}

impl From<std::io::Error> for StreamError {
    fn from(e: std::io::Error) -> Self {
        StreamError::Io(e)
    }
}

/// Streams the rows to `out` in the requested format, one sample in memory at a time.
fn encode(
    out: &mut dyn std::io::Write,
    arm: &Planar3,
    sampler: &JointSampler<'_>,
    times: &SampleTimes,
    cfg: &EmitConfig,
    meta: &serde_json::Value,
) -> Result<(), StreamError> {
    let row = |k: usize| sample(arm, sampler, times.at(k)).map_err(StreamError::Sample);
    match cfg.format {
        EmitFormat::Yaml => {
            let names: Vec<String> = JOINT_NAMES.iter().map(|n| n.to_string()).collect();
            yaml_head(out, meta, &names)?;
            for k in 0..times.len() {
                let p = row(k)?;
                yaml_point(out, p.t, &p.q, &p.qdot, &p.qddot, &p.tau)?;
            }
        }
        EmitFormat::Csv => {
            csv_comments(out, meta)?;
            out.write_all(b"t,q1,q2,q3,qdot1,qdot2,qdot3,qddot1,qddot2,qddot3,tau1,tau2,tau3\n")?;
            for k in 0..times.len() {
                let p = row(k)?;
                write!(out, "{}", p.t)?;
                for v in p.q.iter().chain(&p.qdot).chain(&p.qddot).chain(&p.tau) {
                    // shortest round-trip form: a reader gets the exact double back
                    write!(out, ",{v:?}")?;
                }
                out.write_all(b"\n")?;
            }
        }
        EmitFormat::Json => {
            // the header fields first, then the samples one per line, so no document is built
            out.write_all(b"{\n")?;
            for (key, value) in meta.as_object().into_iter().flatten() {
                let v = serde_json::to_string(value).map_err(|e| StreamError::Io(e.into()))?;
                writeln!(out, "  {}: {v},", serde_json::Value::from(key.as_str()))?;
            }
            out.write_all(b"  \"samples\": [")?;
            for k in 0..times.len() {
                let p = row(k)?;
                let v = serde_json::to_string(&p).map_err(|e| StreamError::Io(e.into()))?;
                write!(out, "{}\n    {v}", if k == 0 { "" } else { "," })?;
            }
            out.write_all(b"\n  ]\n}\n")?;
        }
    }
    Ok(())
}

/// Samples and streams the trajectory to a temporary file in the output's folder, then
/// renames it over the output: a failure leaves no partial file and any previous one intact.
pub fn write(
    arm: &Planar3,
    sampler: &JointSampler<'_>,
    cfg: &EmitConfig,
    meta: &serde_json::Value,
    forced: bool,
) -> Result<Emitted, CliError> {
    let times = SampleTimes::new(sampler.duration(), cfg.rate)?;
    let mut failure = None;
    write_atomic_with(&cfg.path, |f| {
        let mut out = std::io::BufWriter::new(f);
        match encode(&mut out, arm, sampler, &times, cfg, meta) {
            Ok(()) => out.flush(),
            Err(StreamError::Io(e)) => Err(e),
            Err(StreamError::Sample(e)) => {
                failure = Some(e);
                Err(std::io::Error::other("sampling failed"))
            }
        }
    })
    .map_err(|e| {
        failure.take().unwrap_or_else(|| {
            CliError::input(format!(
                "--emit {}: cannot write the file ({e}); check the folder's permissions and free space",
                cfg.path.display()
            ))
        })
    })?;
    Ok(Emitted {
        file: cfg.path.display().to_string(),
        format: match cfg.format {
            EmitFormat::Csv => "csv",
            EmitFormat::Json => "json",
            EmitFormat::Yaml => "yaml",
        },
        rate: cfg.rate,
        rows: times.len(),
        forced,
    })
}
