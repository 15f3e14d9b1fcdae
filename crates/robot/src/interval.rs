//! Sound interval arithmetic: [`Interval`] implements [`Scalar`], so evaluating any model
//! formula on intervals yields a guaranteed enclosure of the formula's range over a box.
//!
//! # What "sound" means here
//!
//! For every operation `f` and every real point `x` of the argument intervals, the exact
//! real value `f(x)` lies inside the computed interval. Floating-point rounding is
//! accounted for by rounding every computed end *outward*:
//!
//! * `+ - * /` and `sqrt` are correctly rounded in IEEE 754 (round to nearest), so the
//!   exact result is within half an ulp of the computed one; each end is moved at least one
//!   ulp outward, which always covers it (also on overflow, where the end becomes
//!   `f64::MAX` at worst, and with gradual underflow). The move is the branch-free
//!   [`round_up`] / [`round_down`]: bit for bit [`f64::next_up`] / [`f64::next_down`] for
//!   every number except a few tiny ones (|v| <= 2^-1020, where it may move two ulps), about
//!   half the instructions (see [`round_up`] for the proof).
//! * `sin`, `cos`, `tanh`, `acos`, `atan2` come from the platform's libm, which is not
//!   correctly rounded: glibc documents at most 1 ulp (2 for `tanh`), musl/FreeBSD msun and
//!   macOS stay below 1 ulp. Each end is widened by [`TRANSCENDENTAL_MARGIN_ULPS`] ulps
//!   (a relative margin of 2^-49 plus eight subnormal steps, then one more ulp for the
//!   rounding of the widening itself), a fourfold headroom over the worst documented error.
//!   The results are finally clamped to the function's true range ([-1, 1], [0, pi], ...),
//!   with pi itself rounded up.
//! * The range reduction that decides which extrema of `sin`/`cos` lie inside an interval
//!   works on an enclosure of `x * 2 / pi` and includes an extremum whenever it *may* lie
//!   inside: ambiguity only widens, never narrows.
//!
//! This relies on Rust's guarantees: the default rounding mode is never changed, and
//! `a * b + c` is never contracted to a fused multiply-add.
//!
//! # NaN and the entire line
//!
//! An `Interval` never holds NaN. Whenever an end would be NaN (a NaN constant,
//! `inf - inf`, `0 * inf`, `inf / inf`, ...) the result is the entire line
//! [`Interval::ENTIRE`] = [-inf, inf]. Because the entire line is how a NaN shows itself,
//! every function keeps an entire argument entire (`sin(ENTIRE) = ENTIRE`, not [-1, 1]),
//! so a NaN that entered a computation can never come out as a narrow interval. Any other
//! unbounded or wide argument gets the function's true range (`sin([0, inf]) = [-1, 1]`).
//!
//! # Domains
//!
//! * Division by an interval that contains 0 gives [`Interval::ENTIRE`].
//! * `sqrt` clamps the argument to its part >= 0; `acos` to its part in [-1, 1]. An
//!   argument with no point in the domain (all negative, resp. disjoint from [-1, 1]) gives
//!   [`Interval::ENTIRE`], the interval image of the NaN that `f64` returns. Callers that
//!   need the domain to hold over the whole interval check it with [`Interval::lo`] /
//!   [`Interval::hi`] first, as the robot's inverse kinematics does.

use crate::Scalar;
use std::f64::consts::{FRAC_2_PI, PI};
use std::fmt;
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// The margin, in ulps of the result, by which the ends of every libm-computed function
/// (`sin`, `cos`, `tanh`, `acos`, `atan2`) are widened outward, at least.
///
/// The widening is `|v| * 2^-49 + 8 * 2^-1074` followed by one [`round_down`] /
/// [`round_up`] (at least one ulp); since ulp(v) <= |v| * 2^-52 for normal `v` and ulp = 2^-1074 for
/// subnormal `v`, that is never less than 8 ulps (and at most about 17).
pub const TRANSCENDENTAL_MARGIN_ULPS: u32 = 8;

/// Relative part of the libm margin: 2^-49 = 8 * 2^-52.
const TRANS_REL: f64 = 1.0 / (1u64 << 49) as f64;
/// Absolute part of the libm margin: eight subnormal steps, for results near zero.
const TRANS_ABS: f64 = 8.0 * f64::from_bits(1);
/// Relative margin of the quarter-turn estimate `x * FRAC_2_PI`: the constant and the
/// product each err by at most 2^-53 relatively, this is four times their sum.
const QUARTER_REL: f64 = 1.0 / (1u64 << 50) as f64;
/// Beyond this magnitude `sin`/`cos` return [-1, 1] without range reduction.
const TRIG_MAX_ARG: f64 = (1u64 << 20) as f64;
/// pi rounded up (`PI` is below the real pi).
const PI_UP: f64 = PI.next_up();

/// A closed interval `[lo, hi]` of reals with `f64` ends (`lo <= hi`, never NaN; ends may
/// be infinite), with outward-rounded arithmetic. See the [module docs](self).
///
/// `Copy` and 16 bytes: pass it by value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Lower end (may be -inf, never NaN).
    lo: f64,
    /// Upper end (may be +inf, never NaN).
    hi: f64,
}

/// 2^-53 (1 + 2^-52): |v| times this is a little more than half an ulp of v (see
/// [`round_up`]).
const HALF_ULP_UP: f64 = (1.0 + f64::EPSILON) / (1u64 << 53) as f64;
/// The smallest subnormal, 2^-1074.
const TINY: f64 = f64::from_bits(1);

