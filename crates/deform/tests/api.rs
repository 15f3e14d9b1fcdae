//! The public API: errors versus verdicts, the joint-space sampler, the offline summaries,
//! entry selection and the serialised report.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
mod common;
use common::*;
use deform::{
    BoundKind, Checker, DeformError, Goal, JointSampler, Report, Settings, StoredTrajectory, Verdict,
    nearest_entry, summarize_intervals,
};
use library::{Entry, EntryStatus, OcpProblem, SolveRecord};
use robot::IkError;

fn checker() -> Checker {
    common::checker(&arm(), Settings::default()).unwrap()
}

#[test]
fn malformed_goals_are_errors() {
    let arm = arm();
    let stored = synthetic_stored(&arm);
    let c = checker();
    let mut nan = DEFORM_END;
    nan[4] = f64::NAN;
    assert!(matches!(
        c.check(&stored, &Goal::to_end(nan)),
        Err(DeformError::GoalNotFinite { .. })
    ));
    let mut inf = START;
    inf[0] = f64::INFINITY;
    assert!(matches!(
        c.check(&stored, &Goal::to_end(DEFORM_END).with_start(inf)),
        Err(DeformError::GoalNotFinite {
            which: deform::Boundary::Start,
            ..
        })
    ));
    for t_h in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(
            matches!(
                c.check(&stored, &paper_deform_goal().with_motion_time(t_h)),
                Err(DeformError::InvalidMotionTime(_))
            ),
            "t_h = {t_h}"
        );
    }
    // beyond reach
    let far = [0.9, 0.1, 0.0, 0.0, 0.0, 0.0];
    let e = c.check(&stored, &Goal::to_end(far)).unwrap_err();
    assert!(
        matches!(
            e,
            DeformError::GoalOutsideWorkspace {
                source: IkError::Unreachable { .. },
                ..
            }
        ),
        "{e}"
    );
    // reachable, but with q2 = 0.05 < q2_min
    let x = arm.forward_kinematics(&[0.5, 0.05, 0.3]);
    let e = c
        .check(&stored, &Goal::to_end([x[0], x[1], x[2], 0.0, 0.0, 0.0]))
        .unwrap_err();
    assert!(
        matches!(
            e,
            DeformError::GoalOutsideWorkspace {
                source: IkError::OutsideWorkspace { .. },
                ..
            }
        ),
        "{e}"
    );
    eprintln!("{e}");
}

#[test]
fn malformed_trajectories_and_settings_are_errors() {
    let arm = arm();
    let tr = synthetic_trajectory(&arm, START, NOMINAL_END, 1.0, 40);
    let s = summarize_intervals(&arm, &tr).unwrap();
    assert!(matches!(
        StoredTrajectory::new(&tr, &s[1..]),
        Err(DeformError::SummaryMismatch { .. })
    ));
    let mut bad = tr.clone();
    bad.t[5] = bad.t[4];
    assert!(matches!(
        summarize_intervals(&arm, &bad),
        Err(DeformError::BadTrajectory(_))
    ));
    let mut one = tr.clone();
    one.t.truncate(1);
    one.x.truncate(1);
    one.xd.truncate(1);
    assert!(matches!(
        StoredTrajectory::new(&one, &[]),
        Err(DeformError::BadTrajectory(_))
    ));
    let entry = Entry {
        name: "broken".into(),
        problem: OcpProblem {
            start: START,
            end: NOMINAL_END,
            tf: 1.0,
            cost: library::CostKind::EffortAboveGravity,
            intervals: 40,
            time_weight: None,
        },
        problem_hash: [0; 32],
        status: EntryStatus::Failed {
            reason: "max iterations".into(),
        },
        solve: SolveRecord {
            status: "failed".into(),
            sqp_iterations: 0,
            qp_iterations: 0,
            objective: 0.0,
            max_defect: 1.0,
            kkt_residual: 1.0,
        },
        trajectory: None,
        intervals: vec![],
        optimality: Default::default(),
    };
    assert!(matches!(
        StoredTrajectory::from_entry(&entry),
        Err(DeformError::FailedEntry { .. })
    ));
    for s in [
        Settings::default().segments(0),
        Settings::default().d_bar(-1.0),
        Settings::default().d_bar(f64::NAN),
        Settings::default().split(2, 0.0),
        Settings::default().gains(deform::Gains {
            kp: [1.0, -1.0, 1.0],
            kv: [1.0; 3],
        }),
    ] {
        assert!(matches!(
            common::checker(&arm, s),
            Err(DeformError::BadSetting { .. })
        ));
    }
}

