//! One query: open a [`deform::Session`] on the robot and the library, name the entry, ask
//! the session (which selects, deforms, checks and runs the fallbacks); and the header facts
//! (entry, distance, deformation size, grid) both outputs print.

use super::config::{DeformConfig, EntryChoice};
use crate::common::CliError;
use deform::{Answer, Report, Session};
use library::LibraryFile;
pub use query::{
    DeformationInfo, EntryInfo, GridInfo, Header, LibraryInfo, QueryInfo, RobotInfo, deform_error,
    load_library, pose_message,
};
use robot::Planar3;
use std::path::Path;

/// A checked query: what the outputs, the simulation, the plot and --emit work on.
pub struct Query<'s> {
    /// Where the robot came from, as the header names it (the --robot file, or the
    /// library's own).
    pub robot_source: String,
    /// The robot, the open library and its constants.
    pub session: &'s Session,
    /// The session's answer: the motion as finally checked (after a rescue, the accepted
    /// one), its report and what the fallbacks did.
    pub answer: Answer<'s>,
    /// Header facts.
    pub header: Header,
}

/// The session of `cfg`: the robot, the boundary poses checked against it (a goal the arm
/// cannot reach is the user's to fix, whatever the library), the library opened for it.
pub fn open_session(cfg: &DeformConfig) -> Result<(Session, String), CliError> {
    Ok(query::open_session(
        cfg.robot.as_deref(),
        &cfg.library,
        &cfg.goal,
        cfg.start.as_ref(),
    )?)
}

/// The entry --entry names (name first, then index; a failed one refused), or `None` for the
/// nearest solved one, which the session chooses.
fn select(cfg: &DeformConfig, lib: &LibraryFile) -> Result<Option<usize>, CliError> {
    match &cfg.entry {
        EntryChoice::Nearest => Ok(None),
        EntryChoice::Index(i) if *i < lib.len() => Ok(Some(*i)),
        EntryChoice::Index(i) => Err(CliError::internal(format!(
            "entry index {i} is outside the library"
        ))),
        EntryChoice::Named(name) => Ok(Some(query::select_entry(lib, &cfg.library, name)?)),
    }
}

/// Runs the query of `cfg` on `session` up to the report and the fallbacks (no simulation,
/// plot or file output).
pub fn run_query<'s>(
    cfg: &DeformConfig,
    session: &'s Session,
    robot_source: &str,
) -> Result<Query<'s>, CliError> {
    let request = deform::Request {
        goal: cfg.goal(),
        entry: select(cfg, session.library())?,
        settings: cfg.settings.clone(),
        fallbacks: cfg.fallbacks.clone(),
    };
    let (answer, header) = query::answer(session, &request, Path::new(robot_source), &cfg.library)?;
    Ok(Query {
        robot_source: robot_source.to_string(),
        session,
        answer,
        header,
    })
}

impl Query<'_> {
    /// The robot.
    pub fn arm(&self) -> &Planar3 {
        self.session.arm()
    }

    /// The check's report.
    pub fn report(&self) -> &Report {
        &self.answer.report
    }

    /// Knots of the superimposed grid: every interval's start and the last end.
    pub fn knots(&self) -> Vec<f64> {
        let r = self.report();
        let mut k: Vec<f64> = r.intervals.iter().map(|i| i.t0).collect();
        k.push(r.intervals.last().map_or(0.0, |i| i.t1));
        k
    }
}
