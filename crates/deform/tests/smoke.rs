mod common;
use common::*;
use deform::{Checker, Settings};

#[test]
fn smoke_paper_deform() {
    let arm = arm();
    let stored = synthetic_stored(&arm);
    let t0 = std::time::Instant::now();
    let checker = Checker::new(&arm, Settings::default()).unwrap();
    eprintln!("constants in {:?}: {:#?}", t0.elapsed(), checker.constants());
    let rep = checker.check(&stored, &paper_deform_goal()).unwrap();
    for ir in &rep.intervals {
        eprintln!(
            "{:.4}-{:.4} p{} s{} sound {:.3?} paper {:.3e} pj {:.3?} kin {} ev {} e {:.2?} u {:.3?}",
            ir.t0,
            ir.t1,
            ir.piece,
            ir.segment,
            ir.tau_sound,
            ir.tau_paper,
            ir.tau_paper_joint,
            ir.kinematic_ok,
            ir.evaluations,
            ir.e,
            ir.u
        );
    }
    eprintln!(
        "{:?} sound {:?} paper {:?} evals {}",
        rep.verdict, rep.sound, rep.paper, rep.evaluations
    );
    eprintln!("{:?}", rep.tracking);
    let t0 = std::time::Instant::now();
    let n = 200;
    let mut r = rep.clone();
    for _ in 0..n {
        checker.check_into(&stored, &paper_deform_goal(), &mut r).unwrap();
    }
    eprintln!("per query {:?}", t0.elapsed() / n);
}

#[test]
fn smoke_robot_evaluator() {
    let arm = arm();
    let stored = synthetic_stored(&arm);
    let checker = Checker::new(&arm, Settings::default().evaluator(deform::Evaluator::Robot)).unwrap();
    let rep = checker.check(&stored, &paper_deform_goal()).unwrap();
    eprintln!(
        "robot evaluator: {:?} sound max {:?} evals {}",
        rep.verdict, rep.sound.max_bound, rep.evaluations
    );
    let t0 = std::time::Instant::now();
    let n = 50;
    let mut r = rep.clone();
    for _ in 0..n {
        checker.check_into(&stored, &paper_deform_goal(), &mut r).unwrap();
    }
    eprintln!("robot evaluator per query {:?}", t0.elapsed() / n);
}