/// A float `>= f64::next_up(v)`: the sound upper end of a correctly rounded result `v`,
/// branch-free; NaN stays NaN.
///
/// `round_up(v) = fl(v + fl(fl(|v| c) + 2^-1074))` with c = 2^-53 (1 + 2^-52), and
/// `-f64::MAX` for `v = -inf` (as `next_up`). Why it is at least `next_up(v)`, and equal to it
/// for |v| >= 2^-1019: let |v| = m 2^e with m in [1, 2), u = 2^(e-52) its ulp, and
/// s = fl(fl(|v| c) + 2^-1074) the step.
///
/// * Lower bound on s. fl(|v| c) >= |v| c (1 - 2^-53) = m (u/2) (1 + 2^-53 - 2^-105) > u/2
///   when the product is normal; when it is subnormal its error is at most 2^-1075 and the
///   added 2^-1074 (exact: both are multiples of 2^-1074 below 2^-1021) restores s > u/2 (and
///   s >= 2^-1074 > 0 for v = 0 or subnormal v). Rounding is monotone, so fl(v + s) with
///   s > u/2 is at least the float above v whenever the floats next to v are u apart, and
///   when v is a negative power of two (spacing u/2 above it) s > u/2 > u/4 likewise.
///   Hence round_up(v) >= next_up(v) for every finite v. Infinities: `inf + inf = inf`;
///   `-inf` is caught explicitly.
/// * Upper bound, for |v| >= 2^-1019 (u >= 8 * 2^-1074): fl(|v| c) is within a relative
///   2^-53 of m (u/2)(1 + 2^-52) when normal, within 2^-1075 when subnormal, so
///   s < u (1 + 2^-51) + 3 * 2^-1075 < 3u/2 and the exact v + s is nearer to v + u than to
///   any other float; when v is a negative power of two (m = 1, floats u/2 apart above it),
///   s <= u/2 + u 2^-53 + 2^-1074 < u/2 + u/4, so fl(v + s) = v + u/2. Either way
///   fl(v + s) = next_up(v), bit for bit.
///
/// The tests compare it with `next_up` over every exponent and 10^7 random bit patterns.
#[inline(always)]
pub fn round_up(v: f64) -> f64 {
    let r = v + (v.abs() * HALF_ULP_UP + TINY);
    if v == f64::NEG_INFINITY { -f64::MAX } else { r }
}

/// A float `<= f64::next_down(v)`: `-round_up(-v)` (rounding to nearest is symmetric), so
/// the same proof holds; `f64::MAX` for `v = inf`.
#[inline(always)]
pub fn round_down(v: f64) -> f64 {
    let r = v - (v.abs() * HALF_ULP_UP + TINY);
    if v == f64::INFINITY { f64::MAX } else { r }
}

/// One ulp down (sound lower end of a correctly rounded result).
#[inline(always)]
fn dn(v: f64) -> f64 {
    round_down(v)
}

/// One ulp up (sound upper end of a correctly rounded result).
#[inline(always)]
fn up(v: f64) -> f64 {
    round_up(v)
}

/// Sound lower end of a libm result (see [`TRANSCENDENTAL_MARGIN_ULPS`]).
#[inline(always)]
fn tdn(v: f64) -> f64 {
    dn(v - (v.abs() * TRANS_REL + TRANS_ABS))
}

/// Sound upper end of a libm result (see [`TRANSCENDENTAL_MARGIN_ULPS`]).
#[inline(always)]
fn tup(v: f64) -> f64 {
    up(v + (v.abs() * TRANS_REL + TRANS_ABS))
}

