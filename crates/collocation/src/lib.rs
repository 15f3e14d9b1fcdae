//! The offline stage of the paper (§III): the optimal control problem (3) in task-space state,
//! transcribed by Hermite-Simpson direct collocation ((5)-(7), docs/method.md §3) into a sparse NLP that
//! [`sqp`] solves, with exact first and second derivatives from the generic robot model through
//! num-dual. [`joint`] is the same transcription with the state in joint space, for any
//! serial chain (`robot::Chain`; docs/method.md §7).
//!
//! ```no_run
//! use collocation::{Collocation, OcpProblem};
//! use robot::{Planar3, RobotSpec};
//! use sqp::SqpSettings;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let arm = Planar3::from_spec(&RobotSpec::from_file("configs/planar3.toml".as_ref())?);
//! let nlp = Collocation::new(arm, OcpProblem::paper())?;
//! let sol = nlp.solve(SqpSettings::default().max_iter(1000))?;
//! assert!(sol.is_solved(1e-8)); // docs/method.md §3: converged, defects <= 1e-8
//! let traj = sol.trajectory.expect("the solution evaluates"); // t, x, xd, xdd, tau at the nodes
//! println!("J = {}, {} nodes", sol.sqp.stats.objective, traj.t.len());
//! # Ok(())
//! # }
//! ```

// Index loops mirror the subscripts of the formulas they implement.
#![allow(clippy::needless_range_loop)]

mod jet;
pub mod joint;
mod nlp;
mod point;
mod problem;
mod solution;

pub use joint::{JointCollocation, JointProblem, JointResiduals, JointSolution, JointState, JointTrajectory};
pub use nlp::Collocation;
pub use problem::{BoundaryState, CostKind, DEFAULT_INTERVALS, FREE_TF_FACTORS, OcpProblem, ProblemError};
pub use solution::{OcpSolution, Residuals, SolveError, Trajectory, solve_ocp};

#[cfg(test)]
mod tests;
