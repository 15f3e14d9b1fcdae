//! From a joint-space solution vector to node arrays and residuals, and the solve entry points.

use super::{JointCollocation, JointTrajectory};
use crate::solution::SolveError;
use sqp::{EvalError, Nlp, SqpCache, SqpOptimizer, SqpSettings, SqpSolution};
use std::time::{Duration, Instant};

/// How well a joint-space solution vector satisfies the discretised problem.
#[derive(Debug, Clone, PartialEq)]
pub struct JointResiduals {
    /// Objective (Simpson's rule of (7)); NaN if the point cannot be evaluated.
    pub objective: f64,
    /// Largest Hermite-Simpson defect (max norm); infinite if the point cannot be evaluated.
    pub max_defect: f64,
    /// Largest boundary residual (max norm over start and end states).
    pub max_boundary: f64,
    /// max_j |tau_j,i| / tau_max,i per joint (at the nodes).
    pub torque_ratio: Vec<f64>,
    /// max_j |qdot_j,i| / v_max,i per joint (at the nodes).
    pub velocity_ratio: Vec<f64>,
}

impl JointResiduals {
    /// The larger of the defect and boundary residuals.
    pub fn max_equality(&self) -> f64 {
        self.max_defect.max(self.max_boundary)
    }
}

/// A solved (or attempted) joint-space OCP.
#[derive(Debug, Clone)]
pub struct JointSolution {
    /// The SQP's result: solution vector, multipliers, status and statistics.
    pub sqp: SqpSolution,
    /// Node arrays of the final iterate (`None` only if it cannot be evaluated).
    pub trajectory: Option<JointTrajectory>,
    /// Residuals of the final iterate.
    pub residuals: JointResiduals,
    /// Wall time of the solve (the SQP plus nothing else).
    pub elapsed: Duration,
}

impl JointSolution {
    /// Solved as for the task-space OCP (`OcpSolution::is_solved`): converged, every defect
    /// and boundary residual <= `defect_tol`, and not refused by the second-order check (a
    /// KKT point shown to be a saddle is no solution; see [`sqp::second_order`]).
    pub fn is_solved(&self, defect_tol: f64) -> bool {
        let saddle = self
            .sqp
            .stats
            .second_order
            .is_some_and(|c| c.verdict == sqp::SecondOrderVerdict::Saddle);
        self.sqp.stats.status.is_converged() && !saddle && self.residuals.max_equality() <= defect_tol
    }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

impl JointCollocation {
    /// Node arrays of the solution vector `z` (accelerations re-evaluated from the dynamics).
    pub fn trajectory(&self, z: &[f64]) -> Result<JointTrajectory, EvalError> {
        let (n, nn) = (self.dof(), self.intervals());
        let qdd = self.node_accelerations(z)?;
        let h = self.step();
        let pick = |o: usize| -> Vec<f64> {
            (0..=nn)
                .flat_map(|j| (0..n).map(move |i| (j, i)))
                .map(|(j, i)| z[self.var(j, o + i)])
                .collect()
        };
        Ok(JointTrajectory {
            dof: n,
            t: (0..=nn).map(|j| j as f64 * h).collect(),
            q: pick(0),
            qd: pick(n),
            qdd,
            tau: pick(2 * n),
        })
    }

    /// Defect and boundary residuals and the limit usage of `z`. The boundary residuals and
    /// the ratios need no dynamics; the objective and defects are NaN and infinite if the
    /// point cannot be evaluated.
    pub fn residuals(&self, z: &[f64]) -> JointResiduals {
        let (n, nn) = (self.dof(), self.intervals());
        let mut c = vec![0.0; self.n_eq()];
        let evaluated = self.constraints(z, &mut c).is_ok();
        let objective = self.objective(z).unwrap_or(f64::NAN);
        let ratio = |o: usize, limit: &dyn Fn(usize) -> f64| -> Vec<f64> {
            (0..n)
                .map(|i| {
                    (0..=nn)
                        .map(|j| z[self.var(j, o + i)].abs() / limit(i))
                        .fold(0.0, f64::max)
                })
                .collect()
        };
        let joints = &self.chain().model.joints;
        let max_boundary = max_abs(&c[2 * n * nn..]);
        JointResiduals {
            objective,
            max_defect: if evaluated {
                max_abs(&c[..2 * n * nn])
            } else {
                f64::INFINITY
            },
            max_boundary: if evaluated {
                max_boundary
            } else {
                self.boundary_residual(z)
            },
            torque_ratio: ratio(2 * n, &|i| joints[i].tau_max),
            velocity_ratio: ratio(n, &|i| joints[i].v_max),
        }
    }

    /// The boundary rows alone (they are linear and need no dynamics).
    fn boundary_residual(&self, z: &[f64]) -> f64 {
        let (n, nn) = (self.dof(), self.intervals());
        let (s, e) = (&self.problem().start, &self.problem().end);
        (0..n)
            .flat_map(|i| {
                [
                    z[self.var(0, i)] - s.q[i],
                    z[self.var(0, n + i)] - s.qd[i],
                    z[self.var(nn, i)] - e.q[i],
                    z[self.var(nn, n + i)] - e.qd[i],
                ]
            })
            .fold(0.0f64, |m, x| m.max(x.abs()))
    }

    /// Solves the NLP from `x0` with `settings`, reusing `cache` (built by `SqpCache::new(self)`,
    /// or by an earlier solve of a problem of the same shape).
    pub fn solve_from(
        &self,
        cache: &mut SqpCache,
        x0: &[f64],
        settings: SqpSettings,
    ) -> Result<JointSolution, SolveError> {
        let t0 = Instant::now();
        let sqp = SqpOptimizer::new(self, cache).with_settings(settings).solve(x0)?;
        let elapsed = t0.elapsed();
        Ok(JointSolution {
            trajectory: self.trajectory(&sqp.x).ok(),
            residuals: self.residuals(&sqp.x),
            sqp,
            elapsed,
        })
    }

    /// Solves the NLP from [`initial_guess`](JointCollocation::initial_guess) with a fresh
    /// solver cache.
    pub fn solve(&self, settings: SqpSettings) -> Result<JointSolution, SolveError> {
        let mut cache = SqpCache::new(self)?;
        self.solve_from(&mut cache, &self.initial_guess(), settings)
    }
}
