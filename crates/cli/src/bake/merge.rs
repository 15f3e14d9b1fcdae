//! `ocp-bake merge A.lib B.lib ... -o ALL.lib`: join shards of one bake
//! ([`bake::merge_files`]).

use crate::common::{CliError, EXIT_OK, print_out, refuse_same_file};
use ::bake::joint::merge_joint_files;
use ::bake::output::ensure_writable;
use ::bake::{AnySpec, merge_files};
use clap::Args;
use library::format::joint as jformat;
use std::path::PathBuf;

/// Flags of `ocp-bake merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Libraries to join (shards of one spec), in shard order unless --config is given.
    #[arg(required = true, value_name = "LIB")]
    pub inputs: Vec<PathBuf>,
    /// Library file to write (atomically: temporary file, then rename).
    #[arg(short = 'o', long = "out", value_name = "LIB")]
    pub out: PathBuf,
    /// The spec the shards were baked from. With it, the entries are put back in spec order
    /// whatever the order of the inputs, every entry must match the spec's problem under its
    /// name, and every spec entry must be present (the result then equals a single bake byte
    /// for byte). Without it, entries are concatenated in the order of the inputs, which is
    /// spec order when the inputs are shards 0, 1, ... N-1 in that order.
    #[arg(long, value_name = "SPEC")]
    pub config: Option<PathBuf>,
}

/// Runs `ocp-bake merge`.
pub fn run(args: &MergeArgs) -> Result<i32, CliError> {
    let mut inputs: Vec<(&str, &std::path::Path)> =
        args.inputs.iter().map(|p| ("LIB", p.as_path())).collect();
    if let Some(c) = &args.config {
        inputs.push(("--config", c));
    }
    super::guard::input_files(&inputs)?;
    refuse_same_file(&[("-o", &args.out)], &inputs)?;
    let spec = args.config.as_deref().map(AnySpec::from_file).transpose()?;
    if let Some(spec) = &spec {
        refuse_same_file(
            &[("-o", &args.out)],
            &[("the spec's robot file", spec.robot_path())],
        )?;
    }
    ensure_writable(&args.out, "--out")?;
    // A bake writing the same file would lose this merge, or this merge its checkpoint.
    let _lock = super::guard::OutputLock::acquire(&args.out, "-o")?;
    let joint = args
        .inputs
        .first()
        .is_some_and(|p| jformat::is_joint_library_file(p));
    let entries = match (joint, &spec) {
        (true, None | Some(AnySpec::Joint(_))) => {
            let spec = match &spec {
                Some(AnySpec::Joint(s)) => Some(s),
                _ => None,
            };
            let lib = merge_joint_files(&args.inputs, spec)?;
            jformat::write(&args.out, &lib).map_err(|e| CliError::input(e.to_string()))?;
            lib.entries.len()
        }
        (false, None | Some(AnySpec::Task(_))) => {
            let spec = match &spec {
                Some(AnySpec::Task(s)) => Some(s),
                _ => None,
            };
            let lib = merge_files(&args.inputs, spec)?;
            library::write(&args.out, &lib).map_err(|e| CliError::input(e.to_string()))?;
            lib.entries.len()
        }
        (joint, Some(s)) => {
            let (spec_kind, lib_kind) = if joint {
                ("planar3", "joint-space")
            } else {
                ("joint-space", "planar3")
            };
            return Err(CliError::input(format!(
                "{}: a {spec_kind} spec, but the inputs are {lib_kind} libraries; give the spec they were baked from",
                s.path().display()
            )));
        }
    };
    print_out(
        &format!(
            "merged {} libraries into {} ({entries} entries)\n",
            args.inputs.len(),
            args.out.display(),
        ),
        "the report (the library was written)",
    )?;
    Ok(EXIT_OK)
}
