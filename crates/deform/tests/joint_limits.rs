//! The joint-space verdicts: position and velocity limits refuse a motion that leaves them,
//! a motion too fast for its motors is infeasible in fact, and a comfortable one is proven
//! (issue 12 §3).

mod joint_fixture;
use collocation::JointState;
use deform::{JointChecker, JointGoal, JointSettings, JointStored, JointVerdict, LimitKind};
use joint_fixture::*;

fn setup() -> (robot::Chain, JointStored) {
    let chain = panda();
    let stored = JointStored::from_entry(&panda_reach(&chain), &chain).unwrap();
    (chain, stored)
}

#[test]
fn a_comfortable_retarget_is_proven_feasible() {
    let (chain, stored) = setup();
    let r = JointChecker::new(&chain, JointSettings::default())
        .unwrap()
        .check(&stored, &shifted_goal(&[0.1, 0.05, 0.0, -0.05, 0.0, 0.1, 0.0]))
        .unwrap();
    assert_eq!(r.verdict, JointVerdict::Feasible);
    assert!(r.feasible && r.margin > 0.0 && !r.undecided() && !r.infeasible_in_fact());
    assert_eq!(r.joint_names[0], "panda_joint1");
}

#[test]
fn an_overshooting_position_is_refused_in_fact() {
    let (chain, stored) = setup();
    // joint 4 (upper limit -0.0698 rad) starts at -0.3 and ends at -0.1 moving down at
    // 1.5 rad/s: the cubic passes above the end, beyond the limit, and comes back
    let mut q0 = reach_start();
    q0[3] = -0.3;
    let mut q = reach_end();
    q[3] = -0.1;
    let mut qd = reach_end_velocity();
    qd[3] = -1.5;
    let goal = JointGoal::to_end(JointState { q, qd }).with_start(JointState::at_rest(q0));
    let r = JointChecker::new(&chain, JointSettings::default())
        .unwrap()
        .check(&stored, &goal)
        .unwrap();
    assert!(
        matches!(
            r.verdict,
            JointVerdict::JointLimit {
                joint: 3,
                kind: LimitKind::Position,
                certain: true,
                ..
            }
        ),
        "{:?}",
        r.verdict
    );
    assert!(!r.feasible && r.infeasible_in_fact());
}

#[test]
fn a_velocity_beyond_its_limit_is_refused() {
    let (chain, stored) = setup();
    // a large position change at the end in a short time: joint 4 must exceed 2.175 rad/s
    let mut q = reach_end();
    q[3] = -0.9;
    let r = JointChecker::new(&chain, JointSettings::default())
        .unwrap()
        .check(
            &stored,
            &JointGoal::to_end(JointState {
                q,
                qd: reach_end_velocity(),
            })
            .with_motion_time(0.6),
        )
        .unwrap();
    assert!(
        matches!(
            r.verdict,
            JointVerdict::JointLimit {
                joint: 3,
                kind: LimitKind::Velocity,
                certain: true,
                ..
            }
        ),
        "{:?}",
        r.verdict
    );
}

#[test]
fn a_motion_too_fast_for_its_motors_is_infeasible_in_fact() {
    let (chain, stored) = setup();
    // the whole reach in 0.3 s: accelerations ~7x, the undisturbed torque above 87 N m
    let checker = JointChecker::new(&chain, JointSettings::default().limit_depth(2)).unwrap();
    let r = checker
        .check(&stored, &JointGoal::default().with_motion_time(0.35))
        .unwrap();
    match r.verdict {
        JointVerdict::TorqueLimit { .. } => {
            assert!(r.infeasible_in_fact(), "{:?}", r.refinement);
            let p = r.refinement.in_fact.unwrap();
            assert!(p.torque.abs() > p.tau_max);
        }
        JointVerdict::JointLimit { certain, .. } => assert!(certain, "{:?}", r.verdict),
        v => panic!("a 0.35 s reach passed as {v:?}"),
    }
    assert!(!r.feasible);
}

