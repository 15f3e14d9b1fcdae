//! The n-joint simulator: bit for bit planar3's on planar3 (same records, same maxima, every
//! model of the standard set), the chain's ABA plant against the closed form, and on the Panda
//! and the UR5 the independent truths of closed_loop.rs: exact tracking without disturbance
//! (torque = inverse dynamics of the reference), the analytic steady state, and the sound
//! amplitude bound of the error.

use robot::chain::{Chain, TrackingGains};
use robot::{Planar3, RobotSpec};
use sim::joint_space::{
    ChainPlant, Fixed3, JointDisturbanceModel, JointDisturbanceSet, JointQuintic, JointRecord,
    JointReference, PLANAR3_MAX_STEP, Planar3Plant, Plant, joint_interval_maxima, simulate_joint,
    simulate_joint_with_max,
};
use sim::{DEFAULT_STEP, DisturbanceSet, FnReference, Gains, JointPolynomial, Record, Reference, SimError};
use std::path::Path;

fn root(p: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(p)
}

fn planar3() -> Planar3 {
    Planar3::from_spec(&RobotSpec::from_file(&root("configs/planar3.toml")).expect("robot file"))
}

fn chain(name: &str) -> Chain {
    Chain::from_file(&root(&format!("robots/{name}.toml"))).expect("robot file")
}

fn paper_gains() -> TrackingGains {
    TrackingGains {
        kp: Gains::PAPER.kp.to_vec(),
        kv: Gains::PAPER.kv.to_vec(),
    }
}

fn sinusoid(duration: f64) -> impl Reference + Clone {
    FnReference::new(duration, |t: f64| {
        let (c, a, w, p) = (
            [0.3, 1.4, -0.5],
            [0.6, 0.5, 0.9],
            [5.0, 7.0, 11.0],
            [0.0, 0.4, 1.1],
        );
        let mut out = ([0.0; 3], [0.0; 3], [0.0; 3]);
        for i in 0..3 {
            let (s, co) = (w[i] * t + p[i]).sin_cos();
            out.0[i] = c[i] + a[i] * s;
            out.1[i] = a[i] * w[i] * co;
            out.2[i] = -a[i] * w[i] * w[i] * s;
        }
        out
    })
}

fn flat(v: &[[f64; 3]]) -> Vec<f64> {
    v.iter().flatten().copied().collect()
}

fn same_record(a: &Record, b: &JointRecord) -> bool {
    a.t == b.t
        && flat(&a.q) == b.q
        && flat(&a.qdot) == b.qdot
        && flat(&a.e) == b.e
        && flat(&a.edot) == b.edot
        && flat(&a.tau) == b.tau
        && flat(&a.tau_d) == b.tau_d
}

/// Every model of planar3's standard set plus one worst case per interval, through both
/// simulators: identical records (==, not approximately) and identical per-interval maxima.
#[test]
fn planar3_through_the_plant_trait_is_bit_identical() {
    let arm = planar3();
    let gains = paper_gains();
    let knots = [0.0, 0.13, 0.4, 0.55, 0.8, 1.0];
    let pieces = [0, 0, 1, 1, 2];
    let quintic = JointPolynomial::quintic([0.2, 1.3, -0.6], [0.9, 0.7, 0.3], 1.0);
    let refs: Vec<(&str, Box<dyn Reference>)> = vec![
        ("quintic", Box::new(quintic)),
        ("sinusoid", Box::new(sinusoid(1.0))),
    ];
    for (rname, r) in &refs {
        for d_bar in [0.05, 0.5] {
            let mut old = DisturbanceSet::standard(d_bar, 3);
            old.entries
                .extend(DisturbanceSet::worst_torque_per_interval(d_bar, &knots).entries);
            let mut new = JointDisturbanceSet::standard(d_bar, 3, 3);
            new.entries
                .extend(JointDisturbanceSet::worst_torque_per_interval(d_bar, 3, &knots).entries);
            assert_eq!(old.len(), new.len());
            let jr = Fixed3(&**r);
            for (o, n) in old.entries.iter().zip(&new.entries) {
                assert_eq!(o.name, n.name);
                let rec_o = sim::simulate(&arm, &**r, &Gains::PAPER, &mut o.model.clone(), DEFAULT_STEP)
                    .expect("planar3 runs");
                let mut plant = Planar3Plant::new(&arm);
                let rec_n = simulate_joint_with_max(
                    &mut plant,
                    &jr,
                    &gains,
                    &mut n.model.clone(),
                    DEFAULT_STEP,
                    PLANAR3_MAX_STEP,
                )
                .expect("n-joint runs");
                assert!(
                    same_record(&rec_o, &rec_n),
                    "{rname} d_bar {d_bar} {}: records differ",
                    o.name
                );
                let (mo, so) = sim::interval_maxima(&arm, &Gains::PAPER, &**r, &rec_o, &knots, &pieces);
                let (mn, sn) = joint_interval_maxima(&mut plant, &gains, &jr, &rec_n, &knots, &pieces);
                assert_eq!(flat(&mo), mn.concat(), "{}: maxima differ", o.name);
                assert_eq!(flat(&so), sn.concat(), "{}: slacks differ", o.name);
            }
        }
    }
}

