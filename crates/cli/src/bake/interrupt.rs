//! SIGINT, SIGTERM and SIGHUP during a batch: counted, never acted on inside the handler.
//!
//! The handler (signal-hook's self-pipe iterator, on a thread of its own) only records the
//! signal and passes it on as a [`bake::Cancel`] request, which the batch loop polls between
//! entries. The first signal stops the workers from taking new entries and lets the ones in
//! flight finish into the checkpoint; a second one stops at once. A bake therefore never dies
//! halfway through writing a file.
//!
//! SIGHUP (the terminal or the ssh session went away) is a stop request like SIGTERM. While
//! the batch runs SIGPIPE is ignored, so that a progress stream that closes (`2>&1 | head`)
//! fails the progress writes, which are dropped, instead of killing the bake with its
//! unsaved entries; the batch goes on and writes its library.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

/// A termination signal the batch was asked to stop by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// SIGINT (Ctrl-C).
    Interrupt,
    /// SIGTERM (`kill`, a cluster scheduler's time limit).
    Terminate,
    /// SIGHUP (the terminal closed, an ssh session dropped).
    Hangup,
}

impl Signal {
    /// The signal's name.
    pub fn name(self) -> &'static str {
        match self {
            Signal::Interrupt => "SIGINT",
            Signal::Terminate => "SIGTERM",
            Signal::Hangup => "SIGHUP",
        }
    }

    /// The exit code of a process that stopped on this signal: 128 + its number, as shells
    /// report a process the signal killed (130, 143, 129).
    pub fn exit_code(self) -> i32 {
        match self {
            Signal::Interrupt => 130,
            Signal::Terminate => 143,
            Signal::Hangup => 129,
        }
    }

    #[cfg(unix)]
    fn from_raw(sig: i32) -> Option<Self> {
        match sig {
            signal_hook::consts::SIGINT => Some(Signal::Interrupt),
            signal_hook::consts::SIGTERM => Some(Signal::Terminate),
            signal_hook::consts::SIGHUP => Some(Signal::Hangup),
            _ => None,
        }
    }
}

/// The termination signals that have arrived: each one a request on [`Interrupt::cancel`],
/// and the last one.
#[derive(Debug, Clone, Default)]
pub struct Interrupt {
    cancel: bake::Cancel,
    last: Arc<AtomicI32>,
    released: Arc<AtomicBool>,
}

impl Interrupt {
    /// Installs the handler for SIGINT, SIGTERM and SIGHUP for the rest of the process, and
    /// ignores SIGPIPE until [`release`](Self::release). Where signals cannot be caught (not
    /// Unix, or the registration fails) the default action stays, which still never corrupts
    /// a library: every file is written through a rename.
    pub fn install() -> Self {
        let me = Self::default();
        #[cfg(unix)]
        {
            use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
            crate::common::ignore_sigpipe();
            if let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) {
                let (cancel, last, released) = (me.cancel.clone(), me.last.clone(), me.released.clone());
                let spawned = std::thread::Builder::new().name("signals".into()).spawn(move || {
                    for sig in signals.forever() {
                        if released.load(Ordering::SeqCst) {
                            // After the batch: what the signal would have done unhandled.
                            let _ = signal_hook::low_level::emulate_default_handler(sig);
                        }
                        last.store(sig, Ordering::SeqCst);
                        cancel.request();
                    }
                });
                if spawned.is_err() {
                    crate::common::note(
                        "ocp-bake: warning: cannot watch for SIGINT/SIGTERM/SIGHUP; an interrupt stops without a checkpoint",
                    );
                }
            }
        }
        me
    }

    /// Gives SIGINT, SIGTERM and SIGHUP their default action back (ending the process) once
    /// the batch is over, so that a signal during the final write is not swallowed; that write
    /// is a rename, so a library is never left half-written. SIGPIPE gets its default back too:
    /// a report piped into a closed `head` ends the process quietly, as C tools do.
    pub fn release(&self) {
        self.released.store(true, Ordering::SeqCst);
        crate::common::default_sigpipe();
    }

    /// The token the batch polls: one request per SIGINT/SIGTERM/SIGHUP.
    pub fn cancel(&self) -> &bake::Cancel {
        &self.cancel
    }

    /// The last signal that arrived, if any.
    pub fn signal(&self) -> Option<Signal> {
        if self.cancel.requests() == 0 {
            return None;
        }
        #[cfg(unix)]
        {
            Signal::from_raw(self.last.load(Ordering::SeqCst)).or(Some(Signal::Interrupt))
        }
        #[cfg(not(unix))]
        {
            Some(Signal::Interrupt)
        }
    }
}
