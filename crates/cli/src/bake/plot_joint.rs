//! `ocp-bake plot` on a joint-space library (issue 12): one row per joint with its position
//! between the joint limits, its velocity between +-v_max and its torque between +-tau_max,
//! each limit from the robot file, each panel's caption giving the peak's share of its limit.
//! Positions and velocities are drawn as the cubic Hermite through the nodes (the collocation's
//! own interpolation of q from (q, qdot) and of qdot from (qdot, qddot)), torques as the node
//! values joined by lines, with a dot per node.

use super::plot::PlotArgs;
use crate::common::{CliError, EXIT_OK, entry_index, fmt_num, print_out, shown, write_atomic};
use crate::plot_panel::panel;
use library::EntryStatus;
use plotters::prelude::*;

const CURVE: RGBColor = RGBColor(30, 90, 200);
const NODE: RGBColor = RGBColor(200, 40, 40);

/// Points per interval of the dense Hermite curves.
const PER_INTERVAL: usize = 8;

/// Width of a row's three panels.
const PANEL_W: u32 = 480;
/// Height of a joint's row.
const ROW_H: u32 = 210;

/// Runs `ocp-bake plot` on a joint-space library (the caller checked the magic bytes).
pub fn run(args: &PlotArgs) -> Result<i32, CliError> {
    let (lib, chain, _) = library::robot_file::open_joint(&args.library, args.robot.as_deref())
        .map_err(|e| CliError::input(e.to_string().replace('\n', " ")))?;
    let path = shown(&args.library.display().to_string());
    let names: Vec<&str> = lib.entries.iter().map(|e| e.name.as_str()).collect();
    let i = entry_index(&names, &args.entry, &path)?;
    let e = &lib.entries[i];
    let (EntryStatus::Solved, Some(t)) = (&e.status, &e.trajectory) else {
        let why = match &e.status {
            EntryStatus::Failed { reason } => format!("it failed to solve ({})", shown(reason)),
            EntryStatus::Solved => "it holds no trajectory".into(),
        };
        return Err(CliError::input(format!(
            "--entry {i}: entry `{}` cannot be drawn: {why}; pick a solved entry from `ocp-bake info {path}`",
            shown(&e.name)
        )));
    };
    let n = chain.dof();
    let p = &e.problem;
    let title = format!(
        "ocp-bake: entry {i} `{}` of {}: tf = {} s, N = {}, {}, objective {}",
        shown(&e.name),
        shown(&chain.model.name),
        fmt_num(p.tf, 3),
        p.intervals,
        p.cost.name(),
        fmt_num(e.solve.objective, 6)
    );
    let mut svg = String::new();
    draw(&mut svg, &title, &chain, t, n)
        .map_err(|err| CliError::internal(format!("plot {}: drawing failed: {err}", args.out.display())))?;
    write_atomic(&args.out, svg.as_bytes()).map_err(|err| {
        CliError::input(format!(
            "-o {}: cannot write the file ({err}); check the folder's permissions and free space",
            args.out.display()
        ))
    })?;
    print_out(
        &format!(
            "plot of entry {i} `{}` written to {}\n",
            shown(&e.name),
            args.out.display()
        ),
        "the report (the plot was written)",
    )?;
    Ok(EXIT_OK)
}

/// The cubic Hermite through (t_k, y_k) with slopes m_k, sampled [`PER_INTERVAL`] times per
/// interval (both ends included).
fn hermite(t: &[f64], y: &[f64], m: &[f64]) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(t.len() * PER_INTERVAL);
    for k in 0..t.len().saturating_sub(1) {
        let h = t[k + 1] - t[k];
        for s in 0..PER_INTERVAL {
            let u = s as f64 / PER_INTERVAL as f64;
            let (h00, h10) = (2.0 * u.powi(3) - 3.0 * u * u + 1.0, u.powi(3) - 2.0 * u * u + u);
            let (h01, h11) = (-2.0 * u.powi(3) + 3.0 * u * u, u.powi(3) - u * u);
            out.push((
                t[k] + u * h,
                h00 * y[k] + h10 * h * m[k] + h01 * y[k + 1] + h11 * h * m[k + 1],
            ));
        }
    }
    if let (Some(&tl), Some(&yl)) = (t.last(), y.last()) {
        out.push((tl, yl));
    }
    out
}

