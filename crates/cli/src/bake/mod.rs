//! `ocp-bake`'s offline commands: bake a spec into a library (in parallel, resumable,
//! sharded), merge shards, list a library, check a library against its spec, draw an entry, and
//! export entries as JSON or CSV.
//!
//! The work is the [`bake`] crate's; these modules hold the flags, the signal handler
//! ([`interrupt`]), the progress bar, the tables and the plot.

pub mod check;
pub mod export;
pub mod guard;
pub mod info;
pub mod interrupt;
pub mod joint;
pub mod merge;
pub mod plot;
pub mod plot_joint;
pub mod run;
pub mod upgrade;
