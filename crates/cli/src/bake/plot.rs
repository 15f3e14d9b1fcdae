//! `ocp-bake plot LIB --entry I -o out.svg`: one library entry as SVG. On the left the path
//! of the tip in the plane with the arm drawn at several instants (light to dark over time);
//! below it the joint positions over time with the workspace's edges (q2 = 0, pi); on the right
//! one panel per joint with the torques: the optimiser's node torques u_j and the inverse
//! dynamics of the position Hermite through the nodes (the x_o that `deform` deforms,
//! docs/method.md §4), between +-tau_max, always on the scale (the margin is the point), the
//! peak's share of tau_max in the caption.

use crate::common::{
    CliError, EXIT_OK, entry_index, fmt_num, print_out, refuse_same_file, shown, write_atomic,
};
use clap::Args;
use library::{Entry, EntryStatus};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Flags of `ocp-bake plot`.
#[derive(Debug, Args)]
#[command(after_help = "\
Examples:
  ocp-bake plot trajectories/paper.lib --entry paper -o paper.svg
  ocp-bake plot trajectories/planar3.lib --entry 3 -o entry3.svg --snapshots 8")]
pub struct PlotArgs {
    /// Library file.
    #[arg(value_name = "LIB")]
    pub library: PathBuf,
    /// The entry to draw: its name, or its index in the order `ocp-bake info LIB` lists.
    #[arg(long, value_name = "NAME|INDEX")]
    pub entry: String,
    /// Output file (SVG); written through a temporary file and a rename.
    #[arg(short = 'o', long = "out", value_name = "FILE.svg")]
    pub out: PathBuf,
    /// Robot description file the library was baked for (a chain's overlay, e.g.
    /// robots/panda.toml, for a joint-space library) [default: the robot the library carries;
    /// for a library of an older format, configs/planar3.toml]. Given, it must be that robot.
    #[arg(long, value_name = "FILE")]
    pub robot: Option<PathBuf>,
    /// Instants at which the arm is drawn, spread evenly over [0, tf] (ends included).
    #[arg(long, default_value_t = 6, value_name = "N", value_parser = clap::value_parser!(u32).range(2..=50))]
    pub snapshots: u32,
}

/// Samples of the torque of the position Hermite per joint over the motion.
const TORQUE_SAMPLES: usize = 800;
/// Samples of the tip's path.
const PATH_SAMPLES: usize = 400;

const PATH: RGBColor = RGBColor(30, 90, 200);
const NODE_TORQUE: RGBColor = RGBColor(200, 40, 40);
const HERMITE_TORQUE: RGBColor = RGBColor(30, 90, 200);
const LIMIT: RGBColor = RGBColor(0, 0, 0);

/// What the figure shows, computed before any drawing so that a failure says what is wrong.
struct EntryFigure {
    title: String,
    /// The tip's path (x, y).
    path: Vec<(f64, f64)>,
    /// Arm points (base, elbow, wrist, tip) at the snapshot instants, with their times.
    arms: Vec<(f64, [[f64; 2]; 4])>,
    /// Node times and the optimiser's torques there.
    node_t: Vec<f64>,
    node_tau: Vec<[f64; 3]>,
    /// Dense times and the inverse dynamics torque of the position Hermite.
    dense_t: Vec<f64>,
    /// Joint positions at the dense times (the IK of the position Hermite).
    dense_q: Vec<[f64; 3]>,
    dense_tau: Vec<[f64; 3]>,
    tau_max: [f64; 3],
    tf: f64,
}

