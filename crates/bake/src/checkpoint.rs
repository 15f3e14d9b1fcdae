//! The checkpoint of an unfinished bake: `<out>.partial`, a library of the entries finished
//! so far (in spec order), so that an interrupted or crashed bake loses at most the entries in
//! flight and the last `--checkpoint-every` seconds.
//!
//! It is written through `library::write` (temporary file, fsync, rename), so whenever the
//! process dies, even by SIGKILL, the file is either absent, the previous checkpoint or the new
//! one, never a partial library. `--out` itself is only written once, complete. `--resume`
//! reads the checkpoint beside `--out`; a bake that wrote `--out` removes it.

use crate::BakeError;
use library::Library;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The checkpoint path of an output library: `<out>.partial`.
pub fn path_for(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".partial");
    PathBuf::from(s)
}

/// Reads the checkpoint at `path` for `--resume`: `None` when there is none, an input error
/// naming the file when it cannot be used (another robot, damaged).
pub fn load(path: &Path, fingerprint: &[u8; 32], robot: &str) -> Result<Option<Library>, BakeError> {
    if !path.exists() {
        return Ok(None);
    }
    library::read_for_robot(path, fingerprint, robot)
        .map(Some)
        .map_err(|e| {
            BakeError::Input(format!(
                "--resume: checkpoint {e}; or delete it to solve its entries again"
            ))
        })
}

/// Writes the checkpoint of one bake when due.
#[derive(Debug)]
pub struct Checkpoint {
    path: PathBuf,
    every: Duration,
    last: Instant,
    saved: usize,
    error: Option<String>,
    failures: usize,
}

impl Checkpoint {
    /// A checkpoint at `path`, rewritten at most every `every` (zero: whenever an entry
    /// finishes), counted from now.
    pub fn new(path: PathBuf, every: Duration) -> Self {
        Self {
            path,
            every,
            last: Instant::now(),
            saved: 0,
            error: None,
            failures: 0,
        }
    }

    /// The checkpoint file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// How many entries the checkpoint this bake last wrote holds (0: none written).
    pub fn saved(&self) -> usize {
        self.saved
    }

    /// How many writes have failed so far.
    pub fn failures(&self) -> usize {
        self.failures
    }

    /// Why the last write failed, if it did.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// Writes the library `build` returns when it would hold more than the last checkpoint
    /// (`finished` entries) and `force` is set or the interval has passed. A failed write
    /// leaves the previous checkpoint and is kept in [`error`](Self::error) (the bake reports
    /// its first one as a warning and goes on, since its results are still in memory).
    /// Returns whether the file now holds `finished` entries.
    pub fn offer(&mut self, finished: usize, force: bool, build: &dyn Fn() -> Library) -> bool {
        self.offer_with(finished, force, &|path| library::write(path, &build()))
    }

    /// [`offer`](Self::offer) for any library kind: `write` writes the checkpoint file at the
    /// path it is given (atomically, as `library::write` and `library::format::joint::write` do).
    pub fn offer_with(
        &mut self,
        finished: usize,
        force: bool,
        write: &dyn Fn(&Path) -> Result<(), library::LibraryError>,
    ) -> bool {
        if finished <= self.saved {
            return finished == self.saved && self.saved > 0;
        }
        if !force && self.last.elapsed() < self.every {
            return false;
        }
        self.last = Instant::now();
        match write(&self.path) {
            Ok(()) => {
                self.saved = finished;
                self.error = None;
                true
            }
            Err(e) => {
                self.error = Some(e.to_string());
                self.failures += 1;
                false
            }
        }
    }

    /// Removes the checkpoint once the output holds every entry.
    pub fn remove(&self) {
        // Absent is fine; any other failure only leaves an obsolete file behind.
        let _ = std::fs::remove_file(&self.path);
    }
}
