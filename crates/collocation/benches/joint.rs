//! Wall time of the joint-space `panda-reach` solve (N = 40, linear initial guess with
//! tau = G(q), default settings) and of its evaluations at the optimum: the exact Lagrangian
//! Hessian (the most expensive one) and the constraint Jacobian with its gradients.
//!
//! `cargo bench -p collocation --bench joint`. Small samples: the figure to watch is the
//! median, set beside IPOPT's by scripts/compare-ipopt --joint.

use collocation::joint::{JointCollocation, JointProblem};
use criterion::{Criterion, criterion_group, criterion_main};
use robot::Chain;
use sqp::{Nlp, SqpSettings};
use std::hint::black_box;
use std::time::Duration;

fn nlp() -> JointCollocation {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots/panda.toml");
    let panda = Chain::from_file(&path).expect("shipped robot file loads");
    JointCollocation::new(&panda, JointProblem::panda_reach()).expect("valid problem")
}

fn bench(c: &mut Criterion) {
    let nlp = nlp();
    let mut g = c.benchmark_group("panda-reach");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    // a fresh solver cache per solve, as a caller of `JointCollocation::solve` gets
    g.bench_function("solve N=40", |b| {
        b.iter(|| {
            let sol = nlp.solve(SqpSettings::default()).expect("solve starts");
            assert!(sol.is_solved(1e-8));
            black_box(sol.residuals.objective)
        })
    });

    let sol = nlp.solve(SqpSettings::default()).expect("solve starts");
    let x = sol.sqp.x.clone();
    let lambda: Vec<f64> = sol.sqp.lambda.iter().map(|l| -l).collect(); // sqp's sign convention
    let mut hv = vec![0.0; nlp.hessian_structure().len()];
    let mut jv = vec![0.0; nlp.jacobian_structure().len()];
    g.sample_size(20).measurement_time(Duration::from_secs(3));
    g.bench_function("hessian N=40", |b| {
        b.iter(|| {
            nlp.hessian_values(black_box(&x), 1.0, &lambda, &mut hv)
                .expect("evaluates at the optimum");
            black_box(hv[0])
        })
    });
    // a new point each time, so that the gradients are recomputed, not read from the cache
    let mut y = x.clone();
    let mut k = 0u32;
    g.bench_function("gradients + jacobian N=40", |b| {
        b.iter(|| {
            k += 1;
            y[0] = x[0] + 1e-12 * f64::from(k % 2);
            nlp.jacobian_values(black_box(&y), &mut jv).expect("evaluates");
            black_box(jv[0])
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
