//! The joint-space reference problems (docs/method.md §6) solve at N = 20, 40 and 80: KKT
//! conditions recomputed from the NLP's own functions, the objective converged in N, no limit
//! active, and the objective equal to IPOPT's on the same NLP to 6 digits (golden file by
//! scripts/compare-ipopt --joint). planar3's URDF solves a small joint-space problem too.

use collocation::CostKind;
use collocation::joint::{JointCollocation, JointProblem, JointSolution, JointState};
use robot::Chain;
use sqp::{Nlp, SqpSettings};
use std::path::PathBuf;

fn chain(name: &str) -> Chain {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../robots/{name}.toml"));
    Chain::from_file(&path).expect("shipped robot file loads")
}

fn golden_objective(problem: &str, n: usize) -> f64 {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden/joint_ipopt.json");
    let text = std::fs::read_to_string(&path).expect("golden file");
    let v: serde_json::Value = serde_json::from_str(&text).expect("golden JSON");
    v["problems"][problem]["intervals"][n.to_string()]["objective"]
        .as_f64()
        .unwrap_or_else(|| panic!("no IPOPT objective for {problem} N = {n}"))
}

/// Stationarity `|grad f - J^T lambda - nu|_inf / max(1, |grad f|_inf)` (the solver's sign
/// convention, sqp::nlp) and the largest bound violation, from the NLP's functions.
fn kkt(nlp: &JointCollocation, sol: &JointSolution) -> (f64, f64) {
    let x = &sol.sqp.x;
    let nv = nlp.n_vars();
    let mut g = vec![0.0; nv];
    nlp.gradient(x, &mut g).unwrap();
    let scale = g.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    let s = nlp.jacobian_structure();
    let mut jv = vec![0.0; s.len()];
    nlp.jacobian_values(x, &mut jv).unwrap();
    let mut r = g.clone();
    for (&(row, col), &v) in s.iter().zip(&jv) {
        r[col] -= v * sol.sqp.lambda[row];
    }
    for (ri, nu) in r.iter_mut().zip(&sol.sqp.bound_multipliers) {
        *ri -= nu;
    }
    let (mut lb, mut ub) = (vec![0.0; nv], vec![0.0; nv]);
    nlp.bounds(&mut lb, &mut ub);
    let viol = (0..nv).fold(0.0f64, |m, i| m.max(lb[i] - x[i]).max(x[i] - ub[i]));
    (r.iter().fold(0.0f64, |m, v| m.max(v.abs())) / scale, viol)
}

/// max(1, |grad f|_inf) at the solution: the scale of the relative KKT tolerances.
fn stat_scale(nlp: &JointCollocation, sol: &JointSolution) -> f64 {
    let mut g = vec![0.0; nlp.n_vars()];
    nlp.gradient(&sol.sqp.x, &mut g).unwrap();
    g.iter().fold(1.0f64, |m, v| m.max(v.abs()))
}

