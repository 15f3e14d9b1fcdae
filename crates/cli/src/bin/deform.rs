//! `deform`: the online stage. Retargets a stored optimal trajectory to new boundary states and
//! checks soundly that the torques stay within their limits (see `deform --help`).

use clap::Parser;
use cli::common::{default_sigpipe, exit_with};
use cli::deform_cmd::{self, args::DeformArgs};

fn main() {
    default_sigpipe();
    let args = DeformArgs::parse();
    exit_with("deform", deform_cmd::run(&args))
}
