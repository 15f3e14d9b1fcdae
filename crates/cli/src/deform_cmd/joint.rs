//! `deform` on a joint-space library (any serial chain, issue 12 §3): the library file is a
//! `library::format::joint` file, the robot a chain overlay (e.g. robots/panda.toml), the
//! goal a joint state. [`wants_joint_mode`] decides from the raw arguments, before clap
//! parses them, so that planar3's flags, help and messages stay exactly as they are.
//!
//! The query itself (entry selection, the tip-pose goal, the check, the verdict line and the
//! JSON document) is [`query::joint`], shared with the Python bindings; this module parses the
//! flags and prints.

use crate::common::{CliError, fmt_given, fmt_num, print_out, shown};
use clap::Parser;
use collocation::JointState;
use deform::{JointGoal, JointReport, JointSettings};
use query::joint::{JointAnswer, JointDocument, JointRequest, JointSelection, verdict_line};
use serde::Serialize;
use std::ffi::OsString;
use std::path::{Path, PathBuf};

pub use query::joint::{POSE_WEIGHT, VELOCITY_WEIGHT};

/// What `--help` prints after the flags in the joint mode.
pub const AFTER_HELP: &str = "\
Example (a Panda library, a goal joint state q1..q7 then qdot1..qdot7):
  deform --library trajectories/panda.lib --robot robots/panda.toml \\
         --goal-q 1.0,-0.35,0,-2.2,0,1.9,0.785,1.2,0.6,0,0.6,0,0,0 --time 0.8 --d-bar 1.2
  deform --library trajectories/panda.lib --robot robots/panda.toml \\
         --goal-pose 0.2454,0.3822,0.5291,3.1416,-0.05,1.0 --goal-twist=-0.353,0.459,0.019,0,0,1.2

Output: a header (robot, library, chosen entry and its distance, grid, tracking bounds), one
row per joint with its binding interval, torque bound, limit and margin; the last line is the
verdict. --json prints the whole report (every interval, the joint names) as one document;
--summary three parts only: the header line, the verdict line, one margin line per joint.

Exit codes:
  0  feasible: every torque bound within its limit, positions and velocities proven within theirs
  1  internal error; the report could not be written
  2  bad input: flags, robot file, library file, a goal of the wrong size, not finite or
     outside the joint limits (one line on stderr naming the problem and the fix)
  3  infeasible (in fact, or undecided within the refinement budget), or --max-time reached";

