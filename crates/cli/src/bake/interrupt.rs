//! SIGINT and SIGTERM during a batch: counted, never acted on inside the handler.
//!
//! The handler (signal-hook's self-pipe iterator, on a thread of its own) only counts; the
//! batch loop polls the count between entries. The first signal stops the workers from taking
//! new entries and lets the ones in flight finish into the checkpoint; a second one stops at
//! once. A bake therefore never dies halfway through writing a file.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicI32, AtomicUsize, Ordering};

/// A termination signal the batch was asked to stop by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// SIGINT (Ctrl-C).
    Interrupt,
    /// SIGTERM (`kill`, a cluster scheduler's time limit).
    Terminate,
}

impl Signal {
    /// The signal's name.
    pub fn name(self) -> &'static str {
        match self {
            Signal::Interrupt => "SIGINT",
            Signal::Terminate => "SIGTERM",
        }
    }

    /// The exit code of a process that stopped on this signal: 128 + its number, as shells
    /// report a process the signal killed (130, 143).
    pub fn exit_code(self) -> i32 {
        match self {
            Signal::Interrupt => 130,
            Signal::Terminate => 143,
        }
    }

    #[cfg(unix)]
    fn from_raw(sig: i32) -> Option<Self> {
        match sig {
            signal_hook::consts::SIGINT => Some(Signal::Interrupt),
            signal_hook::consts::SIGTERM => Some(Signal::Terminate),
            _ => None,
        }
    }
}

/// How many termination signals have arrived, and the last one.
#[derive(Debug, Clone, Default)]
pub struct Interrupt {
    count: Arc<AtomicUsize>,
    last: Arc<AtomicI32>,
    released: Arc<AtomicBool>,
}

impl Interrupt {
    /// A token no signal ever reaches (for callers that install no handler).
    pub fn never() -> Self {
        Self::default()
    }

    /// Installs the handler for SIGINT and SIGTERM for the rest of the process. Where signals
    /// cannot be caught (not Unix, or the registration fails) the default action stays, which
    /// still never corrupts a library: every file is written through a rename.
    pub fn install() -> Self {
        let me = Self::default();
        #[cfg(unix)]
        {
            use signal_hook::consts::{SIGINT, SIGTERM};
            if let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) {
                let (count, last, released) = (me.count.clone(), me.last.clone(), me.released.clone());
                let spawned = std::thread::Builder::new().name("signals".into()).spawn(move || {
                    for sig in signals.forever() {
                        if released.load(Ordering::SeqCst) {
                            // After the batch: what the signal would have done unhandled.
                            let _ = signal_hook::low_level::emulate_default_handler(sig);
                        }
                        last.store(sig, Ordering::SeqCst);
                        count.fetch_add(1, Ordering::SeqCst);
                    }
                });
                if spawned.is_err() {
                    eprintln!(
                        "ocp-bake: warning: cannot watch for SIGINT/SIGTERM; an interrupt stops without a checkpoint"
                    );
                }
            }
        }
        me
    }

    /// Gives SIGINT and SIGTERM their default action back (ending the process) once the batch
    /// is over, so that a signal during the final write is not swallowed; that write is a
    /// rename, so a library is never left half-written.
    pub fn release(&self) {
        self.released.store(true, Ordering::SeqCst);
    }

    /// How many SIGINT/SIGTERM have arrived.
    pub fn count(&self) -> usize {
        self.count.load(Ordering::SeqCst)
    }

    /// The last signal that arrived, if any.
    pub fn signal(&self) -> Option<Signal> {
        if self.count() == 0 {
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

    /// Records a signal as if it had arrived (for tests of the batch loop).
    pub fn raise(&self, signal: Signal) {
        #[cfg(unix)]
        self.last.store(
            match signal {
                Signal::Interrupt => signal_hook::consts::SIGINT,
                Signal::Terminate => signal_hook::consts::SIGTERM,
            },
            Ordering::SeqCst,
        );
        #[cfg(not(unix))]
        let _ = signal;
        self.count.fetch_add(1, Ordering::SeqCst);
    }
}
