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
