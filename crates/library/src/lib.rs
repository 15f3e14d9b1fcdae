//! The trajectory library: the entries the offline stage bakes and the online stage deforms.
//!
//! This module holds the data; the file format (header, checksum, bincode) lives in one
//! module of its own so that a format change stays small.

pub mod types;

pub use types::*;