/// The flags of `deform` on a joint-space library.
#[derive(Debug, Parser)]
#[command(name = "deform", version, about = "Deform a stored joint-space trajectory of a serial arm and check it soundly", after_help = AFTER_HELP)]
pub struct JointDeformArgs {
    /// Joint-space trajectory library baked by `ocp-bake` for the robot.
    #[arg(long, value_name = "LIB")]
    pub library: PathBuf,
    /// The chain's robot file (TOML overlay naming a URDF, e.g. robots/panda.toml) [default:
    /// the robot the library carries]; given, it must be that robot.
    #[arg(long, value_name = "FILE")]
    pub robot: Option<PathBuf>,
    /// New end state q1,...,qn,qdot1,...,qdotn (rad, rad/s) [default: the entry's end].
    #[arg(long, value_name = "Q..,QDOT..", allow_hyphen_values = true)]
    pub goal_q: Option<String>,
    /// New end tip pose x,y,z,roll,pitch,yaw (m, rad; URDF's R = Rz(yaw) Ry(pitch) Rx(roll))
    /// of the robot file's tip frame, turned into a joint state by damped least-squares IK
    /// seeded at the chosen entry's end.
    #[arg(
        long,
        value_name = "X,Y,Z,R,P,Y",
        allow_hyphen_values = true,
        conflicts_with = "goal_q"
    )]
    pub goal_pose: Option<String>,
    /// End tip twist vx,vy,vz,wx,wy,wz (m/s, rad/s, base frame) with --goal-pose, turned
    /// into the minimum-norm joint velocity [default: at rest].
    #[arg(
        long,
        value_name = "VX,VY,VZ,WX,WY,WZ",
        allow_hyphen_values = true,
        requires = "goal_pose"
    )]
    pub goal_twist: Option<String>,
    /// New start state q1,...,qn,qdot1,...,qdotn [default: the entry's start].
    #[arg(long, value_name = "Q..,QDOT..", allow_hyphen_values = true)]
    pub start_q: Option<String>,
    /// Motion time t_h (s, > 0) [default: the entry's tf].
    #[arg(long = "time", value_name = "T_H", allow_hyphen_values = true)]
    pub time: Option<String>,
    /// d_bar: bound on every component of the disturbance torque (N m, >= 0).
    #[arg(long, value_name = "D_BAR", default_value = "0", allow_hyphen_values = true)]
    pub d_bar: String,
    /// K, the number of equal deformation segments (1..=65536).
    #[arg(long, value_name = "K", default_value = "16", allow_hyphen_values = true)]
    pub segments: String,
    /// Interval evaluations the refinement may spend where the verdict is decided
    /// (0..=1048576).
    #[arg(long, value_name = "N", default_value = "256", allow_hyphen_values = true)]
    pub refine_budget: String,
    /// Deform this entry instead of the nearest one: its name or 0-based index.
    #[arg(long, value_name = "NAME|INDEX")]
    pub entry: Option<String>,
    /// Print one JSON document instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Print a short report instead of the table, for scripts and people: the header line
    /// (robot, library, entry), the verdict line, then one line per joint (named) with its
    /// smallest torque margin and where it binds.
    #[arg(long, conflicts_with = "json")]
    pub summary: bool,
    /// Also replay the deformed motion in closed loop (computed torque + PD, RK4 at 0.5 ms)
    /// under the disturbance set (constant corners, bang-bang, sign feedback, the worst case
    /// per joint and interval) and compare every simulated torque and tracking error with its
    /// sound bound. A simulated value beyond its bound is a VIOLATION (exit 1: the bound is
    /// wrong, a bug to report).
    #[arg(long)]
    pub simulate: bool,
    /// Write the deformed motion for a controller, by the extension: CSV (.csv), JSON (.json)
    /// or ROS trajectory_msgs/JointTrajectory YAML (.yaml): t, q, qdot, qddot and the
    /// feed-forward torque per joint, with the guarantee's conditions (robot and library
    /// fingerprints, entry, gains, d_bar, K, verdict, margins) in the file. Only when the
    /// verdict is feasible unless --force; written through a temporary file and a rename.
    #[arg(long, short = 'o', visible_alias = "out", value_name = "FILE")]
    pub emit: Option<PathBuf>,
    /// Sample rate of --emit (Hz, > 0): rows at t = k / HZ up to t_h, plus t_h itself.
    #[arg(
        long,
        value_name = "HZ",
        default_value = "100",
        requires = "emit",
        allow_hyphen_values = true
    )]
    pub rate: String,
    /// With --emit, write the trajectory even when it is not proven feasible (the file says so).
    #[arg(long, requires = "emit")]
    pub force: bool,
    /// Draw the check as SVG: per joint the sound torque enclosure per grid interval between
    /// +-tau_max (with --simulate the simulated extremes), the proven position box between
    /// the joint limits and the |qdot| bound below v_max; written through a temporary file.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
    /// Wall-clock budget of the query in seconds (selection, IK, check, --simulate; not the
    /// writing of the report): past it, deform stops with one line and exit 3, the motion not
    /// proven feasible.
    #[arg(
        long,
        value_name = "SECONDS",
        default_value = "120",
        allow_hyphen_values = true
    )]
    pub max_time: String,
}

/// Whether the raw arguments name a joint-space library (`--library X` or `--library=X`, X
/// a joint library file).
pub fn wants_joint_mode(args: &[OsString]) -> bool {
    let mut it = args.iter().skip(1);
    while let Some(a) = it.next() {
        let s = a.to_string_lossy();
        let path = if s == "--library" {
            it.next().map(PathBuf::from)
        } else {
            s.strip_prefix("--library=").map(PathBuf::from)
        };
        if let Some(p) = path {
            return library::format::joint::is_joint_library_file(&p);
        }
    }
    false
}

/// Parses a finite number.
fn number(flag: &str, text: &str) -> Result<f64, CliError> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(CliError::input(format!(
            "{flag} takes a finite number, got `{}`",
            shown(text)
        ))),
    }
}

/// Parses six comma-separated finite numbers.
fn six(flag: &str, text: &str) -> Result<[f64; 6], CliError> {
    let parts: Vec<&str> = text.split(',').collect();
    if parts.len() != 6 {
        return Err(CliError::input(format!(
            "{flag} takes 6 comma-separated numbers, got {} in `{}`",
            parts.len(),
            shown(text)
        )));
    }
    let mut out = [0.0; 6];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = number(flag, p)?;
    }
    Ok(out)
}

