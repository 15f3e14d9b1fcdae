//! What a library entry holds. The problem, its cost and the node trajectory are
//! `collocation`'s types (re-exported at the crate root), stored as they are.

use collocation::{OcpProblem, Trajectory};
use robot::Interval;
use serde::{Deserialize, Serialize};

/// What the online stage needs precomputed on one interval [t_j, t_j+1] of the optimal grid
/// (the paper does this offline, §IV).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IntervalSummary {
    /// sup over the interval of |xdot_o| per component of the position Hermite.
    pub xd_sup: [f64; 3],
    /// sup over the interval of |xddot_o| per component of the position Hermite.
    pub xdd_sup: [f64; 3],
    /// A sound lower enclosure of q over the interval.
    pub q_lo: [f64; 3],
    /// A sound upper enclosure of q over the interval.
    pub q_hi: [f64; 3],
}

/// Solver statistics that are reproducible (wall times are printed, never stored, so that a
/// bake is byte-identical whatever the thread count).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveRecord {
    /// Final solver status, in words.
    pub status: String,
    /// SQP iterations.
    pub sqp_iterations: u32,
    /// Total QP (interior-point) iterations.
    pub qp_iterations: u32,
    /// Objective value.
    pub objective: f64,
    /// Largest defect or boundary residual (max norm).
    pub max_defect: f64,
    /// KKT stationarity residual, relative.
    pub kkt_residual: f64,
}

/// Whether an entry was solved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum EntryStatus {
    /// Converged to docs/method.md §3's tolerances.
    Solved,
    /// Did not converge; the reason in words.
    Failed {
        /// Why.
        reason: String,
    },
}

/// The second-order check of a stored solution (issue 18; `sqp::second_order`): whether the
/// reduced Hessian of the Lagrangian on the strongly active constraints is positive definite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SecondOrder {
    /// Not checked: a failed solve, or an entry of format version 2 (baked before the check
    /// was stored).
    #[default]
    NotChecked,
    /// A strict local minimum (the second-order sufficient condition holds).
    LocalMinimum,
    /// A saddle point: a direction of negative curvature in the null space of the active
    /// constraints. Never stored as solved.
    Saddle,
    /// Neither shown (a singular reduced Hessian or a degenerate active set).
    Inconclusive,
}

impl SecondOrder {
    /// The verdict in one word, as `ocp-bake info` prints it.
    pub fn name(self) -> &'static str {
        match self {
            SecondOrder::NotChecked => "not-checked",
            SecondOrder::LocalMinimum => "local-minimum",
            SecondOrder::Saddle => "saddle",
            SecondOrder::Inconclusive => "inconclusive",
        }
    }
}

/// An axis of a bake spec's `[[grid]]`, along which two entries are neighbours.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum GridAxis {
    /// The motion time `tf`.
    Tf,
    /// The cost.
    Cost,
    /// `end_dx`.
    Dx,
    /// `end_dy`.
    Dy,
    /// `end_dphi`.
    Dphi,
    /// `end_velocity_scale`.
    Vs,
}

impl GridAxis {
    /// The axis as entry names spell it (`tf`, `cost`, `dx`, `dy`, `dphi`, `vs`).
    pub fn name(self) -> &'static str {
        match self {
            GridAxis::Tf => "tf",
            GridAxis::Cost => "cost",
            GridAxis::Dx => "dx",
            GridAxis::Dy => "dy",
            GridAxis::Dphi => "dphi",
            GridAxis::Vs => "vs",
        }
    }
}

