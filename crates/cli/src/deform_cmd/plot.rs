//! `--plot`: the paper's Fig. 4/5 as SVG. Per joint over the motion time: the joint's sound
//! bound per grid interval as steps beside its limit, the optimal and the deformation grid as
//! dotted and dashed verticals, and with --simulate the simulated torques; beside it the
//! paper's scalar (34), orders of magnitude above the rest, on a log panel of its own with the
//! limit drawn there too; last the joint positions with the proven q2 range.

use super::query::Query;
use super::simulate::Simulation;
use crate::common::{CliError, fmt_num, write_atomic};
use plotters::prelude::*;
use std::path::Path;

/// Colours of the series (the default palette is compiled out).
const PAPER: RGBColor = RGBColor(200, 40, 40);
const SOUND: RGBColor = RGBColor(30, 90, 200);
const LIMIT: RGBColor = RGBColor(0, 0, 0);
const NODES: RGBColor = RGBColor(140, 140, 140);
const KNOTS: RGBColor = RGBColor(40, 150, 70);
const SIMULATED: RGBColor = RGBColor(240, 140, 0);
const NOMINAL: RGBColor = RGBColor(150, 60, 170);

/// Step points of a per-interval value: (t0, v), (t1, v) for each interval.
fn steps(q: &Query<'_>, value: impl Fn(&deform::IntervalReport) -> f64, floor: f64) -> Vec<(f64, f64)> {
    q.report()
        .intervals
        .iter()
        .flat_map(|ir| {
            let v = value(ir).max(floor);
            [(ir.t0, v), (ir.t1, v)]
        })
        .collect()
}

/// At most this many points per simulated curve: the record has one per RK4 step (2000 per
/// second), which only bloats the SVG.
const MAX_CURVE_POINTS: usize = 600;

/// A curve through (t_k, v_k) thinned to at most [`MAX_CURVE_POINTS`] by keeping, per bin of
/// consecutive samples, the one with the largest value: peaks (what a bound is compared with)
/// survive the thinning.
fn thinned(t: &[f64], v: impl Iterator<Item = f64>) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = t.iter().copied().zip(v).collect();
    let bin = pts.len().div_ceil(MAX_CURVE_POINTS).max(1);
    pts.chunks(bin)
        .map(|c| c.iter().copied().fold(c[0], |m, p| if p.1 > m.1 { p } else { m }))
        .collect()
}

/// Draws the figure and writes it to `path` (through a temporary file and a rename).
pub fn draw(path: &Path, q: &Query<'_>, sim: Option<&Simulation>) -> Result<(), CliError> {
    let mut svg = String::new();
    draw_into(&mut svg, q, sim)
        .map_err(|e| CliError::internal(format!("--plot {}: drawing failed: {e}", path.display())))?;
    write_atomic(path, dash_grids(&svg).as_bytes()).map_err(|e| {
        CliError::input(format!(
            "--plot {}: cannot write the file ({e}); check the folder's permissions and free space",
            path.display()
        ))
    })
}

/// One legend line: its label and colour.
struct LegendItem {
    label: String,
    color: RGBColor,
}

/// SVG's stroke pattern for a grid colour: plotters draws a dashed series as one element
/// per dash (thousands for 3 x 58 verticals), so the grids are drawn solid in colours of
/// their own and dashed here, natively, in one attribute per line.
fn dash_grids(svg: &str) -> String {
    let attr = |c: RGBColor| format!("stroke=\"#{:02X}{:02X}{:02X}\"", c.0, c.1, c.2);
    svg.replace(&attr(NODES), &format!("{} stroke-dasharray=\"2 4\"", attr(NODES)))
        .replace(&attr(KNOTS), &format!("{} stroke-dasharray=\"7 4\"", attr(KNOTS)))
}

/// Samples of the joint positions in the position panel.
const POSITION_SAMPLES: usize = 400;

/// Width of the canvas, and of each row's three columns: the sound bound, the paper scalar
/// (34) on its own log panel, the legend.
const WIDTH: u32 = 1400;
const SOUND_W: u32 = 700;
const PAPER_W: u32 = 390;

/// Tick labels of a log axis: 1e3, 1e4, ... (plotters prints 10000000.0, which overlaps the
/// axis label).
fn log_tick(v: &f64) -> String {
    format!("{v:.0e}")
}

/// Tick labels of a linear axis, without a `-0.0`.
fn tick(v: &f64) -> String {
    let v = if v.abs() < 1e-12 { 0.0 } else { *v };
    format!("{v:.1}")
}

/// Draws a legend: one short line in the item's colour and its label per row.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    legend: &[LegendItem],
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let font = ("sans-serif", 13).into_font().color(&BLACK);
    for (k, item) in legend.iter().enumerate() {
        let y = 50 + 22 * k as i32;
        // the grids' colours are dashed by `dash_grids`, here as in the chart
        area.draw(&PathElement::new(
            vec![(8, y), (34, y)],
            item.color.stroke_width(2),
        ))?;
        area.draw(&Text::new(item.label.clone(), (42, y - 7), font.clone()))?;
    }
    Ok(())
}

