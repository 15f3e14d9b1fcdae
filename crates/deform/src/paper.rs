//! The paper's global bounds: (21) on the joint rates and (34) on the torque, with the
//! constants of (14), (15), (35) from [`WorkspaceConstants`].
//!
//! Every function here combines non-negative upper bounds with `+` and `*` only, so the
//! exact result is below the f64 result times (1 + 1e-13) (at most a few dozen roundings of
//! 2^-53, no cancellation): the returned values are sound upper bounds of the exact
//! expressions.

use crate::constants::WorkspaceConstants;
use robot::Planar3;

/// Rounds an f64 expression of non-negative terms up (see the [module docs](self)).
#[inline]
pub(crate) fn pos_up(v: f64) -> f64 {
    v * (1.0 + 1e-13) + 1e-300
}

/// The paper's (21) (with (13)-(15)): from |xdot_d|_inf <= `xd` and |xddot_d|_inf <= `xdd`
/// on an interval, |qdot_d|_inf <= s_max xd and
/// |qddot_d|_inf <= s_max (xdd + j_max s_max xd), with j_max = jdot_rate s_max xd the bound
/// (14) on ||Jdot|| (which grows with the joint speed). Returns (qdot bound, qddot bound).
///
/// Sound when q_d stays inside the workspace (s_max is a supremum over it), which the
/// kinematic check proves.
#[inline]
pub fn joint_rate_bounds(k: &WorkspaceConstants, xd: f64, xdd: f64) -> (f64, f64) {
    let qd = pos_up(k.s_max * xd);
    let j_max = pos_up(qd * k.jdot_rate);
    (qd, pos_up(k.s_max * (xdd + j_max * qd)))
}

/// The paper's scalar torque bound (34), from its proof (36):
///
/// tau_bound = m_bar |qddot_d| + m_bar |u| + c_bar m (|qdot_d| + |edot|)^2 + g_bar
///             + v_b sqrt(m) (|qdot_d| + |edot|) + k_b,
///
/// with m = 3, |u| <= kv |edot| + kp |e| (the caller passes its bound `u`), and the constants
/// of (35) as sound suprema: ||M||_inf <= m_bar, ||C(q, qdot)||_inf <= c_bar ||qdot||_2
/// (so ||C qdot||_inf <= c_bar sqrt(m) ||qdot||_inf^2 <= c_bar m ||qdot||_inf^2 as the paper
/// writes), ||G||_inf <= g_bar, ||F||_inf <= v_b ||qdot||_inf + k_b <= v_b sqrt(m) ||qdot|| + k_b.
/// One scalar for all joints, to be compared with every joint's limit.
#[inline]
pub fn torque_bound(k: &WorkspaceConstants, qd: f64, qdd: f64, edot: f64, u: f64) -> f64 {
    let v = qd + edot;
    let sqrt_m = 3f64.sqrt().next_up();
    pos_up(k.m_bar * qdd + k.m_bar * u + k.c_bar * 3.0 * v * v + k.g_bar + k.v_b * sqrt_m * v + k.k_b)
}

/// The per-joint form of (34) that the paper recommends: row i with the row constants of
/// (35), |tau_i| <= m_bar_i (|qddot_d| + |u|) + c_bar_i sqrt(m) (|qdot_d| + |edot|)^2 + g_bar_i
/// + b_i (|qdot_d| + |edot_i|) + k_c,i (here ||C qdot||_inf uses sqrt(m), not m).
#[inline]
pub fn torque_bound_per_joint(
    k: &WorkspaceConstants,
    arm: &Planar3,
    qd: f64,
    qdd: f64,
    edot: &[f64; 3],
    u: f64,
) -> [f64; 3] {
    let ed_max = edot.iter().fold(0.0f64, |m, v| m.max(*v));
    let v = qd + ed_max;
    let sqrt_m = 3f64.sqrt().next_up();
    std::array::from_fn(|i| {
        pos_up(
            k.m_bar_row[i] * (qdd + u)
                + k.c_bar_row[i] * sqrt_m * v * v
                + k.g_bar_row[i]
                + (qd + edot[i]) * arm.viscous[i]
                + arm.coulomb[i],
        )
    })
}