/// Parses a joint state of `n` positions then `n` velocities.
fn joint_state(flag: &str, text: &str, n: usize) -> Result<JointState, CliError> {
    let parts: Vec<&str> = text.split(',').collect();
    if parts.len() != 2 * n {
        return Err(CliError::input(format!(
            "{flag} takes {} comma-separated numbers (q1..q{n}, then qdot1..qdot{n}), got {}",
            2 * n,
            parts.len()
        )));
    }
    let v: Vec<f64> = parts.iter().map(|p| number(flag, p)).collect::<Result<_, _>>()?;
    Ok(JointState {
        q: v[..n].to_vec(),
        qd: v[n..].to_vec(),
    })
}

/// `--simulate`'s result in the JSON document.
#[derive(Serialize)]
struct Simulation<'a> {
    comparison: &'a campaign::joint::JointComparison,
    violations: &'a [campaign::joint::JointViolation],
}

/// The CLI's part of the JSON document, after the report.
#[derive(Serialize)]
struct Outputs<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    simulation: Option<Simulation<'a>>,
}

/// The text table.
fn render(robot: &str, lib: &Path, sel: &JointSelection, r: &JointReport) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "robot: {} ({} joints)\n",
        shown(robot),
        r.joint_names.len()
    ));
    s.push_str(&format!("library: {}\n", shown(&lib.display().to_string())));
    s.push_str(&format!(
        "entry: {} (#{}, {}{})\n",
        shown(&sel.entry),
        sel.index,
        sel.selected_by,
        sel.distance
            .map_or(String::new(), |d| format!(", distance {d:.4}"))
    ));
    s.push_str(&format!(
        "motion time {} s, K = {}, {} grid intervals, d_bar = {} N m, {} interval evaluations\n",
        fmt_num(r.motion_time, 4),
        r.segments,
        r.intervals.len(),
        fmt_given(r.d_bar),
        r.evaluations
    ));
    let w = r
        .joint_names
        .iter()
        .map(|n| shown(n).len())
        .max()
        .unwrap_or(5)
        .max(5);
    s.push_str(&format!(
        "{:<w$}  {:>17}  {:>10}  {:>9}  {:>8}  {:>9}  {:>9}\n",
        "joint", "binding interval", "bound N m", "limit", "margin", "|e| rad", "|edot|"
    ));
    for (i, name) in r.joint_names.iter().enumerate() {
        let (iv, bound, margin) = match &r.binding_per_joint.get(i).copied().flatten() {
            Some(b) => (
                format!("[{}, {}]", fmt_num(b.t0, 3), fmt_num(b.t1, 3)),
                format!("{:.3}", b.bound),
                format!("{:.1} %", 100.0 * b.relative_margin),
            ),
            None => ("-".into(), "-".into(), "-".into()),
        };
        s.push_str(&format!(
            "{:<w$}  {:>17}  {:>10}  {:>9.3}  {:>8}  {:>9.2e}  {:>9.2e}\n",
            shown(name),
            iv,
            bound,
            r.tau_max[i],
            margin,
            r.tracking.e_max.get(i).copied().unwrap_or(0.0),
            r.tracking.edot_max.get(i).copied().unwrap_or(0.0),
        ));
    }
    s.push_str(&verdict_line(r));
    s.push('\n');
    s
}

/// `--summary`: the header line, the verdict line, one line per joint.
fn summary(robot: &str, lib: &Path, a: &JointAnswer) -> String {
    let (sel, r) = (&a.selection, &a.report);
    let mut s = format!(
        "robot: {} ({} joints), library: {}, entry: {} (#{}, {}{})\n",
        shown(robot),
        r.joint_names.len(),
        shown(&lib.display().to_string()),
        shown(&sel.entry),
        sel.index,
        sel.selected_by,
        sel.distance
            .map_or(String::new(), |d| format!(", distance {d:.4}"))
    );
    s.push_str(&verdict_line(r));
    s.push('\n');
    let w = r.joint_names.iter().map(|n| shown(n).len()).max().unwrap_or(0);
    for (i, name) in r.joint_names.iter().enumerate() {
        let line = match r.binding_per_joint.get(i).copied().flatten() {
            Some(b) => format!(
                "{:<w$}  margin {:>6.1} %  (bound {:.3} of {:.3} N m on [{}, {}] s)",
                shown(name),
                100.0 * b.relative_margin,
                b.bound,
                b.tau_max,
                fmt_num(b.t0, 3),
                fmt_num(b.t1, 3)
            ),
            None => format!("{:<w$}  margin -  (no torque bound)", shown(name)),
        };
        s.push_str(line.trim_end());
        s.push('\n');
    }
    s
}

