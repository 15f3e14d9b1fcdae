//! The joint-space reference problems solve, and their objective is converged in N.

use collocation::joint::{JointCollocation, JointProblem};
use robot::Chain;
use sqp::SqpSettings;
use std::path::PathBuf;

fn chain(name: &str) -> Chain {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../robots/{name}.toml"));
    Chain::from_file(&path).expect("shipped robot file loads")
}

#[test]
fn panda_reach_solves_at_n40() {
    let nlp = JointCollocation::new(&chain("panda"), JointProblem::panda_reach()).unwrap();
    let sol = nlp.solve(SqpSettings::default()).unwrap();
    let s = &sol.sqp.stats;
    eprintln!(
        "panda-reach N=40: {:?} J = {:.9} iters {} qp_it {} time {:?} kkt {:e} res {:?}",
        s.status,
        sol.residuals.objective,
        s.iterations,
        s.qp_iterations,
        sol.elapsed,
        s.kkt_residual,
        sol.residuals
    );
    eprintln!("{:?}", s.times);
    assert!(sol.is_solved(1e-8));
}

#[test]
#[ignore]
fn timing_probe() {
    use sqp::Nlp;
    let nlp = JointCollocation::new(&chain("panda"), JointProblem::panda_reach()).unwrap();
    let z = nlp.initial_guess();
    let mut g = vec![0.0; nlp.n_vars()];
    let mut jv = vec![0.0; nlp.jacobian_structure().len()];
    let mut hv = vec![0.0; nlp.hessian_structure().len()];
    let lam = vec![0.3; nlp.n_eq()];
    let mut zz = z.clone();
    let t = std::time::Instant::now();
    for k in 0..20 {
        zz[0] = z[0] + 1e-9 * k as f64;
        nlp.objective(&zz).unwrap();
    }
    eprintln!("values {:?}", t.elapsed() / 20);
    let t = std::time::Instant::now();
    for k in 0..20 {
        zz[0] = z[0] + 1e-9 * k as f64;
        nlp.gradient(&zz, &mut g).unwrap();
    }
    eprintln!("gradients {:?}", t.elapsed() / 20);
    let t = std::time::Instant::now();
    for _ in 0..20 {
        nlp.jacobian_values(&zz, &mut jv).unwrap();
    }
    eprintln!("jacobian (cached) {:?}", t.elapsed() / 20);
    let t = std::time::Instant::now();
    for _ in 0..20 {
        nlp.hessian_values(&zz, 1.0, &lam, &mut hv).unwrap();
    }
    eprintln!("hessian (cached grads) {:?}", t.elapsed() / 20);
}
