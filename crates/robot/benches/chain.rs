//! f64 rnea, crba and aba on the 7-DoF Panda (robots/panda.toml), and rnea in Interval.

use criterion::{Criterion, criterion_group, criterion_main};
use robot::Interval;
use robot::chain::{self, Chain, Data};
use std::hint::black_box;
use std::path::PathBuf;

fn panda() -> chain::Model {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots/panda.toml");
    Chain::from_file(&path).expect("robots/panda.toml").model
}

fn bench(c: &mut Criterion) {
    let m = panda();
    let q = [0.1, -0.4, 0.3, -2.0, 0.2, 1.6, 0.5];
    let qd = [0.5, -0.3, 0.2, 0.4, -0.6, 0.3, 0.1];
    let qdd = [1.0, -0.5, 0.7, 0.2, -1.1, 0.4, 0.9];
    let mut d = Data::<f64>::new(&m);
    c.bench_function("panda rnea f64", |b| {
        b.iter(|| chain::rnea(&m, &mut d, black_box(&q), black_box(&qd), black_box(&qdd)))
    });
    c.bench_function("panda crba f64", |b| {
        b.iter(|| chain::crba(&m, &mut d, black_box(&q)))
    });
    c.bench_function("panda aba f64", |b| {
        b.iter(|| chain::aba(&m, &mut d, black_box(&q), black_box(&qd), black_box(&qdd)))
    });
    let iv = |v: &[f64; 7]| v.map(|x| Interval::new(x - 1e-3, x + 1e-3));
    let (iq, iqd, iqdd) = (iv(&q), iv(&qd), iv(&qdd));
    let mut di = Data::<Interval>::new(&m);
    c.bench_function("panda rnea Interval", |b| {
        b.iter(|| chain::rnea(&m, &mut di, black_box(&iq), black_box(&iqd), black_box(&iqdd)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
