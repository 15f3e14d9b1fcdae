//! The end state of a tip-pose target through the chain's IK.
use super::spec::PoseTarget;
use robot::Chain;

/// The configuration reaching `target`'s pose, seeded at its seed, within the position limits.
pub fn solve_pose(_chain: &Chain, _target: &PoseTarget) -> Result<Vec<f64>, String> {
    Err("the chain IK is not in this build yet".into())
}

/// The joint velocity giving `target`'s twist at `q`.
pub fn solve_twist(_chain: &Chain, _q: &[f64], _target: &PoseTarget) -> Result<Vec<f64>, String> {
    Err("the chain IK is not in this build yet".into())
}