#[test]
fn a_tiny_budget_leaves_a_tight_case_undecided_and_a_larger_one_decides_it() {
    let (mut chain, stored) = setup();
    let goal = shifted_goal(&[0.1, 0.05, 0.0, -0.05, 0.0, 0.1, 0.0]);
    // the undisturbed peak torque of joint 2 by dense sampling, and a limit 3 % above it
    let d = deform::joint_retarget(&stored, &goal).unwrap();
    let mut data = robot::chain::Data::<f64>::new(&chain.model);
    let (mut q, mut qd, mut qdd) = (vec![0.0; 7], vec![0.0; 7], vec![0.0; 7]);
    let mut peak = 0.0f64;
    for k in 0..=4000 {
        d.sample(d.motion_time() * k as f64 / 4000.0, &mut q, &mut qd, &mut qdd);
        robot::chain::inverse_dynamics(&chain.model, &mut data, &q, &qd, &qdd);
        peak = peak.max(data.tau[1].abs());
    }
    chain.model.joints[1].tau_max = 1.03 * peak;
    let coarse = JointChecker::new(
        &chain,
        JointSettings::default().refine_budget(0).mean_value(false),
    )
    .unwrap();
    let a = coarse.check(&stored, &goal).unwrap();
    assert!(
        !a.feasible && a.undecided() && !a.infeasible_in_fact(),
        "{:?}",
        a.verdict
    );
    assert!(matches!(a.verdict, JointVerdict::TorqueLimit { joint: 1, .. }));
    let b = JointChecker::new(&chain, JointSettings::default())
        .unwrap()
        .check(&stored, &goal)
        .unwrap();
    assert!(b.feasible, "{:?} margin {}", b.verdict, b.margin);
    assert!(b.margin < 0.03 && b.margin >= 0.0);
    // and 1 % below the peak: infeasible in fact
    chain.model.joints[1].tau_max = 0.99 * peak;
    let c = JointChecker::new(&chain, JointSettings::default())
        .unwrap()
        .check(&stored, &goal)
        .unwrap();
    assert!(c.infeasible_in_fact(), "{:?} {:?}", c.verdict, c.refinement);
}

#[test]
fn a_velocity_limit_the_desired_motion_meets_but_the_disturbed_robot_may_not_is_refused() {
    let (mut chain, stored) = setup();
    let goal = shifted_goal(&[0.1, 0.05, 0.0, -0.05, 0.0, 0.1, 0.0]);
    // joint 1's desired peak speed by dense sampling, and a limit 0.05 % above it
    let d = deform::joint_retarget(&stored, &goal).unwrap();
    let (mut q, mut qd, mut qdd) = (vec![0.0; 7], vec![0.0; 7], vec![0.0; 7]);
    let mut peak = 0.0f64;
    for k in 0..=4000 {
        d.sample(d.motion_time() * k as f64 / 4000.0, &mut q, &mut qd, &mut qdd);
        peak = peak.max(qd[0].abs());
    }
    chain.model.joints[0].v_max = 1.0005 * peak;
    // no disturbance: the robot tracks exactly, the desired motion's margin suffices
    let calm = JointChecker::new(&chain, JointSettings::default().d_bar(0.0))
        .unwrap()
        .check(&stored, &goal)
        .unwrap();
    assert!(calm.feasible, "{:?}", calm.verdict);
    // under 1.2 N m the robot's speed is only known within edot_max of the desired one,
    // which is far more than 0.05 % of it: not proven (and not infeasible in fact)
    let pushed = JointChecker::new(&chain, JointSettings::default().d_bar(1.2))
        .unwrap()
        .check(&stored, &goal)
        .unwrap();
    assert!(
        pushed.tracking.edot_max[0] > 0.0005 * peak,
        "{:?}",
        pushed.tracking.edot_max
    );
    assert!(
        matches!(
            pushed.verdict,
            JointVerdict::JointLimit {
                joint: 0,
                kind: LimitKind::Velocity,
                certain: false,
                ..
            }
        ),
        "{:?}",
        pushed.verdict
    );
    assert!(!pushed.feasible && pushed.undecided() && !pushed.infeasible_in_fact());
}

#[test]
fn a_disturbance_that_could_push_the_robot_past_its_limits_is_never_feasible() {
    let (chain, stored) = setup();
    // 1e4 N m: the tracking bound still closes (M >= diag(armature) bounds M^-1 for every
    // q), but it is radians wide, so the robot's own positions are not within the limits
    let r = JointChecker::new(&chain, JointSettings::default().d_bar(1e4))
        .unwrap()
        .check(&stored, &shifted_goal(&[0.1, 0.05, 0.0, -0.05, 0.0, 0.1, 0.0]))
        .unwrap();
    assert!(
        r.tracking.e_max.iter().all(|e| *e > 1.0),
        "{:?}",
        r.tracking.e_max
    );
    assert!(
        matches!(r.verdict, JointVerdict::JointLimit { certain: false, .. }),
        "{:?}",
        r.verdict
    );
    assert!(!r.feasible && r.undecided() && !r.infeasible_in_fact());
}
