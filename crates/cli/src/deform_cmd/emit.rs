//! `--emit`: the deformed motion as a joint trajectory a controller can play, sampled at a
//! fixed rate, with the feed-forward torque from inverse dynamics.

use super::config::{EmitConfig, EmitFormat, MAX_EMIT_ROWS};
use crate::common::{CliError, write_atomic};
use deform::JointSampler;
use robot::Planar3;
use serde::Serialize;
use std::fmt::Write;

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

/// Sample times: k / rate for k = 0.. while <= t_h, plus t_h itself when it is not (close to)
/// a multiple of 1 / rate.
pub fn sample_times(t_h: f64, rate: f64) -> Result<Vec<f64>, CliError> {
    let steps = t_h * rate;
    if !(steps <= MAX_EMIT_ROWS) {
        return Err(CliError::input(format!(
            "--rate {rate}: {steps:.0} rows for t_h = {t_h} s is more than {MAX_EMIT_ROWS:.0}; lower the rate"
        )));
    }
    // a multiple of 1/rate within rounding counts as the end, so 100 Hz over 1 s gives 101 rows
    let n = (steps + 1e-9 * steps.max(1.0)).floor() as usize;
    let mut t: Vec<f64> = (0..=n).map(|k| (k as f64 / rate).min(t_h)).collect();
    let last = t[t.len() - 1];
    if t_h - last > 1e-9 * t_h {
        t.push(t_h);
    } else {
        let i = t.len() - 1;
        t[i] = t_h;
    }
    Ok(t)
}

/// Samples the joint trajectory; fails when a sample is not finite (inverse kinematics fails
/// on the way: the motion leaves the reachable set).
pub fn sample(arm: &Planar3, sampler: &JointSampler<'_>, times: &[f64]) -> Result<Vec<Sample>, CliError> {
    times
        .iter()
        .map(|&t| {
            let (q, qdot, qddot) = sampler.sample(t);
            let tau = arm.inverse_dynamics(&q, &qdot, &qddot);
            let s = Sample { t, q, qdot, qddot, tau };
            if q.iter().chain(&qdot).chain(&qddot).chain(&tau).all(|v| v.is_finite()) {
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
        })
        .collect()
}

/// The file's bytes in the requested format.
fn encode(samples: &[Sample], cfg: &EmitConfig, meta: &serde_json::Value) -> Result<Vec<u8>, CliError> {
    match cfg.format {
        EmitFormat::Csv => {
            let mut s = String::from("t,q1,q2,q3,qdot1,qdot2,qdot3,qddot1,qddot2,qddot3,tau1,tau2,tau3\n");
            for p in samples {
                let _ = write!(s, "{}", p.t);
                for v in p.q.iter().chain(&p.qdot).chain(&p.qddot).chain(&p.tau) {
                    // shortest round-trip form: a reader gets the exact double back
                    let _ = write!(s, ",{v:?}");
                }
                s.push('\n');
            }
            Ok(s.into_bytes())
        }
        EmitFormat::Json => {
            let mut doc = meta.clone();
            doc["samples"] = serde_json::to_value(samples).map_err(|e| CliError::internal(e.to_string()))?;
            serde_json::to_vec_pretty(&doc).map_err(|e| CliError::internal(e.to_string()))
        }
    }
}

/// Samples and writes the trajectory (through a temporary file and a rename).
pub fn write(
    arm: &Planar3,
    sampler: &JointSampler<'_>,
    cfg: &EmitConfig,
    meta: &serde_json::Value,
    forced: bool,
) -> Result<Emitted, CliError> {
    let times = sample_times(sampler.duration(), cfg.rate)?;
    let samples = sample(arm, sampler, &times)?;
    let bytes = encode(&samples, cfg, meta)?;
    write_atomic(&cfg.path, &bytes).map_err(|e| {
        CliError::input(format!(
            "--emit {}: cannot write the file ({e}); check the folder's permissions and free space",
            cfg.path.display()
        ))
    })?;
    Ok(Emitted {
        file: cfg.path.display().to_string(),
        format: match cfg.format {
            EmitFormat::Csv => "csv",
            EmitFormat::Json => "json",
        },
        rate: cfg.rate,
        rows: samples.len(),
        forced,
    })
}
