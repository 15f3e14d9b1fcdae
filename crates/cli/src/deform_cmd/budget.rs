//! `--max-time`: a wall-clock budget for the whole query (selection, check, fallbacks and
//! simulation). Flags that each pass their own range can still combine into hours of work
//! (`--segments 65536 --split-depth 8 --split-tolerance 1e-300`), so a watchdog thread ends
//! the run with one line once the budget is spent. It is disarmed before any output is
//! written, so it never interrupts a file between its temporary name and its rename. Distinct
//! from a refinement budget inside the checker, which bounds evaluations, not seconds.

use crate::common::EXIT_INFEASIBLE;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// The flags of the task-space mode that ask for less work.
pub const LESS_WORK: &str =
    "a smaller --segments or --split-depth, a larger --split-tolerance, no --simulate";

/// A running budget; the phase under way, or `None` once disarmed.
pub struct Budget {
    phase: Arc<Mutex<Option<&'static str>>>,
}

impl Budget {
    /// Starts the watchdog: after `seconds`, unless disarmed, it prints why on stderr and ends
    /// the process with exit code 3 (the motion is not proven feasible, so it must not start).
    /// `less_work` names the flags that ask for less work, for the message.
    pub fn start(seconds: f64, less_work: &'static str) -> Budget {
        let phase = Arc::new(Mutex::new(Some("checking the motion")));
        let watched = Arc::clone(&phase);
        let spawned = std::thread::Builder::new()
            .name("deform-max-time".into())
            .spawn(move || {
                std::thread::sleep(Duration::from_secs_f64(seconds));
                // holding the lock while exiting: the main thread cannot disarm half-way
                let guard = watched.lock().unwrap_or_else(|e| e.into_inner());
                if let Some(what) = *guard {
                    use std::io::Write;
                    let _ = writeln!(
                        std::io::stderr(),
                        "deform: error: --max-time {seconds} s reached while {what}, so no report is printed and \
                         the motion is not proven feasible; raise --max-time, or ask for less work ({less_work})"
                    );
                    std::process::exit(EXIT_INFEASIBLE);
                }
            });
        // without a watchdog the run is merely unbounded, as before: not worth failing over
        drop(spawned);
        Budget { phase }
    }

    /// Names the phase now under way, for the message.
    pub fn enter(&self, what: &'static str) {
        let mut g = self.phase.lock().unwrap_or_else(|e| e.into_inner());
        if g.is_some() {
            *g = Some(what);
        }
    }

    /// Stops the watchdog before outputs are written.
    pub fn disarm(&self) {
        *self.phase.lock().unwrap_or_else(|e| e.into_inner()) = None;
    }
}
