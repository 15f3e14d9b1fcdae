//! [`Fin`]: robot's [`Interval`] arithmetic without its NaN and infinity handling, for the
//! straight-line closed-form evaluations of the online check ([`crate::closed`]), where
//! every operand is known to be small.
//!
//! # Why it is sound, and bit for bit robot's result
//!
//! robot's `+ - *` compute the same ends (the same products, the same min/max, the same
//! outward rounding [`round_down`] / [`round_up`]) and add two things: a NaN end becomes the
//! entire line, and the rounding treats infinite ends specially. Both only matter once an
//! end is infinite or NaN. From finite operands, `+ - *` give finite results or overflow to
//! infinity, never NaN, and they only overflow beyond 2^1024. [`Fin`] is used only where
//! every operand is bounded in magnitude by [`Fin::LIMIT`] = 2^64 (checked on the inputs,
//! [`Fin::small`]; the model constants are checked once) and the expression is a sum of at
//! most a few dozen products of at most five such factors: every intermediate stays below
//! 2^400, nothing overflows, no end is ever infinite or NaN, and robot's extra checks never
//! fire. So a [`Fin`] evaluation gives exactly robot's enclosure, at about half the
//! instructions per operation. Division and the transcendental functions are robot's own
//! (converted; their results are bounded where [`Fin`] is used: tanh in [-1, 1], a
//! division by the friction smoothing velocity, which is checked to be at least 2^-64).
//!
//! Outside that discipline (an unbounded operand) the result could be wrong, which is why
//! the type is private to the crate and every entry point checks its inputs and falls back to
//! robot's arithmetic otherwise.

use robot::interval::{round_down, round_up};
use robot::{Interval, Scalar};
use std::ops::{Add, Div, Mul, Neg, Sub};

/// An interval [lo, hi] with finite, small ends (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fin {
    lo: f64,
    hi: f64,
}

