//! sqp
