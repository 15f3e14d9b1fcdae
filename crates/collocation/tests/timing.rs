//! Wall time of the NLP evaluations (ignored: run with `--ignored --nocapture` in release).

mod common;

use collocation::OcpProblem;
use sqp::Nlp;
use std::time::Instant;

fn time<F: FnMut()>(name: &str, reps: usize, mut f: F) {
    // best of several batches: the machine is shared, the minimum is the least disturbed
    let mut best = f64::INFINITY;
    for _ in 0..10 {
        let t = Instant::now();
        for _ in 0..reps {
            f();
        }
        best = best.min(t.elapsed().as_secs_f64() * 1e6 / reps as f64);
    }
    eprintln!("{name:>12}: {best:8.1} us");
}

#[test]
#[ignore]
fn evaluation_times() {
    let nlp = common::nlp(OcpProblem::paper());
    let z0 = common::perturbed_guess(&nlp, 1, 0.3);
    let mut z = z0.clone();
    let lam = common::random_multipliers(nlp.n_eq() + nlp.n_ineq(), 2);
    let mut c = vec![0.0; lam.len()];
    let mut g = vec![0.0; z.len()];
    let mut jv = vec![0.0; nlp.jacobian_structure().len()];
    let mut hv = vec![0.0; nlp.hessian_structure().len()];
    let mut k = 0u64;
    // move the point each time so that the cache never hits
    let mut bump = |z: &mut Vec<f64>| {
        k += 1;
        z[0] = z0[0] + 1e-9 * (k % 7) as f64;
    };
    time("objective", 50, || {
        bump(&mut z);
        nlp.objective(&z).unwrap();
    });
    time("constraints", 50, || {
        bump(&mut z);
        nlp.constraints(&z, &mut c).unwrap();
    });
    time("gradient", 50, || {
        bump(&mut z);
        nlp.gradient(&z, &mut g).unwrap();
    });
    time("jacobian", 50, || {
        bump(&mut z);
        nlp.jacobian_values(&z, &mut jv).unwrap();
    });
    time("hessian", 20, || {
        bump(&mut z);
        nlp.hessian_values(&z, 1.0, &lam, &mut hv).unwrap();
    });
}
