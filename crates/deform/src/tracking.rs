//! Bounds on the tracking error of the computed-torque + PD controller (paper §V-A.3,
//! (22)-(33), with docs/method.md §5's fixes).
//!
//! # Error dynamics (the sign)
//!
//! The plant is M(q) qddot + N(q, qdot) = tau + tau_d and the controller commands
//! tau = M(q)(qddot_d + u) + N(q, qdot) with u = kv edot + kp e, e = q_d - q. Subtracting,
//! M(q)(qddot - qddot_d - u) = tau_d, so qddot = qddot_d + u + w with w = M(q)^-1 tau_d and
//! e'' = qddot_d - qddot = -u - w: per joint
//!
//! e_i'' + kv_i e_i' + kp_i e_i = -w_i,   |w_i| <= d_bar sum_k |(M^-1)_ik|.
//!
//! (The paper's (22) writes e'' = u + w_dist with its own sign convention; the sign does not
//! change any amplitude bound.)
//!
//! # Amplitude bounds (sound)
//!
//! With e(0) = edot(0) = 0, e = -(g * w) where g is the impulse response of
//! 1/(s^2 + kv s + kp), hence |e|_inf <= ||g||_1 |w|_inf (Young's inequality) — the L1 norm of
//! the impulse response is the exact amplitude-to-amplitude gain. Likewise edot with g' (the
//! response of s/(s^2 + kv s + kp)) and the feedback u = kv edot + kp e with the response of
//! (kv s + kp)/(s^2 + kv s + kp), whose L1 norm is smaller than kv ||g'||_1 + kp ||g||_1
//! because it keeps the cancellation between the two terms. For critical damping
//! (kv = 2 sqrt(kp), omega = sqrt(kp)): ||g||_1 = 1/kp, ||g'||_1 = 2/(e omega) and
//! ||(kv s + kp)/(...)||_1 = 1 + 2 e^-2 (independent of kp). [`impulse_l1`] computes these
//! norms in closed form for every damping.
//!
//! # The paper's bounds (for comparison)
//!
//! (26)-(32) multiply the H2 norms ||G||_2 = (2 kv kp)^-1/2, ||s G||_2 = (2 kv)^-1/2 ((31) for
//! kv = 2 sqrt(kp)) by the disturbance amplitude; that bounds the peak only against the
//! disturbance's energy, so it is not a valid amplitude bound (docs/method.md §5). (33) with the fix of docs/method.md §5:
//! |eddot_i| <= kp_i |e_i| + kv_i |edot_i| + m_inv d_bar.

use serde::Serialize;

pub use robot::Gains;

/// Relative inflation applied to the closed-form L1 norms to cover their floating-point
/// rounding (a few dozen operations, each correctly rounded or within a few ulps in libm).
const L1_INFLATION: f64 = 1e-10;

/// cosh-like and sinh/sqrt-like fundamental solutions of y'' + 2 alpha y' + kp y = 0 after
/// removing e^{-alpha t}: with D = alpha^2 - kp, ch(t) = cosh(sqrt(D) t) and
/// sh(t) = sinh(sqrt(D) t)/sqrt(D) for D > 0, cos / sin(sqrt(-D) t)/sqrt(-D) for D < 0, and
/// 1, t for D = 0; by series when |D| t^2 is small (no cancellation near critical damping).
fn ch_sh(d: f64, t: f64) -> (f64, f64) {
    let x = d * t * t;
    if x.abs() < 1e-3 {
        // cosh(sqrt x) = sum x^k/(2k)!, sinh(sqrt x)/sqrt x = sum x^k/(2k+1)!
        let (mut c, mut s, mut term_c, mut term_s) = (1.0, 1.0, 1.0, 1.0);
        for k in 1..8 {
            let k = k as f64;
            term_c *= x / ((2.0 * k - 1.0) * (2.0 * k));
            term_s *= x / ((2.0 * k) * (2.0 * k + 1.0));
            c += term_c;
            s += term_s;
        }
        (c, s * t)
    } else if d > 0.0 {
        let g = d.sqrt();
        ((g * t).cosh(), (g * t).sinh() / g)
    } else {
        let b = (-d).sqrt();
        ((b * t).cos(), (b * t).sin() / b)
    }
}

