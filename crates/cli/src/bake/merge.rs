//! `ocp-bake merge A.lib B.lib ... -o ALL.lib`: join shards of one bake.

use super::output::ensure_writable;
use super::spec::BakeSpec;
use crate::common::{CliError, EXIT_OK};
use clap::Args;
use library::{Entry, Library};
use std::collections::HashMap;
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
    let spec = args.config.as_deref().map(BakeSpec::from_file).transpose()?;
    ensure_writable(&args.out, "--out")?;
    let mut merged: Option<Library> = None;
    let mut origin: HashMap<String, PathBuf> = HashMap::new();
    let first = &args.inputs[0];
    for path in &args.inputs {
        let lib = library::read(path).map_err(|e| CliError::input(e.to_string()))?;
        let m = merged.get_or_insert_with(|| Library {
            robot_name: lib.robot_name.clone(),
            robot_fingerprint: lib.robot_fingerprint,
            entries: Vec::new(),
            constants: lib.constants.clone(),
        });
        if lib.robot_fingerprint != m.robot_fingerprint {
            return Err(CliError::input(format!(
                "{}: baked for robot `{}` with other parameters than {} (robot `{}`); merge only shards of one robot",
                path.display(),
                lib.robot_name,
                first.display(),
                m.robot_name
            )));
        }
        for e in lib.entries {
            if let Some(other) = origin.get(&e.name) {
                return Err(CliError::input(format!(
                    "{}: entry {:?} is also in {}; merge each shard once",
                    path.display(),
                    e.name,
                    other.display()
                )));
            }
            origin.insert(e.name.clone(), path.clone());
            m.entries.push(e);
        }
    }
    let mut lib = merged.expect("at least one input (clap requires it)");
    if let Some(spec) = &spec {
        lib = in_spec_order(lib, spec, &origin)?;
    }
    library::write(&args.out, &lib).map_err(|e| CliError::input(e.to_string()))?;
    println!(
        "merged {} libraries into {} ({} entries)",
        args.inputs.len(),
        args.out.display(),
        lib.entries.len()
    );
    Ok(EXIT_OK)
}

/// Puts the entries back in spec order, refusing entries the spec does not have (or has with
/// another problem) and reporting spec entries no input holds.
fn in_spec_order(
    lib: Library,
    spec: &BakeSpec,
    origin: &HashMap<String, PathBuf>,
) -> Result<Library, CliError> {
    if lib.robot_fingerprint != spec.fingerprint {
        return Err(CliError::input(format!(
            "the inputs were baked for robot `{}` with other parameters than {}'s robot; merge with the spec they were baked from",
            lib.robot_name,
            spec.path.display()
        )));
    }
    let mut by_name: HashMap<String, Entry> = lib.entries.into_iter().map(|e| (e.name.clone(), e)).collect();
    let mut entries = Vec::with_capacity(spec.entries.len());
    let mut missing = Vec::new();
    for s in &spec.entries {
        match by_name.remove(&s.name) {
            Some(e) if e.problem_hash == s.hash => entries.push(e),
            Some(e) => {
                return Err(CliError::input(format!(
                    "{}: entry {:?} solves another problem than {} defines under that name; re-bake that shard",
                    origin[&e.name].display(),
                    e.name,
                    spec.path.display()
                )));
            }
            None => missing.push(s.name.as_str()),
        }
    }
    if let Some(name) = by_name.keys().min() {
        return Err(CliError::input(format!(
            "{}: entry {name:?} is not in {}; merge with the spec it was baked from",
            origin[name].display(),
            spec.path.display()
        )));
    }
    if !missing.is_empty() {
        return Err(CliError::input(format!(
            "the inputs lack {} of the {} entries of {} (first: {:?}); bake the missing shard first (nothing was written)",
            missing.len(),
            spec.entries.len(),
            spec.path.display(),
            missing[0]
        )));
    }
    Ok(Library { entries, ..lib })
}
