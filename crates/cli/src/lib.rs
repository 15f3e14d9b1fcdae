//! The command-line layer of the two binaries, `ocp-bake` and `deform`.
//!
//! This crate turns raw flags into typed, validated configurations before any work starts
//! (as ripgrep does), calls the library crates, and prints tables or JSON. It holds no
//! mathematics of its own.

pub mod bake;
pub mod common;
pub mod deform_cmd;
pub mod plot_panel;
pub mod robot_cmd;