/// Runs `ocp-bake plot`.
pub fn run(args: &PlotArgs) -> Result<i32, CliError> {
    if args.out.extension().and_then(|e| e.to_str()) != Some("svg") {
        return Err(CliError::input(format!(
            "-o {}: plots are written as SVG; give a file name ending in .svg",
            args.out.display()
        )));
    }
    let mut inputs = vec![("LIB", args.library.as_path())];
    if let Some(r) = &args.robot {
        inputs.push(("--robot", r.as_path()));
    }
    super::guard::input_files(&inputs)?;
    refuse_same_file(&[("-o", &args.out)], &inputs)?;
    if library::format::joint::is_joint_library_file(&args.library) {
        return super::plot_joint::run(args);
    }
    let file = library::LibraryFile::open(&args.library).map_err(|e| CliError::input(e.to_string()))?;
    let (arm, _) = file
        .robot_of()
        .planar3(args.robot.as_deref(), Path::new(query::DEFAULT_ROBOT))
        .map_err(|e| CliError::input(e.to_string()))?;
    let lib = file.into_library().map_err(|e| CliError::input(e.to_string()))?;
    let path = args.library.display().to_string();
    let names: Vec<&str> = lib.entries.iter().map(|e| e.name.as_str()).collect();
    let i = entry_index(&names, &args.entry, &path)?;
    let fig = figure(&arm, &lib.entries[i], i, args.snapshots as usize, &path)?;
    let mut svg = String::new();
    draw_into(&mut svg, &fig)
        .map_err(|e| CliError::internal(format!("plot {}: drawing failed: {e}", args.out.display())))?;
    write(&args.out, &svg)?;
    print_out(
        &format!(
            "plot of entry {i} `{}` written to {}\n",
            shown(&lib.entries[i].name),
            args.out.display()
        ),
        "the report (the plot was written)",
    )?;
    Ok(EXIT_OK)
}

fn write(out: &Path, svg: &str) -> Result<(), CliError> {
    write_atomic(out, svg.as_bytes()).map_err(|e| {
        CliError::input(format!(
            "-o {}: cannot write the file ({e}); check the folder's permissions and free space",
            out.display()
        ))
    })
}

/// The figure's data for entry `i`.
fn figure(
    arm: &robot::Planar3,
    e: &Entry,
    i: usize,
    snapshots: usize,
    path: &str,
) -> Result<EntryFigure, CliError> {
    let (EntryStatus::Solved, Some(traj)) = (&e.status, &e.trajectory) else {
        let why = match &e.status {
            EntryStatus::Failed { reason } => format!("it failed to solve ({reason})"),
            EntryStatus::Solved => "it holds no trajectory".into(),
        };
        return Err(CliError::input(format!(
            "--entry {i}: entry `{}` cannot be drawn: {why}; pick a solved entry from `ocp-bake info {path}`",
            e.name
        )));
    };
    let stored = deform::StoredTrajectory::from_entry(e).map_err(|err| {
        CliError::input(format!(
            "{path}: entry `{}` is malformed: {err}; re-bake the library with ocp-bake",
            e.name
        ))
    })?;
    let tf = stored.tf();
    let at = |k: usize, n: usize| tf * k as f64 / n as f64;
    let unreachable = |t: f64, err: robot::IkError| {
        CliError::input(format!(
            "{path}: entry `{}` leaves the arm's reach at t = {} s ({err}); re-bake the library",
            e.name,
            fmt_num(t, 4)
        ))
    };
    let path_pts = (0..=PATH_SAMPLES)
        .map(|k| {
            let (x, _, _) = stored.sample(at(k, PATH_SAMPLES));
            (x[0], x[1])
        })
        .collect();
    let mut arms = Vec::with_capacity(snapshots);
    for k in 0..snapshots {
        let t = at(k, snapshots - 1);
        let (x, _, _) = stored.sample(t);
        let q = arm
            .inverse_kinematics_branch(&x)
            .map_err(|err| unreachable(t, err))?;
        arms.push((t, arm.link_points(&q)));
    }
    let mut dense_t = Vec::with_capacity(TORQUE_SAMPLES + 1);
    let mut dense_q = Vec::with_capacity(TORQUE_SAMPLES + 1);
    let mut dense_tau = Vec::with_capacity(TORQUE_SAMPLES + 1);
    for k in 0..=TORQUE_SAMPLES {
        let t = at(k, TORQUE_SAMPLES);
        let (x, xd, xdd) = stored.sample(t);
        let (_, tau) = arm
            .task_inverse_dynamics(&x, &xd, &xdd)
            .map_err(|err| unreachable(t, err))?;
        let q = arm
            .inverse_kinematics_branch(&x)
            .map_err(|err| unreachable(t, err))?;
        dense_t.push(t);
        dense_q.push(q);
        dense_tau.push(tau);
    }
    let p = &e.problem;
    let title = format!(
        "ocp-bake: entry {i} `{}`: tf = {} s, N = {}, {}, objective {}",
        e.name,
        fmt_num(tf, 3),
        p.intervals,
        p.cost.name(),
        fmt_num(e.solve.objective, 6)
    );
    Ok(EntryFigure {
        title,
        path: path_pts,
        arms,
        node_t: traj.t.clone(),
        node_tau: traj.tau.clone(),
        dense_t,
        dense_q,
        dense_tau,
        tau_max: arm.tau_max,
        tf,
    })
}

