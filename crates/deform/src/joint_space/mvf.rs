//! The centred (mean-value) form of the joint-space torque enclosure, the chain analogue of
//! [`crate::mvf`] (planar3's), with the tracking error as a second direction.
//!
//! # Why it is sound
//!
//! On a sub-interval [a, b] of one grid interval the desired motion is one cubic per joint,
//! so f(t, e, edot) = ID(q_d(t) - e, qdot_d(t) - edot, qddot_d(t)) (the commanded torque
//! without the feedback, which enters linearly as M(q) u; RNEA with the smooth friction) is
//! continuously differentiable. With the centre (t*, 0, 0), t* = (a + b)/2, the mean-value
//! theorem along the segment to any admissible (t, e, edot) gives
//! f = f(t*, 0) + f_t(xi) (t - t*) + f_q(xi) (-e) + f_qd(xi) (-edot)
//! for some xi in the box. [`Dual2`] carries two derivative parts through the generic
//! `robot::chain::inverse_dynamics`: part 0 seeded with the rates of the desired motion
//! (qdot_d, qddot_d and the constant jerk boxes: f_t by the chain rule), part 1 with the
//! error boxes themselves ([-E, E], [-Edot, Edot]: an enclosure of every
//! f_x(xi) . delta with delta in the error box), the value parts being the whole box. Each
//! operation is the exact derivative rule in outward-rounded interval arithmetic, so both
//! parts enclose their derivative sets (the inclusion property), and the torque lies in
//! f(t*, 0) + D_0 [-(b - a)/2, (b - a)/2] + D_1 for every t in [a, b] and every error the
//! disturbances within d_bar cause. The checker intersects this with the plain enclosure (both hold).
//!
//! # Why it pays
//!
//! The plain enclosure over a box overestimates the range by the interval dependency of
//! every term of the recursion (each sine, cosine and rate over its own box), a width of
//! order (box width) x (a constant well above |df/dx|); the centred form's width is
//! |df/dx| (box width) + O(width^2), so the excess shrinks quadratically under bisection.

use super::check::Errors;
use crate::poly::{Ball, Coef, CubicB, diff};
use robot::chain::{self, Data, Model};
use robot::{Interval, Scalar};
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A value and K first-order derivative parts (directions), all enclosed by intervals:
/// forward-mode differentiation in outward-rounded interval arithmetic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DualN<const K: usize> {
    /// Enclosure of the value.
    pub v: Interval,
    /// Enclosures of the K directional derivatives.
    pub d: [Interval; K],
}

/// Two directions: the time and the tracking error of the torque's centred form.
pub type Dual2 = DualN<2>;

/// The point 0.
#[inline]
fn zero() -> Interval {
    Interval::point(0.0)
}

impl<const K: usize> DualN<K> {
    /// A value with derivative parts `d`.
    #[inline]
    pub fn new(v: Interval, d: [Interval; K]) -> Self {
        Self { v, d }
    }
    /// `self.d * k` per part.
    #[inline]
    fn scaled(self, k: Interval) -> [Interval; K] {
        std::array::from_fn(|j| self.d[j] * k)
    }
}

impl<const K: usize> Add for DualN<K> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self::new(self.v + o.v, std::array::from_fn(|j| self.d[j] + o.d[j]))
    }
}
impl<const K: usize> Sub for DualN<K> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Self::new(self.v - o.v, std::array::from_fn(|j| self.d[j] - o.d[j]))
    }
}
// The product and quotient rules mix operators by nature.
#[allow(clippy::suspicious_arithmetic_impl)]
impl<const K: usize> Mul for DualN<K> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        Self::new(
            self.v * o.v,
            std::array::from_fn(|j| self.d[j] * o.v + self.v * o.d[j]),
        )
    }
}
#[allow(clippy::suspicious_arithmetic_impl)]
impl<const K: usize> Div for DualN<K> {
    type Output = Self;
    /// (a / b)' = (a' - (a / b) b') / b.
    #[inline]
    fn div(self, o: Self) -> Self {
        let q = self.v / o.v;
        Self::new(q, std::array::from_fn(|j| (self.d[j] - q * o.d[j]) / o.v))
    }
}
impl<const K: usize> Neg for DualN<K> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self::new(-self.v, std::array::from_fn(|j| -self.d[j]))
    }
}
impl<const K: usize> Add<f64> for DualN<K> {
    type Output = Self;
    #[inline]
    fn add(self, c: f64) -> Self {
        Self::new(self.v + c, self.d)
    }
}
impl<const K: usize> Sub<f64> for DualN<K> {
    type Output = Self;
    #[inline]
    fn sub(self, c: f64) -> Self {
        Self::new(self.v - c, self.d)
    }
}
impl<const K: usize> Mul<f64> for DualN<K> {
    type Output = Self;
    #[inline]
    fn mul(self, c: f64) -> Self {
        Self::new(self.v * c, std::array::from_fn(|j| self.d[j] * c))
    }
}
impl<const K: usize> Div<f64> for DualN<K> {
    type Output = Self;
    #[inline]
    fn div(self, c: f64) -> Self {
        Self::new(self.v / c, std::array::from_fn(|j| self.d[j] / c))
    }
}

