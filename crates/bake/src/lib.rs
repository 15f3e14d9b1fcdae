//! The offline stage as a library: a bake spec ([`BakeSpec`]) is parsed and validated, each of
//! its problems ([`collocation::OcpProblem`]) is posed as the Hermite-Simpson NLP of the
//! paper's §III, (5)-(7), solved by [`sqp`] and turned into a [`library::Entry`]
//! ([`solve_entry`]); a [`Bake`] runs them in parallel with resume, shards and checkpoints and
//! writes the library; [`merge_files`] joins shards and [`check`] re-solves a library against
//! its spec.
//!
//! Nothing here knows a terminal or a signal: progress goes to a [`Progress`] the caller
//! implements, and a caller stops a batch through a [`Cancel`] token (the `ocp-bake` binary
//! sets it from its SIGINT/SIGTERM handler). Bake docs/method.md §3's `paper` problem:
//!
//! ```
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/paper.toml");
//! let spec = bake::BakeSpec::from_file(config.as_ref())?;
//! let dir = tempfile::tempdir()?;
//! let report = bake::Bake::new(&spec, dir.path().join("paper.lib")).jobs(1).run()?;
//! let entry = &report.library.entries[0];
//! assert_eq!(entry.status, library::EntryStatus::Solved);
//! println!("{}: J = {}", entry.name, entry.solve.objective);
//! # Ok(())
//! # }
//! ```

pub mod batch;
pub mod check;
pub mod checkpoint;
pub mod guard;
pub mod joint;
pub mod limits;
pub mod merge;
pub mod output;
pub mod resume;
pub mod solve;
pub mod spec;

pub use batch::{
    Bake, BakeEnd, BakeReport, BakedEntry, BatchEnd, Cancel, Finished, FirstPass, NoProgress, Plan, Progress,
    Stopped, run_pool, solve_all, solve_with,
};
pub use check::{EntryCheck, OptimalityCheck, check_entries, check_optimality, check_structure};
pub use merge::merge_files;
pub use output::Shard;
pub use solve::{
    Guess, Outcome, TIE_REL, Timing, best_of, lowest_objective, solve_entry, solve_failure, solve_warm,
    warm_guess,
};
pub use spec::{BakeSpec, Neighbour, SolverConfig, SpecEntry, entry_hash, problem_hash, round_hash};

/// Why a bake, merge or check cannot go on. Every message is one line naming the problem and
/// the fix.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// The spec (or the robot file it names) is invalid: `file:line: key: problem; fix`.
    #[error("{0}")]
    Spec(String),
    /// Another input is unusable: the output path, a library to resume from or to merge.
    #[error("{0}")]
    Input(String),
    /// A bug, or a fault of the environment that no input causes (a worker thread died).
    #[error("{0}")]
    Internal(String),
}

/// A bake spec of either kind, told apart by the robot file it names: a chain overlay
/// (`robot::chain::is_chain_file`) gives a joint-space spec, anything else the planar3 one.
#[derive(Debug, Clone)]
pub enum AnySpec {
    /// A planar3 (task-space) spec.
    Task(BakeSpec),
    /// A serial-chain (joint-space) spec.
    Joint(joint::JointSpec),
}

impl AnySpec {
    /// Reads and validates a spec file of either kind.
    pub fn from_file(path: &std::path::Path) -> Result<AnySpec, BakeError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            BakeError::Spec(format!(
                "{}: cannot read the spec ({e}); check the path",
                path.display()
            ))
        })?;
        if joint::spec::names_chain(&text, path) {
            joint::JointSpec::from_toml(&text, path).map(AnySpec::Joint)
        } else {
            BakeSpec::from_toml(&text, path).map(AnySpec::Task)
        }
    }

    /// The spec's file.
    pub fn path(&self) -> &std::path::Path {
        match self {
            AnySpec::Task(s) => &s.path,
            AnySpec::Joint(s) => &s.path,
        }
    }

    /// The robot file the spec names.
    pub fn robot_path(&self) -> &std::path::Path {
        match self {
            AnySpec::Task(s) => &s.robot_path,
            AnySpec::Joint(s) => &s.robot_path,
        }
    }
}