/// planar3's URDF through `Chain` (RNEA + ABA) against the closed form (M, N, solve3): the
/// same closed loop to rounding, under a disturbance that switches.
#[test]
fn the_chain_plant_matches_the_closed_form_on_planar3() {
    let arm = planar3();
    let ch = chain("planar3");
    let gains = paper_gains();
    let r = Fixed3(JointPolynomial::quintic([0.2, 1.3, -0.6], [0.9, 0.7, 0.3], 1.0));
    for model in JointDisturbanceSet::standard(0.5, 5, 3)
        .entries
        .iter()
        .filter(|m| {
            m.name.starts_with("random(dwell=10") || m.name == "sign(tau)" || m.name == "worst-tau[j2]@peak"
        })
    {
        let a = simulate_joint(
            &mut Planar3Plant::new(&arm),
            &r,
            &gains,
            &mut model.model.clone(),
            DEFAULT_STEP,
        )
        .expect("closed form");
        let b = simulate_joint(
            &mut ChainPlant::new(&ch.model),
            &r,
            &gains,
            &mut model.model.clone(),
            DEFAULT_STEP,
        )
        .expect("chain");
        let dev = |x: &[f64], y: &[f64]| x.iter().zip(y).fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        let (de, dtau) = (dev(&a.e, &b.e), dev(&a.tau, &b.tau));
        println!("{}: max|de| {de:.2e}, max|dtau| {dtau:.2e}", model.name);
        // a bang-bang sign may flip on a rounding-level difference, so compare loosely
        // relative to the disturbance's own effect (|e| ~ 1e-3 here)
        assert!(de <= 1e-6 && dtau <= 1e-4, "{}: de {de}, dtau {dtau}", model.name);
    }
}

/// A reference through the middle of the Panda's or the UR5's range that ends moving.
fn reach(ch: &Chain) -> JointQuintic {
    let n = ch.dof();
    let mid: Vec<f64> = ch
        .model
        .joints
        .iter()
        .map(|j| 0.5 * (j.q_min + j.q_max))
        .collect();
    let span: Vec<f64> = ch
        .model
        .joints
        .iter()
        .map(|j| 0.2 * (j.q_max - j.q_min).min(4.0))
        .collect();
    let q0: Vec<f64> = (0..n).map(|i| mid[i] - 0.5 * span[i]).collect();
    let q1: Vec<f64> = (0..n).map(|i| mid[i] + 0.5 * span[i]).collect();
    let v1: Vec<f64> = (0..n).map(|i| 0.3 * ch.model.joints[i].v_max).collect();
    let z = vec![0.0; n];
    JointQuintic::new([&q0, &z, &z], [&q1, &v1, &z], 0.8)
}

fn minv(plant: &mut ChainPlant<'_>, q: &[f64]) -> Vec<f64> {
    let n = q.len();
    let mut m = vec![0.0; n * n];
    plant.mass_matrix(q, &mut m);
    let mut out = vec![0.0; n * n];
    let (mut unit, mut row) = (vec![0.0; n], vec![0.0; n]);
    for k in 0..n {
        unit.fill(0.0);
        unit[k] = 1.0;
        plant.solve_mass(&m, &unit, &mut row);
        out[k * n..(k + 1) * n].copy_from_slice(&row);
    }
    out
}