/// Minimum of two non-NaN numbers (a single `minsd`).
#[inline(always)]
fn min(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// Maximum of two non-NaN numbers (a single `maxsd`).
#[inline(always)]
fn max(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// Range of sin (`max_at = 1`) or cos (`max_at = 0`) over [a, b] from its end values fa, fb
/// and the n quarter turns k pi/2 from k_lo that [a, b] may hold: the function has its
/// maxima at k = max_at mod 4, its minima at k = max_at + 2 mod 4, and is monotone between
/// consecutive multiples of pi/2; end values are widened by the libm margin, clamped to [-1, 1].
#[inline(always)]
fn trig_range(fa: f64, fb: f64, max_at: i64, k_lo: i64, n: i64) -> Interval {
    let has = |r: i64| n > 0 && (r - k_lo).rem_euclid(4) < n;
    let lo = if has(max_at + 2) {
        -1.0
    } else {
        max(tdn(min(fa, fb)), -1.0)
    };
    let hi = if has(max_at) {
        1.0
    } else {
        min(tup(max(fa, fb)), 1.0)
    };
    Interval { lo, hi }
}

/// A lower bound on `x * 2 / pi`, the position of `x` in quarter turns.
#[inline(always)]
fn quarter_turns_lb(x: f64) -> f64 {
    let p = x * FRAC_2_PI;
    dn(p - p.abs() * QUARTER_REL)
}

/// An upper bound on `x * 2 / pi`.
#[inline(always)]
fn quarter_turns_ub(x: f64) -> f64 {
    let p = x * FRAC_2_PI;
    up(p + p.abs() * QUARTER_REL)
}

/// `floor(x)` for |x| < 2^52, without a libm call (`roundsd` needs SSE4.1).
#[inline(always)]
fn floor_i64(x: f64) -> i64 {
    let t = x as i64; // truncates toward zero
    t - i64::from((t as f64) > x)
}

/// `ceil(x)` for |x| < 2^52.
#[inline(always)]
fn ceil_i64(x: f64) -> i64 {
    let t = x as i64;
    t + i64::from((t as f64) < x)
}

impl Interval {
    /// The entire real line [-inf, inf]: the result of anything undefined (NaN).
    pub const ENTIRE: Interval = Interval {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };

    /// The interval [lo, hi].
    ///
    /// A NaN end gives [`Interval::ENTIRE`].
    ///
    /// # Panics
    ///
    /// If `lo > hi` (in release builds too: a reversed interval would be unsound). Use
    /// [`Interval::try_new`] to get `None` instead.
    #[inline]
    #[track_caller]
    pub fn new(lo: f64, hi: f64) -> Interval {
        assert!(
            lo <= hi || lo.is_nan() || hi.is_nan(),
            "Interval::new: lo = {lo} > hi = {hi}"
        );
        Interval::raw(lo, hi)
    }

    /// The interval [lo, hi], or `None` if `lo > hi`. A NaN end gives
    /// `Some(Interval::ENTIRE)`.
    #[inline]
    pub fn try_new(lo: f64, hi: f64) -> Option<Interval> {
        if lo > hi {
            None
        } else {
            Some(Interval::raw(lo, hi))
        }
    }

    /// The point interval [v, v] (entire if `v` is NaN).
    #[inline]
    pub fn point(v: f64) -> Interval {
        Interval::raw(v, v)
    }

    /// Builds from ends known to satisfy `!(lo > hi)`, mapping any NaN to the entire line.
    #[inline(always)]
    fn raw(lo: f64, hi: f64) -> Interval {
        if lo.is_nan() || hi.is_nan() {
            Interval::ENTIRE
        } else {
            Interval { lo, hi }
        }
    }

    /// Lower end.
    #[inline]
    pub fn lo(self) -> f64 {
        self.lo
    }

    /// Upper end.
    #[inline]
    pub fn hi(self) -> f64 {
        self.hi
    }

    /// Whether this is the entire line [-inf, inf] (which is also how NaN shows itself).
    #[inline]
    pub fn is_entire(self) -> bool {
        self.lo == f64::NEG_INFINITY && self.hi == f64::INFINITY
    }

    /// Whether both ends are finite.
    #[inline]
    pub fn is_bounded(self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }

    /// The smallest interval containing both.
    #[inline]
    pub fn hull(self, other: Interval) -> Interval {
        Interval {
            lo: min(self.lo, other.lo),
            hi: max(self.hi, other.hi),
        }
    }

    /// The common part, or `None` if the two are disjoint.
    #[inline]
    pub fn intersect(self, other: Interval) -> Option<Interval> {
        let lo = max(self.lo, other.lo);
        let hi = min(self.hi, other.hi);
        if lo > hi { None } else { Some(Interval { lo, hi }) }
    }

    /// An upper bound on the width `hi - lo`: exact when `hi - lo` is representable,
    /// otherwise rounded up by one ulp; `inf` for unbounded intervals.
    #[inline]
    pub fn width(self) -> f64 {
        let w = self.hi - self.lo;
        // TwoSum error term of hi + (-lo): positive when the exact width exceeds w.
        let bv = w - self.hi;
        let err = (self.hi - (w - bv)) + (-self.lo - bv);
        if err > 0.0 { up(w) } else { w }
    }

    /// A point inside the interval near its centre: `(lo + hi) / 2` rounded, 0 for the
    /// entire line, `-f64::MAX` / `f64::MAX` for half-unbounded intervals.
    #[inline]
    pub fn mid(self) -> f64 {
        match (self.lo == f64::NEG_INFINITY, self.hi == f64::INFINITY) {
            (true, true) => 0.0,
            (true, false) => -f64::MAX,
            (false, true) => f64::MAX,
            (false, false) => (0.5 * self.lo + 0.5 * self.hi).clamp(self.lo, self.hi),
        }
    }

    /// Whether `v` lies in the interval (false for NaN).
    #[inline]
    pub fn contains(self, v: f64) -> bool {
        self.lo <= v && v <= self.hi
    }

    /// Whether every point of `self` lies in `other`.
    #[inline]
    pub fn is_subset(self, other: Interval) -> bool {
        other.lo <= self.lo && self.hi <= other.hi
    }

    /// Magnitude: the largest |x| over the interval, max(|lo|, |hi|).
    #[inline]
    pub fn mag(self) -> f64 {
        max(self.lo.abs(), self.hi.abs())
    }

    /// Mignitude: the smallest |x| over the interval (0 if it contains 0).
    #[inline]
    pub fn mig(self) -> f64 {
        if self.lo > 0.0 {
            self.lo
        } else if self.hi < 0.0 {
            -self.hi
        } else {
            0.0
        }
    }

    /// Absolute value {|x|}: [mig, mag] (exact, no rounding).
    #[inline]
    pub fn abs(self) -> Interval {
        Interval {
            lo: self.mig(),
            hi: self.mag(),
        }
    }

    /// Square {x^2}, tighter than `x * x`: an interval containing 0 gives lower end 0.
    #[inline]
    pub fn sqr(self) -> Interval {
        if self.is_entire() {
            return Interval::ENTIRE;
        }
        let (a, b) = (self.mig(), self.mag());
        Interval {
            lo: max(dn(a * a), 0.0),
            hi: up(b * b),
        }
    }

    /// Square root of the part of the interval that is >= 0 (see the [module docs](self)
    /// on domains); an all-negative interval gives [`Interval::ENTIRE`].
    #[inline]
    pub fn sqrt(self) -> Interval {
        if self.hi < 0.0 || self.is_entire() {
            return Interval::ENTIRE;
        }
        let lo = max(self.lo, 0.0);
        Interval {
            lo: max(dn(lo.sqrt()), 0.0),
            hi: up(self.hi.sqrt()),
        }
    }

    /// Sine: the exact range (extrema inside the interval included), widened outward by
    /// the libm margin and clamped to [-1, 1].
    #[inline]
    pub fn sin(self) -> Interval {
        self.trig(f64::sin, 1)
    }

    /// Cosine: the exact range (extrema inside the interval included), widened outward by
    /// the libm margin and clamped to [-1, 1].
    #[inline]
    pub fn cos(self) -> Interval {
        self.trig(f64::cos, 0)
    }

    /// (sine, cosine) at once: exactly [`Interval::sin`] and [`Interval::cos`], sharing the
    /// range reduction and the libm calls (one `sincos` per end instead of a `sin` and a `cos`).
    #[inline]
    pub fn sin_cos(self) -> (Interval, Interval) {
        match self.quarter_turns() {
            Err(both) => (both, both),
            Ok((k_lo, n)) => {
                let (sa, ca) = self.lo.sin_cos();
                let (sb, cb) = self.hi.sin_cos();
                (trig_range(sa, sb, 1, k_lo, n), trig_range(ca, cb, 0, k_lo, n))
            }
        }
    }

    /// Range of `f` = sin (`max_at = 1`) or cos (`max_at = 0`) over the interval (see
    /// [`trig_range`]).
    #[inline(always)]
    fn trig(self, f: fn(f64) -> f64, max_at: i64) -> Interval {
        match self.quarter_turns() {
            Err(both) => both,
            Ok((k_lo, n)) => trig_range(f(self.lo), f(self.hi), max_at, k_lo, n),
        }
    }

    /// The range reduction shared by sin and cos: `Ok((k_lo, n))` when the multiples k pi/2
    /// inside the interval are among the n (< 4) integers from k_lo (maybe a few more), else
    /// the range both functions have: entire for an entire argument, [-1, 1] for one too wide
    /// or too large to reduce.
    #[inline(always)]
    fn quarter_turns(self) -> Result<(i64, i64), Interval> {
        const FULL: Interval = Interval { lo: -1.0, hi: 1.0 };
        if self.is_entire() {
            return Err(Interval::ENTIRE);
        }
        let (a, b) = (self.lo, self.hi);
        if !(a.abs() <= TRIG_MAX_ARG && b.abs() <= TRIG_MAX_ARG) {
            return Err(FULL);
        }
        let k_lo = ceil_i64(quarter_turns_lb(a));
        let k_hi = floor_i64(quarter_turns_ub(b));
        let n = k_hi - k_lo + 1;
        if n >= 4 { Err(FULL) } else { Ok((k_lo, n)) }
    }

    /// Hyperbolic tangent (increasing), widened by the libm margin, clamped to [-1, 1].
    #[inline]
    pub fn tanh(self) -> Interval {
        if self.is_entire() {
            return Interval::ENTIRE;
        }
        Interval {
            lo: max(tdn(self.lo.tanh()), -1.0),
            hi: min(tup(self.hi.tanh()), 1.0),
        }
    }

    /// Arc cosine (decreasing) of the part of the interval inside [-1, 1], widened by the
    /// libm margin and clamped to [0, pi]; an interval disjoint from [-1, 1] gives
    /// [`Interval::ENTIRE`] (see the [module docs](self) on domains).
    #[inline]
    pub fn acos(self) -> Interval {
        let lo = max(self.lo, -1.0);
        let hi = min(self.hi, 1.0);
        if lo > hi || self.is_entire() {
            return Interval::ENTIRE;
        }
        Interval {
            lo: max(tdn(hi.acos()), 0.0),
            hi: min(tup(lo.acos()), PI_UP),
        }
    }

    /// Four-quadrant arc tangent of `self / x`, i.e. the angle of the points (x, y) with
    /// y in `self`, in (-pi, pi].
    ///
    /// If the box contains the origin or touches the branch cut on the negative x axis
    /// (`x.lo <= 0` and `self` contains 0), the result is [-pi, pi]. Otherwise the angle is
    /// continuous on the box, whose extreme rays from the origin pass through corners, so
    /// the range is that of two well-chosen corners, widened by the libm margin.
    #[inline]
    pub fn atan2(self, x: Interval) -> Interval {
        const FULL: Interval = Interval {
            lo: -PI_UP,
            hi: PI_UP,
        };
        let y = self;
        if y.is_entire() || x.is_entire() {
            return Interval::ENTIRE;
        }
        let (lo, hi) = if y.lo > 0.0 {
            // upper half plane, angles in (0, pi): clockwise-most corner has x = x.hi
            let amin = y_corner(x.hi >= 0.0, y.lo, y.hi).atan2(x.hi);
            let amax = y_corner(x.lo >= 0.0, y.hi, y.lo).atan2(x.lo);
            (amin, amax)
        } else if y.hi < 0.0 {
            // lower half plane, angles in (-pi, 0)
            let amin = y_corner(x.lo >= 0.0, y.lo, y.hi).atan2(x.lo);
            let amax = y_corner(x.hi >= 0.0, y.hi, y.lo).atan2(x.hi);
            (amin, amax)
        } else if x.lo > 0.0 {
            // right half plane, y contains 0: angles in (-pi/2, pi/2)
            (y.lo.atan2(x.lo), y.hi.atan2(x.lo))
        } else {
            // origin inside or the branch cut crossed or touched
            return FULL;
        };
        Interval {
            lo: max(tdn(lo), -PI_UP),
            hi: min(tup(hi), PI_UP),
        }
    }
}

/// `if cond { a } else { b }`, named for the corner choice in [`Interval::atan2`].
#[inline(always)]
fn y_corner(cond: bool, a: f64, b: f64) -> f64 {
    if cond { a } else { b }
}

impl Default for Interval {
    /// The point 0.
    #[inline]
    fn default() -> Interval {
        Interval { lo: 0.0, hi: 0.0 }
    }
}

impl From<f64> for Interval {
    /// The point interval [v, v] (entire if `v` is NaN).
    #[inline]
    fn from(v: f64) -> Interval {
        Interval::point(v)
    }
}

impl fmt::Display for Interval {
    /// `[lo, hi]`, each end with the formatter's precision if one is given.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match f.precision() {
            Some(p) => write!(f, "[{:.*}, {:.*}]", p, self.lo, p, self.hi),
            None => write!(f, "[{}, {}]", self.lo, self.hi),
        }
    }
}

