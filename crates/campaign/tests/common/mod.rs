//! docs/method.md §3's `paper` problem solved in-process as a one-entry library: the campaign's
//! fallback when no library file exists yet (shared by the test and the example).

use library::{Library, SolveRecord};
use robot::Planar3;

/// Solves `paper` (N = 40, a few seconds) and wraps it as a library.
pub fn paper_library(arm: &Planar3) -> Result<Library, String> {
    let p = collocation::OcpProblem::paper();
    let sol = collocation::solve_ocp(arm, &p, sqp::SqpSettings::default().max_iter(2000))
        .map_err(|e| e.to_string())?;
    if !sol.is_solved(1e-8) {
        return Err(format!(
            "the paper problem did not solve: {:?}",
            sol.sqp.stats.status
        ));
    }
    let traj = sol.trajectory.clone().ok_or("the solution does not evaluate")?;
    let stats = &sol.sqp.stats;
    let record = SolveRecord {
        status: format!("{:?}", stats.status),
        sqp_iterations: stats.iterations as u32,
        qp_iterations: stats.qp_iterations as u32,
        objective: stats.objective,
        max_defect: sol.residuals.as_ref().map_or(f64::NAN, |r| r.max_equality()),
        kkt_residual: stats.kkt_residual,
    };
    let entry = campaign::entry_from_trajectory(arm, "paper", p, traj, record).map_err(|e| e.to_string())?;
    Ok(Library {
        robot_name: arm.name.clone(),
        robot_fingerprint: arm.fingerprint(),
        entries: vec![entry],
        constants: None,
        robot: None,
    })
}
