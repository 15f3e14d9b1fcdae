//! The validated configuration of one `deform` run: every raw flag parsed and checked before
//! any file is read or any bound computed (as ripgrep does), so a typo fails in a
//! millisecond with one line naming the flag.

use super::args::{BoundArg, DeformArgs};
use crate::common::{CliError, parse_number, parse_numbers, refuse_same_file, shown};
use ::bake::output::ensure_writable;
use deform::{BoundKind, Gains, Settings};
use library::BoundaryState;
use std::path::{Path, PathBuf};

/// Largest K accepted (the deform crate's own limit).
pub const MAX_SEGMENTS: usize = 1 << 16;
/// Largest `--split-depth`: 2^8 evaluations per grid interval keep a query well under a
/// second at the default K.
pub const MAX_SPLIT_DEPTH: u32 = 8;
pub use query::MAX_EMIT_ROWS;

/// Largest `--max-time` (s): a week, far beyond any query, and well inside `Duration`.
pub const MAX_MAX_TIME: f64 = 604_800.0;

/// Which entry of the library to deform.
#[derive(Debug, Clone, PartialEq)]
pub enum EntryChoice {
    /// The nearest solved entry by [`deform::nearest_entry`].
    Nearest,
    /// By name, or by 0-based index when no entry has that name and it is a number.
    Named(String),
    /// By 0-based index (a fallback's accepted entry).
    Index(usize),
}

/// File format of --emit, from the file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EmitFormat {
    /// Comma-separated values with a header row.
    Csv,
    /// One JSON document.
    Json,
    /// ROS `trajectory_msgs/JointTrajectory` as YAML.
    Yaml,
}

/// The --emit request.
#[derive(Debug, Clone, PartialEq)]
pub struct EmitConfig {
    /// Output file.
    pub path: PathBuf,
    /// Its format.
    pub format: EmitFormat,
    /// Sample rate (Hz).
    pub rate: f64,
    /// Write even when infeasible.
    pub force: bool,
}

/// Everything a run needs, typed and validated.
#[derive(Debug, Clone)]
pub struct DeformConfig {
    /// Robot file, if given (else the library's own).
    pub robot: Option<PathBuf>,
    /// Library file.
    pub library: PathBuf,
    /// New end state.
    pub goal: BoundaryState,
    /// New start state, if given.
    pub start: Option<BoundaryState>,
    /// Motion time t_h, if given (else the entry's tf).
    pub motion_time: Option<f64>,
    /// Checker settings (K, gains, d_bar, bound kind; the rest at deform's defaults).
    pub settings: Settings,
    /// Entry selection.
    pub entry: EntryChoice,
    /// JSON output.
    pub json: bool,
    /// --summary output.
    pub summary: bool,
    /// --emit, if asked for.
    pub emit: Option<EmitConfig>,
    /// --simulate.
    pub simulate: bool,
    /// --plot file, if asked for.
    pub plot: Option<PathBuf>,
    /// Wall-clock budget of the query (s), --max-time.
    pub max_time: f64,
    /// The fallbacks to try when the check fails (--fallbacks, --allow-retime).
    pub fallbacks: deform::FallbackPlan,
}

/// `--max-time`: seconds in (0, [`MAX_MAX_TIME`]] (both modes).
pub fn parse_max_time(text: &str) -> Result<f64, CliError> {
    let max_time = parse_number("--max-time", text)?;
    if !(max_time > 0.0 && max_time <= MAX_MAX_TIME) {
        return Err(CliError::input(format!(
            "--max-time {}: the budget must lie in (0, {MAX_MAX_TIME}] s; give e.g. --max-time 120",
            shown(text)
        )));
    }
    Ok(max_time)
}

/// Three gains, each finite and > 0.
fn parse_gains(flag: &str, text: &str) -> Result<[f64; 3], CliError> {
    let g = parse_numbers::<3>(flag, text)?;
    if let Some(i) = (0..3).find(|&i| !(g[i] > 0.0)) {
        return Err(CliError::input(format!(
            "{flag}: gain {} is {}; every gain must be > 0 (the error dynamics are unstable otherwise), \
             e.g. {flag} {}",
            i + 1,
            g[i],
            if flag == "--kp" {
                "1369,1089,841"
            } else {
                "74,66,58"
            }
        )));
    }
    Ok(g)
}

/// The extension of an output path, lower case.
fn extension(path: &Path) -> Option<String> {
    path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase())
}

