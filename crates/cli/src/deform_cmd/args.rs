//! The raw flags of `deform`, as clap sees them. Numbers stay strings here: they are parsed
//! and validated into a [`super::config::DeformConfig`] so that every bad value (NaN, a
//! wrong count, a negative d_bar) gets the same one-line message and exit code 2.

use clap::{Parser, ValueEnum};
use std::path::PathBuf;

/// What `--help` prints after the flags: exit codes and a worked example.
pub const AFTER_HELP: &str = "\
Example (docs/method.md §4's paper-deform query: the nominal start at rest, a moved and turned goal):
  deform --library trajectories/planar3.lib \\
         --goal=-0.23,0.56,0.64,-0.53,0.66,0.03 --time 1.0 --disturbance 0.01
  deform --library trajectories/planar3.lib --goal=-0.23,0.56,0.64,-0.53,0.66,0.03 \\
         --simulate --plot fig4.svg --emit motion.csv --rate 500
  deform --library trajectories/planar3.lib --goal=-0.23,0.56,0.64,-0.53,0.66,0.03 --json

States are task-space (x, y, phi, xdot, ydot, phidot) in m, m, rad, m/s, m/s, rad/s.
A list may start with a minus sign (--goal -0.23,...); --goal=-0.23,... works too.

Output: a header (robot, library, chosen entry and its distance, deformation size, grid),
one row per interval of the superimposed grid (optimal nodes + K deformation knots) with the
bounds on |qdot_d|, |qddot_d|, |e|, |edot|, the paper's scalar torque bound (34), the sound
per-joint torque bounds tau_i,bound and the smallest margin to tau_max; the last line is the
verdict with the binding joint and interval. --json prints the same as one JSON document;
--summary three parts only: the header line (robot, library, entry), the verdict line, one
margin line per joint.

Exit codes:
  0  feasible: every torque bound within its limit and q2 proven inside the workspace
  1  internal error; the report could not be written (stdout full or closed); with
     --simulate also when a simulation exceeded its sound bound (a bug)
  2  bad input: flags, robot file, library file, a goal outside the reachable set or the
     workspace (one line on stderr naming the problem and the fix, nothing written)
  3  infeasible (a torque bound above its limit, or q2 not proven inside the workspace);
     --emit then writes nothing unless --force; also when --max-time ran out (not proven)";

/// Which torque bound decides the verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BoundArg {
    /// The paper's scalar bound (34) with global constants, against every joint's limit
    /// (on this robot about five orders of magnitude above the real torque).
    Paper,
    /// The per-joint sound interval bound (docs/method.md §5).
    Sound,
}