impl<const K: usize> Scalar for DualN<K> {
    fn cst(v: f64) -> Self {
        Self::new(Interval::point(v), [zero(); K])
    }
    fn lo(&self) -> f64 {
        self.v.lo()
    }
    fn hi(&self) -> f64 {
        self.v.hi()
    }
    fn sin(&self) -> Self {
        let (s, c) = self.v.sin_cos();
        Self::new(s, self.scaled(c))
    }
    fn cos(&self) -> Self {
        let (s, c) = self.v.sin_cos();
        Self::new(c, self.scaled(-s))
    }
    fn tanh(&self) -> Self {
        let t = Scalar::tanh(&self.v);
        Self::new(t, self.scaled(Interval::point(1.0) - t.sqr()))
    }
    fn sqrt(&self) -> Self {
        let s = Scalar::sqrt(&self.v);
        let k = Interval::point(1.0) / (s * 2.0);
        Self::new(s, self.scaled(k))
    }
    fn acos(&self) -> Self {
        let r = Scalar::sqrt(&(Interval::point(1.0) - self.v.sqr()));
        let k = -(Interval::point(1.0) / r);
        Self::new(Scalar::acos(&self.v), self.scaled(k))
    }
    fn atan2(&self, x: &Self) -> Self {
        let den = x.v.sqr() + self.v.sqr();
        Self::new(
            Scalar::atan2(&self.v, &x.v),
            std::array::from_fn(|j| (x.v * self.d[j] - self.v * x.d[j]) / den),
        )
    }
    fn sqr(&self) -> Self {
        let k = self.v * 2.0;
        Self::new(self.v.sqr(), self.scaled(k))
    }
}

/// The buffers of the mean-value form (allocated once per checker workspace).
#[derive(Debug, Clone)]
pub(crate) struct MvfWork {
    dd: Data<Dual2>,
    di: Data<Interval>,
    q: Vec<Dual2>,
    qd: Vec<Dual2>,
    qdd: Vec<Dual2>,
    cq: Vec<Interval>,
    cqd: Vec<Interval>,
    cqdd: Vec<Interval>,
    out: Vec<Interval>,
}

impl MvfWork {
    pub(crate) fn new(model: &Model) -> Self {
        let n = model.nq();
        let zd = vec![Dual2::cst(0.0); n];
        let zi = vec![zero(); n];
        Self {
            dd: Data::new(model),
            di: Data::new(model),
            q: zd.clone(),
            qd: zd.clone(),
            qdd: zd,
            cq: zi.clone(),
            cqd: zi.clone(),
            cqdd: zi.clone(),
            out: zi,
        }
    }

    /// The centred enclosure of ID(q_d - e, qdot_d - edot, qddot_d) over [a, b] (inside the
    /// grid interval starting at `t0`, whose cubics about t0 are `cubics`) under the error
    /// boxes `errs` (the feedback u enters linearly, outside: see the checker);
    /// `boxes` are the desired motion's (q_d, qdot_d, qddot_d, jerk) boxes over [a, b].
    pub(crate) fn torque(
        &mut self,
        model: &Model,
        (cubics, t0): (&[CubicB], f64),
        a: f64,
        b: f64,
        errs: &Errors<'_>,
        boxes: (&[Interval], &[Interval], &[Interval], &[Interval]),
    ) -> &[Interval] {
        let (bq, bqd, bqdd, bj) = boxes;
        let n = cubics.len();
        let tm = 0.5 * (a + b);
        let sm: Ball = diff(t0, tm);
        for i in 0..n {
            let (e, ed) = (sym(errs.e[i]), sym(errs.edot[i]));
            self.q[i] = Dual2::new(bq[i] + e, [bqd[i], e]);
            self.qd[i] = Dual2::new(bqd[i] + ed, [bqdd[i], ed]);
            self.qdd[i] = Dual2::new(bqdd[i], [bj[i], zero()]);
            // the centre: the desired motion at t*, no error
            let c = cubics[i].shifted(sm);
            self.cq[i] = c.0[0].to_interval();
            self.cqd[i] = c.0[1].to_interval();
            self.cqdd[i] = (c.0[2] * 2.0).to_interval();
        }
        chain::inverse_dynamics(model, &mut self.dd, &self.q, &self.qd, &self.qdd);
        chain::inverse_dynamics(model, &mut self.di, &self.cq, &self.cqd, &self.cqdd);
        // t - t* lies in [-(b - a)/2, (b - a)/2]
        let half = (Interval::point(b) - Interval::point(a)) * 0.5;
        let r = Interval::new(-half.hi(), half.hi());
        for i in 0..n {
            let d = self.dd.tau[i];
            self.out[i] = self.di.tau[i] + d.d[0] * r + d.d[1];
        }
        &self.out
    }
}

/// The symmetric interval [-a, a].
#[inline]
fn sym(a: f64) -> Interval {
    Interval::new(-a, a)
}