/// The colour of the arm at time t: light grey at the start to near black at the end.
fn arm_colour(t: f64, tf: f64) -> RGBColor {
    let s = if tf > 0.0 { (t / tf).clamp(0.0, 1.0) } else { 1.0 };
    let v = (190.0 - 170.0 * s).round() as u8;
    RGBColor(v, v, v)
}

/// Renders the figure as SVG text into `svg`.
fn draw_into(svg: &mut String, fig: &EntryFigure) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::with_string(svg, (1400, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, rest) = root.split_vertically(40);
    top.draw(&Text::new(
        fig.title.clone(),
        (20, 12),
        ("sans-serif", 20).into_font().color(&BLACK),
    ))?;
    let (left, right) = rest.split_horizontally(640);
    let (left, q_area) = left.split_vertically(600);

    // The plane, with equal scales on both axes so that the arm keeps its shape.
    let mut xs: Vec<f64> = fig.path.iter().map(|p| p.0).collect();
    let mut ys: Vec<f64> = fig.path.iter().map(|p| p.1).collect();
    for (_, pts) in &fig.arms {
        xs.extend(pts.iter().map(|p| p[0]));
        ys.extend(pts.iter().map(|p| p[1]));
    }
    let (x_lo, x_hi) = min_max(&xs);
    let (y_lo, y_hi) = min_max(&ys);
    let half = 0.5 * (x_hi - x_lo).max(y_hi - y_lo) * 1.1 + 0.02;
    let (cx, cy) = (0.5 * (x_lo + x_hi), 0.5 * (y_lo + y_hi));
    let mut plane = ChartBuilder::on(&left)
        .caption(
            "path of the tip and the arm at several instants",
            ("sans-serif", 17),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(cx - half..cx + half, cy - half..cy + half)?;
    plane
        .configure_mesh()
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .x_desc("x (m)")
        .y_desc("y (m), gravity along -y")
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .draw()?;
    for (t, pts) in &fig.arms {
        let c = arm_colour(*t, fig.tf);
        let line: Vec<(f64, f64)> = pts.iter().map(|p| (p[0], p[1])).collect();
        plane
            .draw_series(LineSeries::new(line.clone(), c.stroke_width(4)))?
            .label(format!("arm at t = {} s", fmt_num(*t, 3)))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(4)));
        plane.draw_series(line.iter().map(|&p| Circle::new(p, 4, c.filled())))?;
    }
    plane
        .draw_series(LineSeries::new(fig.path.clone(), PATH.stroke_width(2)))?
        .label("path of the tip (position Hermite)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], PATH.stroke_width(2)));
    if let (Some(a), Some(b)) = (fig.path.first(), fig.path.last()) {
        plane.draw_series([
            Circle::new(*a, 6, PATH.filled()),
            Circle::new(*b, 6, NODE_TORQUE.filled()),
        ])?;
    }
    plane
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(200, 200, 200))
        .label_font(("sans-serif", 12))
        .position(SeriesLabelPosition::LowerLeft)
        .draw()?;

    // The joint positions over time, with the workspace's edges q2 = 0 and pi (the elbow).
    let all_q: Vec<f64> = fig.dense_q.iter().flatten().copied().collect();
    let (q_lo, q_hi) = min_max(&all_q);
    let (q_lo, q_hi) = (q_lo.min(0.0), q_hi.max(std::f64::consts::PI));
    let pad = 0.08 * (q_hi - q_lo);
    // headroom above the curves for the legend
    let room = 0.5 * (q_hi - q_lo);
    let mut qc = ChartBuilder::on(&q_area)
        .caption("joint positions (IK of the path)", ("sans-serif", 16))
        .margin(15)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..fig.tf, q_lo - pad..q_hi + room)?;
    qc.configure_mesh()
        .disable_x_mesh()
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .x_desc("t (s)")
        .y_desc("q (rad)")
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .draw()?;
    for edge in [0.0, std::f64::consts::PI] {
        qc.draw_series(LineSeries::new(
            vec![(0.0, edge), (fig.tf, edge)],
            LIMIT.stroke_width(1),
        ))?;
    }
    for (k, c) in Q_COLOURS.into_iter().enumerate() {
        qc.draw_series(LineSeries::new(
            fig.dense_t.iter().zip(&fig.dense_q).map(|(&t, v)| (t, v[k])),
            c.stroke_width(2),
        ))?
        .label(format!("q{}", k + 1))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    qc.draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
        .label("q2 = 0, pi: workspace edges")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], LIMIT.stroke_width(1)));
    qc.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(200, 200, 200))
        .label_font(("sans-serif", 12))
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;

    // One torque panel per joint, its legend beside it (a legend inside would hide the curves).
    for (j, panel) in right.split_evenly((3, 1)).iter().enumerate() {
        let (area, legend_area) = panel.split_horizontally(470);
        let lim = fig.tau_max[j];
        let values: Vec<f64> = fig.dense_tau.iter().chain(&fig.node_tau).map(|v| v[j]).collect();
        let (lo, hi) = min_max(&values);
        // +-tau_max always on the scale: the margin to the limit is what the plot is for
        let (lo, hi) = (lo.min(-lim), hi.max(lim));
        let peak = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let pad = 0.08 * (hi - lo).max(1e-9);
        let mut chart = ChartBuilder::on(&area)
            .caption(
                format!(
                    "joint {}: torque, peak {} N m = {:.1} % of tau_max",
                    j + 1,
                    fmt_num(peak, 3),
                    100.0 * peak / lim
                ),
                ("sans-serif", 16),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..fig.tf, lo - pad..hi + pad)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(215, 215, 215))
            .x_desc("t (s)")
            .y_desc(format!("tau_{} (N m)", j + 1))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .draw()?;
        for s in [1.0, -1.0] {
            chart.draw_series(LineSeries::new(
                vec![(0.0, s * lim), (fig.tf, s * lim)],
                LIMIT.stroke_width(2),
            ))?;
        }
        chart.draw_series(LineSeries::new(
            fig.dense_t.iter().zip(&fig.dense_tau).map(|(&t, v)| (t, v[j])),
            HERMITE_TORQUE.stroke_width(2),
        ))?;
        chart.draw_series(
            fig.node_t
                .iter()
                .zip(&fig.node_tau)
                .map(|(&t, v)| Circle::new((t, v[j]), 3, NODE_TORQUE.filled())),
        )?;
        let font = ("sans-serif", 12).into_font().color(&BLACK);
        let items = [
            (
                "inverse dynamics of the position Hermite".to_string(),
                HERMITE_TORQUE,
                false,
            ),
            ("(the x_o that deform bounds)".to_string(), WHITE, false),
            ("node torques u_j of the NLP".to_string(), NODE_TORQUE, true),
            (
                format!("+-tau_max,{} = {} N m", j + 1, fmt_num(lim, 3)),
                LIMIT,
                false,
            ),
        ];
        for (k, (label, color, dot)) in items.into_iter().enumerate() {
            let y = 50 + 20 * k as i32;
            if dot {
                legend_area.draw(&Circle::new((20, y), 3, color.filled()))?;
            } else {
                legend_area.draw(&PathElement::new(vec![(8, y), (34, y)], color.stroke_width(2)))?;
            }
            legend_area.draw(&Text::new(label, (42, y - 7), font.clone()))?;
        }
    }
    root.present()?;
    Ok(())
}

/// Colours of q1, q2, q3.
const Q_COLOURS: [RGBColor; 3] = [
    RGBColor(150, 80, 0),
    RGBColor(0, 120, 160),
    RGBColor(120, 40, 160),
];

/// Tick labels without a `-0.0` (plotters prints the rounding of a tiny negative as one), to
/// the precision of the axis' range.
fn tick(v: &f64) -> String {
    let v = if v.abs() < 1e-9 { 0.0 } else { *v };
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// (min, max) of finite values; (0, 1) when there are none.
fn min_max(v: &[f64]) -> (f64, f64) {
    let (lo, hi) = v
        .iter()
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
    if lo <= hi { (lo, hi) } else { (0.0, 1.0) }
}
