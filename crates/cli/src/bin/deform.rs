//! `deform`: the online stage. Retargets a stored optimal trajectory to new boundary states and
//! checks soundly that the torques stay within their limits (see `deform --help`).

use clap::Parser;
use cli::common::{CliError, default_sigpipe, exit_with, stdout_open};
use cli::deform_cmd::{self, args::DeformArgs};

fn main() {
    default_sigpipe();
    if !stdout_open() {
        exit_with(
            "deform",
            Err(CliError::internal(
                "stdout is closed, so the report would be lost; redirect it instead (e.g. > report.txt or > /dev/null)",
            )),
        );
    }
    // a joint-space library takes the joint mode's flags; everything else is planar3's
    let raw: Vec<std::ffi::OsString> = std::env::args_os().collect();
    if deform_cmd::joint::wants_joint_mode(&raw) {
        let args = deform_cmd::joint::JointDeformArgs::parse_from(raw);
        exit_with("deform", deform_cmd::joint::run(&args))
    }
    let args = DeformArgs::parse();
    exit_with("deform", deform_cmd::run(&args))
}
