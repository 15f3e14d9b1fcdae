//! What both binaries share: exit codes, one-line errors, parsing of number lists.

pub use query::{fmt_given, fmt_num, shown};
use std::fmt;
use std::path::Path;

/// Exit code: success (for `deform`: the motion is feasible).
pub const EXIT_OK: i32 = 0;
/// Exit code: an internal error (a bug or an environment fault the user cannot fix by input).
pub const EXIT_INTERNAL: i32 = 1;
/// Exit code: bad input (flags, config, goal, library file).
pub const EXIT_INPUT: i32 = 2;
/// Exit code of `deform`: the motion is infeasible (or a check failed).
pub const EXIT_INFEASIBLE: i32 = 3;
/// Exit code of `ocp-bake`: `check` found drift, or a bake had failed entries (all of them, or
/// any with `--strict`). The same value as [`EXIT_INFEASIBLE`]: "the answer is no".
pub const EXIT_FAILED: i32 = 3;

/// An error that ends a command: one line for the user and the exit code it maps to.
#[derive(Debug)]
pub struct CliError {
    /// Exit code ([`EXIT_INPUT`] or [`EXIT_INTERNAL`], or a command's own).
    pub code: i32,
    /// One line that names the problem and the fix.
    pub message: String,
}

impl CliError {
    /// Bad input: exit code 2.
    pub fn input(message: impl Into<String>) -> Self {
        CliError {
            code: EXIT_INPUT,
            message: message.into(),
        }
    }
    /// Internal fault: exit code 1.
    pub fn internal(message: impl Into<String>) -> Self {
        CliError {
            code: EXIT_INTERNAL,
            message: message.into(),
        }
    }
}

impl From<bake::BakeError> for CliError {
    fn from(e: bake::BakeError) -> Self {
        match e {
            bake::BakeError::Spec(m) | bake::BakeError::Input(m) => CliError::input(m),
            bake::BakeError::Internal(m) => CliError::internal(m),
        }
    }
}

impl From<query::QueryError> for CliError {
    fn from(e: query::QueryError) -> Self {
        match e.kind {
            query::ErrorKind::Input => CliError::input(e.message),
            query::ErrorKind::Internal => CliError::internal(e.message),
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

/// Restores the default action of SIGPIPE (end the process quietly), as C tools have it.
///
/// Rust starts programs with SIGPIPE ignored, so `ocp-bake info LIB | head` made `println!`
/// panic on the closed pipe. Called first thing in both binaries.
pub fn default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: called at the start of main, before any thread exists; SIG_DFL is a valid
    // disposition for SIGPIPE and no handler of ours is replaced.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// Ignores SIGPIPE, so that a write to a closed pipe fails (and is dropped, for progress
/// lines: [`note`]) instead of ending the process: a bake calls it first, so that `2>&1 | head`
/// never kills it with its work unsaved; the batch's end gives the default back
/// ([`default_sigpipe`]) for the report.
pub fn ignore_sigpipe() {
    #[cfg(unix)]
    // SAFETY: SIG_IGN is a valid disposition for SIGPIPE and no handler of ours is replaced.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_IGN);
    }
}

/// Runs a command body and turns its result into a process exit, printing errors as one
/// line on stderr prefixed with the program name.
pub fn exit_with(program: &str, result: Result<i32, CliError>) -> ! {
    match result {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            use std::io::Write;
            // unchecked on purpose: when stderr cannot take the line, the exit code still tells
            let _ = writeln!(std::io::stderr(), "{program}: error: {}", one_line(&e.message));
            std::process::exit(e.code)
        }
    }
}

/// A message as one terminal line: newlines become blanks and every other control character
/// (an ANSI escape, NUL) is escaped as in Rust (`\u{1b}`), so that a name read from a file can
/// neither forge lines nor drive the terminal. Backslashes stay as they are (Windows paths).
pub fn one_line(message: &str) -> String {
    let mut s = String::with_capacity(message.len());
    for c in message.chars() {
        match c {
            '\n' | '\r' => s.push(' '),
            c if c.is_control() => s.extend(c.escape_debug()),
            c => s.push(c),
        }
    }
    s
}

/// Writes a progress line or a note to stderr, ignoring a failure: a lost progress line (a
/// full disk, a closed pipe, a dropped terminal) must never stop the work it reports on.
pub fn note(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "{}", one_line(line));
}

/// Appends one formatted line to a report being built in a `String`, which is then printed
/// at once and checked by [`print_out`]: `outln!(out, "{} entries", n)`.
#[macro_export]
macro_rules! outln {
    ($buf:expr) => {
        $buf.push('\n')
    };
    ($buf:expr, $($arg:tt)*) => {{
        use std::fmt::Write as _;
        // writing to a String cannot fail
        let _ = writeln!($buf, $($arg)*);
    }};
}