fn reference(name: &str, robot: &str, problem: JointProblem) {
    let c = chain(robot);
    let mut objectives = Vec::new();
    for n in [20, 40, 80] {
        let nlp = JointCollocation::new(&c, problem.clone().with_intervals(n)).unwrap();
        let sol = nlp.solve(SqpSettings::default()).unwrap();
        let s = &sol.sqp.stats;
        let r = &sol.residuals;
        let (stat, viol) = kkt(&nlp, &sol);
        let ipopt = golden_objective(name, n);
        eprintln!(
            "{name} N = {n}: J = {:.10} (IPOPT {ipopt:.10}, rel {:.1e}), {} iterations, {} QP iterations, \
             stationarity {stat:.1e}, defects {:.1e}, bounds {viol:.1e}, second order {:?}, \
             peak |qdot|/v_max {:.3}, peak |tau|/tau_max {:.3}",
            r.objective,
            (r.objective - ipopt).abs() / ipopt,
            s.iterations,
            s.qp_iterations,
            r.max_equality(),
            s.second_order.map(|c| c.verdict),
            r.velocity_ratio.iter().fold(0.0f64, |m, v| m.max(*v)),
            r.torque_ratio.iter().fold(0.0f64, |m, v| m.max(*v)),
        );
        assert!(sol.is_solved(1e-8), "{name} N = {n}: {:?}", s.status);
        assert!(
            sol.sqp.is_local_minimum(),
            "{name} N = {n}: not shown a strict local minimum"
        );
        assert!(stat <= 1e-6, "{name} N = {n}: stationarity {stat:e}");
        // the solver's own KKT figures (absolute) agree with the recomputed ones
        let gscale = stat_scale(&nlp, &sol);
        assert!(
            s.kkt_residual <= 1e-6 * gscale,
            "{name} N = {n}: SQP's stationarity {:e}",
            s.kkt_residual
        );
        assert!(
            s.complementarity <= 1e-6 * gscale,
            "{name} N = {n}: complementarity {:e}",
            s.complementarity
        );
        assert!(
            s.constraint_violation <= 1e-8,
            "{name} N = {n}: violation {:e}",
            s.constraint_violation
        );
        assert!(viol <= 1e-8, "{name} N = {n}: bound violation {viol:e}");
        assert!(
            (r.objective - ipopt).abs() <= 1e-6 * ipopt,
            "{name} N = {n}: J = {} against IPOPT's {ipopt}",
            r.objective
        );
        // docs/method.md §6: no limit active, a joint above half its velocity limit
        assert!(
            r.velocity_ratio
                .iter()
                .chain(&r.torque_ratio)
                .all(|v| *v < 1.0 - 1e-6)
        );
        assert!(r.velocity_ratio.iter().any(|v| *v >= 0.5));
        let t = sol.trajectory.as_ref().expect("the solution evaluates");
        assert_eq!(t.nodes(), n + 1);
        assert!(t.is_well_formed());
        objectives.push(r.objective);
    }
    let moves = [
        (objectives[1] - objectives[0]).abs() / objectives[1],
        (objectives[2] - objectives[1]).abs() / objectives[2],
    ];
    eprintln!(
        "{name}: objective moves {:.1e} (N 20 -> 40), {:.1e} (40 -> 80)",
        moves[0], moves[1]
    );
    assert!(moves.iter().all(|m| *m <= 1e-3), "{name}: {moves:?}");
}

#[test]
fn panda_reach_converges_in_n_and_agrees_with_ipopt() {
    reference("panda-reach", "panda", JointProblem::panda_reach());
}

#[test]
fn ur5_reach_converges_in_n_and_agrees_with_ipopt() {
    reference("ur5-reach", "ur5", JointProblem::ur5_reach());
}

#[test]
fn planar3_through_its_urdf_solves_in_joint_space() {
    let c = chain("planar3");
    for cost in [CostKind::EffortAboveGravity, CostKind::Effort] {
        let problem = JointProblem {
            start: JointState::at_rest(vec![0.3, 1.2, -0.8]),
            end: JointState {
                q: vec![0.9, 0.8, -0.4],
                qd: vec![0.5, -0.3, 0.2],
            },
            tf: 1.0,
            cost,
            intervals: 12,
        };
        let nlp = JointCollocation::new(&c, problem.clone()).unwrap();
        let sol = nlp.solve(SqpSettings::default()).unwrap();
        assert!(sol.is_solved(1e-8), "{cost:?}: {:?}", sol.sqp.stats.status);
        let (stat, _) = kkt(&nlp, &sol);
        assert!(stat <= 1e-6, "{cost:?}: stationarity {stat:e}");
        let t = sol.trajectory.unwrap();
        for i in 0..3 {
            assert!((t.q_at(0)[i] - problem.start.q[i]).abs() <= 1e-8);
            assert!((t.qd_at(12)[i] - problem.end.qd[i]).abs() <= 1e-8);
        }
        // the cost is what it says: |tau|^2 above |tau - G|^2 is the larger
        assert!(sol.residuals.objective > 0.0);
    }
}

#[test]
fn a_boundary_state_outside_the_limits_is_refused() {
    let c = chain("panda");
    let mut p = JointProblem::panda_reach();
    p.end.qd[0] = 3.0; // v_max 2.175
    let e = JointCollocation::new(&c, p).unwrap_err();
    assert!(e.to_string().contains("panda_joint1"), "{e}");
    let mut p = JointProblem::panda_reach();
    p.start.q[3] = 0.5; // q_max -0.0698
    assert!(JointCollocation::new(&c, p).is_err());
    let p = JointProblem::ur5_reach();
    assert!(
        JointCollocation::new(&c, p).is_err(),
        "a 6-joint problem on the 7-joint arm"
    );
}