impl fmt::LowerExp for Interval {
    /// `[lo, hi]` with each end in `{:e}` form (precision honoured), to show every digit.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match f.precision() {
            Some(p) => write!(f, "[{:.*e}, {:.*e}]", p, self.lo, p, self.hi),
            None => write!(f, "[{:e}, {:e}]", self.lo, self.hi),
        }
    }
}

impl Neg for Interval {
    type Output = Interval;
    /// {-x}: [-hi, -lo], exact.
    #[inline]
    fn neg(self) -> Interval {
        Interval {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}

impl Add for Interval {
    type Output = Interval;
    /// {x + y}, rounded outward.
    #[inline]
    fn add(self, o: Interval) -> Interval {
        Interval::raw(dn(self.lo + o.lo), up(self.hi + o.hi))
    }
}

impl Sub for Interval {
    type Output = Interval;
    /// {x - y}, rounded outward.
    #[inline]
    fn sub(self, o: Interval) -> Interval {
        Interval::raw(dn(self.lo - o.hi), up(self.hi - o.lo))
    }
}

impl Mul for Interval {
    type Output = Interval;
    /// {x y}: hull of the four end products, rounded outward. A `0 * inf` end product
    /// gives [`Interval::ENTIRE`].
    #[inline]
    fn mul(self, o: Interval) -> Interval {
        let p1 = self.lo * o.lo;
        let p2 = self.lo * o.hi;
        let p3 = self.hi * o.lo;
        let p4 = self.hi * o.hi;
        if p1.is_nan() | p2.is_nan() | p3.is_nan() | p4.is_nan() {
            return Interval::ENTIRE;
        }
        Interval {
            lo: dn(min(min(p1, p2), min(p3, p4))),
            hi: up(max(max(p1, p2), max(p3, p4))),
        }
    }
}

impl Div for Interval {
    type Output = Interval;
    /// {x / y}, rounded outward; [`Interval::ENTIRE`] if `y` contains 0.
    #[inline]
    fn div(self, o: Interval) -> Interval {
        if o.lo <= 0.0 && o.hi >= 0.0 {
            return Interval::ENTIRE;
        }
        let q1 = self.lo / o.lo;
        let q2 = self.lo / o.hi;
        let q3 = self.hi / o.lo;
        let q4 = self.hi / o.hi;
        if q1.is_nan() | q2.is_nan() | q3.is_nan() | q4.is_nan() {
            return Interval::ENTIRE;
        }
        Interval {
            lo: dn(min(min(q1, q2), min(q3, q4))),
            hi: up(max(max(q1, q2), max(q3, q4))),
        }
    }
}

impl Add<f64> for Interval {
    type Output = Interval;
    /// {x + c}, rounded outward.
    #[inline]
    fn add(self, c: f64) -> Interval {
        Interval::raw(dn(self.lo + c), up(self.hi + c))
    }
}

impl Sub<f64> for Interval {
    type Output = Interval;
    /// {x - c}, rounded outward.
    #[inline]
    fn sub(self, c: f64) -> Interval {
        Interval::raw(dn(self.lo - c), up(self.hi - c))
    }
}

impl Mul<f64> for Interval {
    type Output = Interval;
    /// {x c}, rounded outward.
    #[inline]
    fn mul(self, c: f64) -> Interval {
        let (p, q) = (self.lo * c, self.hi * c);
        if c >= 0.0 {
            Interval::raw(dn(p), up(q))
        } else {
            Interval::raw(dn(q), up(p))
        }
    }
}

impl Div<f64> for Interval {
    type Output = Interval;
    /// {x / c}, rounded outward; [`Interval::ENTIRE`] if `c` is 0 or NaN.
    #[inline]
    fn div(self, c: f64) -> Interval {
        let (p, q) = (self.lo / c, self.hi / c);
        if c > 0.0 {
            Interval::raw(dn(p), up(q))
        } else if c < 0.0 {
            Interval::raw(dn(q), up(p))
        } else {
            Interval::ENTIRE
        }
    }
}

impl Add<Interval> for f64 {
    type Output = Interval;
    /// {c + x}, rounded outward.
    #[inline]
    fn add(self, x: Interval) -> Interval {
        x + self
    }
}

impl Sub<Interval> for f64 {
    type Output = Interval;
    /// {c - x}, rounded outward.
    #[inline]
    fn sub(self, x: Interval) -> Interval {
        Interval::raw(dn(self - x.hi), up(self - x.lo))
    }
}

impl Mul<Interval> for f64 {
    type Output = Interval;
    /// {c x}, rounded outward.
    #[inline]
    fn mul(self, x: Interval) -> Interval {
        x * self
    }
}

impl Div<Interval> for f64 {
    type Output = Interval;
    /// {c / x}, rounded outward; [`Interval::ENTIRE`] if `x` contains 0.
    #[inline]
    fn div(self, x: Interval) -> Interval {
        Interval::point(self) / x
    }
}

/// `op=` forms, all defined as `*self = *self op rhs`.
macro_rules! assign_ops {
    ($($tr:ident $m:ident $op:tt),*) => {$(
        impl $tr for Interval {
            #[doc = concat!("`self = self ", stringify!($op), " rhs`.")]
            #[inline]
            fn $m(&mut self, rhs: Interval) {
                *self = *self $op rhs;
            }
        }
        impl $tr<f64> for Interval {
            #[doc = concat!("`self = self ", stringify!($op), " rhs`.")]
            #[inline]
            fn $m(&mut self, rhs: f64) {
                *self = *self $op rhs;
            }
        }
    )*};
}
assign_ops!(AddAssign add_assign +, SubAssign sub_assign -, MulAssign mul_assign *, DivAssign div_assign /);

impl Scalar for Interval {
    #[inline]
    fn cst(v: f64) -> Self {
        Interval::point(v)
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
        Interval::sin(*self)
    }
    #[inline]
    fn cos(&self) -> Self {
        Interval::cos(*self)
    }
    #[inline]
    fn tanh(&self) -> Self {
        Interval::tanh(*self)
    }
    #[inline]
    fn sqrt(&self) -> Self {
        Interval::sqrt(*self)
    }
    #[inline]
    fn acos(&self) -> Self {
        Interval::acos(*self)
    }
    #[inline]
    fn atan2(&self, x: &Self) -> Self {
        Interval::atan2(*self, *x)
    }
    #[inline]
    fn sqr(&self) -> Self {
        Interval::sqr(*self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, TAU};

    /// A general interval: centre in [-60, 60], width 1e-12 .. 100.
    fn general() -> impl Strategy<Value = Interval> {
        (-60.0..60.0f64, -12.0..2.0f64, 0.0..1.0f64).prop_map(|(c, e, s)| {
            let w = 10f64.powf(e);
            Interval::new(c - s * w, c + (1.0 - s) * w)
        })
    }

    /// An interval around 0 (often with an exact 0 end).
    fn straddle() -> impl Strategy<Value = Interval> {
        (0.0..10.0f64, 0.0..10.0f64, 0..4u8).prop_map(|(a, b, k)| match k {
            0 => Interval::new(0.0, b),
            1 => Interval::new(-a, 0.0),
            _ => Interval::new(-a, b),
        })
    }

    fn iv() -> impl Strategy<Value = Interval> {
        prop_oneof![
            4 => general(),
            1 => straddle(),
            1 => (-60.0..60.0f64).prop_map(Interval::point),
        ]
    }

    /// A fraction in [0, 1] that is often exactly an end.
    fn frac() -> impl Strategy<Value = f64> {
        prop_oneof![1 => Just(0.0), 1 => Just(1.0), 4 => 0.0..=1.0f64]
    }

    /// The point at fraction t of x.
    fn at(x: Interval, t: f64) -> f64 {
        (x.lo() + t * (x.hi() - x.lo())).clamp(x.lo(), x.hi())
    }

    fn check(r: Interval, v: f64, what: &str) -> Result<(), TestCaseError> {
        prop_assert!(
            r.contains(v) || (v.is_nan() && r.is_entire()),
            "{what}: {v:e} not in {r:e}"
        );
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]

        #[test]
        fn interval_arith_contains(x in iv(), y in iv(), s in frac(), t in frac(), c in -30.0..30.0f64) {
            let (a, b) = (at(x, s), at(y, t));
            check(x + y, a + b, "add")?;
            check(x - y, a - b, "sub")?;
            check(x * y, a * b, "mul")?;
            if y.contains(0.0) {
                prop_assert!((x / y).is_entire());
            } else {
                check(x / y, a / b, "div")?;
            }
            check(-x, -a, "neg")?;
            check(x + c, a + c, "add f64")?;
            check(x - c, a - c, "sub f64")?;
            check(x * c, a * c, "mul f64")?;
            check(x / c, a / c, "div f64")?;
            check(c + x, c + a, "f64 add")?;
            check(c - x, c - a, "f64 sub")?;
            check(c * x, c * a, "f64 mul")?;
            if !x.contains(0.0) {
                check(c / x, c / a, "f64 div")?;
            }
            check(x.sqr(), a * a, "sqr")?;
            prop_assert!(x.sqr().is_subset(x * x));
            check(x.abs(), a.abs(), "abs")?;
            prop_assert!(x.mag() >= a.abs() && x.mig() <= a.abs());
            check(x.abs().sqrt(), a.abs().sqrt(), "sqrt")?;
            let h = x.hull(y);
            prop_assert!(h.contains(a) && h.contains(b));
            if let Some(i) = x.intersect(y) {
                prop_assert!(i.is_subset(x) && i.is_subset(y));
            } else {
                prop_assert!(x.hi() < y.lo() || y.hi() < x.lo());
            }
            prop_assert!(x.contains(x.mid()));
            prop_assert!(x.width() >= x.hi() - x.lo() && x.width() >= 0.0);
        }

        #[test]
        fn interval_assign_ops_match(x in iv(), y in iv(), c in -30.0..30.0f64) {
            let mut z = x;
            z += y;
            z -= c;
            z *= y;
            z /= c;
            prop_assert_eq!(z, ((x + y) - c) * y / c);
        }

        #[test]
        fn interval_transcendental_contains(x in iv(), s in frac()) {
            let a = at(x, s);
            check(x.sin(), a.sin(), "sin")?;
            check(x.cos(), a.cos(), "cos")?;
            check(x.tanh(), a.tanh(), "tanh")?;
            let u = x / 60.0;
            let ua = at(u, s);
            if ua.abs() <= 1.0 {
                check(u.acos(), ua.acos(), "acos")?;
            }
            prop_assert!(x.sin().is_subset(Interval::new(-1.0, 1.0)));
            prop_assert!(x.cos().is_subset(Interval::new(-1.0, 1.0)));
            prop_assert!(x.tanh().is_subset(Interval::new(-1.0, 1.0)));
        }

        /// sin/cos on intervals around the extrema k pi/2, narrow and wide.
        #[test]
        fn interval_trig_near_extrema(k in -40i32..40, off in -1.0..1.0f64, e in -15.0..0.9f64, s in frac()) {
            let c = f64::from(k) * FRAC_PI_2 + off * 10f64.powf(e);
            let w = 10f64.powf(e);
            let x = Interval::new(c - w, c + 0.5 * w);
            let a = at(x, s);
            check(x.sin(), a.sin(), "sin")?;
            check(x.cos(), a.cos(), "cos")?;
            // the f64 nearest to the extremum, when it lies inside, must be covered too
            let ext = f64::from(k) * FRAC_PI_2;
            for p in [ext.next_down(), ext, ext.next_up()] {
                if x.contains(p) {
                    check(x.sin(), p.sin(), "sin at extremum")?;
                    check(x.cos(), p.cos(), "cos at extremum")?;
                }
            }
            // tightness: the enclosure reaches at most a hair beyond the sampled range
            let (mut smin, mut smax, mut cmin, mut cmax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for i in 0..=200 {
                let p = at(x, f64::from(i) / 200.0);
                smin = smin.min(p.sin());
                smax = smax.max(p.sin());
                cmin = cmin.min(p.cos());
                cmax = cmax.max(p.cos());
            }
            // sampling step <= w/200: the sampled extremum misses the true one by <= (w/200)^2/2
            let slack = 1e-14 + (w / 200.0).powi(2);
            prop_assert!(x.sin().hi() <= smax + slack && x.sin().lo() >= smin - slack, "sin {x:e} -> {:e}, sampled [{smin:e}, {smax:e}]", x.sin());
            prop_assert!(x.cos().hi() <= cmax + slack && x.cos().lo() >= cmin - slack, "cos {x:e} -> {:e}, sampled [{cmin:e}, {cmax:e}]", x.cos());
        }

        /// atan2 over boxes in all quadrants, against the four corners and random points.
        #[test]
        fn interval_atan2_contains(y in iv(), x in iv(), s in frac(), t in frac()) {
            let (y, x) = (y / 20.0, x / 20.0);
            let r = y.atan2(x);
            let (ya, xa) = (at(y, s) + 0.0, at(x, t)); // + 0.0: the real 0 has angle pi, not -pi
            if !(ya == 0.0 && xa == 0.0) {
                check(r, ya.atan2(xa), "atan2")?;
            }
            prop_assert!(r.is_subset(Interval::new(-PI_UP, PI_UP)));
            let crosses = y.contains(0.0) && x.lo() <= 0.0;
            if crosses {
                prop_assert_eq!(r, Interval::new(-PI_UP, PI_UP));
            } else {
                // tight: the corner hull, up to the libm margin
                let mut lo = f64::MAX;
                let mut hi = f64::MIN;
                for (cy, cx) in [(y.lo(), x.lo()), (y.lo(), x.hi()), (y.hi(), x.lo()), (y.hi(), x.hi())] {
                    let v = (cy + 0.0).atan2(cx);
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
                prop_assert!(r.contains(lo) && r.contains(hi));
                prop_assert!(r.lo() >= lo - 1e-14 && r.hi() <= hi + 1e-14, "{r:e} vs corners [{lo:e}, {hi:e}]");
            }
        }

        /// Composite expressions: the interval evaluation encloses the f64 evaluation.
        #[test]
        fn interval_composite_contains(x in general(), y in general(), s in frac(), t in frac()) {
            let (x, y) = (x / 10.0, y / 10.0);
            let (a, b) = (at(x, s), at(y, t));
            fn f<T: Scalar>(x: T, y: T) -> T {
                let u = x.sin() * y.clone() + (x.clone() - y.clone()).sqr() / (y.sqr() + 1.0);
                let v = (x.clone() * y.clone() * 0.3).tanh() - y.cos() * x.cos() * 2.0;
                let w = (v.clone() / 4.0).acos() + x.sqr().sqrt() + y.atan2(&(x.sqr() + 0.5));
                u * v - w / 3.0
            }
            check(f(x, y), f(a, b), "composite")?;
        }
    }

    /// Finite f64 from raw bits (all magnitudes, subnormals included).
    fn any_finite() -> impl Strategy<Value = f64> {
        any::<u64>()
            .prop_map(f64::from_bits)
            .prop_filter("finite", |v| v.is_finite())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(5000))]

        /// Over all magnitudes, the exact result of a point operation (known through the
        /// error-free transformations TwoSum and FMA) is enclosed: rounding really goes outward.
        #[test]
        fn interval_rounding_is_outward(a in any_finite(), b in any_finite()) {
            let (x, y) = (Interval::point(a), Interval::point(b));
            let s = a + b;
            if s.is_finite() {
                let bv = s - a;
                let err = (a - (s - bv)) + (b - bv); // exact a + b - s
                let r = x + y;
                prop_assert!(r.contains(s) && (err <= 0.0 || r.hi() > s) && (err >= 0.0 || r.lo() < s));
            }
            let p = a * b;
            if p.is_finite() && (p == 0.0 || p.abs() > 1e-290) {
                let err = a.mul_add(b, -p); // exact a b - p
                let r = x * y;
                prop_assert!(r.contains(p) && (err <= 0.0 || r.hi() > p) && (err >= 0.0 || r.lo() < p));
                let q = x.sqr();
                prop_assert!(q.contains(a * a) && q.lo() >= 0.0);
            }
            if b != 0.0 {
                let q = a / b;
                let r = x / y;
                if q.is_finite() && (q == 0.0 || q.abs() > 1e-290) {
                    let err = (-q).mul_add(b, a); // exact a - q b, sign of (a/b - q) * sign(b)
                    let e = if b > 0.0 { err } else { -err };
                    prop_assert!(r.contains(q) && (e <= 0.0 || r.hi() > q) && (e >= 0.0 || r.lo() < q));
                }
                prop_assert!(r.lo() <= r.hi());
            }
            let r = (x * 1e-3 + y).sin() - (x / 7.0).cos() * y.tanh();
            prop_assert!(r.lo() <= r.hi());
        }
    }

    /// `round_up` / `round_down` against `next_up` / `next_down`: never narrower, and bit
    /// for bit equal for |v| >= 2^-1019 (and for 0), on every exponent with special and
    /// random mantissas and on 10^7 random bit patterns.
    #[test]
    fn fast_rounding_is_next_up_and_next_down() {
        let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut rnd = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let check = |v: f64| {
            let (u, d) = (round_up(v), round_down(v));
            if v.is_nan() {
                assert!(u.is_nan() && d.is_nan());
                return;
            }
            assert!(u >= v.next_up() && d <= v.next_down(), "{v:e}: {u:e}, {d:e}");
            if v.abs() >= 2f64.powi(-1019) || v == 0.0 {
                assert_eq!(u.to_bits(), v.next_up().to_bits(), "up {v:e}");
                assert_eq!(d.to_bits(), v.next_down().to_bits(), "down {v:e}");
            }
        };
        let specials = [
            0.0,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MAX,
            -f64::MAX,
        ];
        for v in specials {
            check(v);
        }
        let mant = [
            0u64,
            1,
            2,
            3,
            (1 << 51) - 1,
            1 << 51,
            (1 << 51) + 1,
            (1 << 52) - 2,
            (1 << 52) - 1,
        ];
        for e in 0..2047u64 {
            for sign in [0u64, 1] {
                for m in mant {
                    check(f64::from_bits(sign << 63 | e << 52 | m));
                }
                for _ in 0..200 {
                    check(f64::from_bits(sign << 63 | e << 52 | (rnd() & ((1 << 52) - 1))));
                }
            }
        }
        for _ in 0..10_000_000 {
            check(f64::from_bits(rnd()));
        }
    }

    /// `sin_cos` is exactly `sin` and `cos`.
    #[test]
    fn sin_cos_is_sin_and_cos() {
        let mut state: u64 = 0x2545_F491_4F6C_DD1D;
        let mut rnd = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for k in 0..200_000 {
            let c = (rnd() - 0.5) * [1.0, 10.0, 100.0, 1e7][k % 4];
            let w = [0.0, 1e-9, 1e-3, 0.3, 2.0, 7.0][k % 6] * rnd();
            let x = Interval::new(c, c + w);
            assert_eq!(x.sin_cos(), (x.sin(), x.cos()), "{x:e}");
        }
        for x in [
            Interval::ENTIRE,
            Interval::new(0.0, f64::INFINITY),
            Interval::point(0.0),
        ] {
            assert_eq!(x.sin_cos(), (x.sin(), x.cos()));
        }
    }

    #[test]
    fn interval_tightness() {
        let close = |r: Interval, lo: f64, hi: f64| {
            assert!(r.contains(lo) && r.contains(hi), "{r:e} misses [{lo}, {hi}]");
            assert!(
                (r.lo() - lo).abs() <= 1e-15 * lo.abs().max(1e-300) * 20.0 + 1e-320,
                "{r:e} lo vs {lo}"
            );
            assert!(
                (r.hi() - hi).abs() <= 1e-15 * hi.abs().max(1e-300) * 20.0 + 1e-320,
                "{r:e} hi vs {hi}"
            );
        };
        assert_eq!(Interval::new(-2.0, 1.0).sqr().lo(), 0.0);
        close(Interval::new(-2.0, 1.0).sqr(), 0.0, 4.0);
        close(Interval::new(-3.0, -2.0).sqr(), 4.0, 9.0);
        close(Interval::new(0.0, PI).sin(), 0.0, 1.0);
        assert_eq!(Interval::new(0.0, PI).sin().hi(), 1.0);
        close(Interval::new(0.0, PI).cos(), -1.0, 1.0);
        close(
            Interval::new(FRAC_PI_4, 3.0 * FRAC_PI_4).sin(),
            FRAC_PI_4.sin(),
            1.0,
        );
        close(Interval::new(0.1, 0.2).sin(), 0.1f64.sin(), 0.2f64.sin());
        close(Interval::new(0.1, 0.2).cos(), 0.2f64.cos(), 0.1f64.cos());
        close(Interval::new(-0.5, 0.5).cos(), 0.5f64.cos(), 1.0);
        close(Interval::new(3.0, 3.5).cos(), -1.0, 3.5f64.cos());
        assert_eq!(Interval::new(0.0, TAU).sin(), Interval::new(-1.0, 1.0));
        assert_eq!(Interval::new(-1e30, 1.0).cos(), Interval::new(-1.0, 1.0));
        assert_eq!(Interval::new(0.0, f64::INFINITY).sin(), Interval::new(-1.0, 1.0));
        close(Interval::new(-1.0, 0.5).acos(), 0.5f64.acos(), PI);
        close(Interval::new(-2.0, 3.0).tanh(), (-2f64).tanh(), 3f64.tanh());
        close(Interval::new(4.0, 9.0).sqrt(), 2.0, 3.0);
        close(Interval::new(-4.0, 9.0).sqrt(), 0.0, 3.0);
        close(
            Interval::new(1.0, 2.0).atan2(Interval::new(1.0, 2.0)),
            0.5f64.atan(),
            2f64.atan(),
        );
        close(
            Interval::new(1.0, 2.0).atan2(Interval::new(-2.0, 1.0)),
            1f64.atan2(1.0),
            1f64.atan2(-2.0),
        );
        close(
            Interval::new(-2.0, -1.0).atan2(Interval::new(-2.0, -1.0)),
            (-1f64).atan2(-2.0),
            (-2f64).atan2(-1.0),
        );
        close(
            Interval::new(-1.0, 1.0).atan2(Interval::new(1.0, 2.0)),
            -FRAC_PI_4,
            FRAC_PI_4,
        );
        assert_eq!(
            Interval::new(1.0, 2.0) + Interval::new(3.0, 4.0),
            Interval::new(4f64.next_down(), 6f64.next_up())
        );
        assert_eq!(Interval::new(0.0, 1.0).width(), 1.0);
        assert_eq!(Interval::new(-1e-20, 1.0).width(), 1f64.next_up());
        assert_eq!(Interval::new(1e-20, 1.0).width(), 1.0);
        assert_eq!(Interval::point(0.3).width(), 0.0);
        assert_eq!(Interval::new(-3.0, 2.0).mag(), 3.0);
        assert_eq!(Interval::new(-3.0, 2.0).mid(), -0.5);
    }

    #[test]
    fn interval_branch_cut_and_origin() {
        let full = Interval::new(-PI_UP, PI_UP);
        assert_eq!(Interval::new(-1.0, 1.0).atan2(Interval::new(-2.0, -1.0)), full);
        assert_eq!(Interval::new(0.0, 1.0).atan2(Interval::new(-2.0, -1.0)), full);
        assert_eq!(Interval::new(-1.0, -0.0).atan2(Interval::new(-2.0, -1.0)), full);
        assert_eq!(Interval::new(-1.0, 1.0).atan2(Interval::new(-1.0, 1.0)), full);
        assert_eq!(Interval::new(-1.0, 1.0).atan2(Interval::new(0.0, 1.0)), full);
        let r = Interval::new(0.5, 1.0).atan2(Interval::new(-2.0, -1.0));
        assert!(r.hi() < PI && r.lo() > FRAC_PI_2);
        assert!(Interval::point(1.0).atan2(Interval::point(-1e300)).contains(PI));
        assert!(
            Interval::point(1.0)
                .atan2(Interval::point(-f64::INFINITY))
                .contains(PI)
        );
        assert!(
            Interval::point(f64::INFINITY)
                .atan2(Interval::point(1.0))
                .contains(FRAC_PI_2)
        );
    }

    #[test]
    fn interval_nan_and_domains() {
        let e = Interval::ENTIRE;
        assert!(Interval::point(f64::NAN).is_entire());
        assert!(Interval::new(f64::NAN, 1.0).is_entire());
        assert_eq!(Interval::try_new(2.0, 1.0), None);
        assert!(std::panic::catch_unwind(|| Interval::new(2.0, 1.0)).is_err());
        let inf = Interval::new(1.0, f64::INFINITY);
        assert!((inf - inf).is_entire());
        assert!((Interval::point(0.0) * inf).is_entire());
        assert!((inf * 0.0).is_entire());
        assert!((inf / inf).is_entire());
        assert!((inf / f64::INFINITY).is_entire());
        assert!((Interval::point(1.0) / Interval::new(-1.0, 1.0)).is_entire());
        assert!((Interval::point(1.0) / Interval::new(0.0, 1.0)).is_entire());
        assert!((Interval::point(1.0) / Interval::new(-1.0, -0.0)).is_entire());
        assert!((Interval::point(1.0) / 0.0).is_entire());
        assert!((Interval::point(1.0) / f64::NAN).is_entire());
        assert!((Interval::point(1.0) * f64::NAN).is_entire());
        assert!((Interval::point(1.0) + f64::NAN).is_entire());
        for f in [
            Interval::sin,
            Interval::cos,
            Interval::tanh,
            Interval::sqrt,
            Interval::acos,
            Interval::sqr,
        ] {
            assert!(f(e).is_entire());
        }
        assert!(e.atan2(Interval::point(1.0)).is_entire());
        assert!(Interval::point(1.0).atan2(e).is_entire());
        assert!(Interval::new(-2.0, -1.0).sqrt().is_entire());
        assert!(Interval::new(1.5, 2.0).acos().is_entire());
        assert!(Interval::new(-3.0, -1.5).acos().is_entire());
        assert_eq!(Interval::new(0.5, 2.0).acos().lo(), 0.0);
        // overflow rounds to the largest finite number, not past it
        let big = Interval::point(f64::MAX) * 2.0;
        assert_eq!(big, Interval::new(f64::MAX, f64::INFINITY));
        assert_eq!(Interval::ENTIRE.mid(), 0.0);
        assert_eq!(inf.mid(), f64::MAX);
        assert_eq!(format!("{:.2}", Interval::new(0.5, 1.0)), "[0.50, 1.00]");
    }
}