/// Minimum of two non-NaN numbers (as robot's).
#[inline(always)]
fn min(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// Maximum of two non-NaN numbers (as robot's).
#[inline(always)]
fn max(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

impl Fin {
    /// Largest operand magnitude [`Fin`] is used with: 2^64.
    pub const LIMIT: f64 = 18_446_744_073_709_551_616.0;

    /// Whether `v` may enter a [`Fin`] evaluation (both ends within [`Fin::LIMIT`]; false for
    /// NaN and infinite ends).
    #[inline(always)]
    pub fn small(v: Interval) -> bool {
        v.lo() >= -Self::LIMIT && v.hi() <= Self::LIMIT
    }

    /// From an interval (the caller has checked [`Fin::small`]).
    #[inline(always)]
    pub fn of(v: Interval) -> Fin {
        Fin {
            lo: v.lo(),
            hi: v.hi(),
        }
    }

    /// Back to an interval.
    #[inline(always)]
    pub fn iv(self) -> Interval {
        Interval::new(self.lo, self.hi)
    }
}

impl Neg for Fin {
    type Output = Fin;
    #[inline(always)]
    fn neg(self) -> Fin {
        Fin {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}

impl Add for Fin {
    type Output = Fin;
    #[inline(always)]
    fn add(self, o: Fin) -> Fin {
        Fin {
            lo: round_down(self.lo + o.lo),
            hi: round_up(self.hi + o.hi),
        }
    }
}

impl Sub for Fin {
    type Output = Fin;
    #[inline(always)]
    fn sub(self, o: Fin) -> Fin {
        Fin {
            lo: round_down(self.lo - o.hi),
            hi: round_up(self.hi - o.lo),
        }
    }
}

impl Mul for Fin {
    type Output = Fin;
    #[inline(always)]
    fn mul(self, o: Fin) -> Fin {
        let p1 = self.lo * o.lo;
        let p2 = self.lo * o.hi;
        let p3 = self.hi * o.lo;
        let p4 = self.hi * o.hi;
        Fin {
            lo: round_down(min(min(p1, p2), min(p3, p4))),
            hi: round_up(max(max(p1, p2), max(p3, p4))),
        }
    }
}

impl Div for Fin {
    type Output = Fin;
    /// robot's division (its result must be small where [`Fin`] is used).
    #[inline]
    fn div(self, o: Fin) -> Fin {
        Fin::of(self.iv() / o.iv())
    }
}

impl Add<f64> for Fin {
    type Output = Fin;
    #[inline(always)]
    fn add(self, c: f64) -> Fin {
        Fin {
            lo: round_down(self.lo + c),
            hi: round_up(self.hi + c),
        }
    }
}

impl Sub<f64> for Fin {
    type Output = Fin;
    #[inline(always)]
    fn sub(self, c: f64) -> Fin {
        Fin {
            lo: round_down(self.lo - c),
            hi: round_up(self.hi - c),
        }
    }
}

impl Mul<f64> for Fin {
    type Output = Fin;
    #[inline(always)]
    fn mul(self, c: f64) -> Fin {
        let (p, q) = (self.lo * c, self.hi * c);
        if c >= 0.0 {
            Fin {
                lo: round_down(p),
                hi: round_up(q),
            }
        } else {
            Fin {
                lo: round_down(q),
                hi: round_up(p),
            }
        }
    }
}

impl Div<f64> for Fin {
    type Output = Fin;
    /// robot's division by a float.
    #[inline]
    fn div(self, c: f64) -> Fin {
        Fin::of(self.iv() / c)
    }
}

impl Scalar for Fin {
    #[inline]
    fn cst(v: f64) -> Self {
        Fin { lo: v, hi: v }
    }
    #[inline]
    fn lo(&self) -> f64 {
        self.lo
    }
    #[inline]
    fn hi(&self) -> f64 {
        self.hi
    }
    #[inline]
    fn sin(&self) -> Self {
        Fin::of(self.iv().sin())
    }
    #[inline]
    fn cos(&self) -> Self {
        Fin::of(self.iv().cos())
    }
    #[inline]
    fn tanh(&self) -> Self {
        Fin::of(self.iv().tanh())
    }
    #[inline]
    fn sqrt(&self) -> Self {
        Fin::of(self.iv().sqrt())
    }
    #[inline]
    fn acos(&self) -> Self {
        Fin::of(self.iv().acos())
    }
    #[inline]
    fn atan2(&self, x: &Self) -> Self {
        Fin::of(self.iv().atan2(x.iv()))
    }
    /// robot's square (lower end 0 for an interval containing 0), without its entire-line
    /// check.
    #[inline(always)]
    fn sqr(&self) -> Self {
        let (a, b) = (self.iv().mig(), self.iv().mag());
        Fin {
            lo: max(round_down(a * a), 0.0),
            hi: round_up(b * b),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn iv() -> impl Strategy<Value = Interval> {
        (-1e6..1e6f64, 0.0..1e3f64, -300i32..20).prop_map(|(c, w, e)| {
            let s = 2f64.powi(e);
            Interval::new(c * s, (c + w) * s)
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20000))]

        /// On small operands every operation is bit for bit robot's.
        #[test]
        fn fin_is_robot_interval_on_small_operands(x in iv(), y in iv(), c in -1e3..1e3f64) {
            let (a, b) = (Fin::of(x), Fin::of(y));
            prop_assert_eq!((a + b).iv(), x + y);
            prop_assert_eq!((a - b).iv(), x - y);
            prop_assert_eq!((a * b).iv(), x * y);
            prop_assert_eq!((-a).iv(), -x);
            prop_assert_eq!((a + c).iv(), x + c);
            prop_assert_eq!((a - c).iv(), x - c);
            prop_assert_eq!((a * c).iv(), x * c);
            prop_assert_eq!(a.sqr().iv(), x.sqr());
            prop_assert_eq!((a / c).iv(), x / c);
            prop_assert_eq!(a.tanh().iv(), x.tanh());
        }
    }

    #[test]
    fn small_refuses_nan_infinite_and_large() {
        assert!(Fin::small(Interval::new(-1.0, 1.0)));
        assert!(!Fin::small(Interval::ENTIRE));
        assert!(!Fin::small(Interval::new(0.0, 1e20)));
        assert!(!Fin::small(Interval::new(-1e20, 0.0)));
        assert!(Fin::small(Interval::new(-Fin::LIMIT, Fin::LIMIT)));
    }
}
