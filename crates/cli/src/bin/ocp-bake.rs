//! `ocp-bake`: the offline stage. Solves optimal control problems and fills trajectory libraries.

use clap::{Parser, Subcommand};
use cli::common::exit_with;

/// Bake optimal trajectories (Hermite-Simpson collocation solved by SQP on Clarabel) into a library.
#[derive(Debug, Parser)]
#[command(name = "ocp-bake", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print the robot's parameters, and its kinematics and dynamics at a configuration or pose.
    Robot(cli::robot_cmd::RobotArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Robot(a) => cli::robot_cmd::run(a),
    };
    exit_with("ocp-bake", result)
}