#[test]
fn chains_track_exactly_without_disturbance_and_command_inverse_dynamics() {
    for name in ["panda", "ur5"] {
        let ch = chain(name);
        let n = ch.dof();
        let r = reach(&ch);
        let mut plant = ChainPlant::new(&ch.model);
        let rec = simulate_joint(
            &mut plant,
            &r,
            &ch.gains,
            &mut JointDisturbanceModel::None,
            DEFAULT_STEP,
        )
        .expect("simulation");
        assert_eq!(rec.len(), 1601);
        let (mut q, mut qd, mut qdd, mut id) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut dtau = 0.0f64;
        for k in 0..rec.len() {
            r.sample(rec.t[k], &mut q, &mut qd, &mut qdd);
            plant.inverse_dynamics(&q, &qd, &qdd, &mut id);
            for (a, b) in rec.at(&rec.tau, k).iter().zip(&id) {
                dtau = dtau.max((a - b).abs());
            }
        }
        let (e, ed) = (rec.max_abs_error(), rec.max_abs_error_rate());
        println!(
            "{name}: max|e| {:.1e}, max|edot| {:.1e}, max|tau - ID| {dtau:.1e}",
            e.iter().fold(0.0f64, |a, b| a.max(*b)),
            ed.iter().fold(0.0f64, |a, b| a.max(*b))
        );
        assert!(e.iter().all(|v| *v <= 1e-9) && ed.iter().all(|v| *v <= 1e-8));
        assert!(dtau <= 1e-8, "{name}: {dtau}");
    }
}

#[test]
fn chains_settle_at_the_analytic_steady_state() {
    for name in ["panda", "ur5"] {
        let ch = chain(name);
        let n = ch.dof();
        let q_hold: Vec<f64> = ch
            .model
            .joints
            .iter()
            .map(|j| 0.5 * (j.q_min + j.q_max) + 0.1)
            .collect();
        let z = vec![0.0; n];
        let hold = JointQuintic::new([&q_hold, &z, &z], [&q_hold, &z, &z], 1.5);
        let tau_d: Vec<f64> = (0..n).map(|i| if i % 2 == 0 { 1.0 } else { -0.7 }).collect();
        let mut plant = ChainPlant::new(&ch.model);
        let rec = simulate_joint(
            &mut plant,
            &hold,
            &ch.gains,
            &mut JointDisturbanceModel::Constant(tau_d.clone()),
            DEFAULT_STEP,
        )
        .expect("simulation");
        let k = rec.len() - 1;
        let q = rec.at(&rec.q, k).to_vec();
        let mi = minv(&mut plant, &q);
        for i in 0..n {
            let w: f64 = (0..n).map(|j| mi[i * n + j] * tau_d[j]).sum();
            let e_ss = -w / ch.gains.kp[i];
            let e = rec.at(&rec.e, k)[i];
            assert!(
                (e - e_ss).abs() <= 1e-5 * e_ss.abs() + 1e-12,
                "{name} joint {i}: e {e} vs {e_ss}"
            );
            assert!(rec.at(&rec.qdot, k)[i].abs() < 1e-9);
        }
    }
}

/// |e_i| <= sup_t |(M^-1 tau_d)_i| / kp_i and |edot_i| <= 2 sup |w_i| / (e sqrt(kp_i)) (the L1
/// bound, critical damping), with w from the disturbance actually applied along the measured
/// path: the truth the check's tracking bound rests on, under every model of the standard set.
#[test]
fn chain_errors_stay_within_the_l1_bound_of_the_applied_disturbance() {
    for name in ["ur5", "panda"] {
        let ch = chain(name);
        let n = ch.dof();
        let r = reach(&ch);
        let d_bar = 2.0;
        let mut set = JointDisturbanceSet::standard(d_bar, 1, n);
        // the 2^n corners are many on 7 joints; keep every 16th and the rest of the set
        set.entries.retain(|m| {
            !m.name.starts_with("const(") || m.name.len() % 16 == 0 || m.name.contains("const(+,+")
        });
        let mut plant = ChainPlant::new(&ch.model);
        let mut worst = vec![0.0f64; 2 * n];
        for m in &set.entries {
            let rec =
                simulate_joint(&mut plant, &r, &ch.gains, &mut m.model.clone(), DEFAULT_STEP).expect("runs");
            let mut w_sup = vec![0.0f64; n];
            for k in 0..rec.len() {
                let mi = minv(&mut plant, rec.at(&rec.q, k));
                let td = rec.at(&rec.tau_d, k);
                for i in 0..n {
                    let w: f64 = (0..n).map(|j| mi[i * n + j] * td[j]).sum();
                    w_sup[i] = w_sup[i].max(w.abs());
                }
            }
            let (e, ed) = (rec.max_abs_error(), rec.max_abs_error_rate());
            for i in 0..n {
                let (be, bed) = (
                    w_sup[i] / ch.gains.kp[i],
                    2.0 * w_sup[i] / (std::f64::consts::E * ch.gains.kp[i].sqrt()),
                );
                // 1e-3: the sup of w between samples and RK4's error
                assert!(
                    e[i] <= be * 1.001 + 1e-12,
                    "{name} {} joint {i}: |e| {} > {be}",
                    m.name,
                    e[i]
                );
                assert!(
                    ed[i] <= bed * 1.001 + 1e-12,
                    "{name} {} joint {i}: |edot| {} > {bed}",
                    m.name,
                    ed[i]
                );
                worst[i] = worst[i].max(e[i] / be);
                worst[n + i] = worst[n + i].max(ed[i] / bed);
            }
        }
        println!("{name}: {} models, largest |e|/bound {:.3?}", set.len(), worst);
        // the worst-case error models attain the bound closely on some joint
        assert!(
            worst[..n].iter().any(|&r| r > 0.9),
            "{name}: no model comes near the bound"
        );
    }
}