/// A motion whose boundary poses are fine but which leaves the workspace in between is an
/// infeasible verdict, not an error; so is one that needs too much torque.
#[test]
fn leaving_the_workspace_or_the_torque_limits_is_a_verdict() {
    let arm = arm();
    let stored = synthetic_stored(&arm);
    let c = checker();
    // end nearly stretched (q2 = 0.2), arriving fast from outside the reach
    let q_end = [1.2, 0.2, 0.4];
    let x = arm.forward_kinematics(&q_end);
    let radial = [x[0].cos_dir(x[1]), x[1].sin_dir(x[0])];
    let end = [x[0], x[1], x[2], -1.5 * radial[0], -1.5 * radial[1], 0.0];
    let rep = c.check(&stored, &Goal::to_end(end)).unwrap();
    eprintln!("{:?}", rep.verdict);
    assert!(
        matches!(rep.verdict, Verdict::Workspace { certain: true, .. }),
        "{:?}",
        rep.verdict
    );
    assert!(!rep.feasible && !rep.kinematic_ok);
    // the same goal, three times faster: far beyond the torque limits
    let rep = c
        .check(&stored, &paper_deform_goal().with_motion_time(0.25))
        .unwrap();
    assert!(rep.kinematic_ok);
    assert!(
        matches!(rep.verdict, Verdict::TorqueLimit { .. }),
        "{:?}",
        rep.verdict
    );
    let b = rep.sound.binding.unwrap();
    assert!(b.margin < 0.0 && b.bound > b.tau_max);
}

trait Dir {
    fn cos_dir(self, other: f64) -> f64;
    fn sin_dir(self, other: f64) -> f64;
}
impl Dir for f64 {
    fn cos_dir(self, y: f64) -> f64 {
        self / self.hypot(y)
    }
    fn sin_dir(self, x: f64) -> f64 {
        self / x.hypot(self)
    }
}

#[test]
fn paper_kind_rejects_what_the_sound_kind_accepts() {
    let arm = arm();
    let stored = synthetic_stored(&arm);
    let sound = checker().check(&stored, &paper_deform_goal()).unwrap();
    let paper = common::checker(&arm, Settings::default().bound_kind(BoundKind::Paper))
        .unwrap()
        .check(&stored, &paper_deform_goal())
        .unwrap();
    assert!(sound.feasible && sound.sound.feasible && !sound.paper.feasible);
    assert!(!paper.feasible && paper.decided_by == BoundKind::Paper);
    assert_eq!(sound.intervals, paper.intervals);
    // the paper's scalar is about five orders of magnitude above the sound bound
    let ratio = sound.paper.max_bound[0] / sound.sound.max_bound.iter().cloned().fold(0.0, f64::max);
    eprintln!("paper scalar / sound per-joint max: {ratio:.2e}");
    assert!(ratio > 1e4);
    // the sound bound uses the L1 norms; the paper's (32) for comparison
    let t = &sound.tracking;
    for i in 0..3 {
        assert!(t.u[i] < t.u_termwise[i]);
        assert!(t.e[i] > 0.0 && t.e_paper[i] > 0.0);
    }
}

#[test]
fn zero_disturbance_means_zero_tracking_error() {
    let arm = arm();
    let stored = synthetic_stored(&arm);
    let rep = common::checker(&arm, Settings::default().d_bar(0.0))
        .unwrap()
        .check(&stored, &paper_deform_goal())
        .unwrap();
    assert!(
        rep.intervals
            .iter()
            .all(|i| i.e == [0.0; 3] && i.edot == [0.0; 3] && i.u == [0.0; 3])
    );
}

