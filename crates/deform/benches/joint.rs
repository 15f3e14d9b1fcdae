//! One joint-space check on the Panda (K = 16, N = 40): a retarget of a quintic stand-in for
//! `panda-reach` (docs/method.md §6), undisturbed and at d_bar = 1.2 N m; and the interval
//! evaluations a check is made of.

use criterion::{Criterion, criterion_group, criterion_main};
use deform::{Dual2, DualN, JointChecker, JointReport, JointSettings, JointStored};
use robot::Interval;
use robot::chain::{self, Data};
use std::hint::black_box;

#[path = "../tests/joint_fixture/mod.rs"]
mod joint_fixture;
use joint_fixture::*;

fn bench(c: &mut Criterion) {
    let chain = panda();
    let stored = JointStored::from_entry(&panda_reach(&chain), &chain).unwrap();
    let goal = shifted_goal(&[0.1, 0.05, 0.0, -0.05, 0.0, 0.1, 0.0]);
    for d_bar in [0.0, 1.2] {
        let checker = JointChecker::new(&chain, JointSettings::default().d_bar(d_bar)).unwrap();
        let mut report = JointReport::default();
        checker.check_into(&stored, &goal, &mut report).unwrap();
        assert!(report.feasible);
        c.bench_function(&format!("joint check panda K=16 d_bar={d_bar}"), |b| {
            b.iter(|| {
                checker
                    .check_into(black_box(&stored), black_box(&goal), &mut report)
                    .unwrap();
                black_box(report.margin)
            })
        });
    }
    let model = &chain.model;
    let q = reach_end();
    let box_of =
        |v: &[f64], r: f64| -> Vec<Interval> { v.iter().map(|x| Interval::new(x - r, x + r)).collect() };
    let (qi, qdi, qddi) = (
        box_of(&q, 0.01),
        box_of(&reach_end_velocity(), 0.05),
        box_of(&[0.5; 7], 0.5),
    );
    let mut di = Data::<Interval>::new(model);
    c.bench_function("interval inverse_dynamics panda", |b| {
        b.iter(|| {
            chain::inverse_dynamics(model, &mut di, black_box(&qi), &qdi, &qddi);
            black_box(di.tau[0])
        })
    });
    let dual = |v: &[Interval]| -> Vec<Dual2> { v.iter().map(|x| Dual2::new(*x, [*x, *x])).collect() };
    let (qd2, qdd2, qddd2) = (dual(&qi), dual(&qdi), dual(&qddi));
    let mut d2 = Data::<Dual2>::new(model);
    c.bench_function("Dual2 inverse_dynamics panda", |b| {
        b.iter(|| {
            chain::inverse_dynamics(model, &mut d2, black_box(&qd2), &qdd2, &qddd2);
            black_box(d2.tau[0])
        })
    });
    let q8: Vec<DualN<8>> = qi.iter().map(|x| DualN::new(*x, [*x; 8])).collect();
    let mut d8 = Data::<DualN<8>>::new(model);
    c.bench_function("DualN<8> crba panda", |b| {
        b.iter(|| {
            chain::crba(model, &mut d8, black_box(&q8));
            black_box(d8.m[0])
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).warm_up_time(std::time::Duration::from_millis(300)).measurement_time(std::time::Duration::from_secs(1));
    targets = bench
}
criterion_main!(benches);