/// Where a solve of the multi-start began.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Start {
    /// docs/method.md §3's initial guess (linear states, zero torques).
    Spec,
    /// The solution, from docs/method.md §3's guess, of the grid neighbour one step along
    /// `axis` (`step` -1: the previous value of that list, +1: the next), time-scaled to this
    /// entry's tf and shifted onto its boundary states.
    Neighbour {
        /// The axis the neighbour differs in.
        axis: GridAxis,
        /// -1 or +1.
        step: i8,
    },
    /// The solution, from docs/method.md §3's guess, of the grid neighbour one step along each
    /// of two axes (a diagonal of the grid), time-scaled and shifted as for [`Start::Neighbour`]:
    /// optima that the one-axis neighbours miss lie in its basin (docs/BENCHMARKS.md, "Bake
    /// quality").
    Diagonal {
        /// The two axes, in [`GridAxis`] order.
        axes: [GridAxis; 2],
        /// The step along each, -1 or +1.
        steps: [i8; 2],
    },
    /// The multi-start result (not the first-pass solution) of the one-axis neighbour along
    /// `axis`: the multi-start's second round, tried when that neighbour's own multi-start
    /// moved it away from its first-pass solution.
    Refined {
        /// The axis the neighbour differs in.
        axis: GridAxis,
        /// -1 or +1.
        step: i8,
    },
}

impl std::fmt::Display for Start {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Start::Spec => f.write_str("spec"),
            Start::Neighbour { axis, step } => write!(f, "{}{}", axis.name(), sign(*step)),
            Start::Diagonal { axes, steps } => write!(
                f,
                "{}{}{}{}",
                axes[0].name(),
                sign(steps[0]),
                axes[1].name(),
                sign(steps[1])
            ),
            Start::Refined { axis, step } => write!(f, "round2:{}{}", axis.name(), sign(*step)),
        }
    }
}

/// A grid step's sign as start names spell it.
fn sign(step: i8) -> char {
    if step < 0 { '-' } else { '+' }
}

/// One start of the multi-start and what its solve reached.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartRecord {
    /// Where it began.
    pub start: Start,
    /// Whether the solve is a candidate: converged to docs/method.md §3's tolerances and not a
    /// saddle. (A neighbour whose own solve failed gives no start and is not listed.)
    pub solved: bool,
    /// The objective reached (NaN when the solve did not get that far).
    pub objective: f64,
    /// SQP iterations of this solve.
    pub sqp_iterations: u32,
    /// Its second-order check.
    pub second_order: SecondOrder,
}

/// What the bake knows of how good an entry's optimum is (issue 18): the second-order check of
/// the stored solution and every start of the multi-start.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Optimality {
    /// The second-order check of the stored solution.
    pub second_order: SecondOrder,
    /// Every start tried, in the spec's fixed order (docs/method.md §3's guess first, then the
    /// grid neighbours in spec order); empty for an entry of format version 2.
    pub starts: Vec<StartRecord>,
    /// Index into `starts` of the solution stored (the lowest objective, ties to the earlier
    /// start); `None` when no start is a candidate, or not recorded.
    pub winner: Option<u32>,
}

impl Optimality {
    /// The start whose solution is stored.
    pub fn winning_start(&self) -> Option<&StartRecord> {
        self.winner.and_then(|w| self.starts.get(w as usize))
    }

    /// SQP iterations of the solve from docs/method.md §3's guess (the cost without warm
    /// starts), when recorded.
    pub fn spec_iterations(&self) -> Option<u32> {
        self.starts
            .iter()
            .find(|s| s.start == Start::Spec)
            .map(|s| s.sqp_iterations)
    }

    /// SQP iterations of the warm starts (from neighbours' solutions): their count and sum.
    pub fn warm_iterations(&self) -> (usize, u64) {
        self.starts
            .iter()
            .filter(|s| s.start != Start::Spec)
            .fold((0, 0), |(n, sum), s| (n + 1, sum + u64::from(s.sqp_iterations)))
    }
}