#[test]
fn report_serialises_and_reuses_its_buffer() {
    let arm = arm();
    let stored = synthetic_stored(&arm);
    let c = checker();
    let mut rep = Report::default();
    c.check_into(&stored, &paper_deform_goal(), &mut rep).unwrap();
    let (ptr, cap) = (rep.intervals.as_ptr(), rep.intervals.capacity());
    c.check_into(&stored, &Goal::to_end(NOMINAL_END), &mut rep)
        .unwrap();
    assert_eq!((rep.intervals.as_ptr(), rep.intervals.capacity()), (ptr, cap));
    let json = serde_json::to_string(&rep).unwrap();
    assert!(json.contains("\"verdict\"") && json.contains("\"tau_sound\"") && json.contains("\"binding\""));
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["intervals"].as_array().unwrap().len(), rep.intervals.len());
}

#[test]
fn joint_sampler_inverts_the_kinematics() {
    let arm = arm();
    let stored = synthetic_stored(&arm);
    let d = deform::retarget(&arm, &stored, &paper_deform_goal()).unwrap();
    let js = JointSampler::new(&arm, &d);
    for k in 0..=100 {
        let t = k as f64 / 100.0 * 0.999 + 0.0003;
        let (x, xd, xdd) = d.sample(t);
        let (q, qd, qdd) = js.sample(t);
        let xf = arm.forward_kinematics(&q);
        let vf = robot::mat_vec(&arm.jacobian(&q), &qd);
        let jq = robot::mat_vec(&arm.jacobian(&q), &qdd);
        let jd = arm.jdot_qdot(&q, &qd);
        for c in 0..3 {
            assert!((xf[c] - x[c]).abs() < 1e-12);
            assert!((vf[c] - xd[c]).abs() < 1e-11);
            assert!((jq[c] + jd[c] - xdd[c]).abs() < 1e-9);
        }
        // and qd is the time derivative of q
        let h = 1e-6;
        let (qp, _, _) = js.sample(t + h);
        let (qm, _, _) = js.sample(t - h);
        for i in 0..3 {
            assert!(((qp[i] - qm[i]) / (2.0 * h) - qd[i]).abs() < 1e-5);
        }
    }
}

#[test]
fn offline_summaries_are_sound_and_tight() {
    let arm = arm();
    let tr = synthetic_trajectory(&arm, START, NOMINAL_END, 1.0, 40);
    let s = summarize_intervals(&arm, &tr).unwrap();
    let stored = StoredTrajectory::new(&tr, &s).unwrap();
    for (j, sum) in s.iter().enumerate() {
        let (a, b) = (tr.t[j], tr.t[j + 1]);
        let mut v = [0.0f64; 3];
        let mut acc = [0.0f64; 3];
        for k in 0..=200 {
            let t = (a + (b - a) * k as f64 / 200.0).clamp(a + 1e-12, b - 1e-12);
            let (x, xd, xdd) = stored.sample(t);
            let q = arm.inverse_kinematics_branch(&x).unwrap();
            for c in 0..3 {
                v[c] = v[c].max(xd[c].abs());
                acc[c] = acc[c].max(xdd[c].abs());
                assert!(
                    sum.q_lo[c] <= q[c] && q[c] <= sum.q_hi[c],
                    "interval {j}: q[{c}] = {} not in [{}, {}]",
                    q[c],
                    sum.q_lo[c],
                    sum.q_hi[c]
                );
            }
        }
        for c in 0..3 {
            assert!(
                v[c] <= sum.xd_sup[c] && sum.xd_sup[c] <= v[c] * (1.0 + 1e-6) + 1e-9,
                "interval {j}: xd sup {} vs sampled {}",
                sum.xd_sup[c],
                v[c]
            );
            assert!(acc[c] <= sum.xdd_sup[c] && sum.xdd_sup[c] <= acc[c] + 1e-9);
            assert!(sum.q_hi[c] - sum.q_lo[c] < 0.2);
        }
    }
}

