//! The file checks of every `ocp-bake` command: the bake crate's ([`::bake::guard`]), which the
//! Python bindings' `bake` calls too.

pub use ::bake::guard::{OutputLock, input_file, input_files, lock_path};