impl DeformConfig {
    /// Parses and validates the raw flags. Touches the file system only to check that the
    /// output folders of --emit and --plot are writable.
    pub fn from_args(a: &DeformArgs) -> Result<Self, CliError> {
        let goal = parse_numbers::<6>("--goal", &a.goal)?;
        let start = a
            .start
            .as_deref()
            .map(|s| parse_numbers::<6>("--start", s))
            .transpose()?;
        let motion_time = match a.time.as_deref() {
            None => None,
            Some(t) => {
                let v = parse_number("--time", t)?;
                if !(v > 0.0) {
                    return Err(CliError::input(format!(
                        "--time {t}: the motion time t_h must be > 0 s; give a positive duration, e.g. --time 1.0"
                    )));
                }
                Some(v)
            }
        };
        let segments: usize = match a.segments.trim().parse::<i64>() {
            Ok(k) if k >= 1 && k as usize <= MAX_SEGMENTS => k as usize,
            Ok(k) => {
                return Err(CliError::input(format!(
                    "--segments {k}: K must lie in 1..={MAX_SEGMENTS}; give a positive count, e.g. --segments 16"
                )));
            }
            Err(_) => {
                return Err(CliError::input(format!(
                    "--segments: `{}` is not a whole number; give K in 1..={MAX_SEGMENTS}, e.g. --segments 16",
                    a.segments
                )));
            }
        };
        let split_depth: u32 = match a.split_depth.trim().parse::<i64>() {
            Ok(d) if (0..=MAX_SPLIT_DEPTH as i64).contains(&d) => d as u32,
            _ => {
                return Err(CliError::input(format!(
                    "--split-depth {}: give a whole number in 0..={MAX_SPLIT_DEPTH}, e.g. --split-depth 4",
                    a.split_depth
                )));
            }
        };
        let split_tolerance = parse_number("--split-tolerance", &a.split_tolerance)?;
        if !(split_tolerance > 0.0) {
            return Err(CliError::input(format!(
                "--split-tolerance {}: a fraction of tau_max must be > 0; give e.g. --split-tolerance 0.01",
                a.split_tolerance
            )));
        }
        let refine_budget: u32 = match a.refine_budget.trim().parse::<i64>() {
            Ok(n) if (0..=deform::MAX_REFINE_BUDGET as i64).contains(&n) => n as u32,
            _ => {
                return Err(CliError::input(format!(
                    "--refine-budget {}: give a whole number of evaluations in 0..={}, e.g. --refine-budget 4096",
                    a.refine_budget,
                    deform::MAX_REFINE_BUDGET
                )));
            }
        };
        let kp = parse_gains("--kp", &a.kp)?;
        let kv = parse_gains("--kv", &a.kv)?;
        let d_bar = parse_number("--disturbance", &a.disturbance)?;
        if !(d_bar >= 0.0) {
            return Err(CliError::input(format!(
                "--disturbance {}: d_bar bounds |tau_d,i| and must be >= 0 N m; give e.g. --disturbance 0.01 (or 0)",
                a.disturbance
            )));
        }
        let bound_kind = match a.bound {
            BoundArg::Paper => BoundKind::Paper,
            BoundArg::Sound => BoundKind::Sound,
        };
        let entry = match a.entry.as_deref().map(str::trim) {
            None => EntryChoice::Nearest,
            Some("") => {
                return Err(CliError::input(
                    "--entry is empty; give an entry name or index (`ocp-bake info LIB` lists them)",
                ));
            }
            Some(s) => EntryChoice::Named(s.to_string()),
        };
        let emit = match &a.emit {
            None => None,
            Some(path) => {
                let format = match extension(path).as_deref() {
                    Some("csv") => EmitFormat::Csv,
                    Some("json") => EmitFormat::Json,
                    Some("yaml" | "yml") => EmitFormat::Yaml,
                    _ => {
                        return Err(CliError::input(format!(
                            "--emit {}: the format comes from the extension; name the file *.csv, *.json or *.yaml (ROS trajectory_msgs/JointTrajectory)",
                            path.display()
                        )));
                    }
                };
                let rate = parse_number("--rate", &a.rate)?;
                if !(rate > 0.0) {
                    return Err(CliError::input(format!(
                        "--rate {}: the sample rate must be > 0 Hz; give e.g. --rate 100",
                        a.rate
                    )));
                }
                ensure_writable(path, "--emit")?;
                Some(EmitConfig {
                    path: path.clone(),
                    format,
                    rate,
                    force: a.force,
                })
            }
        };
        if let Some(p) = &a.plot {
            if extension(p).as_deref() != Some("svg") {
                return Err(CliError::input(format!(
                    "--plot {}: the plot is SVG; name the file *.svg",
                    p.display()
                )));
            }
            ensure_writable(p, "--plot")?;
        }
        // an output that is an input (or the other output) would destroy it: refuse before any work
        let mut outputs: Vec<(&str, &Path)> = Vec::new();
        if let Some(e) = &emit {
            outputs.push(("--emit", &e.path));
        }
        if let Some(p) = &a.plot {
            outputs.push(("--plot", p));
        }
        if let (Some(e), Some(t_h)) = (&emit, motion_time) {
            // the size limit of --emit, before any work (retiming can only lengthen t_h: checked again)
            super::emit::SampleTimes::new(t_h, e.rate)?;
        }
        let mut inputs: Vec<(&str, &Path)> = vec![("--library", &a.library)];
        if let Some(r) = &a.robot {
            inputs.push(("--robot", r));
        }
        refuse_same_file(&outputs, &inputs)?;
        let settings = Settings::default()
            .segments(segments)
            .gains(Gains { kp, kv })
            .d_bar(d_bar)
            .bound_kind(bound_kind)
            .split(split_depth, split_tolerance)
            .refine_budget(refine_budget);
        let fallbacks = deform::FallbackPlan::from_cli(a.fallbacks.as_deref(), a.allow_retime)
            .map_err(|e| CliError::input(format!("--fallbacks: {e}")))?;
        let max_time = parse_max_time(&a.max_time)?;
        Ok(Self {
            max_time,
            fallbacks,
            robot: a.robot.clone(),
            library: a.library.clone(),
            goal,
            start,
            motion_time,
            settings,
            entry,
            json: a.json,
            summary: a.summary,
            emit,
            simulate: a.simulate,
            plot: a.plot.clone(),
        })
    }

    /// The deformation goal of this run.
    pub fn goal(&self) -> deform::Goal {
        let mut g = deform::Goal::to_end(self.goal);
        if let Some(s) = self.start {
            g = g.with_start(s);
        }
        if let Some(t) = self.motion_time {
            g = g.with_motion_time(t);
        }
        g
    }
}
