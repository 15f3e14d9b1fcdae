//! `deform --plot` on a joint-space library (issue 12): the paper's Fig. 4/5 for a serial
//! chain. One row per joint over the motion time, three panels: the sound torque enclosure
//! [torque_lo, torque_hi] per grid interval as steps between +-tau_max (with --simulate the
//! simulated extremes per interval), the proven box of the joint's position between its limits,
//! and the bound on |qdot| below v_max. Every limit is the robot file's.

use crate::common::{CliError, fmt_num, shown, write_atomic};
use crate::plot_panel::panel;
use campaign::joint::JointComparison;
use deform::JointReport;
use plotters::prelude::*;
use std::path::Path;

const SOUND: RGBColor = RGBColor(30, 90, 200);
const SIMULATED: RGBColor = RGBColor(240, 140, 0);

const PANEL_W: u32 = 480;
const ROW_H: u32 = 210;

/// Step points (t0, v), (t1, v) of a per-interval value.
fn steps(r: &JointReport, v: impl Fn(usize) -> f64) -> Vec<(f64, f64)> {
    r.intervals
        .iter()
        .enumerate()
        .flat_map(|(k, iv)| [(iv.t0, v(k)), (iv.t1, v(k))])
        .collect()
}

/// Draws the figure and writes it to `path` (a temporary file renamed).
pub fn draw(
    path: &Path,
    title: &str,
    r: &JointReport,
    limits: &[(f64, f64, f64)],
    sim: Option<&JointComparison>,
) -> Result<(), CliError> {
    let mut svg = String::new();
    draw_into(&mut svg, title, r, limits, sim)
        .map_err(|e| CliError::internal(format!("--plot {}: drawing failed: {e}", path.display())))?;
    write_atomic(path, svg.as_bytes()).map_err(|e| {
        CliError::input(format!(
            "--plot {}: cannot write the file ({e}); check the folder's permissions and free space",
            shown(&path.display().to_string())
        ))
    })
}

fn draw_into(
    svg: &mut String,
    title: &str,
    r: &JointReport,
    limits: &[(f64, f64, f64)],
    sim: Option<&JointComparison>,
) -> Result<(), Box<dyn std::error::Error>> {
    let n = r.joint_names.len();
    let root = SVGBackend::with_string(svg, (3 * PANEL_W + 20, 90 + ROW_H * n as u32)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, rest) = root.split_vertically(90);
    let font = ("sans-serif", 17).into_font().color(&BLACK);
    for (k, line) in title.lines().enumerate() {
        top.draw(&Text::new(
            line.to_string(),
            (20, 8 + 26 * k as i32),
            font.clone(),
        ))?;
    }
    top.draw(&Text::new(
        format!(
            "blue: the sound enclosure per grid interval{}; black: the robot file's limits",
            if sim.is_some() {
                "; orange: the simulated extremes per interval over every disturbance model"
            } else {
                ""
            }
        ),
        (20, 66),
        ("sans-serif", 13).into_font().color(&BLACK),
    ))?;
    let t_h = r.motion_time.max(f64::MIN_POSITIVE);
    for (j, row) in rest.split_evenly((n, 1)).iter().enumerate() {
        let name = shown(&r.joint_names[j]);
        let (q_min, q_max, v_max) = limits[j];
        let cells = row.split_evenly((1, 3));
        let mut torque = vec![
            (steps(r, |k| r.intervals[k].torque_lo[j]), SOUND),
            (steps(r, |k| r.intervals[k].torque_hi[j]), SOUND),
        ];
        if let Some(c) = sim {
            torque.push((steps(r, |k| c.lo[k][j]), SIMULATED));
            torque.push((steps(r, |k| c.hi[k][j]), SIMULATED));
        }
        let peak = r
            .intervals
            .iter()
            .map(|iv| iv.torque_lo[j].abs().max(iv.torque_hi[j].abs()))
            .fold(0.0f64, f64::max);
        let tau_max = r.tau_max[j];
        panel(
            &cells[0],
            format!(
                "{name}: torque bound, peak {} N m = {:.1} % of tau_max",
                fmt_num(peak, 3),
                100.0 * peak / tau_max
            ),
            "tau (N m)",
            t_h,
            &torque,
            None,
            &[-tau_max, tau_max],
        )?;
        panel(
            &cells[1],
            format!(
                "{name}: position box, limits [{}, {}] rad",
                fmt_num(q_min, 3),
                fmt_num(q_max, 3)
            ),
            "q (rad)",
            t_h,
            &[
                (steps(r, |k| r.intervals[k].q_lo[j]), SOUND),
                (steps(r, |k| r.intervals[k].q_hi[j]), SOUND),
            ],
            None,
            &[q_min, q_max],
        )?;
        let qd_peak = r.intervals.iter().map(|iv| iv.qd_abs[j]).fold(0.0f64, f64::max);
        panel(
            &cells[2],
            format!(
                "{name}: |qdot| bound, peak {} rad/s = {:.1} % of v_max",
                fmt_num(qd_peak, 3),
                100.0 * qd_peak / v_max
            ),
            "|qdot| (rad/s)",
            t_h,
            &[(steps(r, |k| r.intervals[k].qd_abs[j]), SOUND)],
            None,
            &[v_max],
        )?;
    }
    root.present()?;
    Ok(())
}
