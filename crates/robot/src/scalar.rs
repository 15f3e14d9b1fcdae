//! The scalar abstraction the robot model is written against.
//!
//! Every kinematic and dynamic formula in this crate is written once, generic over
//! [`Scalar`], so that the same source yields plain values (`f64`), exact derivatives
//! (any `num-dual` number) and sound enclosures ([`crate::Interval`]).

use num_dual::DualNum;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A number the robot model can be evaluated on.
///
/// `lo`/`hi` are the smallest and largest real value the number can stand for: equal to
/// the real part for points and dual numbers, the interval's ends for intervals. Domain
/// checks (IK's arccos, the workspace) use them, so a check on an interval is a proof
/// over the whole interval.
pub trait Scalar:
    Clone
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// The constant `v`.
    fn cst(v: f64) -> Self;
    /// Smallest real value this number can take.
    fn lo(&self) -> f64;
    /// Largest real value this number can take.
    fn hi(&self) -> f64;
    /// Sine.
    fn sin(&self) -> Self;
    /// Cosine.
    fn cos(&self) -> Self;
    /// Hyperbolic tangent.
    fn tanh(&self) -> Self;
    /// Square root (argument must be >= 0).
    fn sqrt(&self) -> Self;
    /// Arc cosine (argument must lie in [-1, 1]).
    fn acos(&self) -> Self;
    /// Four-quadrant arc tangent of `self / x`.
    fn atan2(&self, x: &Self) -> Self;
    /// Square, written separately because intervals enclose `x^2` tighter than `x * x`.
    fn sqr(&self) -> Self {
        self.clone() * self.clone()
    }
}

impl<D> Scalar for D
where
    D: DualNum<Primitive = f64> + Copy,
{
    fn cst(v: f64) -> Self {
        D::from(v)
    }
    fn lo(&self) -> f64 {
        self.re()
    }
    fn hi(&self) -> f64 {
        self.re()
    }
    fn sin(&self) -> Self {
        DualNum::sin(self)
    }
    fn cos(&self) -> Self {
        DualNum::cos(self)
    }
    fn tanh(&self) -> Self {
        DualNum::tanh(self)
    }
    fn sqrt(&self) -> Self {
        DualNum::sqrt(self)
    }
    fn acos(&self) -> Self {
        DualNum::acos(self)
    }
    fn atan2(&self, x: &Self) -> Self {
        DualNum::atan2(self, *x)
    }
    fn sqr(&self) -> Self {
        DualNum::powi(self, 2)
    }
}
