//! `ocp-bake upgrade LIB --robot FILE -o OUT`: rewrite a library of an older format in the
//! current one, with the robot file it was baked for attached, without re-solving anything.
//!
//! The robot file must rebuild to the fingerprint the library stores, so only the robot the
//! entries were baked for can be attached; the entries, their problem hashes and every stored
//! number are copied as decoded.

use crate::common::{CliError, EXIT_OK, print_out, refuse_same_file, shown};
use ::bake::output::ensure_writable;
use clap::Args;
use library::format::joint as jformat;
use library::{RobotFile, RobotFileError};
use std::path::PathBuf;

/// Flags of `ocp-bake upgrade`.
#[derive(Debug, Args)]
#[command(after_help = "\
Examples:
  ocp-bake upgrade trajectories/planar3.lib --robot configs/planar3.toml -o trajectories/planar3.lib
  ocp-bake upgrade trajectories/panda.lib --robot robots/panda.toml -o trajectories/panda.lib")]
pub struct UpgradeArgs {
    /// Library file (planar3 or joint-space, any format version this build reads).
    #[arg(value_name = "LIB")]
    pub library: PathBuf,
    /// The robot file the library was baked for (planar3 TOML, or a chain's overlay naming a
    /// URDF); refused unless it rebuilds to the library's robot fingerprint.
    #[arg(long, value_name = "FILE")]
    pub robot: PathBuf,
    /// Library file to write (may be LIB itself); written through a temporary file and a
    /// rename.
    #[arg(short = 'o', long = "out", value_name = "OUT")]
    pub out: PathBuf,
}

/// Runs `ocp-bake upgrade`.
pub fn run(args: &UpgradeArgs) -> Result<i32, CliError> {
    let inputs = [("LIB", args.library.as_path()), ("--robot", args.robot.as_path())];
    super::guard::input_files(&inputs)?;
    refuse_same_file(&[("-o", &args.out)], &inputs[1..])?;
    ensure_writable(&args.out, "--out")?;
    let _lock = super::guard::OutputLock::acquire(&args.out, "-o")?;
    let lib_shown = args.library.display().to_string();
    let robot_shown = args.robot.display().to_string();
    let input = |e: RobotFileError| CliError::input(e.to_string().replace('\n', " "));
    let refuse = |name: &str, carried: Option<String>| {
        CliError::input(match carried {
            Some(d) => format!(
                "--robot {}: differs from the robot {} carries in {d}; pass the robot file it was baked for",
                shown(&robot_shown),
                shown(&lib_shown)
            ),
            None => format!(
                "--robot {}: robot `{}` is not the robot {} was baked for (its fingerprint differs from the library's); pass the robot file it was baked for",
                shown(&robot_shown),
                shown(name),
                shown(&lib_shown)
            ),
        })
    };
    let (from, to, entries) = if jformat::is_joint_library_file(&args.library) {
        let mut lib = jformat::read(&args.library).map_err(|e| CliError::input(e.to_string()))?;
        let from = lib.robot_of(&lib_shown).version;
        let (robot, chain) = RobotFile::read_chain(&args.robot).map_err(input)?;
        if chain.fingerprint() != lib.robot_fingerprint {
            let own = lib.robot_of(&lib_shown).chain(None).ok();
            let d = own.and_then(|(c, _)| library::robot_file::chain_difference(&chain, &c));
            return Err(refuse(&chain.model.name, d));
        }
        lib.robot = Some(robot);
        jformat::write(&args.out, &lib).map_err(|e| CliError::input(e.to_string()))?;
        (from, jformat::JOINT_FORMAT_VERSION, lib.entries.len())
    } else {
        let file = library::LibraryFile::open(&args.library).map_err(|e| CliError::input(e.to_string()))?;
        let from = file.version();
        let (robot, arm) = RobotFile::read_planar3(&args.robot).map_err(input)?;
        if &arm.fingerprint() != file.robot_fingerprint() {
            let own = file
                .robot()
                .and_then(|r| r.planar3(&lib_shown, file.robot_fingerprint()).ok());
            let d = own.and_then(|own| library::robot_file::planar3_difference(&arm, &own));
            return Err(refuse(&arm.name, d));
        }
        let mut lib = file.into_library().map_err(|e| CliError::input(e.to_string()))?;
        lib.robot = Some(robot);
        library::write(&args.out, &lib).map_err(|e| CliError::input(e.to_string()))?;
        (from, library::format::FORMAT_VERSION, lib.entries.len())
    };
    print_out(
        &format!(
            "upgraded {} (format version {from}, {entries} entries) to version {to} carrying robot file {}: written to {}\n",
            shown(&lib_shown),
            shown(&robot_shown),
            shown(&args.out.display().to_string())
        ),
        "the report (the library was written)",
    )?;
    Ok(EXIT_OK)
}