/// Peak |v| over the curve as a share of `limit` (for the caption), or its value alone.
fn peak_caption(what: &str, curve: &[(f64, f64)], limit: f64, unit: &str) -> String {
    let peak = curve.iter().fold(0.0f64, |m, p| m.max(p.1.abs()));
    if limit.is_finite() && limit > 0.0 {
        format!(
            "{what}: peak {} {unit} = {:.1} % of its limit",
            fmt_num(peak, 3),
            100.0 * peak / limit
        )
    } else {
        format!("{what}: peak {} {unit}", fmt_num(peak, 3))
    }
}

fn draw(
    svg: &mut String,
    title: &str,
    chain: &robot::Chain,
    t: &collocation::JointTrajectory,
    n: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::with_string(svg, (3 * PANEL_W + 20, 60 + ROW_H * n as u32)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, rest) = root.split_vertically(60);
    top.draw(&Text::new(
        title.to_string(),
        (20, 10),
        ("sans-serif", 18).into_font().color(&BLACK),
    ))?;
    top.draw(&Text::new(
        "position and velocity: cubic Hermite through the nodes; torque: node values (dots), joined by lines; black: the robot file's limits",
        (20, 36),
        ("sans-serif", 13).into_font().color(&BLACK),
    ))?;
    let tf = t.t.last().copied().unwrap_or(1.0).max(f64::MIN_POSITIVE);
    let column = |v: &[f64], j: usize| -> Vec<f64> { v.chunks(n).map(|r| r[j]).collect() };
    for (j, row) in rest.split_evenly((n, 1)).iter().enumerate() {
        let joint = &chain.model.joints[j];
        let name = shown(&joint.name);
        let (q, qd, qdd, tau) = (
            column(&t.q, j),
            column(&t.qd, j),
            column(&t.qdd, j),
            column(&t.tau, j),
        );
        let cells = row.split_evenly((1, 3));
        let q_curve = hermite(&t.t, &q, &qd);
        let span = if joint.q_min.is_finite() && joint.q_max.is_finite() {
            // the range the motion covers beside the limits (a share of |q| says nothing)
            // rounding-level values (a start at -3e-16 rad) read as 0
            let clean = |v: f64| if v.abs() < 1e-9 { 0.0 } else { v };
            format!(
                "{name}: q in [{}, {}], limits [{}, {}] rad",
                fmt_num(clean(q.iter().copied().fold(f64::INFINITY, f64::min)), 3),
                fmt_num(clean(q.iter().copied().fold(f64::NEG_INFINITY, f64::max)), 3),
                fmt_num(joint.q_min, 3),
                fmt_num(joint.q_max, 3)
            )
        } else {
            format!("{name}: q (no position limit)")
        };
        panel(
            &cells[0],
            span,
            "q (rad)",
            tf,
            &[(q_curve, CURVE)],
            None,
            &[joint.q_min, joint.q_max],
        )?;
        let qd_curve = hermite(&t.t, &qd, &qdd);
        panel(
            &cells[1],
            peak_caption(&format!("{name}: qdot"), &qd_curve, joint.v_max, "rad/s"),
            "qdot (rad/s)",
            tf,
            &[(qd_curve.clone(), CURVE)],
            None,
            &[-joint.v_max, joint.v_max],
        )?;
        let tau_pts: Vec<(f64, f64)> = t.t.iter().copied().zip(tau.iter().copied()).collect();
        panel(
            &cells[2],
            peak_caption(&format!("{name}: tau"), &tau_pts, joint.tau_max, "N m"),
            "tau (N m)",
            tf,
            &[(tau_pts.clone(), CURVE)],
            Some((&tau_pts, NODE)),
            &[-joint.tau_max, joint.tau_max],
        )?;
    }
    root.present()?;
    Ok(())
}
