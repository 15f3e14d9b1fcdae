//! The online stage as a program uses it: one robot and one open library, queried many
//! times (paper §IV-V, end to end).
//!
//! A [`Session`] holds the robot, the open [`LibraryFile`] and the robot's
//! [`WorkspaceConstants`] (the library's stored ones, or computed once when it has none):
//! explicit values, shared by every checker it builds. [`Session::answer`] runs one
//! [`Request`]: it selects the entry (nearest by the selection metric, or given), reads and
//! prepares that entry once (later queries on it reuse it), retargets the goal once and
//! checks the deformed motion; when the check fails it runs the fallbacks of the request's
//! [`FallbackPlan`] and re-checks the accepted parameters, so that the [`Answer`] always
//! describes the motion that may be started (or the failed base query).
//!
//! ```
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! # let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
//! use deform::{Goal, Request, Session};
//! let arm = robot::Planar3::from_spec(&robot::RobotSpec::from_file(&root.join("configs/planar3.toml"))?);
//! let lib = library::LibraryFile::open_for_robot(
//!     &root.join("trajectories/planar3.lib"),
//!     &arm.fingerprint(),
//!     &arm.name,
//! )?;
//! let session = Session::new(arm, lib); // the library's stored constants: no analysis
//! for t_h in [1.0, 1.1, 1.2] {
//!     let goal = Goal::to_end([-0.23, 0.56, 0.64, -0.53, 0.66, 0.03]).with_motion_time(t_h);
//!     let answer = session.answer(&Request::new(goal))?;
//!     let entry = &session.library().outline(answer.entry).unwrap().name;
//!     println!("t_h {t_h} s: entry {entry}, feasible {}", answer.report.feasible);
//!     assert!(answer.report.feasible, "the paper-deform goal (docs/method.md §4), slowed down, stays feasible");
//! }
//! # Ok(())
//! # }
//! ```

use crate::check::{Checker, Report, Settings};
use crate::constants::{self, WorkspaceConstants};
use crate::error::DeformError;
use crate::fallback::{FallbackOutcome, FallbackPlan, run_fallbacks};
use crate::lte::{Deformed, Goal};
use crate::select::nearest_entry;
use crate::stored::StoredTrajectory;
use library::{Entry, LibraryError, LibraryFile};
use robot::Planar3;
use std::sync::{Arc, OnceLock};

/// One query of a [`Session`]: the goal, which entry to deform, the checker's settings and
/// the fallbacks to try when the check fails. Built by [`Request::new`] and the setters.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// New boundary states and motion time (missing ones: the entry's, time-scaled).
    pub goal: Goal,
    /// The library entry to deform by index; `None`: the nearest solved one
    /// ([`nearest_entry`], which needs the goal's end state).
    pub entry: Option<usize>,
    /// Checker settings (K, gains, d_bar, bound kind, bisection).
    pub settings: Settings,
    /// The remedies to try, in order, when the check fails (an empty plan: none).
    pub fallbacks: FallbackPlan,
}

impl Request {
    /// A request for `goal` on the nearest entry, with the default settings and the paper's
    /// fallbacks ([`FallbackPlan::paper`]).
    pub fn new(goal: Goal) -> Self {
        Self {
            goal,
            entry: None,
            settings: Settings::default(),
            fallbacks: FallbackPlan::default(),
        }
    }

    /// Deforms library entry `index` instead of the nearest one.
    pub fn entry(mut self, index: usize) -> Self {
        self.entry = Some(index);
        self
    }

    /// Sets the checker's settings.
    pub fn settings(mut self, settings: Settings) -> Self {
        self.settings = settings;
        self
    }

    /// Sets the fallbacks.
    pub fn fallbacks(mut self, plan: FallbackPlan) -> Self {
        self.fallbacks = plan;
        self
    }
}

/// How the answered entry was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Selection {
    /// The nearest solved entry ([`nearest_entry`]).
    Nearest,
    /// Given by the request.
    Given,
    /// Accepted by a fallback (the entry it rescued the motion with).
    Fallback,
}

