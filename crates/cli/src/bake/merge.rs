//! `ocp-bake merge A.lib B.lib ... -o ALL.lib`: join shards of one bake
//! ([`bake::merge_files`](::bake::merge_files)).

use crate::common::{CliError, EXIT_OK};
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
    /// Library file to write.
    #[arg(short, long, value_name = "LIB")]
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
    let spec = args.config.as_deref().map(AnySpec::from_file).transpose()?;
    ensure_writable(&args.out, "--out")?;
    if args
        .inputs
        .first()
        .is_some_and(|p| jformat::is_joint_library_file(p))
    {
        let spec = match spec {
            None => None,
            Some(AnySpec::Joint(s)) => Some(s),
            Some(AnySpec::Task(s)) => {
                return Err(CliError::input(format!(
                    "{}: a planar3 spec, but the inputs are joint-space libraries; give the spec they were baked from",
                    s.path.display()
                )));
            }
        };
        let lib = merge_joint_files(&args.inputs, spec.as_ref())?;
        jformat::write(&args.out, &lib).map_err(|e| CliError::input(e.to_string()))?;
        println!(
            "merged {} libraries into {} ({} entries)",
            args.inputs.len(),
            args.out.display(),
            lib.entries.len()
        );
        return Ok(EXIT_OK);
    }
    let spec = match spec {
        None => None,
        Some(AnySpec::Task(s)) => Some(s),
        Some(AnySpec::Joint(s)) => {
            return Err(CliError::input(format!(
                "{}: a joint-space spec, but the inputs are planar3 libraries; give the spec they were baked from",
                s.path.display()
            )));
        }
    };
    let lib = merge_files(&args.inputs, spec.as_ref())?;
    library::write(&args.out, &lib).map_err(|e| CliError::input(e.to_string()))?;
    println!(
        "merged {} libraries into {} ({} entries)",
        args.inputs.len(),
        args.out.display(),
        lib.entries.len()
    );
    Ok(EXIT_OK)
}
