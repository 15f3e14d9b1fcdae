//! The tracking-error bound and the torque enclosure hold in closed loop: computed torque +
//! PD on the Panda, RK4 at 0.5 ms, under worst-sign constant and bang-bang disturbances of
//! amplitude d_bar (issue 12 §3; the `sim` crate's campaign is the full check).

mod joint_fixture;
use deform::{JointChecker, JointSettings, JointStored};
use joint_fixture::*;
use robot::chain::{self, Data};

const STEP: f64 = 0.5e-3;

/// A disturbance tau_d,i(t) and its name.
type Disturbance = (&'static str, Box<dyn Fn(f64, usize) -> f64>);

struct Outcome {
    /// Largest |e_i| / e_max_i, |edot_i| / edot_max_i and torque excess over the enclosure.
    e_ratio: f64,
    edot_ratio: f64,
    torque_outside: usize,
}

fn simulate(
    chain: &robot::Chain,
    d: &deform::JointDeformed<'_>,
    r: &deform::JointReport,
    kp: &[f64],
    kv: &[f64],
    dist: &dyn Fn(f64, usize) -> f64,
) -> Outcome {
    let n = chain.dof();
    let model = &chain.model;
    let mut data = Data::<f64>::new(model);
    let (mut qd_d, mut q_d, mut qdd_d) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    d.sample(0.0, &mut q_d, &mut qd_d, &mut qdd_d);
    let (mut q, mut v) = (q_d.clone(), qd_d.clone());
    let mut tau = vec![0.0; n];
    // the commanded torque and the plant's acceleration at (t, q, v)
    let mut eval = |t: f64, q: &[f64], v: &[f64], tau: &mut [f64], acc: &mut [f64]| {
        let (mut a, mut b, mut c) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        d.sample(t, &mut a, &mut b, &mut c);
        let cmd: Vec<f64> = (0..n)
            .map(|i| c[i] + kv[i] * (b[i] - v[i]) + kp[i] * (a[i] - q[i]))
            .collect();
        chain::inverse_dynamics(model, &mut data, q, v, &cmd);
        tau.copy_from_slice(&data.tau);
        chain::friction(model, &mut data, v);
        let plant: Vec<f64> = (0..n).map(|i| tau[i] + dist(t, i) - data.tau[i]).collect();
        chain::aba(model, &mut data, q, v, &plant);
        acc.copy_from_slice(&data.qdd);
    };
    let t_h = d.motion_time();
    let steps = (t_h / STEP).ceil() as usize;
    let h = t_h / steps as f64;
    let mut out = Outcome {
        e_ratio: 0.0,
        edot_ratio: 0.0,
        torque_outside: 0,
    };
    let mut acc = vec![0.0; n];
    for k in 0..=steps {
        let t = k as f64 * h;
        // check the state at t
        eval(t, &q, &v, &mut tau, &mut acc);
        d.sample(t, &mut q_d, &mut qd_d, &mut qdd_d);
        let tr = &r.tracking;
        for i in 0..n {
            out.e_ratio = out.e_ratio.max((q_d[i] - q[i]).abs() / tr.e_max[i]);
            out.edot_ratio = out.edot_ratio.max((qd_d[i] - v[i]).abs() / tr.edot_max[i]);
        }
        let c = r
            .intervals
            .partition_point(|ir| ir.t1 <= t)
            .min(r.intervals.len() - 1);
        let ir = &r.intervals[c];
        for (i, t) in tau.iter().enumerate() {
            if !(*t >= ir.torque_lo[i] && *t <= ir.torque_hi[i]) {
                out.torque_outside += 1;
            }
        }
        if k == steps {
            break;
        }
        // RK4
        let (mut k1v, mut k2v, mut k3v, mut k4v) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut scratch = vec![0.0; n];
        eval(t, &q, &v, &mut scratch, &mut k1v);
        let k1q = v.clone();
        let q2: Vec<f64> = (0..n).map(|i| q[i] + 0.5 * h * k1q[i]).collect();
        let v2: Vec<f64> = (0..n).map(|i| v[i] + 0.5 * h * k1v[i]).collect();
        eval(t + 0.5 * h, &q2, &v2, &mut scratch, &mut k2v);
        let q3: Vec<f64> = (0..n).map(|i| q[i] + 0.5 * h * v2[i]).collect();
        let v3: Vec<f64> = (0..n).map(|i| v[i] + 0.5 * h * k2v[i]).collect();
        eval(t + 0.5 * h, &q3, &v3, &mut scratch, &mut k3v);
        let q4: Vec<f64> = (0..n).map(|i| q[i] + h * v3[i]).collect();
        let v4: Vec<f64> = (0..n).map(|i| v[i] + h * k3v[i]).collect();
        eval(t + h, &q4, &v4, &mut scratch, &mut k4v);
        for i in 0..n {
            q[i] += h / 6.0 * (k1q[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            v[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
        }
    }
    out
}

#[test]
fn closed_loop_stays_inside_every_bound() {
    let chain = panda();
    let stored = JointStored::from_entry(&panda_reach(&chain), &chain).unwrap();
    let d_bar = 1.2;
    let checker = JointChecker::new(&chain, JointSettings::default().d_bar(d_bar)).unwrap();
    let goal = shifted_goal(&[0.1, 0.05, 0.0, -0.05, 0.0, 0.1, 0.0]);
    let r = checker.check(&stored, &goal).unwrap();
    assert!(
        r.tracking.e_max.iter().all(|e| *e > 0.0 && e.is_finite()),
        "{:?}",
        r.tracking
    );
    let d = checker.retarget(&stored, &goal).unwrap();
    let (kp, kv) = checker.gains();
    let (kp, kv) = (kp.to_vec(), kv.to_vec());
    // resonant bang-bang: the sign of sin at each joint's natural frequency sqrt(kp)
    let omega: Vec<f64> = kp.iter().map(|k| k.sqrt()).collect();
    let cases: Vec<Disturbance> = vec![
        ("constant +", Box::new(move |_, _| d_bar)),
        ("constant -", Box::new(move |_, _| -d_bar)),
        (
            "constant alternating",
            Box::new(move |_, i| if i % 2 == 0 { d_bar } else { -d_bar }),
        ),
        (
            "bang-bang resonant",
            Box::new(move |t, i| d_bar * (omega[i] * t).sin().signum()),
        ),
        (
            "bang-bang 4 Hz",
            Box::new(move |t, i| d_bar * (std::f64::consts::TAU * 4.0 * t + i as f64).sin().signum()),
        ),
    ];
    let mut worst_e = 0.0f64;
    for (name, dist) in &cases {
        let o = simulate(&chain, &d, &r, &kp, &kv, dist.as_ref());
        assert!(
            o.e_ratio <= 1.0,
            "{name}: |e| reached {:.3} of its bound",
            o.e_ratio
        );
        assert!(
            o.edot_ratio <= 1.0,
            "{name}: |edot| reached {:.3} of its bound",
            o.edot_ratio
        );
        assert_eq!(
            o.torque_outside, 0,
            "{name}: commanded torque outside its enclosure"
        );
        worst_e = worst_e.max(o.e_ratio);
    }
    // the disturbance does move the arm (the test is not vacuous)
    assert!(worst_e > 0.01, "largest |e| / bound {worst_e}");
}
