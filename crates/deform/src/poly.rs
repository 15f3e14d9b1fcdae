//! Cubic pieces and their Bernstein forms (paper (6)-(8), (16)-(20)).
//!
//! Every piece of the stored and of the deformed trajectory is a cubic per task component.
//! Pieces are kept in Taylor form about the left end of their interval,
//! p(s) = c0 + c1 s + c2 s^2 + c3 s^3 with s in [0, Delta] in seconds, so that velocities and
//! accelerations are read off without dividing by Delta (SPEC §5's 1/Delta factors are then
//! built in). [`Cubic`] holds the f64 coefficients that *define* a reference; [`CubicI`] holds
//! interval coefficients, and every enclosure computed from it ([`CubicI::bernstein_hull`],
//! [`CubicI::velocity_range`], ...) is sound: it contains the exact real value of the defined
//! polynomial for every real s in the interval, rounding included (robot's [`Interval`] rounds
//! every operation outward).

use robot::Interval;

/// A cubic in Taylor form about the left end of its interval:
/// p(s) = c[0] + c[1] s + c[2] s^2 + c[3] s^3, s >= 0 in seconds (the power form of (6)/(8)).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Cubic(pub [f64; 4]);

impl Cubic {
    /// The cubic Hermite interpolant on [0, h] through (p0, v0) at 0 and (p1, v1) at h:
    /// the paper's (7) (a_j,k there are these coefficients times h^k).
    pub fn hermite(p0: f64, v0: f64, p1: f64, v1: f64, h: f64) -> Cubic {
        let d = (p1 - p0) / h;
        Cubic([
            p0,
            v0,
            (3.0 * d - 2.0 * v0 - v1) / h,
            (v0 + v1 - 2.0 * d) / (h * h),
        ])
    }

    /// (p(s), p'(s), p''(s)) in f64 (Horner).
    #[inline]
    pub fn eval(&self, s: f64) -> [f64; 3] {
        let [c0, c1, c2, c3] = self.0;
        [
            c0 + s * (c1 + s * (c2 + s * c3)),
            c1 + s * (2.0 * c2 + s * 3.0 * c3),
            2.0 * c2 + s * 6.0 * c3,
        ]
    }

    /// Bernstein control points of p on [0, len] (paper (8) with the parameter u = s/len):
    /// b0 = c0, b1 = c0 + c1 len/3, b2 = c0 + 2 c1 len/3 + c2 len^2/3, b3 = p(len).
    pub fn bernstein(&self, len: f64) -> [f64; 4] {
        let [c0, c1, c2, c3] = self.0;
        let (a1, a2, a3) = (c1 * len, c2 * len * len, c3 * len * len * len);
        [
            c0,
            c0 + a1 / 3.0,
            c0 + 2.0 * a1 / 3.0 + a2 / 3.0,
            c0 + a1 + a2 + a3,
        ]
    }
}

/// A cubic with interval coefficients, in Taylor form about the left end of its interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CubicI(pub [Interval; 4]);

impl CubicI {
    /// The exact (point) coefficients of `c`.
    #[inline]
    pub fn from_cubic(c: &Cubic) -> CubicI {
        CubicI(c.0.map(Interval::point))
    }

    /// The same polynomial re-expanded about `s0` (an enclosure of the shift point):
    /// coefficients p(s0), p'(s0), p''(s0)/2, c3.
    #[inline]
    pub fn shifted(&self, s0: Interval) -> CubicI {
        let [c0, c1, c2, c3] = self.0;
        let e3 = c3;
        let e2 = c2 + c3 * s0 * 3.0;
        let e1 = c1 + (c2 * 2.0 + c3 * s0 * 3.0) * s0;
        let e0 = c0 + (c1 + (c2 + c3 * s0) * s0) * s0;
        CubicI([e0, e1, e2, e3])
    }

    /// p(r s): coefficients times 1, r, r^2, r^3 (`rp` holds those powers).
    #[inline]
    pub fn time_scaled(&self, rp: &[Interval; 4]) -> CubicI {
        CubicI(std::array::from_fn(|k| self.0[k] * rp[k]))
    }

    /// The sum of two cubics about the same point.
    #[inline]
    pub fn add(&self, o: &CubicI) -> CubicI {
        CubicI(std::array::from_fn(|k| self.0[k] + o.0[k]))
    }

    /// Bernstein control points of p on [0, len] (paper (8), (17)).
    #[inline]
    pub fn bernstein(&self, len: Interval) -> [Interval; 4] {
        let [c0, c1, c2, c3] = self.0;
        let a1 = c1 * len;
        let a2 = c2 * len.sqr();
        let a3 = c3 * len.sqr() * len;
        [c0, c0 + a1 / 3.0, c0 + (a1 * 2.0 + a2) / 3.0, c0 + a1 + a2 + a3]
    }

