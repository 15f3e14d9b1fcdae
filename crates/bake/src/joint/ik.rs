//! The end state of a tip-pose target through the chain's damped least-squares IK
//! (`robot::chain::ik`), with its default settings (they enter every entry's problem hash
//! through the end state they produce).

use super::spec::PoseTarget;
use robot::Chain;
use robot::chain::{Data, Pose};
use robot::chain::{IkSettings, inverse_kinematics, joint_velocity};

/// The configuration reaching `target`'s pose, iterated from its seed, within the position
/// limits (the IK clamps every iterate into them and refuses a pose it cannot reach so).
pub fn solve_pose(chain: &Chain, target: &PoseTarget) -> Result<Vec<f64>, String> {
    let model = &chain.model;
    let mut data = Data::<f64>::new(model);
    let pose = Pose {
        rotation: target.rotation,
        translation: target.position,
    };
    inverse_kinematics(model, &mut data, &pose, &target.seed, &IkSettings::default())
        .map_err(|e| e.to_string())
}

/// The joint velocity giving `target`'s twist at `q`: the least-squares solution through J,
/// or, with [`PoseTarget::qd_near`], the one nearest to that velocity (it plus the
/// least-squares correction of the twist it misses). Refuses a near-singular J.
pub fn solve_twist(chain: &Chain, q: &[f64], target: &PoseTarget) -> Result<Vec<f64>, String> {
    let model = &chain.model;
    let mut data = Data::<f64>::new(model);
    let settings = IkSettings::default();
    match &target.qd_near {
        None => joint_velocity(model, &mut data, q, &target.twist, &settings).map_err(|e| e.to_string()),
        Some(near) => {
            robot::chain::jacobian(model, &mut data, q);
            let missed: [f64; 6] = std::array::from_fn(|r| {
                target.twist[r] - data.j.iter().zip(near).map(|(col, v)| col[r] * v).sum::<f64>()
            });
            let dqd = joint_velocity(model, &mut data, q, &missed, &settings).map_err(|e| e.to_string())?;
            Ok(near.iter().zip(&dqd).map(|(a, b)| a + b).collect())
        }
    }
}