/// The answer to one [`Request`]: the deformed motion as finally checked and its report.
///
/// After a rescue by a fallback, `request` is the accepted query (its entry, every boundary
/// state and t_h explicit, its gains and K) and `report` its full check; `fallback` says
/// what was tried.
#[derive(Debug)]
pub struct Answer<'s> {
    /// The library entry deformed.
    pub entry: usize,
    /// How it was chosen.
    pub selection: Selection,
    /// The request as checked.
    pub request: Request,
    /// The checker of that request (the settings, gains and constants it used).
    pub checker: Checker,
    /// The deformed motion (borrowing the session's prepared entry).
    pub deformed: Deformed<'s>,
    /// The check's report and verdict.
    pub report: Report,
    /// What the fallbacks did, when the base check failed and the plan had steps.
    pub fallback: Option<FallbackOutcome>,
}

/// Why a request has no answer.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// The library could not read an entry (a damaged payload, a read error).
    #[error("{0}")]
    Library(#[from] LibraryError),
    /// The query on library entry `entry` is malformed (goal, motion time, settings) or the
    /// entry cannot be deformed.
    #[error("entry `{entry}`: {source}")]
    Deform {
        /// The entry's name.
        entry: String,
        /// Why.
        source: DeformError,
    },
    /// No entry is solved, so there is nothing to deform.
    #[error("the library has no solved entry to deform")]
    NoSolvedEntry,
    /// The nearest entry is asked for without an end state to be near to.
    #[error("choosing the nearest entry needs the goal's end state")]
    NoGoalEnd,
    /// The requested entry index is not in the library.
    #[error("entry index {index} is outside the library ({len} entries)")]
    NoSuchEntry {
        /// The index asked for.
        index: usize,
        /// Entries in the library.
        len: usize,
    },
    /// The fallbacks could not run (an invalid plan).
    #[error("fallbacks: {0}")]
    Fallbacks(DeformError),
    /// A fallback's accepted parameters failed their re-check: a bug of the fallbacks.
    #[error("a fallback's accepted parameters did not pass when re-checked; this is a bug")]
    RescueNotConfirmed,
}

/// A robot, its open library and its workspace constants: open once, answer many
/// [`Request`]s (see the docs of the `session` module).
#[derive(Debug)]
pub struct Session {
    arm: Planar3,
    library: LibraryFile,
    constants: Arc<WorkspaceConstants>,
    /// Each entry prepared for deformation on first use (read and verified once).
    stored: Vec<OnceLock<StoredTrajectory>>,
    /// Every entry, read and verified when the fallbacks first need them.
    entries: OnceLock<Vec<Entry>>,
}

impl Session {
    /// A session on `library` (opened for `arm`: [`LibraryFile::open_for_robot`]) with the
    /// workspace constants it stores, or, when it stores none of this build's analysis
    /// ([`constants::is_current`]), computed now (a few tenths of a second).
    pub fn new(arm: Planar3, library: LibraryFile) -> Self {
        let constants = constants::stored_or_computed(library.constants(), &arm);
        Self::with_constants(arm, library, Arc::new(constants))
    }

    /// A session with the given workspace constants (they must belong to `arm`).
    pub fn with_constants(arm: Planar3, library: LibraryFile, constants: Arc<WorkspaceConstants>) -> Self {
        let stored = (0..library.len()).map(|_| OnceLock::new()).collect();
        Self {
            arm,
            library,
            constants,
            stored,
            entries: OnceLock::new(),
        }
    }

    /// The robot.
    pub fn arm(&self) -> &Planar3 {
        &self.arm
    }

    /// The open library.
    pub fn library(&self) -> &LibraryFile {
        &self.library
    }

    /// The workspace constants every checker of this session uses.
    pub fn constants(&self) -> &Arc<WorkspaceConstants> {
        &self.constants
    }

    /// A checker with `settings` on this session's robot and constants.
    pub fn checker(&self, settings: Settings) -> Result<Checker, DeformError> {
        Checker::new(&self.arm, settings, self.constants.clone())
    }