/// Runs `deform` on a joint-space library and returns its exit code.
pub fn run(args: &JointDeformArgs) -> Result<i32, CliError> {
    let (lib, chain, robot_source) = query::joint::open_library(&args.library, args.robot.as_deref())?;
    let robot_path = args.robot.clone().unwrap_or_default();
    let max_time = super::config::parse_max_time(&args.max_time)?;
    let emit = match &args.emit {
        Some(path) => {
            let format = super::emit_joint::Format::of(path)?;
            let rate = number("--rate", &args.rate)?;
            if !(rate > 0.0) {
                return Err(CliError::input(format!(
                    "--rate {}: the sample rate must be > 0 Hz; give e.g. --rate 100",
                    fmt_given(rate)
                )));
            }
            let mut outputs: Vec<(&str, &Path)> = vec![("--emit", path)];
            if let Some(plot) = &args.plot {
                outputs.push(("--plot", plot));
            }
            crate::common::refuse_same_file(
                &outputs,
                &[("--library", &args.library), ("--robot", &robot_path)],
            )?;
            Some((path, format, rate))
        }
        None => None,
    };
    if let Some(plot) = &args.plot {
        if plot.extension().and_then(|e| e.to_str()) != Some("svg") {
            return Err(CliError::input(format!(
                "--plot {}: plots are written as SVG; give a file name ending in .svg",
                shown(&plot.display().to_string())
            )));
        }
        crate::common::refuse_same_file(
            &[("--plot", plot)],
            &[("--library", &args.library), ("--robot", &robot_path)],
        )?;
    }
    let n = chain.dof();
    let mut goal = JointGoal::default();
    if let Some(t) = &args.time {
        let t_h = number("--time", t)?;
        if !(t_h > 0.0) {
            return Err(CliError::input(format!(
                "--time {t_h}: the motion time must be > 0 s; give e.g. --time 0.8"
            )));
        }
        goal.motion_time = Some(t_h);
    }
    goal.end = args
        .goal_q
        .as_deref()
        .map(|t| joint_state("--goal-q", t, n))
        .transpose()?;
    goal.start = args
        .start_q
        .as_deref()
        .map(|t| joint_state("--start-q", t, n))
        .transpose()?;
    let d_bar = number("--d-bar", &args.d_bar)?;
    let segments = match args.segments.trim().parse::<usize>() {
        Ok(k) if (1..=65536).contains(&k) => k,
        _ => {
            return Err(CliError::input(format!(
                "--segments {}: K must be an integer in 1..=65536",
                shown(&args.segments)
            )));
        }
    };
    let budget = match args.refine_budget.trim().parse::<u32>() {
        Ok(b) if b <= deform::MAX_REFINE_BUDGET => b,
        _ => {
            return Err(CliError::input(format!(
                "--refine-budget {}: give an integer in 0..={}",
                shown(&args.refine_budget),
                deform::MAX_REFINE_BUDGET
            )));
        }
    };
    let pose = args
        .goal_pose
        .as_deref()
        .map(|t| six("--goal-pose", t))
        .transpose()?;
    let twist = args
        .goal_twist
        .as_deref()
        .map(|t| six("--goal-twist", t))
        .transpose()?;
    let request = JointRequest {
        goal,
        pose,
        twist,
        entry: args.entry.clone(),
        settings: JointSettings::default()
            .d_bar(d_bar)
            .segments(segments)
            .refine_budget(budget),
    };
    // flags that each pass their range can still combine into hours of work (K = 65536 with
    // --simulate runs n K closed loops): the watchdog ends such a run with one line
    let watchdog =
        super::budget::Budget::start(max_time, "a smaller --segments or --refine-budget, no --simulate");
    let answer = query::joint::answer(&chain, &lib, &request)?;
    let (sel, report) = (&answer.selection, &answer.report);
    let simulated = if args.simulate {
        watchdog.enter("simulating the motion (--simulate)");
        Some(campaign::joint::simulate_check(
            &chain,
            &answer.deformed()?,
            report,
            sim::DEFAULT_STEP,
        ))
    } else {
        None
    };
    watchdog.disarm();
    if let Some(plot) = &args.plot {
        let limits: Vec<(f64, f64, f64)> = chain
            .model
            .joints
            .iter()
            .map(|j| (j.q_min, j.q_max, j.v_max))
            .collect();
        let title = format!(
            "deform: {} entry `{}`\nt_h = {} s, d_bar = {} N m, K = {}: {}",
            shown(&chain.model.name),
            shown(&sel.entry),
            fmt_num(report.motion_time, 3),
            fmt_given(report.d_bar),
            report.segments,
            verdict_line(report).trim_start_matches("verdict: ")
        );
        super::plot_joint::draw(plot, &title, report, &limits, simulated.as_ref().map(|(c, _)| c))?;
    }
    if let Some((path, format, rate)) = emit {
        if report.feasible || args.force {
            let deformed = answer.deformed()?;
            let bytes = std::fs::read(&args.library).map_err(|e| {
                CliError::input(format!(
                    "--library {}: cannot read it again to fingerprint it ({e})",
                    shown(&args.library.display().to_string())
                ))
            })?;
            let meta = super::emit_joint::Meta {
                chain: &chain,
                library: args.library.display().to_string(),
                library_hash: blake3::hash(&bytes).to_hex().to_string(),
                entry: &sel.entry,
                report,
                forced: !report.feasible,
            };
            super::emit_joint::write(path, format, rate, &deformed, &meta)?;
            if !report.feasible {
                crate::common::note(&format!(
                    "deform: --force: wrote {} although the motion is not proven feasible; the file says so",
                    shown(&path.display().to_string())
                ));
            }
        } else {
            crate::common::note(&format!(
                "deform: not writing {}: the motion is not proven feasible (--force writes it anyway)",
                shown(&path.display().to_string())
            ));
        }
    }
    let code = query::joint::exit_code(report);
    let lost = if report.feasible {
        "the report (verdict: feasible)"
    } else {
        "the report (verdict: infeasible)"
    };
    if args.json {
        let outputs = Outputs {
            simulation: simulated.as_ref().map(|(c, v)| Simulation {
                comparison: c,
                violations: v,
            }),
        };
        let doc = JointDocument::new(
            &chain.model.name,
            &robot_source,
            &args.library,
            &answer,
            code,
            outputs,
        );
        print_out(&format!("{}\n", doc.to_json()?), lost)?;
    } else if args.summary {
        print_out(&summary(&chain.model.name, &args.library, &answer), lost)?;
    } else {
        let mut text = render(&chain.model.name, &args.library, sel, report);
        if let Some((c, v)) = &simulated {
            text.push_str(&simulation_lines(report, c, v));
        }
        print_out(&text, lost)?;
    }
    if let Some((c, _)) = &simulated
        && !c.failures.is_empty()
    {
        return Err(CliError::internal(format!(
            "--simulate: {} closed-loop run(s) failed ({}); no comparison is complete",
            c.failures.len(),
            shown(&c.failures[0])
        )));
    }
    if let Some((_, v)) = &simulated
        && !v.is_empty()
    {
        return Err(CliError::internal(format!(
            "--simulate: {} simulated value(s) exceed their sound bound (printed as VIOLATION): \
             the bound is wrong; this is a bug, please report the query",
            v.len()
        )));
    }
    Ok(code)
}

