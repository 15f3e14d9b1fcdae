//! Join the shards of one bake into one library.

use crate::BakeError;
use crate::spec::BakeSpec;
use library::{Entry, Library};
use std::collections::HashMap;
use std::path::PathBuf;

/// Joins libraries baked from one spec (its shards): the inputs must share the robot and
/// hold no entry twice. With `spec`, the entries are put back in spec order whatever the order
/// of the inputs, every entry must match the spec's problem under its name and every spec
/// entry must be present (the result then equals a single bake byte for byte); without it,
/// entries are concatenated in the order of the inputs. `inputs` must not be empty.
pub fn merge_files(inputs: &[PathBuf], spec: Option<&BakeSpec>) -> Result<Library, BakeError> {
    let mut merged: Option<Library> = None;
    let mut origin: HashMap<String, PathBuf> = HashMap::new();
    let Some(first) = inputs.first() else {
        return Err(BakeError::Input("merge needs at least one library".into()));
    };
    for path in inputs {
        let lib = library::read(path).map_err(|e| BakeError::Input(e.to_string()))?;
        let m = merged.get_or_insert_with(|| Library {
            robot_name: lib.robot_name.clone(),
            robot_fingerprint: lib.robot_fingerprint,
            entries: Vec::new(),
            constants: lib.constants.clone(),
            robot: None,
        });
        // the shards of one robot carry the same model; keep the first robot file carried
        if m.robot.is_none() {
            m.robot = lib.robot.clone();
        }
        if lib.robot_fingerprint != m.robot_fingerprint {
            return Err(BakeError::Input(format!(
                "{}: baked for robot `{}` with other parameters than {} (robot `{}`); merge only shards of one robot",
                path.display(),
                lib.robot_name,
                first.display(),
                m.robot_name
            )));
        }
        for e in lib.entries {
            if let Some(other) = origin.get(&e.name) {
                return Err(BakeError::Input(format!(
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
    let lib = merged.expect("at least one input");
    match spec {
        Some(spec) => in_spec_order(lib, spec, &origin),
        None => Ok(lib),
    }
}

/// Puts the entries back in spec order, refusing entries the spec does not have (or has with
/// another problem) and reporting spec entries no input holds.
fn in_spec_order(
    lib: Library,
    spec: &BakeSpec,
    origin: &HashMap<String, PathBuf>,
) -> Result<Library, BakeError> {
    if lib.robot_fingerprint != spec.fingerprint {
        return Err(BakeError::Input(format!(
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
                return Err(BakeError::Input(format!(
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
        return Err(BakeError::Input(format!(
            "{}: entry {name:?} is not in {}; merge with the spec it was baked from",
            origin[name].display(),
            spec.path.display()
        )));
    }
    if !missing.is_empty() {
        return Err(BakeError::Input(format!(
            "the inputs lack {} of the {} entries of {} (first: {:?}); bake the missing shard first (nothing was written)",
            missing.len(),
            spec.entries.len(),
            spec.path.display(),
            missing[0]
        )));
    }
    // shards of an older format carry no robot: the spec's file is the robot they were baked for
    let robot = lib.robot.or_else(|| Some(spec.robot_file.clone()));
    Ok(Library {
        entries,
        robot,
        ..lib
    })
}
