//! Interval inverse kinematics of task boxes (the kinematic check of §V-A).

use robot::{IkError, Interval, Planar3};
use std::f64::consts::PI;

/// Sound enclosure of q = IK(x) over the task box `xbox` on the elbow branch, by the robot's
/// interval inverse kinematics; with `workspace` it also proves q2 in [q2_min, q2_max] over
/// the whole box (`Planar3::check_workspace`).
///
/// When the wrist box touches the branch cut of atan2 (the negative x axis) the direct
/// evaluation returns q1 in [-pi, pi]; the box is then solved rotated by pi about the base,
/// IK(-x, -y, phi + pi) = (q1 + pi, q2, q3), which keeps q1 narrow. The result may differ
/// from the point IK by 2 pi in q1 (and q3 = phi - q1 - q2 by the opposite amount); the
/// kinematics and dynamics are 2 pi-periodic in every joint angle, so every enclosure
/// computed from it is still sound.
pub fn task_box_ik(arm: &Planar3, xbox: &[Interval; 3], workspace: bool) -> Result<[Interval; 3], IkError> {
    let mut q = arm.inverse_kinematics_branch(xbox)?;
    if q[0].width() > PI {
        let rot = [-xbox[0], -xbox[1], xbox[2] + PI];
        let qr = arm.inverse_kinematics_branch(&rot)?;
        if qr[0].width() < q[0].width() {
            q = [qr[0] - PI, qr[1], qr[2]];
        }
    }
    if workspace {
        arm.check_workspace(&q)?;
    }
    Ok(q)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::test_arm as arm;

    #[test]
    fn rotated_ik_encloses_points_across_the_branch_cut() {
        let arm = arm();
        // wrist on the negative x axis
        let q0 = [PI - 0.3, 1.0, 0.2];
        let x = arm.forward_kinematics(&q0);
        let xbox = x.map(|v| Interval::new(v - 1e-3, v + 1e-3));
        let q = task_box_ik(&arm, &xbox, true).unwrap();
        assert!(q[0].width() < 0.1, "{q:?}");
        for k in 0..50 {
            let f = k as f64 / 49.0;
            let xp = [x[0] - 1e-3 + 2e-3 * f, x[1] + 1e-3 - 2e-3 * f, x[2]];
            let qp = arm.inverse_kinematics(&xp).unwrap();
            let wrap = |a: f64, iv: Interval| {
                let n = ((iv.mid() - a) / (2.0 * PI)).round();
                a + 2.0 * PI * n
            };
            assert!(
                q[0].contains(wrap(qp[0], q[0])) && q[1].contains(qp[1]) && q[2].contains(wrap(qp[2], q[2]))
            );
        }
    }
}
