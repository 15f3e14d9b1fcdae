//! Shared fixtures: the shipped robot, a synthetic stored trajectory, SPEC's goals, and a
//! joint-space reference for the simulator.
#![allow(dead_code)]

use deform::{Deformed, Goal, JointSampler, StoredTrajectory, summarize_intervals};
use library::Trajectory;
use robot::{Planar3, RobotSpec, Vec3};
use sim::{JointPolynomial, Reference};
use std::f64::consts::FRAC_PI_4;
use std::path::PathBuf;

/// The shipped robot.
pub fn arm() -> Planar3 {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/planar3.toml");
    Planar3::from_spec(&RobotSpec::from_file(&path).expect("shipped robot file loads"))
}

/// SPEC §3 nominal start (0, 0.30, pi/4) at rest.
pub const START: [f64; 6] = [0.0, 0.30, FRAC_PI_4, 0.0, 0.0, 0.0];
/// SPEC §3 nominal end.
pub const NOMINAL_END: [f64; 6] = [-0.18, 0.46, FRAC_PI_4, -0.40, 0.40, 0.08];
/// SPEC §4 `paper-deform` end.
pub const DEFORM_END: [f64; 6] = [-0.23, 0.56, 0.64, -0.53, 0.66, 0.03];

/// The `paper-deform` goal (t_h = 1 s).
pub fn paper_deform_goal() -> Goal {
    Goal::to_end(DEFORM_END).with_motion_time(1.0)
}

/// A smooth stand-in for the baked `paper` trajectory: a joint-space quintic from IK(start) at
/// rest to IK(nominal end) with the nominal end velocity (zero end acceleration), mapped to task
/// space through FK, nodes every tf/n, torques from inverse dynamics.
pub fn synthetic_trajectory(arm: &Planar3, start: [f64; 6], end: [f64; 6], tf: f64, n: usize) -> Trajectory {
    let q0 = arm.inverse_kinematics(&[start[0], start[1], start[2]]).unwrap();
    let q1 = arm.inverse_kinematics(&[end[0], end[1], end[2]]).unwrap();
    let v0 = arm.inverse_velocity(&q0, &[start[3], start[4], start[5]]);
    let v1 = arm.inverse_velocity(&q1, &[end[3], end[4], end[5]]);
    let poly = JointPolynomial::quintic_boundary([q0, v0, [0.0; 3]], [q1, v1, [0.0; 3]], tf);
    let mut tr = Trajectory {
        t: vec![],
        x: vec![],
        xd: vec![],
        xdd: vec![],
        tau: vec![],
    };
    for j in 0..=n {
        let t = if j == n { tf } else { tf * j as f64 / n as f64 };
        let (q, qd, qdd) = poly.sample(t);
        let jac = arm.jacobian(&q);
        let xd = robot::mat_vec(&jac, &qd);
        let jq = robot::mat_vec(&jac, &qdd);
        let jdqd = arm.jdot_qdot(&q, &qd);
        tr.t.push(t);
        tr.x.push(arm.forward_kinematics(&q));
        tr.xd.push(xd);
        tr.xdd.push(std::array::from_fn(|i| jq[i] + jdqd[i]));
        tr.tau.push(arm.inverse_dynamics(&q, &qd, &qdd));
    }
    tr
}

/// The synthetic `paper` trajectory (tf = 1 s, N = 40) prepared for deformation.
pub fn synthetic_stored(arm: &Planar3) -> StoredTrajectory {
    let tr = synthetic_trajectory(arm, START, NOMINAL_END, 1.0, 40);
    let s = summarize_intervals(arm, &tr).expect("synthetic trajectory is reachable");
    StoredTrajectory::new(&tr, &s).unwrap()
}

/// The deformed trajectory as a simulator reference (q_d, qdot_d, qddot_d).
pub struct DeformedReference<'a>(pub JointSampler<'a>);

impl<'a> DeformedReference<'a> {
    /// Wraps a deformed trajectory.
    pub fn new(arm: &Planar3, d: &Deformed<'a>) -> Self {
        Self(JointSampler::new(arm, d))
    }
}

impl Reference for DeformedReference<'_> {
    fn duration(&self) -> f64 {
        self.0.duration()
    }
    fn sample(&self, t: f64) -> (Vec3<f64>, Vec3<f64>, Vec3<f64>) {
        self.0.sample(t)
    }
}
