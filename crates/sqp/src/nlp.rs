//! The nonlinear program the solver works on.
//!
//! # Problem
//!
//! ```text
//! min f(x)   s.t.   c_E(x) = 0,   c_I(x) >= 0,   lb <= x <= ub
//! ```
//!
//! with `n = n_vars()` variables, `n_eq()` equality rows `c_E` and `n_ineq()` inequality rows
//! `c_I`. Bounds may be `-inf`/`+inf`; `lb[i] == ub[i]` fixes a variable.
//!
//! # Sign convention of the multipliers
//!
//! The solver uses the Lagrangian
//!
//! ```text
//! L(x, lambda, nu) = f(x) - lambda^T c(x) - nu^T x
//! ```
//!
//! so at a KKT point `grad f(x) = J(x)^T lambda + nu`, with `lambda_I >= 0` for the inequality rows
//! (`c_I >= 0`), `lambda_E` free, and the bound multiplier `nu_i >= 0` where the lower bound is
//! active, `nu_i <= 0` where the upper bound is active, `nu_i = 0` for a free variable.
//!
//! [`Nlp::hessian_values`] is a plain weighted sum `sigma * nabla^2 f + sum_i w_i nabla^2 c_i`;
//! the solver calls it with `sigma = 1` and `w = -lambda` to get `nabla^2_xx L`. An implementor
//! therefore needs no sign convention of its own: it only computes the weighted sum it is given.

use thiserror::Error;

/// Why an NLP could not evaluate one of its functions at a point.
///
/// The solver treats every variant the same way during a line search: the trial point is
/// rejected and the step is shortened. Only at the starting point is it fatal
/// ([`SolveStatus::EvaluationFailed`](crate::SolveStatus::EvaluationFailed)).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EvalError {
    /// The point is outside the function's domain (e.g. an `acos` argument beyond +-1).
    #[error("point outside the function's domain: {0}")]
    OutsideDomain(String),
    /// The evaluation produced a NaN or an infinity.
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
    /// Any other failure of the model code.
    #[error("evaluation failed: {0}")]
    Other(String),
}

/// A smooth nonlinear program with sparse derivatives.
///
/// `min f(x)  s.t.  c_E(x) = 0,  c_I(x) >= 0,  lb <= x <= ub` (bounds may be +-inf).
///
/// Constraint rows are numbered `0..n_eq()` for the equalities followed by
/// `n_eq()..n_eq()+n_ineq()` for the inequalities, everywhere (values, Jacobian rows,
/// multipliers). Sparsity structures are queried once per solve and must stay fixed for the life
/// of the NLP; the value arrays follow the order of the structure vectors. See the
/// [module documentation](self) for the multiplier sign convention.
///
/// Every evaluation may fail with an [`EvalError`]; returning NaN or inf is treated the same
/// way. Implementations need not be thread-safe; the solver calls them sequentially.
pub trait Nlp {
    /// Number of variables `n`.
    fn n_vars(&self) -> usize;
    /// Number of equality rows `c_E`.
    fn n_eq(&self) -> usize;
    /// Number of inequality rows `c_I` (`c_I(x) >= 0`).
    fn n_ineq(&self) -> usize;
    /// Writes the variable bounds; both slices have length `n_vars()`. Use `f64::NEG_INFINITY` /
    /// `f64::INFINITY` for absent bounds.
    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]);
    /// Objective value `f(x)`.
    fn objective(&self, x: &[f64]) -> Result<f64, EvalError>;
    /// Dense objective gradient, `g.len() == n_vars()`.
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError>;
    /// All constraint values: the `n_eq` equality rows first, then the `n_ineq` inequality rows.
    fn constraints(&self, x: &[f64], c: &mut [f64]) -> Result<(), EvalError>;
    /// Sparsity of the constraint Jacobian as `(row, col)` pairs, rows numbered as in
    /// [`constraints`](Nlp::constraints); fixed for the NLP's life. Duplicates are summed.
    fn jacobian_structure(&self) -> Vec<(usize, usize)>;
    /// Jacobian values in the order of [`jacobian_structure`](Nlp::jacobian_structure).
    fn jacobian_values(&self, x: &[f64], vals: &mut [f64]) -> Result<(), EvalError>;
    /// Sparsity of the Hessian of the Lagrangian, upper triangle only (`row <= col`);
    /// duplicates are allowed and summed. (A lower-triangle entry is mirrored, not rejected.)
    fn hessian_structure(&self) -> Vec<(usize, usize)>;
    /// Values, in the order of [`hessian_structure`](Nlp::hessian_structure), of
    /// `sigma * nabla^2 f(x) + sum_i lambda_i nabla^2 c_i(x)` with `lambda` over all constraint
    /// rows. The solver passes `lambda = -multipliers` (see the [module documentation](self)).
    fn hessian_values(
        &self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        vals: &mut [f64],
    ) -> Result<(), EvalError>;
}
