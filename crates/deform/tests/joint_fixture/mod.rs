//! Joint-space test motions built without a baked library: a quintic per joint through the
//! `panda-reach` boundary states of docs/method.md §6, torques from the chain's inverse
//! dynamics at the nodes, packed into a `library::JointEntry`.
#![allow(dead_code)]

use collocation::{CostKind, JointProblem, JointState, JointTrajectory};
use library::{EntryStatus, JointEntry, SolveRecord};
use std::f64::consts::PI;
use std::path::PathBuf;

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn panda() -> robot::Chain {
    robot::Chain::from_file(&root().join("robots/panda.toml")).expect("the shipped Panda loads")
}

/// `panda-reach` (docs/method.md §6).
pub fn reach_start() -> Vec<f64> {
    vec![0.0, -PI / 4.0, 0.0, -3.0 * PI / 4.0, 0.0, PI / 2.0, PI / 4.0]
}
pub fn reach_end() -> Vec<f64> {
    vec![1.0, -0.35, 0.0, -2.2, 0.0, 1.9, PI / 4.0]
}
pub fn reach_end_velocity() -> Vec<f64> {
    vec![1.2, 0.6, 0.0, 0.6, 0.0, 0.0, 0.0]
}

/// The quintic on [0, tf] with q(0) = q0, q'(0) = v0, q''(0) = 0, q(tf) = q1, q'(tf) = v1,
/// q''(tf) = 0: (q, q', q'') at t.
pub fn quintic(q0: f64, v0: f64, q1: f64, v1: f64, tf: f64, t: f64) -> [f64; 3] {
    // q = q0 + v0 t + c3 t^3 + c4 t^4 + c5 t^5
    let (t2, t3) = (tf * tf, tf * tf * tf);
    let dq = q1 - q0 - v0 * tf;
    let dv = v1 - v0;
    // c3 t3 + c4 t4 + c5 t5 = dq ; 3 c3 t2 + 4 c4 t3 + 5 c5 t4 = dv ; 6 c3 t + 12 c4 t2 + 20 c5 t3 = 0
    let c3 = (10.0 * dq - 4.0 * dv * tf) / t3;
    let c4 = (-15.0 * dq + 7.0 * dv * tf) / (t3 * tf);
    let c5 = (6.0 * dq - 3.0 * dv * tf) / (t3 * t2);
    [
        q0 + v0 * t + c3 * t.powi(3) + c4 * t.powi(4) + c5 * t.powi(5),
        v0 + 3.0 * c3 * t * t + 4.0 * c4 * t.powi(3) + 5.0 * c5 * t.powi(4),
        6.0 * c3 * t + 12.0 * c4 * t * t + 20.0 * c5 * t.powi(3),
    ]
}

/// A joint entry: the quintic from (q0, rest) to (q1, v1) in tf on `intervals` uniform
/// intervals, tau = ID(q, qdot, qddot) at the nodes.
pub fn quintic_entry(
    chain: &robot::Chain,
    q0: &[f64],
    q1: &[f64],
    v1: &[f64],
    tf: f64,
    intervals: usize,
) -> JointEntry {
    let n = chain.dof();
    let mut data = robot::chain::Data::<f64>::new(&chain.model);
    let mut traj = JointTrajectory {
        dof: n,
        t: Vec::new(),
        q: Vec::new(),
        qd: Vec::new(),
        qdd: Vec::new(),
        tau: Vec::new(),
    };
    for j in 0..=intervals {
        let t = if j == intervals {
            tf
        } else {
            tf * j as f64 / intervals as f64
        };
        traj.t.push(t);
        let s: Vec<[f64; 3]> = (0..n).map(|i| quintic(q0[i], 0.0, q1[i], v1[i], tf, t)).collect();
        let (q, qd, qdd): (Vec<f64>, Vec<f64>, Vec<f64>) = (
            s.iter().map(|v| v[0]).collect(),
            s.iter().map(|v| v[1]).collect(),
            s.iter().map(|v| v[2]).collect(),
        );
        robot::chain::inverse_dynamics(&chain.model, &mut data, &q, &qd, &qdd);
        traj.q.extend(&q);
        traj.qd.extend(&qd);
        traj.qdd.extend(&qdd);
        traj.tau.extend(&data.tau);
    }
    JointEntry {
        name: "quintic".into(),
        problem: JointProblem {
            start: JointState::at_rest(q0.to_vec()),
            end: JointState {
                q: q1.to_vec(),
                qd: v1.to_vec(),
            },
            tf,
            cost: CostKind::EffortAboveGravity,
            intervals,
        },
        problem_hash: [0; 32],
        status: EntryStatus::Solved,
        solve: SolveRecord {
            status: "test fixture".into(),
            sqp_iterations: 0,
            qp_iterations: 0,
            objective: 0.0,
            max_defect: 0.0,
            kkt_residual: 0.0,
        },
        trajectory: Some(traj),
    }
}

/// `panda-reach`'s boundary states as a quintic, tf = 0.8 s, N = 40.
pub fn panda_reach(chain: &robot::Chain) -> JointEntry {
    quintic_entry(
        chain,
        &reach_start(),
        &reach_end(),
        &reach_end_velocity(),
        0.8,
        40,
    )
}

/// A goal near `panda-reach`'s end: every joint moved by `dq`, velocities kept.
pub fn shifted_goal(dq: &[f64]) -> deform::JointGoal {
    let q: Vec<f64> = reach_end().iter().zip(dq).map(|(a, b)| a + b).collect();
    deform::JointGoal::to_end(JointState {
        q,
        qd: reach_end_velocity(),
    })
}