/// The per-interval torque-targeted worst case never lowers its joint's peak inside its
/// interval below the undisturbed run's, and mostly beats every constant corner (it beats a constant by up
/// to 1 + 2/e^2).
#[test]
fn chain_worst_torque_beats_constants_in_its_interval() {
    let ch = chain("ur5");
    let n = ch.dof();
    let r = reach(&ch);
    let knots = [0.0, 0.2, 0.4, 0.6, 0.8];
    let pieces = [0, 1, 2, 3];
    let d_bar = 2.8;
    let mut plant = ChainPlant::new(&ch.model);
    let mut run = |model: &JointDisturbanceModel| {
        let rec = simulate_joint(&mut plant, &r, &ch.gains, &mut model.clone(), DEFAULT_STEP).expect("runs");
        joint_interval_maxima(&mut plant, &ch.gains, &r, &rec, &knots, &pieces).0
    };
    let corners: Vec<Vec<Vec<f64>>> = JointDisturbanceSet::constant_corners(d_bar, n)
        .entries
        .iter()
        .map(|m| run(&m.model))
        .collect();
    let none = run(&JointDisturbanceModel::None);
    let worst = JointDisturbanceSet::worst_torque_per_interval(d_bar, n, &knots);
    let mut wins = 0;
    for (k, m) in worst.entries.iter().enumerate() {
        let (j, iv) = (k / 4, k % 4);
        let got = run(&m.model)[iv][j];
        let best_const = corners.iter().map(|c| c[iv][j]).fold(0.0f64, f64::max);
        // (a peak at t = 0, before any disturbance acts, leaves it equal)
        assert!(
            got >= none[iv][j] - 1e-9,
            "{}: {got} vs undisturbed {}",
            m.name,
            none[iv][j]
        );
        if got >= best_const - 1e-9 {
            wins += 1;
        }
    }
    println!(
        "worst-tau beats every constant corner in {wins} of {} cells",
        worst.len()
    );
    assert!(wins * 4 >= worst.len() * 3, "{wins} of {}", worst.len());
}

#[test]
fn invalid_inputs_are_refused() {
    let ch = chain("panda");
    let r = reach(&ch);
    let mut plant = ChainPlant::new(&ch.model);
    let mut none = JointDisturbanceModel::None;
    let e = simulate_joint(&mut plant, &r, &ch.gains, &mut none, 1e-3).unwrap_err();
    assert!(matches!(e, SimError::StepTooLarge { .. }), "{e}");
    let bad = paper_gains();
    let e = simulate_joint(&mut plant, &r, &bad, &mut none, DEFAULT_STEP).unwrap_err();
    assert!(e.to_string().contains("7 joints"), "{e}");
    let planar = Fixed3(JointPolynomial::hold([0.0; 3], 1.0));
    let e = simulate_joint(&mut plant, &planar, &ch.gains, &mut none, DEFAULT_STEP).unwrap_err();
    assert!(matches!(e, SimError::JointCount { reference: 3, .. }), "{e}");
    // a constant beyond its own bound is impossible by construction; a model lying about it
    // is caught: sign feedback with bound d_bar never exceeds it
    let mut wild = JointDisturbanceModel::Constant(vec![f64::NAN; 7]);
    let e = simulate_joint(&mut plant, &r, &ch.gains, &mut wild, DEFAULT_STEP).unwrap_err();
    assert!(matches!(e, SimError::DisturbanceOutOfBound { .. }), "{e}");
}
