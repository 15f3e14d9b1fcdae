//! `ocp-bake`: the offline stage. Solves optimal control problems and fills trajectory libraries.

use clap::{Parser, Subcommand};
use cli::bake;
use cli::common::{CliError, default_sigpipe, exit_with, stdout_open};

/// Bake optimal trajectories (Hermite-Simpson collocation solved by SQP on Clarabel) into a library.
///
/// Without a subcommand, bakes the spec given by --config into the library given by --out:
/// every entry is solved in parallel, a failed solve is stored with its reason and does not stop
/// the batch, and the output is byte-identical for the same spec whatever --jobs is. Finished
/// entries are checkpointed to LIB.partial; --out is written once, complete.
#[derive(Debug, Parser)]
#[command(
    name = "ocp-bake",
    version,
    // bare `ocp-bake`: the help with its subcommands, not a missing-flag error
    arg_required_else_help = true,
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true,
    after_help = "\
Examples:
  ocp-bake --config configs/paper.toml --out trajectories/paper.lib
  ocp-bake --config configs/library.toml --out trajectories/planar3.lib --jobs 2
  ocp-bake --config configs/library.toml --out trajectories/planar3.lib --resume
  ocp-bake --config configs/library.toml --out part0.lib --shard 0/4 --max-time 600
  ocp-bake merge part0.lib part1.lib part2.lib part3.lib -o all.lib --config configs/library.toml
  ocp-bake info trajectories/planar3.lib --json
  ocp-bake check trajectories/planar3.lib --config configs/library.toml --sample 4
  ocp-bake plot trajectories/paper.lib --entry paper -o paper.svg
  ocp-bake export trajectories/panda.lib --entry 0 --format csv -o reach.csv
  ocp-bake upgrade old.lib --robot configs/planar3.toml -o new.lib

Exit codes:
  0  success
  1  internal error (a bug, or an environment fault not caused by the input)
  2  bad input: flags, spec, library file, unwritable output (one line on stderr, nothing written)
  3  `check` found drift; or a bake had failed entries: all of them, or any with --strict
  130, 143, 129  stopped by SIGINT, SIGTERM, SIGHUP: the finished entries are in LIB.partial, --out is
     untouched; the same command with --resume goes on (a second signal stops at once)

What each kind of fault does: README.md, section \"Failure behaviour\"."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    bake: bake::run::BakeArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print the robot's parameters, and its kinematics and dynamics at a configuration or pose.
    Robot(cli::robot_cmd::RobotArgs),
    /// Join libraries baked with --shard into one (refuses other robots and duplicate entries).
    Merge(bake::merge::MergeArgs),
    /// List a library: robot, format version, and every entry's problem, status and residuals.
    Info(bake::info::InfoArgs),
    /// Re-solve entries of a library and fail (exit 3) when any drifted past the tolerances.
    Check(bake::check::CheckArgs),
    /// Draw an entry as SVG: the tip's path with the arm at several instants, and its torques.
    Plot(bake::plot::PlotArgs),
    /// Write entries (problem, status, nodes: times, states, torques) as JSON or CSV for other tools.
    Export(bake::export::ExportArgs),
    /// Rewrite a library in the current format with the robot file it was baked for attached (no re-solve).
    Upgrade(bake::upgrade::UpgradeArgs),
}

fn main() {
    default_sigpipe();
    if !stdout_open() {
        exit_with(
            "ocp-bake",
            Err(CliError::internal(
                "stdout is closed, so the report would be lost; redirect it instead (e.g. > report.txt or > /dev/null)",
            )),
        );
    }
    let cli = Cli::parse();
    let result = match &cli.command {
        Some(Command::Robot(a)) => cli::robot_cmd::run(a),
        Some(Command::Merge(a)) => bake::merge::run(a),
        Some(Command::Info(a)) => bake::info::run(a),
        Some(Command::Check(a)) => bake::check::run(a),
        Some(Command::Plot(a)) => bake::plot::run(a),
        Some(Command::Export(a)) => bake::export::run(a),
        Some(Command::Upgrade(a)) => bake::upgrade::run(a),
        None => bake::run::run(&cli.bake),
    };
    exit_with("ocp-bake", result)
}