/// Deform a stored optimal trajectory to new boundary states (Laplacian trajectory editing)
/// and check, soundly, that the torques stay within their limits under a bounded disturbance.
///
/// Picks the library entry nearest to the goal (or --entry), retargets it to the goal (and
/// --start) in motion time --time, bounds the deformed motion on every interval of the
/// superimposed grid and prints the bounds and the verdict.
#[derive(Debug, Parser)]
#[command(name = "deform", version, after_help = AFTER_HELP)]
pub struct DeformArgs {
    /// Trajectory library baked by `ocp-bake` for the same robot.
    #[arg(long, value_name = "LIB", default_value = "trajectories/planar3.lib")]
    pub library: PathBuf,
    /// Robot description file (docs/method.md §1 as TOML) [default: the robot the library
    /// carries]. Given, it must be that robot (a mismatch names the parameter that differs);
    /// a library of format version 3 or older carries none and needs it [default there:
    /// configs/planar3.toml].
    #[arg(long, value_name = "FILE")]
    pub robot: Option<PathBuf>,
    /// New end state x,y,phi,vx,vy,omega (m, m, rad, m/s, m/s, rad/s).
    #[arg(long, value_name = "X,Y,PHI,VX,VY,OMEGA", allow_hyphen_values = true)]
    pub goal: String,
    /// New start state x,y,phi,vx,vy,omega [default: the entry's start, time-scaled].
    #[arg(long, value_name = "X,Y,PHI,VX,VY,OMEGA", allow_hyphen_values = true)]
    pub start: Option<String>,
    /// Motion time t_h (s, > 0) [default: the entry's tf]. Other than tf, the stored motion
    /// is first rescaled in time (velocities times tf/t_h, accelerations times (tf/t_h)^2).
    #[arg(long = "time", value_name = "T_H", allow_hyphen_values = true)]
    pub time: Option<String>,
    /// K, the number of equal deformation segments of the superimposed grid (1..=65536);
    /// more segments give tighter bounds.
    #[arg(long, value_name = "K", default_value = "16", allow_hyphen_values = true)]
    pub segments: String,
    /// Largest bisection depth of a grid interval for the sound torque bound (0..=8): deeper
    /// gives tighter bounds at up to 2^depth interval evaluations per interval. Where a plain
    /// effort motion is called infeasible at the default, depth 4 often proves it feasible.
    #[arg(long, value_name = "N", default_value = "2", allow_hyphen_values = true)]
    pub split_depth: String,
    /// Bisect an interval while its torque enclosure exceeds the undisturbed torque at its
    /// midpoint by more than this fraction of tau_max (> 0): smaller splits more.
    #[arg(
        long,
        value_name = "FRACTION",
        default_value = "0.05",
        allow_hyphen_values = true
    )]
    pub split_tolerance: String,
    /// Interval evaluations the sound bound may add where the verdict is decided (0..=1048576;
    /// 0: off): a sub-interval whose torque enclosure exceeds tau_max is bisected further until
    /// it is proven, the undisturbed torque at a point is found above tau_max (infeasible in
    /// fact), or this budget is spent ("undecided within budget", exit 3).
    #[arg(long, value_name = "N", default_value = "512", allow_hyphen_values = true)]
    pub refine_budget: String,
    /// PD position gains kp1,kp2,kp3 (1/s^2, each > 0).
    #[arg(
        long,
        value_name = "A,B,C",
        default_value = "1369,1089,841",
        allow_hyphen_values = true
    )]
    pub kp: String,
    /// PD velocity gains kv1,kv2,kv3 (1/s, each > 0); kv = 2 sqrt(kp) is critically damped.
    #[arg(
        long,
        value_name = "A,B,C",
        default_value = "74,66,58",
        allow_hyphen_values = true
    )]
    pub kv: String,
    /// d_bar: bound on every component of the disturbance torque (N m, >= 0).
    #[arg(
        long,
        value_name = "D_BAR",
        default_value = "0.01",
        allow_hyphen_values = true
    )]
    pub disturbance: String,
    /// Which bound decides the verdict; both are always computed and printed.
    #[arg(long, value_enum, value_name = "KIND", default_value = "sound")]
    pub bound: BoundArg,
    /// Deform this entry instead of the nearest one: its name, or its 0-based index in the
    /// library (`ocp-bake info LIB` lists both).
    #[arg(long, value_name = "NAME|INDEX")]
    pub entry: Option<String>,
    /// Print one JSON document (the report plus the header fields) instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Print a short report instead of tables, for scripts and people: the header line
    /// (robot, library, entry), the verdict line, then one line per joint with its smallest
    /// torque margin under the deciding bound and where it binds.
    #[arg(long, conflicts_with = "json")]
    pub summary: bool,
    /// Write the deformed motion as a joint trajectory a controller can play: t, q, qdot,
    /// qddot and the feed-forward torque (inverse dynamics), as CSV (.csv), JSON (.json) or ROS
    /// trajectory_msgs/JointTrajectory YAML (.yaml) by the extension, with the guarantee's
    /// conditions in the file (robot and library fingerprints, entry, gains as accepted after a
    /// fallback, d_bar, K, split settings, verdict, margins; the motion ends at the goal's
    /// velocity); only when the verdict is feasible unless --force. Written through a
    /// temporary file and a rename. `-o`/`--out` is the same flag, as in ocp-bake.
    #[arg(long, short = 'o', visible_alias = "out", value_name = "FILE")]
    pub emit: Option<PathBuf>,
    /// Sample rate of --emit (Hz, > 0): rows at t = k / HZ for k = 0, 1, ... up to t_h, plus a
    /// last row at t_h when t_h is not a multiple of 1/HZ.
    #[arg(
        long,
        value_name = "HZ",
        default_value = "100",
        requires = "emit",
        allow_hyphen_values = true
    )]
    pub rate: String,
    /// With --emit, write the trajectory even when the verdict is infeasible.
    #[arg(long, requires = "emit")]
    pub force: bool,
    /// Run the closed-loop simulator (RK4, 0.5 ms) on the deformed motion under sim's standard
    /// disturbance set at d_bar plus one worst-torque disturbance per joint and grid interval,
    /// and print per interval and joint the largest simulated |tau_i| beside its sound bound.
    /// A simulated torque above its bound is a VIOLATION (exit 1: the bound is wrong).
    #[arg(long)]
    pub simulate: bool,
    /// When the check fails, the remedies to try in order (paper §V, end): a comma list of
    /// `gains` (minimax (37) over kp with kv = 2 sqrt(kp)), `segments` (double K up to 256),
    /// `other-trajectory` (the next entries by the selection metric), `retime` (stretch t_h,
    /// needs --allow-retime), or `none`. [default: gains,segments,other-trajectory, then retime
    /// when --allow-retime]
    #[arg(long, value_name = "LIST")]
    pub fallbacks: Option<String>,
    /// Allow the retiming fallback: the smallest stretch s >= 1 of t_h that passes (the goal's
    /// end velocity is kept, never scaled).
    #[arg(long)]
    pub allow_retime: bool,
    /// Wall-clock budget of the query in seconds (selection, check, fallbacks, --simulate; not
    /// the writing of outputs): past it, deform stops with one line and exit 3, the motion not
    /// proven feasible.
    #[arg(
        long,
        value_name = "SECONDS",
        default_value = "120",
        allow_hyphen_values = true
    )]
    pub max_time: String,
    /// Draw the paper's Fig. 4/5 as SVG, one panel per joint: the per-interval sound bound as
    /// steps with the limit (linear axis) and the paper scalar (34) (right, log axis), the
    /// optimal and the deformation grid as dotted verticals, and with --simulate the simulated
    /// torques.
    #[arg(long, value_name = "OUT.svg")]
    pub plot: Option<PathBuf>,
}