    /// Entry `index` prepared for deformation: read, verified and prepared on first use.
    pub fn stored(&self, index: usize) -> Result<&StoredTrajectory, SessionError> {
        let cell = self.stored.get(index).ok_or(SessionError::NoSuchEntry {
            index,
            len: self.library.len(),
        })?;
        if let Some(s) = cell.get() {
            return Ok(s);
        }
        let entry = self.library.entry(index)?;
        let s = StoredTrajectory::from_entry(&entry).map_err(|source| SessionError::Deform {
            entry: entry.name.clone(),
            source,
        })?;
        Ok(cell.get_or_init(|| s))
    }

    /// Every entry of the library, read and verified once (what the fallbacks rank).
    pub fn entries(&self) -> Result<&[Entry], SessionError> {
        if let Some(e) = self.entries.get() {
            return Ok(e);
        }
        let all = self.library.entries()?;
        Ok(self.entries.get_or_init(|| all))
    }

    /// The entry `request` asks for, and how it was chosen.
    fn select(&self, request: &Request) -> Result<(usize, Selection), SessionError> {
        match request.entry {
            Some(i) if i < self.library.len() => Ok((i, Selection::Given)),
            Some(index) => Err(SessionError::NoSuchEntry {
                index,
                len: self.library.len(),
            }),
            None => {
                let end = request.goal.end.ok_or(SessionError::NoGoalEnd)?;
                nearest_entry(self.library.outlines(), &end, request.goal.start.as_ref())
                    .map(|i| (i, Selection::Nearest))
                    .ok_or(SessionError::NoSolvedEntry)
            }
        }
    }

    /// The check of `request` on entry `entry`: one retarget, one full check.
    fn check(
        &self,
        entry: usize,
        selection: Selection,
        request: Request,
    ) -> Result<Answer<'_>, SessionError> {
        let stored = self.stored(entry)?;
        let name = || {
            self.library
                .outline(entry)
                .map_or_else(String::new, |o| o.name.clone())
        };
        let deform_err = |source| SessionError::Deform {
            entry: name(),
            source,
        };
        let checker = self.checker(request.settings.clone()).map_err(deform_err)?;
        let deformed = checker.retarget(stored, &request.goal).map_err(deform_err)?;
        let mut report = Report::default();
        checker.check_deformed(&deformed, &mut report);
        Ok(Answer {
            entry,
            selection,
            request,
            checker,
            deformed,
            report,
            fallback: None,
        })
    }

    /// Answers one request: select, retarget, check and, when the check fails and the plan
    /// has steps, the fallbacks (paper §V, end) with the accepted parameters re-checked.
    pub fn answer(&self, request: &Request) -> Result<Answer<'_>, SessionError> {
        let (entry, selection) = self.select(request)?;
        let base = self.check(entry, selection, request.clone())?;
        if base.report.feasible || request.fallbacks.steps.is_empty() {
            return Ok(base);
        }
        // the fallbacks rank and deform other entries: only now is the whole library read
        // (every entry verified, so a damaged one stops them with its name)
        let entries = self.entries()?;
        let outcome = run_fallbacks(
            &self.arm,
            &self.constants,
            entries,
            entry,
            &request.goal,
            &request.settings,
            &request.fallbacks,
        )
        .map_err(SessionError::Fallbacks)?;
        let mut answer = match (&outcome.accepted, outcome.rescued_by) {
            (Some(a), Some(_)) => {
                // the accepted parameters, checked in full as a query of their own: every
                // output then shows the motion that may be started
                let rescued = Request {
                    goal: Goal {
                        start: outcome.goal.start,
                        end: outcome.goal.end.or(request.goal.end),
                        motion_time: Some(a.motion_time),
                    },
                    entry: Some(a.entry),
                    settings: request.settings.clone().gains(a.gains).segments(a.segments),
                    fallbacks: request.fallbacks.clone(),
                };
                let answer = self.check(a.entry, Selection::Fallback, rescued)?;
                if !answer.report.feasible {
                    return Err(SessionError::RescueNotConfirmed);
                }
                answer
            }
            _ => base,
        };
        answer.fallback = Some(outcome);
        Ok(answer)
    }
}