/// The L1 norm int_0^inf |y(t)| dt of the impulse response y of
/// (p s + q) / (s^2 + kv s + kp), kp, kv > 0, in closed form for every damping.
///
/// y(t) = e^{-alpha t} (p ch(t) + (q - p alpha) sh(t)) with alpha = kv/2 (see `ch_sh`), and its
/// integral from 0 is S(t) = q/kp + e^{-alpha t}(z0 ch(t) + (z1 + alpha z0) sh(t)) with
/// z0 = -q/kp, z1 = p. The norm is the sum of |S| increments between the sign changes of y:
/// none or one for real poles; for complex poles the first zero t1 followed by zeros every
/// pi/beta, where S - q/kp shrinks by rho = e^{-alpha pi / beta} and flips sign each time,
/// a geometric series: |S(t1)| + |S(t1) - q/kp| (1 + rho)/(1 - rho).
///
/// Examples (critical damping, omega = sqrt(kp)): (p, q) = (0, 1) gives 1/kp, (1, 0) gives
/// 2/(e omega), (kv, kp) gives 1 + 2/e^2. The result is inflated by a relative 1e-10 to cover
/// rounding.
pub fn impulse_l1(p: f64, q: f64, kv: f64, kp: f64) -> f64 {
    let alpha = 0.5 * kv;
    let d = alpha * alpha - kp;
    let b = q - p * alpha;
    let (z0, z1) = (-q / kp, p);
    let s_at = |t: f64| {
        let (c, s) = ch_sh(d, t);
        q / kp + (-alpha * t).exp() * (z0 * c + (z1 + alpha * z0) * s)
    };
    let s_inf = q / kp;
    let total = if d < 0.0 {
        // complex poles: zeros of p cos(beta t) + b sin(beta t)/beta at beta t = theta + n pi
        let beta = (-d).sqrt();
        let theta = (-p * beta).atan2(b);
        let mut first = theta.rem_euclid(std::f64::consts::PI);
        if first <= 0.0 {
            first = std::f64::consts::PI;
        }
        let t1 = first / beta;
        let rho = (-alpha * std::f64::consts::PI / beta).exp();
        let s1 = s_at(t1);
        s1.abs() + (s1 - s_inf).abs() * (1.0 + rho) / (1.0 - rho)
    } else {
        // real poles: p ch + b sh = 0 <=> sh/ch = -p/b; sh/ch rises from 0 towards
        // 1/sqrt(D) (infinity when D = 0)
        let k = if b != 0.0 { -p / b } else { f64::NAN };
        let t1 = if k > 0.0 {
            if d == 0.0 {
                Some(k)
            } else {
                let g = d.sqrt();
                if g * k < 1.0 {
                    Some((g * k).atanh() / g)
                } else {
                    None
                }
            }
        } else {
            None
        };
        match t1 {
            Some(t1) if t1 > 0.0 => {
                let s1 = s_at(t1);
                s1.abs() + (s_inf - s1).abs()
            }
            _ => s_inf.abs(),
        }
    };
    total * (1.0 + L1_INFLATION)
}

/// Per-joint amplitude gains from |w_i|_inf to the tracking quantities (see the
/// docs of the `tracking` module).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorGains {
    /// ||g||_1: |e_i|_inf <= e |w_i|_inf (1/kp for critical damping).
    pub e: [f64; 3],
    /// ||g'||_1: |edot_i|_inf <= edot |w_i|_inf (2/(e sqrt(kp)) for critical damping).
    pub edot: [f64; 3],
    /// L1 norm of the response of u = kv edot + kp e: |u_i|_inf <= u |w_i|_inf
    /// (1 + 2 e^-2 for critical damping).
    pub u: [f64; 3],
    /// The paper's ||G||_2 = (2 kv kp)^-1/2 ((31)), for comparison only.
    pub e_h2: [f64; 3],
    /// The paper's ||s G||_2 = (2 kv)^-1/2 ((31)), for comparison only.
    pub edot_h2: [f64; 3],
}

impl ErrorGains {
    /// The gains for the PD gains `g` (assumed valid).
    pub fn new(g: &Gains) -> Self {
        Self {
            e: std::array::from_fn(|i| impulse_l1(0.0, 1.0, g.kv[i], g.kp[i])),
            edot: std::array::from_fn(|i| impulse_l1(1.0, 0.0, g.kv[i], g.kp[i])),
            u: std::array::from_fn(|i| impulse_l1(g.kv[i], g.kp[i], g.kv[i], g.kp[i])),
            e_h2: std::array::from_fn(|i| (1.0 / (2.0 * g.kv[i] * g.kp[i])).sqrt()),
            edot_h2: std::array::from_fn(|i| (1.0 / (2.0 * g.kv[i])).sqrt()),
        }
    }
}

/// Sound tracking bounds for a per-joint bound `w` on |M^-1 tau_d|: (|e|, |edot|, |u|).
#[inline]
pub fn tracking_bounds(eg: &ErrorGains, w: &[f64; 3]) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let up = |a: f64, b: f64| {
        if b == 0.0 {
            0.0
        } else {
            (robot::Interval::point(a) * b).hi()
        }
    };
    (
        std::array::from_fn(|i| up(eg.e[i], w[i])),
        std::array::from_fn(|i| up(eg.edot[i], w[i])),
        std::array::from_fn(|i| up(eg.u[i], w[i])),
    )
}

/// The paper's (32) and the corrected (33) of docs/method.md §5 for a scalar bound m_inv d_bar on |w|:
/// (|e_i|, |edot_i|, |eddot_i|) per joint. Not a valid amplitude bound (docs/method.md §5); reported for
/// comparison.
pub fn paper_error_bounds(eg: &ErrorGains, g: &Gains, m_inv_d: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let e: [f64; 3] = std::array::from_fn(|i| eg.e_h2[i] * m_inv_d);
    let ed: [f64; 3] = std::array::from_fn(|i| eg.edot_h2[i] * m_inv_d);
    let edd = std::array::from_fn(|i| g.kp[i] * e[i] + g.kv[i] * ed[i] + m_inv_d);
    (e, ed, edd)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn critical_damping_closed_forms() {
        for kp in [841.0, 1089.0, 1369.0, 4.0] {
            let kv = 2.0 * f64::sqrt(kp);
            let w = kp.sqrt();
            let rel = |a: f64, b: f64| (a - b).abs() / b;
            assert!(rel(impulse_l1(0.0, 1.0, kv, kp), 1.0 / kp) < 1e-9);
            assert!(rel(impulse_l1(1.0, 0.0, kv, kp), 2.0 / (std::f64::consts::E * w)) < 1e-9);
            assert!(rel(impulse_l1(kv, kp, kv, kp), 1.0 + 2.0 * (-2.0f64).exp()) < 1e-9);
        }
    }

    #[test]
    fn underdamped_position_norm_matches_the_coth_formula() {
        let (kp, kv) = (100.0f64, 6.0);
        let a = 3.0f64;
        let b = (kp - a * a).sqrt();
        let want = 1.0 / (kp * (a * std::f64::consts::PI / (2.0 * b)).tanh());
        assert!((impulse_l1(0.0, 1.0, kv, kp) - want).abs() < 1e-9 * want);
    }
}