    /// Bernstein coefficients of the velocity p' on [0, len]: the control points
    /// 3 (b_k+1 - b_k) / len of (18) with SPEC §5's 1/len, computed as
    /// [c1, c1 + c2 len, c1 + 2 c2 len + 3 c3 len^2] (no division by len).
    #[inline]
    pub fn velocity_bernstein(&self, len: Interval) -> [Interval; 3] {
        let [_, c1, c2, c3] = self.0;
        let c2l = c2 * len;
        [c1, c1 + c2l, c1 + c2l * 2.0 + c3 * len.sqr() * 3.0]
    }

    /// Bernstein coefficients of the acceleration p'' on [0, len]: the control points
    /// 6 (b_k+2 - 2 b_k+1 + b_k) / len^2 of (19) with SPEC §5's 1/len^2, computed as
    /// [2 c2, 2 c2 + 6 c3 len].
    #[inline]
    pub fn acceleration_bernstein(&self, len: Interval) -> [Interval; 2] {
        let [_, _, c2, c3] = self.0;
        [c2 * 2.0, c2 * 2.0 + c3 * len * 6.0]
    }

    /// Sound enclosure of p over [0, len]: the hull of its Bernstein control points
    /// (the convex-hull property behind (20)).
    #[inline]
    pub fn bernstein_hull(&self, len: Interval) -> Interval {
        bernstein_hull(&self.bernstein(len))
    }

    /// The exact range of the velocity p' (a quadratic) over [0, len], enclosed soundly:
    /// the hull of its values at both ends and, when the vertex s* = -c2/(3 c3) may lie in
    /// [0, len], at the vertex (p'(s*) = c1 - c2^2/(3 c3)). If c3's enclosure contains 0 the
    /// Bernstein hull is used (a sound superset, exact for a linear p').
    #[inline]
    pub fn velocity_range(&self, len: Interval) -> Interval {
        let [_, c1, c2, c3] = self.0;
        let vb = self.velocity_bernstein(len);
        let ends = vb[0].hull(vb[2]);
        if c3.contains(0.0) {
            return ends.hull(vb[1]);
        }
        let s_star = -c2 / (c3 * 3.0);
        if s_star.hi() >= 0.0 && s_star.lo() <= len.hi() {
            ends.hull(c1 - c2.sqr() / (c3 * 3.0))
        } else {
            ends
        }
    }

    /// The exact range of the acceleration p'' (linear) over [0, len]: the hull of its ends.
    #[inline]
    pub fn acceleration_range(&self, len: Interval) -> Interval {
        let a = self.acceleration_bernstein(len);
        a[0].hull(a[1])
    }
}

/// The hull of a set of Bernstein control points: by non-negativity of the Bernstein basis
/// (the argument of (20)) it encloses the polynomial over its whole parameter interval.
#[inline]
pub fn bernstein_hull(cp: &[Interval]) -> Interval {
    cp.iter().skip(1).fold(cp[0], |h, c| h.hull(*c))
}

/// Largest magnitude over a set of intervals (the max |.| of (20)).
#[inline]
pub fn max_mag(v: &[Interval]) -> f64 {
    v.iter().fold(0.0f64, |m, c| m.max(c.mag()))
}

/// An enclosure of `b - a` for floats `a <= b`.
#[inline]
pub fn diff(a: f64, b: f64) -> Interval {
    Interval::point(b) - Interval::point(a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_meets_its_ends() {
        let c = Cubic::hermite(0.3, -1.0, 0.7, 2.0, 0.25);
        let a = c.eval(0.0);
        let b = c.eval(0.25);
        assert!((a[0] - 0.3).abs() < 1e-15 && (a[1] + 1.0).abs() < 1e-15);
        assert!((b[0] - 0.7).abs() < 1e-14 && (b[1] - 2.0).abs() < 1e-13);
    }

    #[test]
    fn shift_and_bernstein_agree_with_f64() {
        let c = Cubic([0.1, -0.4, 3.0, -7.0]);
        let ci = CubicI::from_cubic(&c);
        let s0 = 0.13;
        let sh = ci.shifted(Interval::point(s0));
        for k in 0..=10 {
            let s = 0.02 * k as f64;
            let want = c.eval(s0 + s);
            let got = sh.0[0] + sh.0[1] * s + sh.0[2] * s * s + sh.0[3] * s * s * s;
            assert!((got.mid() - want[0]).abs() < 1e-14);
        }
        let b = ci.bernstein(Interval::point(0.2));
        let bf = c.bernstein(0.2);
        for k in 0..4 {
            assert!(b[k].contains(bf[k]) || (b[k].mid() - bf[k]).abs() < 1e-15);
        }
    }

    #[test]
    fn velocity_range_is_exact_for_an_interior_vertex() {
        // p' = 1 - 4 (s - 0.5)^2 = -4 s^2 + 4 s on [0, 1]: range [0, 1]
        let c = CubicI::from_cubic(&Cubic([0.0, 0.0, 2.0, -4.0 / 3.0]));
        let r = c.velocity_range(Interval::point(1.0));
        assert!(r.contains(0.0) && r.contains(1.0));
        assert!(r.hi() < 1.0 + 1e-14 && r.lo() > -1e-14, "{r:?}");
    }
}
