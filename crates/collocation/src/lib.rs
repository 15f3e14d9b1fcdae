//! The offline stage of the paper (§III): the optimal control problem (3) in task-space state,
//! transcribed by Hermite-Simpson direct collocation ((5)-(7), SPEC §3) into a sparse NLP that
//! [`sqp`] solves, with exact first and second derivatives from the generic robot model through
//! num-dual.
//!
//! ```ignore
//! let arm = robot::Planar3::from_spec(&robot::RobotSpec::from_file("configs/planar3.toml")?);
//! let nlp = collocation::Collocation::new(arm, collocation::OcpProblem::paper())?;
//! let sol = nlp.solve(sqp::SqpSettings::default())?;
//! assert!(sol.is_solved(1e-8));
//! let traj = sol.trajectory.unwrap(); // t, x, xd, xdd, tau at the nodes
//! ```

// Index loops mirror the subscripts of the formulas they implement.
#![allow(clippy::needless_range_loop)]

mod nlp;
mod point;
mod problem;
mod solution;

pub use nlp::Collocation;
pub use problem::{CostKind, DEFAULT_INTERVALS, FREE_TF_FACTORS, OcpProblem, ProblemError, State};
pub use solution::{NodeTrajectory, OcpSolution, Residuals, SolveError, solve_ocp};

#[cfg(test)]
mod tests;
