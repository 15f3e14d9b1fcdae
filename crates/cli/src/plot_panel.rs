//! The plot panel both joint-space figures draw (`ocp-bake plot` and `deform --plot` on a
//! chain): step or curve series over [0, t_end] between limit lines, the axis fitted to the
//! finite values and limits, with optional node dots; the house style of the other figures.

use plotters::coord::Shift;
use plotters::prelude::*;

/// The limit lines' colour.
pub const LIMIT: RGBColor = RGBColor(0, 0, 0);

/// Tick labels without a `-0` (the rounding of a tiny negative), trailing zeros trimmed.
pub fn tick(v: &f64) -> String {
    let v = if v.abs() < 1e-9 { 0.0 } else { *v };
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// One panel: `series` (points and colour each), `dots` drawn as small circles, and a line at
/// every finite value of `limits` (a continuous joint has no position limit). A non-finite
/// value of a series (a bound not proven) is drawn at the panel's edge.
pub fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: String,
    y_desc: &str,
    t_end: f64,
    series: &[(Vec<(f64, f64)>, RGBColor)],
    dots: Option<(&[(f64, f64)], RGBColor)>,
    limits: &[f64],
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let values = series
        .iter()
        .flat_map(|(s, _)| s.iter().map(|p| p.1))
        .chain(limits.iter().copied())
        .filter(|v| v.is_finite());
    let (mut lo, mut hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
        (lo, hi) = (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0);
    }
    let pad = 0.08 * (hi - lo);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 14))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .x_desc("t (s)")
        .y_desc(y_desc)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .draw()?;
    for &l in limits.iter().filter(|l| l.is_finite()) {
        chart.draw_series(LineSeries::new(vec![(0.0, l), (t_end, l)], LIMIT.stroke_width(2)))?;
    }
    for (s, c) in series {
        let clipped = s.iter().map(|&(t, v)| (t, v.clamp(lo - pad, hi + pad)));
        chart.draw_series(LineSeries::new(clipped, c.stroke_width(2)))?;
    }
    if let Some((points, c)) = dots {
        chart.draw_series(points.iter().map(|&p| Circle::new(p, 2, c.filled())))?;
    }
    Ok(())
}