/// The text lines of `--simulate`: per joint the simulated peak torque against the bound's
/// peak, the simulated tracking errors against their bounds, and every violation.
fn simulation_lines(
    r: &JointReport,
    c: &campaign::joint::JointComparison,
    v: &[campaign::joint::JointViolation],
) -> String {
    let mut s = format!(
        "simulated: {} closed-loop run(s), RK4 at {} ms\njoint          sim |tau| N m   bound N m   sim |e| rad   bound |e|\n",
        c.simulations,
        sim::DEFAULT_STEP * 1e3
    );
    for (j, name) in r.joint_names.iter().enumerate() {
        let bound = r
            .intervals
            .iter()
            .map(|iv| iv.torque_hi[j].abs().max(iv.torque_lo[j].abs()))
            .fold(0.0f64, f64::max);
        s.push_str(&format!(
            "{:<14} {:>13.3} {:>11.3} {:>13.2e} {:>11.2e}\n",
            shown(name),
            c.peak_torque[j],
            bound,
            c.e[j],
            r.tracking.e_max[j]
        ));
    }
    for x in v {
        s.push_str(&format!(
            "VIOLATION: {:?} of {} on interval {}: simulated {:.6} beyond the bound {:.6} (slack {:.2e})\n",
            x.bound,
            shown(&r.joint_names[x.joint]),
            x.interval,
            x.simulated,
            x.limit,
            x.slack
        ));
    }
    for f in &c.failures {
        s.push_str(&format!("simulation failed: {}\n", shown(f)));
    }
    s.push_str(&format!("violations: {}\n", v.len()));
    s
}
