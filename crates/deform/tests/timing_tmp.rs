mod common;
use common::*;
use robot::Interval;
use std::hint::black_box;

#[test]
fn timing() {
    let arm = arm();
    let q = [0.3, 1.2, -0.5].map(|v: f64| Interval::new(v, v + 0.01));
    let qd = [0.3, 1.2, -0.5].map(|v: f64| Interval::new(v, v + 0.1));
    let n = 20000;
    let t = std::time::Instant::now();
    for _ in 0..n {
        black_box(arm.inverse_dynamics(black_box(&q), black_box(&qd), black_box(&qd)));
    }
    eprintln!("interval ID {:?}", t.elapsed() / n);
    let t = std::time::Instant::now();
    for _ in 0..n {
        black_box(arm.mass_matrix(black_box(&q)));
    }
    eprintln!("interval M {:?}", t.elapsed() / n);
    let t = std::time::Instant::now();
    for _ in 0..n {
        black_box(arm.coriolis_matrix(black_box(&q), black_box(&qd)));
    }
    eprintln!("interval C {:?}", t.elapsed() / n);
    let t = std::time::Instant::now();
    for _ in 0..n {
        black_box(black_box(q[0]).sin());
    }
    eprintln!("interval sin {:?}", t.elapsed() / n);
    let t = std::time::Instant::now();
    for _ in 0..n {
        black_box(black_box(q[0]) * black_box(q[1]));
    }
    eprintln!("interval mul {:?}", t.elapsed() / n);
    let x = arm
        .forward_kinematics(&[0.3, 1.2, -0.5])
        .map(|v| Interval::new(v, v + 0.001));
    let t = std::time::Instant::now();
    for _ in 0..n {
        black_box(arm.inverse_kinematics(black_box(&x)).unwrap());
    }
    eprintln!("interval IK {:?}", t.elapsed() / n);
    let qf = [0.3, 1.2, -0.5];
    let t = std::time::Instant::now();
    for _ in 0..n {
        black_box(arm.inverse_dynamics(black_box(&qf), black_box(&qf), black_box(&qf)));
    }
    eprintln!("f64 ID {:?}", t.elapsed() / n);
}

#[test]
fn timing_closed() {
    let arm = arm();
    let cf = deform::closed::ClosedForm::new(&arm);
    let q = [0.3, 1.2, -0.5].map(|v: f64| Interval::new(v, v + 0.01));
    let qd = [0.3, 1.2, -0.5].map(|v: f64| Interval::new(v, v + 0.1));
    let n = 20000;
    let t = std::time::Instant::now();
    for _ in 0..n {
        black_box(deform::closed::Trig::from_q(black_box(&q)));
    }
    eprintln!("trig {:?}", t.elapsed() / n);
    let tr = deform::closed::Trig::from_q(&q);
    let t = std::time::Instant::now();
    for _ in 0..n {
        black_box(cf.inverse_dynamics(black_box(&tr), black_box(&qd), black_box(&qd)));
    }
    eprintln!("closed ID {:?}", t.elapsed() / n);
    let t = std::time::Instant::now();
    for _ in 0..n {
        black_box(cf.inverse_jacobian(black_box(&tr), black_box(&qd)));
    }
    eprintln!("closed Jinv {:?}", t.elapsed() / n);
    let t = std::time::Instant::now();
    for _ in 0..n {
        black_box(deform::inverse3(&cf.mass_matrix(black_box(&tr))));
    }
    eprintln!("closed Minv {:?}", t.elapsed() / n);
    let stored = synthetic_stored(&arm);
    let d = deform::retarget(&arm, &stored, &paper_deform_goal()).unwrap();
    let t = std::time::Instant::now();
    for _ in 0..n {
        black_box(deform::superimposed_grid(black_box(&d), 16));
    }
    eprintln!("grid {:?}", t.elapsed() / n);
}