fn entry(name: &str, end: [f64; 6], status: EntryStatus, with_traj: bool) -> Entry {
    let arm = arm();
    let tr = synthetic_trajectory(&arm, START, NOMINAL_END, 1.0, 8);
    Entry {
        name: name.into(),
        problem: OcpProblem {
            start: START,
            end,
            tf: 1.0,
            cost: library::CostKind::EffortAboveGravity,
            intervals: 8,
            time_weight: None,
        },
        problem_hash: [0; 32],
        status,
        solve: SolveRecord {
            status: "ok".into(),
            sqp_iterations: 1,
            qp_iterations: 1,
            objective: 0.0,
            max_defect: 0.0,
            kkt_residual: 0.0,
        },
        intervals: if with_traj {
            summarize_intervals(&arm, &tr).unwrap()
        } else {
            vec![]
        },
        trajectory: with_traj.then_some(tr),
        optimality: Default::default(),
    }
}

#[test]
fn nearest_entry_uses_the_scaled_metric_and_skips_failures() {
    let ok = EntryStatus::Solved;
    let entries = vec![
        entry("a", NOMINAL_END, ok.clone(), true),
        entry(
            "b",
            [-0.22, 0.55, 0.65, -0.5, 0.6, 0.0],
            EntryStatus::Failed { reason: "x".into() },
            false,
        ),
        entry("c", [-0.25, 0.50, 0.60, -0.5, 0.6, 0.0], ok.clone(), true),
        entry("d", [0.10, 0.40, 0.0, 0.0, 0.0, 0.0], ok.clone(), true),
    ];
    // b is nearest but failed: c wins
    assert_eq!(nearest_entry(&entries, &DEFORM_END, None), Some(2));
    assert_eq!(nearest_entry(&entries, &NOMINAL_END, Some(&START)), Some(0));
    // a start far from every entry's start does not change the order of the ends
    let far_start = [0.1, 0.2, 0.0, 0.0, 0.0, 0.0];
    assert_eq!(
        nearest_entry(&entries, &[0.1, 0.41, 0.0, 0.0, 0.0, 0.0], Some(&far_start)),
        Some(3)
    );
    assert_eq!(nearest_entry(&entries[1..2], &DEFORM_END, None), None);
    // a library index's outlines select exactly as the decoded entries do
    let outlines: Vec<library::EntryOutline> = entries.iter().map(library::EntryOutline::of).collect();
    for (goal, start) in [
        (DEFORM_END, None),
        (NOMINAL_END, Some(&START)),
        ([0.1, 0.41, 0.0, 0.0, 0.0, 0.0], Some(&far_start)),
    ] {
        assert_eq!(
            nearest_entry(&outlines, &goal, start),
            nearest_entry(&entries, &goal, start)
        );
        let m = deform::EntryMetric::default();
        assert_eq!(
            deform::rank_entries(&outlines, &goal, start, &m),
            deform::rank_entries(&entries, &goal, start, &m)
        );
    }
    // metric: 1 rad of phi weighs like 0.1 m, 1 m/s like 0.25 m
    let m = deform::EntryMetric::default();
    let z = [0.0; 6];
    assert!((m.distance_squared(&z, &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]) - 0.01).abs() < 1e-15);
    assert!((m.distance_squared(&z, &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]) - 0.0625).abs() < 1e-15);
    // the chosen entry is deformable
    let s = StoredTrajectory::from_entry(&entries[2]).unwrap();
    assert!(checker().check(&s, &Goal::to_end(DEFORM_END)).is_ok());
}

#[test]
fn summaries_that_understate_the_sups_are_refused() {
    let arm = arm();
    let tr = synthetic_trajectory(&arm, START, NOMINAL_END, 1.0, 40);
    let mut s = summarize_intervals(&arm, &tr).unwrap();
    assert!(StoredTrajectory::new(&tr, &s).is_ok());
    s[7].xd_sup[1] *= 0.9;
    assert!(matches!(
        StoredTrajectory::new(&tr, &s),
        Err(DeformError::BadTrajectory(_))
    ));
}
