//! `ocp-bake`'s offline commands: bake a spec into a library (in parallel, resumable,
//! sharded), merge shards, list a library, check a library against its spec, and draw an entry.
//!
//! The modules parse and validate ([`spec`]), call the collocation and SQP crates ([`solve`]),
//! keep interrupted work ([`checkpoint`], [`interrupt`]) and print; no mathematics lives here.

pub mod check;
pub mod checkpoint;
pub mod info;
pub mod interrupt;
pub mod merge;
pub mod output;
pub mod plot;
pub mod run;
pub mod solve;
pub mod spec;