/// Parses `n` comma-separated finite numbers, e.g. a goal `-0.23,0.56,0.64,-0.53,0.66,0.03`.
pub fn parse_numbers<const N: usize>(flag: &str, text: &str) -> Result<[f64; N], CliError> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != N {
        return Err(CliError::input(format!(
            "{flag} takes {N} comma-separated numbers, got {} in `{text}`",
            parts.len()
        )));
    }
    let mut out = [0.0; N];
    for (i, p) in parts.iter().enumerate() {
        let v: f64 = p
            .parse()
            .map_err(|_| CliError::input(format!("{flag}: `{p}` (number {}) is not a number", i + 1)))?;
        if !v.is_finite() {
            return Err(CliError::input(format!(
                "{flag}: number {} is `{p}`; give a finite number",
                i + 1
            )));
        }
        out[i] = v;
    }
    Ok(out)
}

/// Loads and validates a robot file.
pub fn load_robot(path: &Path) -> Result<robot::Planar3, CliError> {
    Ok(query::load_robot(path)?)
}

/// Lower-case hex of `bytes` (fingerprints and hashes in listings and files).
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// A finite f64 in the shortest form that reads back to the same value, as JSON prints it
/// (`-3.018938434339382e-16`, not Rust's positional `-0.00000000000000030189...`).
pub fn num(x: f64) -> String {
    serde_json::Value::from(x).to_string()
}

/// A CSV field (RFC 4180): quoted when it holds a comma, a quote or a line break, quotes doubled.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Parses one finite number, e.g. `--time 1.0`; NaN and infinities are refused by name.
pub fn parse_number(flag: &str, text: &str) -> Result<f64, CliError> {
    let t = text.trim();
    let v: f64 = t.parse().map_err(|_| {
        CliError::input(format!(
            "{flag}: `{text}` is not a number; give one number, e.g. {flag} 1.0"
        ))
    })?;
    if !v.is_finite() {
        return Err(CliError::input(format!(
            "{flag} is `{text}`; give a finite number"
        )));
    }
    Ok(v)
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename, so a
/// reader never sees a partial file and a failure leaves any previous file intact.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    write_atomic_with(path, |f| f.write_all(bytes))
}

/// [`write_atomic`] for content streamed by `fill` into the temporary file (which it may wrap
/// in a buffer; it must flush it): the file is synced and renamed only when `fill` succeeds,
/// and removed otherwise.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other("the path names no file"))?;
    let tmp = dir.join(format!(".{}.{}.tmp", name.to_string_lossy(), std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        fill(&mut f)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

pub use query::entry_index;

pub use ::bake::guard::{refuse_same_file, same_file};

/// Whether stdout was open when the process started. The Rust runtime reopens a closed
/// stdout (`>&-`) on /dev/null before `main` (read-write, which no shell redirection does), and
/// then drops every write silently: such a stdout counts as closed, so the report is never
/// lost without a word.
pub fn stdout_open() -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::{FileTypeExt, MetadataExt};
        // SAFETY: F_GETFL only queries the descriptor's status flags.
        let flags = unsafe { libc::fcntl(1, libc::F_GETFL) };
        if flags == -1 {
            return false;
        }
        if flags & libc::O_ACCMODE != libc::O_RDWR {
            return true;
        }
        let null = std::fs::metadata("/dev/null").ok();
        let out = std::fs::metadata("/proc/self/fd/1").ok();
        !matches!((null, out), (Some(n), Some(o))
            if o.file_type().is_char_device() && o.rdev() == n.rdev())
    }
    #[cfg(not(unix))]
    {
        true
    }
}

/// Writes `text` to stdout and flushes it; a failure (a full disk, an I/O error) is an
/// internal error (exit 1) naming what was lost. A closed pipe never gets here: SIGPIPE ends
/// the process first ([`default_sigpipe`]).
pub fn print_out(text: &str, what: &str) -> Result<(), CliError> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|e| CliError::internal(format!("cannot write {what} to stdout ({e}), so it is lost")))
}

/// Writes one line to stderr; a failure is an internal error like [`print_out`]'s.
pub fn print_err(line: &str, what: &str) -> Result<(), CliError> {
    use std::io::Write;
    let mut err = std::io::stderr().lock();
    writeln!(err, "{line}")
        .and_then(|()| err.flush())
        .map_err(|e| CliError::internal(format!("cannot write {what} to stderr ({e}), so it is lost")))
}