/// One baked OCP and its solution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// Name from the batch spec.
    pub name: String,
    /// The problem.
    pub problem: OcpProblem,
    /// The identity of the computation (problem, robot, every solver setting), for resume,
    /// merge and check; computed by the bake (`bake::problem_hash`).
    pub problem_hash: [u8; 32],
    /// Solved or failed.
    pub status: EntryStatus,
    /// Solver statistics.
    pub solve: SolveRecord,
    /// The trajectory (present when solved).
    pub trajectory: Option<Trajectory>,
    /// Per-interval precomputation, one per interval of `trajectory` (empty when failed).
    pub intervals: Vec<IntervalSummary>,
    /// The second-order check and the multi-start (format version 3; default when read
    /// from version 2).
    pub optimality: Optimality,
}

/// Cells per turn, per axis, of [`WorkspaceConstants::m_inv_table`], the table of local
/// M^-1 bounds over the (q2, q3) torus.
pub const M_INV_CELLS: usize = 64;

/// Sound global constants of one robot (paper (14), (15), (26), (35)) and what sampling
/// found: computed by `deform`'s workspace analysis (interval branch-and-bound), stored in
/// the library at bake time so that a one-shot query needs no analysis, and read back as
/// this same type (the file keeps them in the version-2 index layout, see [`crate::format`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorkspaceConstants {
    /// Version of the analysis that computed the values: a reader with another analysis
    /// recomputes instead of trusting them.
    pub version: u32,
    /// s_max of (15): sqrt(m) / sigma_min(J) over the workspace, bounded above by
    /// sqrt(3) sup ||J^-1||_F (>= sqrt(3) ||J^-1||_2); ||J^-1||_inf <= s_max.
    pub s_max: f64,
    /// j per unit joint speed (14): ||Jdot||_inf <= jdot_rate ||qdot||_inf and
    /// ||Jdot qdot||_inf <= jdot_rate ||qdot||_inf^2.
    pub jdot_rate: f64,
    /// m_bar (35): sup ||M(q)||_inf (max row sum) over all q.
    pub m_bar: f64,
    /// Per row: sup sum_k |M_ik(q)|.
    pub m_bar_row: [f64; 3],
    /// m_inv (26): sup ||M(q)^-1||_inf over all q.
    pub m_inv_bar: f64,
    /// Per row: sup sum_k |(M^-1)_ik(q)| (so |w_i| <= d_bar m_inv_row_i).
    pub m_inv_row: [f64; 3],
    /// c_bar (35): sup over q and ||qdot||_2 = 1 of ||C(q, qdot)||_inf.
    pub c_bar: f64,
    /// Per row: sup over q and ||qdot||_2 = 1 of sum_k |C_ik(q, qdot)|.
    pub c_bar_row: [f64; 3],
    /// g_bar (35): sup ||G(q)||_inf.
    pub g_bar: f64,
    /// Per joint: sup |G_i(q)|.
    pub g_bar_row: [f64; 3],
    /// v_b (35): max viscous coefficient (||F|| <= v_b ||qdot|| + k_b).
    pub v_b: f64,
    /// k_b (35): max Coulomb coefficient.
    pub k_b: f64,
    /// The largest values found at sampled box centres, for the same quantities (a lower
    /// estimate of each supremum: how tight the sound constants are).
    pub sampled: SampledConstants,
    /// Box evaluations spent.
    pub box_evaluations: usize,
    /// Local sound bounds on the row sums of |M^-1| over the cells of a uniform
    /// [`M_INV_CELLS`] x [`M_INV_CELLS`] grid of the (q2, q3) torus, row-major in q2 (the
    /// local constants of the tracking error; see [`WorkspaceConstants::m_inv_rows_over`]).
    pub m_inv_table: Vec<[f64; 3]>,
}

/// Sampled (lower) estimates of the suprema in [`WorkspaceConstants`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct SampledConstants {
    /// sqrt(3) max ||J^-1||_F over sampled points.
    pub s_max: f64,
    /// Per row of M.
    pub m_bar_row: [f64; 3],
    /// Per row of M^-1.
    pub m_inv_row: [f64; 3],
    /// Per row of C.
    pub c_bar_row: [f64; 3],
}