/// Renders the figure as SVG text into `svg`: a two-line title; per joint a row with the
/// sound bound beside tau_max (linear axis, the margin visible), the paper scalar (34) on its
/// own log panel with tau_max for reference (so that a log curve never seems to cross a linear
/// limit), and the legend; last the joint positions of the deformed motion with the proven q2
/// range per interval and the workspace's edges q2 = 0 and pi.
fn draw_into(
    svg: &mut String,
    q: &Query<'_>,
    sim: Option<&Simulation>,
) -> Result<(), Box<dyn std::error::Error>> {
    let r = q.report();
    let h = &q.header;
    let t_h = h.query.motion_time;
    let finite = |v: f64| v.is_finite() && v > 0.0;
    // the paper scalar's own (log) range, with every joint's tau_max inside it
    let (mut p_lo, mut p_hi) = (f64::INFINITY, 0.0f64);
    for v in r.intervals.iter().map(|ir| ir.tau_paper).chain(h.robot.tau_max) {
        if finite(v) {
            p_lo = p_lo.min(v);
            p_hi = p_hi.max(v);
        }
    }
    if !(p_hi > 0.0) {
        (p_lo, p_hi) = (1.0, 10.0);
    }
    let p_lo = 10f64.powf((p_lo / 2.0).log10().floor());
    let p_hi = 10f64.powf((p_hi * 2.0).log10().ceil()).max(p_lo * 10.0);

    let root = SVGBackend::with_string(svg, (WIDTH, 1420)).into_drawing_area();
    root.fill(&WHITE)?;
    let verdict = if r.feasible { "FEASIBLE" } else { "INFEASIBLE" };
    let (top, rest) = root.split_vertically(70);
    let font = ("sans-serif", 19).into_font().color(&BLACK);
    top.draw(&Text::new(
        format!("deform: entry `{}`", crate::common::shown(&h.entry.name)),
        (20, 10),
        font.clone(),
    ))?;
    top.draw(&Text::new(
        format!(
            "t_h = {} s, d_bar = {} N m, K = {}: {verdict} ({})",
            fmt_num(t_h, 3),
            fmt_num(h.query.d_bar, 4),
            h.grid.segments,
            super::text::kind_name(r.decided_by)
        ),
        (20, 38),
        font,
    ))?;
    let rows = rest.split_evenly((4, 1));
    for (i, row) in rows.iter().take(3).enumerate() {
        let (area, others) = row.split_horizontally(SOUND_W);
        let (paper_area, legend_area) = others.split_horizontally(PAPER_W);
        let lim = h.robot.tau_max[i];
        // linear torque axis up to above the limit and every finite bound
        let mut top_v = lim;
        for ir in &r.intervals {
            if ir.tau_sound[i].is_finite() {
                top_v = top_v.max(ir.tau_sound[i]);
            }
        }
        if let Some(s) = sim {
            for w in &s.intervals {
                if w.simulated[i].is_finite() {
                    top_v = top_v.max(w.simulated[i]);
                }
            }
        }
        let y_hi = top_v * 1.15;
        let mut chart = ChartBuilder::on(&area)
            .caption(
                format!("joint {}: sound torque bound per grid interval", i + 1),
                ("sans-serif", 17),
            )
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_h, 0.0..y_hi)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(215, 215, 215))
            .x_desc("t (s)")
            .y_desc(format!("|tau_{}| (N m)", i + 1))
            .x_label_formatter(&|v| format!("{v:.1}"))
            .y_label_formatter(&tick)
            .draw()?;
        let mut legend = Vec::new();
        // the grids first, so that the bounds are drawn over them
        for &t in &h.grid.node_times {
            chart.draw_series(LineSeries::new(vec![(t, 0.0), (t, y_hi)], NODES.stroke_width(1)))?;
        }
        legend.push(LegendItem {
            label: format!("optimal nodes (N = {}), dotted", h.grid.optimal_intervals),
            color: NODES,
        });
        for &t in &h.grid.knot_times {
            chart.draw_series(LineSeries::new(vec![(t, 0.0), (t, y_hi)], KNOTS.stroke_width(1)))?;
        }
        legend.push(LegendItem {
            label: format!("deformation knots (K = {}), dashed", h.grid.segments),
            color: KNOTS,
        });
        chart.draw_series(LineSeries::new(
            steps(
                q,
                |ir| {
                    if ir.tau_sound[i].is_finite() {
                        ir.tau_sound[i]
                    } else {
                        y_hi
                    }
                },
                0.0,
            ),
            SOUND.stroke_width(2),
        ))?;
        legend.push(LegendItem {
            label: format!("sound bound tau_{},bound (left)", i + 1),
            color: SOUND,
        });
        chart.draw_series(LineSeries::new(
            vec![(0.0, lim), (t_h, lim)],
            LIMIT.stroke_width(2),
        ))?;
        legend.push(LegendItem {
            label: format!("tau_max,{} = {} N m (both panels)", i + 1, fmt_num(lim, 3)),
            color: LIMIT,
        });
        if let Some(s) = sim {
            chart.draw_series(LineSeries::new(
                thinned(&s.t, s.envelope.iter().map(|v| v[i])),
                SIMULATED.stroke_width(2),
            ))?;
            legend.push(LegendItem {
                label: format!("simulated max |tau_{}| ({} disturbances)", i + 1, s.models),
                color: SIMULATED,
            });
            if !s.nominal.is_empty() {
                chart.draw_series(LineSeries::new(
                    thinned(&s.t, s.nominal.iter().map(|v| v[i].abs())),
                    NOMINAL.stroke_width(1),
                ))?;
                legend.push(LegendItem {
                    label: format!("simulated |tau_{}|, no disturbance", i + 1),
                    color: NOMINAL,
                });
            }
        }
        // the paper's scalar on its own log panel, with the limit for reference
        let mut paper = ChartBuilder::on(&paper_area)
            .caption("paper scalar (34), log axis", ("sans-serif", 15))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(52)
            .build_cartesian_2d(0.0..t_h, (p_lo..p_hi).log_scale())?;
        paper
            .configure_mesh()
            .disable_x_mesh()
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(215, 215, 215))
            .x_desc("t (s)")
            .y_desc("N m")
            .x_label_formatter(&|v| format!("{v:.1}"))
            .y_label_formatter(&log_tick)
            .draw()?;
        paper.draw_series(LineSeries::new(
            steps(q, |ir| ir.tau_paper, p_lo),
            PAPER.stroke_width(2),
        ))?;
        paper.draw_series(LineSeries::new(
            vec![(0.0, lim), (t_h, lim)],
            LIMIT.stroke_width(2),
        ))?;
        legend.push(LegendItem {
            label: "paper scalar bound (34) (right panel)".into(),
            color: PAPER,
        });
        draw_legend(&legend_area, &legend)?;
    }
    // joint positions of the deformed motion, and what the check proved of q2
    let (area, legend_area) = rows[3].split_horizontally(SOUND_W + PAPER_W);
    let sampler = deform::JointSampler::new(q.arm(), &q.answer.deformed);
    let ts: Vec<f64> = (0..=POSITION_SAMPLES)
        .map(|k| t_h * k as f64 / POSITION_SAMPLES as f64)
        .collect();
    let qs: Vec<[f64; 3]> = ts.iter().map(|&t| sampler.sample(t).0).collect();
    let (mut lo, mut hi) = (0.0f64, std::f64::consts::PI);
    for v in qs.iter().flatten() {
        lo = lo.min(*v);
        hi = hi.max(*v);
    }
    let pad = 0.08 * (hi - lo);
    let mut chart = ChartBuilder::on(&area)
        .caption(
            "joint positions of the deformed motion; q2 as proven per interval",
            ("sans-serif", 17),
        )
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_h, (lo - pad)..(hi + pad))?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .x_desc("t (s)")
        .y_desc("q (rad)")
        .x_label_formatter(&|v| format!("{v:.1}"))
        .y_label_formatter(&tick)
        .draw()?;
    let mut legend = Vec::new();
    // the proven q2 box per interval, as a band
    let band = RGBColor(150, 200, 230);
    for ir in &r.intervals {
        let [a, b] = ir.q2_range;
        if a.is_finite() && b.is_finite() {
            chart.draw_series(std::iter::once(Rectangle::new(
                [(ir.t0, a), (ir.t1, b)],
                band.filled(),
            )))?;
        }
    }
    legend.push(LegendItem {
        label: "q2 range proven per interval (band)".into(),
        color: band,
    });
    // colours of their own: the grids' are dashed by `dash_grids`, the bounds' mean bounds
    for (k, c) in [
        RGBColor(150, 80, 0),
        RGBColor(0, 120, 160),
        RGBColor(120, 40, 160),
    ]
    .into_iter()
    .enumerate()
    {
        chart.draw_series(LineSeries::new(
            ts.iter().zip(&qs).map(|(&t, v)| (t, v[k])),
            c.stroke_width(2),
        ))?;
        legend.push(LegendItem {
            label: format!("q{}(t), desired", k + 1),
            color: c,
        });
    }
    for edge in [0.0, std::f64::consts::PI] {
        chart.draw_series(LineSeries::new(
            vec![(0.0, edge), (t_h, edge)],
            LIMIT.stroke_width(2),
        ))?;
    }
    legend.push(LegendItem {
        label: "q2 = 0 and pi: the workspace's edges (elbow)".into(),
        color: LIMIT,
    });
    draw_legend(&legend_area, &legend)?;
    root.present()?;
    Ok(())
}
