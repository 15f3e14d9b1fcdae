//! What a resumed bake would drop from the files it resumes (issue 15): entries of the old
//! output or checkpoint that the spec (or the shard) no longer has, by name and by problem.

use crate::BakeError;
use crate::spec::SpecEntry;
use std::collections::HashSet;
use std::path::PathBuf;

/// The names of the `old` entries (name, problem hash) that a bake of `selected` keeps
/// neither under their name nor, renamed, by their problem hash: writing the output would
/// drop them. Each name once, in the order of `old`.
pub fn dropped<'a>(
    old: impl IntoIterator<Item = (&'a str, &'a [u8; 32])>,
    selected: &[SpecEntry],
) -> Vec<String> {
    let names: HashSet<&str> = selected.iter().map(|e| e.name.as_str()).collect();
    let hashes: HashSet<&[u8; 32]> = selected.iter().map(|e| &e.hash).collect();
    let mut seen = HashSet::new();
    old.into_iter()
        .filter(|(n, h)| !names.contains(n) && !hashes.contains(h))
        .filter(|(n, _)| seen.insert(*n))
        .map(|(n, _)| n.to_string())
        .collect()
}

/// A few of `names` for a message: the first three, then how many more.
pub fn some_names(names: &[String]) -> String {
    let shown: Vec<String> = names.iter().take(3).map(|n| format!("`{n}`")).collect();
    match names.len() {
        n if n > 3 => format!("{} and {} more", shown.join(", "), n - 3),
        _ => shown.join(", "),
    }
}

/// Refuses a resume that would drop entries (see [`dropped`]) unless `prune` allows it.
pub fn refuse_drops(dropped: &[String], sources: &[PathBuf], prune: bool) -> Result<(), BakeError> {
    if dropped.is_empty() || prune {
        return Ok(());
    }
    let from = sources
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(" and ");
    Err(BakeError::Input(format!(
        "--resume: {from} hold {} entries that this spec (and shard) does not define ({}), so the new library would drop them; use the spec they were baked from, or pass --prune to drop them",
        dropped.len(),
        some_names(dropped)
    )))
}