impl WorkspaceConstants {
    /// A sound bound on sup sum_k |(M^-1)_ik| over every q with q2 in `q2` and q3 in `q3`
    /// (any real angles): the max over the table cells the box overlaps (angles reduced
    /// modulo 2 pi, cell indices widened by a margin), or the global bound for boxes of a
    /// turn or more.
    pub fn m_inv_rows_over(&self, q2: Interval, q3: Interval) -> [f64; 3] {
        let n = M_INV_CELLS as i64;
        let cells = |iv: Interval| -> Option<(i64, i64)> {
            if !iv.is_bounded() || iv.width() >= 6.0 {
                return None;
            }
            let scale = n as f64 / std::f64::consts::TAU;
            // cell k covers [-pi + k 2pi/n, -pi + (k+1) 2pi/n]
            let a = ((iv.lo() + std::f64::consts::PI) * scale - 1e-6).floor() as i64;
            let b = ((iv.hi() + std::f64::consts::PI) * scale + 1e-6).floor() as i64;
            Some((a, b))
        };
        let (Some((a2, b2)), Some((a3, b3))) = (cells(q2), cells(q3)) else {
            return self.m_inv_row;
        };
        let mut out = [0.0f64; 3];
        for i in a2..=b2 {
            for k in a3..=b3 {
                let c = &self.m_inv_table[(i.rem_euclid(n) * n + k.rem_euclid(n)) as usize];
                for (o, v) in out.iter_mut().zip(c) {
                    *o = o.max(*v);
                }
            }
        }
        out
    }

    /// Whether every value can serve as a bound: finite and non-negative, every table cell
    /// finite and positive, the table complete.
    pub fn is_well_formed(&self) -> bool {
        let s = &self.sampled;
        let scalars = [
            self.s_max,
            self.jdot_rate,
            self.m_bar,
            self.m_inv_bar,
            self.c_bar,
            self.g_bar,
            self.v_b,
            self.k_b,
            s.s_max,
        ];
        let rows = [
            self.m_bar_row,
            self.m_inv_row,
            self.c_bar_row,
            self.g_bar_row,
            s.m_bar_row,
            s.m_inv_row,
            s.c_bar_row,
        ];
        scalars
            .iter()
            .chain(rows.iter().flatten())
            .all(|x| x.is_finite() && *x >= 0.0)
            && self.m_inv_table.len() == M_INV_CELLS * M_INV_CELLS
            && self
                .m_inv_table
                .iter()
                .flatten()
                .all(|x| x.is_finite() && *x > 0.0)
    }
}

/// What a library file's index holds of an entry: all of it but the trajectory and the
/// interval summaries, so that a query can choose an entry (by name, status and boundary
/// states) without reading any other entry's trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EntryOutline {
    /// Name from the batch spec.
    pub name: String,
    /// The problem.
    pub problem: OcpProblem,
    /// The identity of the computation (see [`Entry::problem_hash`]).
    pub problem_hash: [u8; 32],
    /// Solved or failed.
    pub status: EntryStatus,
    /// Solver statistics.
    pub solve: SolveRecord,
    /// Whether the entry stores a trajectory.
    pub has_trajectory: bool,
    /// The second-order check and the multi-start (see [`Entry::optimality`]).
    pub optimality: Optimality,
}

impl EntryOutline {
    /// The outline of `entry`.
    pub fn of(entry: &Entry) -> Self {
        Self {
            name: entry.name.clone(),
            problem: entry.problem.clone(),
            problem_hash: entry.problem_hash,
            status: entry.status.clone(),
            solve: entry.solve.clone(),
            has_trajectory: entry.trajectory.is_some(),
            optimality: entry.optimality.clone(),
        }
    }

    /// Whether the entry can be deformed: solved, with a trajectory (what selection accepts).
    pub fn is_solved(&self) -> bool {
        matches!(self.status, EntryStatus::Solved) && self.has_trajectory
    }
}
