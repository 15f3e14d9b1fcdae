//! What every writer of a library checks of its files before any work (issue 15): an input
//! that is not a regular file (a FIFO would block forever, a device never end), an output
//! that is the same file as an input, and a second writer of the same output. `ocp-bake`'s
//! commands and the Python bindings' `bake` call the same checks.
//!
//! The checks take paths, not specs, so any kind of bake (task-space or joint-space) gets
//! them by calling them with its own inputs and output.

use crate::BakeError;
use library::shown;
use std::fs::File;
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// Refuses an input that exists but is neither a regular file nor a folder (a FIFO, a device,
/// a socket), before anything opens it: opening a FIFO blocks until a writer comes, and
/// `/dev/zero` never ends. A missing file or a folder is left to the reader, which names it.
pub fn input_file(flag: &str, path: &Path) -> Result<(), BakeError> {
    library::format::regular_file(path).map_err(|e| {
        BakeError::Input(format!(
            "{flag} {}: {e}; give the path of a file",
            shown(&path.display().to_string())
        ))
    })
}

/// [`input_file`] for every `(flag, path)`.
pub fn input_files(inputs: &[(&str, &Path)]) -> Result<(), BakeError> {
    inputs.iter().try_for_each(|(flag, p)| input_file(flag, p))
}

/// An advisory lock on an output file and its checkpoint, held while a command writes them: a
/// second `ocp-bake` on the same output is refused at once instead of taking the first one's
/// checkpoint for an interrupted bake's. The lock is on a hidden file beside the output
/// (`.NAME.lock`, holding the writer's process id), since the output and the checkpoint are
/// replaced by renames and so cannot carry a lock themselves. It is released (and the file
/// removed) when this value drops; a killed process releases it too, as the kernel drops the
/// locks of a closed file. It is std's `File::try_lock` (flock on Unix, LockFileEx on
/// Windows; stable since Rust 1.89), so no crate is added for it.
#[derive(Debug)]
pub struct OutputLock {
    file: File,
    path: PathBuf,
}

/// The lock file of `out`: `.NAME.lock` in its folder.
pub fn lock_path(out: &Path) -> PathBuf {
    let name = out
        .file_name()
        .map_or_else(|| "out".to_string(), |n| n.to_string_lossy().into_owned());
    crate::output::folder_of(out).join(format!(".{name}.lock"))
}

impl OutputLock {
    /// Takes the lock of `out` (named by `flag` in messages), or fails with one line naming the
    /// process that holds it. Where the file system has no locks, the command goes on unlocked.
    pub fn acquire(out: &Path, flag: &str) -> Result<Self, BakeError> {
        let path = lock_path(out);
        let shown_out = shown(&out.display().to_string());
        // A holder removes the file before it unlocks, so a lock taken on a file that is no
        // longer at `path` is worthless: try again on the new one.
        for _ in 0..8 {
            let mut file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(|e| {
                    BakeError::Input(format!(
                        "{flag} {shown_out}: cannot create the lock file {} ({e}); check the folder's permissions",
                        shown(&path.display().to_string())
                    ))
                })?;
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    let mut holder = String::new();
                    let _ = file.read_to_string(&mut holder);
                    let who = match holder.trim().parse::<u32>() {
                        Ok(pid) => format!("another ocp-bake (process {pid})"),
                        Err(_) => "another ocp-bake".to_string(),
                    };
                    return Err(BakeError::Input(format!(
                        "{flag} {shown_out}: {who} is writing this file and its checkpoint (lock {}); wait for it to end, or pick another {flag}",
                        shown(&path.display().to_string())
                    )));
                }
                // No locks here (some network file systems): as before locks existed.
                Err(std::fs::TryLockError::Error(_)) => return Ok(Self { file, path }),
            }
            if !same_inode(&file, &path) {
                continue;
            }
            // The holder's id, for the message a second writer shows; best effort.
            let _ = file
                .set_len(0)
                .and_then(|()| file.rewind())
                .and_then(|()| writeln!(file, "{}", std::process::id()));
            return Ok(Self { file, path });
        }
        Err(BakeError::Internal(format!(
            "{flag} {shown_out}: the lock file {} keeps being replaced; is another program removing it?",
            shown(&path.display().to_string())
        )))
    }
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        // Removed while still locked, so that a waiting writer sees a new file (see acquire).
        let _ = std::fs::remove_file(&self.path);
        let _ = self.file.unlock();
    }
}

/// Whether the open `file` is still the one at `path`.
fn same_inode(file: &File, path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (file.metadata(), std::fs::metadata(path)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = (file, path);
        true
    }
}

/// Whether two paths name the same file: the same canonical path, or (where both exist) the
/// same device and inode, so symlinks, `..` detours and hard links are all caught. A path that
/// does not exist yet is compared through its canonical folder and its file name.
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return ma.dev() == mb.dev() && ma.ino() == mb.ino();
        }
    }
    match (canonical(a), canonical(b)) {
        (Some(ca), Some(cb)) => ca == cb,
        _ => false,
    }
}

/// The canonical form of `path`; for a missing file, its canonical folder joined with its name.
fn canonical(path: &Path) -> Option<std::path::PathBuf> {
    if let Ok(c) = std::fs::canonicalize(path) {
        return Some(c);
    }
    let name = path.file_name()?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    Some(std::fs::canonicalize(dir).ok()?.join(name))
}

/// Refuses any output that is the same file as an input or as another output (see
/// [`same_file`]), before any work: writing it would replace the input. `outputs` and
/// `inputs` pair each path with the flag that named it, for the message.
pub fn refuse_same_file(outputs: &[(&str, &Path)], inputs: &[(&str, &Path)]) -> Result<(), BakeError> {
    for (i, (oflag, out)) in outputs.iter().enumerate() {
        for (iflag, input) in inputs.iter().chain(&outputs[..i]) {
            if same_file(out, input) {
                return Err(BakeError::Input(format!(
                    "{oflag} {} is the same file as {iflag} {}: writing it would replace that file; \
                     name another output file",
                    shown(&out.display().to_string()),
                    shown(&input.display().to_string())
                )));
            }
        }
    }
    Ok(())
}

/// The checks of a bake's files before any work: the spec and the robot file are regular
/// files, neither is the output or its checkpoint, and no other `ocp-bake` writes the output
/// (the lock is held until the returned value drops). `robot` is `None` before the spec is
/// read (then only the spec is checked); any kind of bake calls this with its own files.
pub fn guard_files(config: &Path, robot: Option<&Path>, out: &Path) -> Result<Option<OutputLock>, BakeError> {
    let checkpoint = crate::checkpoint::path_for(out);
    let outputs = [("--out", out), ("--out's checkpoint", checkpoint.as_path())];
    let Some(robot) = robot else {
        input_file("--config", config)?;
        refuse_same_file(&outputs, &[("--config", config)])?;
        return Ok(None);
    };
    input_file("the spec's robot file", robot)?;
    refuse_same_file(
        &outputs,
        &[("--config", config), ("the spec's robot file", robot)],
    )?;
    crate::output::ensure_writable(out, "--out")?;
    OutputLock::acquire(out, "--out").map(Some)
}
