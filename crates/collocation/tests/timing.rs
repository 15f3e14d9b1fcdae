//! Wall time of the NLP evaluations and of whole SQP solves, with the solver's call counts
//! (ignored: run with `cargo test --release -p collocation --test timing -- --ignored --nocapture`).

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

/// Counts the solver's calls into the NLP.
struct Counting<'a> {
    nlp: &'a collocation::Collocation,
    calls: std::cell::RefCell<[usize; 5]>,
}

impl Nlp for Counting<'_> {
    fn n_vars(&self) -> usize {
        self.nlp.n_vars()
    }
    fn n_eq(&self) -> usize {
        self.nlp.n_eq()
    }
    fn n_ineq(&self) -> usize {
        self.nlp.n_ineq()
    }
    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        self.nlp.bounds(lb, ub)
    }
    fn objective(&self, x: &[f64]) -> Result<f64, sqp::EvalError> {
        self.calls.borrow_mut()[0] += 1;
        self.nlp.objective(x)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), sqp::EvalError> {
        self.calls.borrow_mut()[1] += 1;
        self.nlp.gradient(x, g)
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) -> Result<(), sqp::EvalError> {
        self.calls.borrow_mut()[2] += 1;
        self.nlp.constraints(x, c)
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.nlp.jacobian_structure()
    }
    fn jacobian_values(&self, x: &[f64], v: &mut [f64]) -> Result<(), sqp::EvalError> {
        self.calls.borrow_mut()[3] += 1;
        self.nlp.jacobian_values(x, v)
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        self.nlp.hessian_structure()
    }
    fn hessian_values(&self, x: &[f64], s: f64, l: &[f64], v: &mut [f64]) -> Result<(), sqp::EvalError> {
        self.calls.borrow_mut()[4] += 1;
        self.nlp.hessian_values(x, s, l, v)
    }
}

#[test]
#[ignore]
fn solve_time_and_calls() {
    for n in [20, 40, 80] {
        let nlp = common::nlp(OcpProblem::paper().with_intervals(n));
        let counting = Counting {
            nlp: &nlp,
            calls: std::cell::RefCell::new([0; 5]),
        };
        let mut best = f64::INFINITY;
        let mut stats = None;
        for _ in 0..3 {
            let mut cache = sqp::SqpCache::new(&counting).unwrap();
            let t = Instant::now();
            let sol = sqp::SqpOptimizer::new(&counting, &mut cache)
                .with_settings(sqp::SqpSettings::default().max_iter(1000))
                .solve(&nlp.initial_guess())
                .unwrap();
            best = best.min(t.elapsed().as_secs_f64() * 1e3);
            stats = Some(sol.stats);
        }
        let st = stats.unwrap();
        let c = counting.calls.borrow();
        eprintln!(
            "N = {n}: {:?}, {} iterations, {} QP solves, {} QP iterations, objective {:.12}, best of 3: {best:.1} ms \
             (derivatives {:.1?}, QP {:.1?}, line search {:.1?}); calls per solve: f {}, g {}, c {}, J {}, H {}",
            st.status,
            st.iterations,
            st.qp_solves,
            st.qp_iterations,
            st.objective,
            st.times.derivatives,
            st.times.qp,
            st.times.line_search,
            c[0] / 3,
            c[1] / 3,
            c[2] / 3,
            c[3] / 3,
            c[4] / 3
        );
    }
}
