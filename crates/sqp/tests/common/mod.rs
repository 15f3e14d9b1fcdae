//! Test helpers: a dense closure-based NLP, a finite-difference check of its derivatives and an
//! independent KKT check of a returned solution.
#![allow(dead_code)]

use sqp::{EvalError, Nlp, SqpSolution};

type Scalar = Box<dyn Fn(&[f64]) -> Result<f64, EvalError>>;
type Vector = Box<dyn Fn(&[f64], &mut [f64]) -> Result<(), EvalError>>;
type Hess = Box<dyn Fn(&[f64], f64, &[f64], &mut [f64]) -> Result<(), EvalError>>;

/// A small NLP given by dense closures: `jac` writes the `m x n` Jacobian row-major, `hess` the
/// full symmetric `n x n` matrix `sigma H_f + sum_i w_i H_ci` row-major.
pub struct Dense {
    pub n: usize,
    pub m_eq: usize,
    pub m_ineq: usize,
    pub lb: Vec<f64>,
    pub ub: Vec<f64>,
    pub f: Scalar,
    pub grad: Vector,
    pub cons: Vector,
    pub jac: Vector,
    pub hess: Hess,
}

impl Dense {
    pub fn unbounded(n: usize, m_eq: usize, m_ineq: usize) -> Self {
        Self {
            n,
            m_eq,
            m_ineq,
            lb: vec![f64::NEG_INFINITY; n],
            ub: vec![f64::INFINITY; n],
            f: Box::new(|_| Ok(0.0)),
            grad: Box::new(|_, g| {
                g.fill(0.0);
                Ok(())
            }),
            cons: Box::new(|_, _| Ok(())),
            jac: Box::new(|_, _| Ok(())),
            hess: Box::new(|_, _, _, h| {
                h.fill(0.0);
                Ok(())
            }),
        }
    }
    fn m(&self) -> usize {
        self.m_eq + self.m_ineq
    }
}

impl Nlp for Dense {
    fn n_vars(&self) -> usize {
        self.n
    }
    fn n_eq(&self) -> usize {
        self.m_eq
    }
    fn n_ineq(&self) -> usize {
        self.m_ineq
    }
    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        lb.copy_from_slice(&self.lb);
        ub.copy_from_slice(&self.ub);
    }
    fn objective(&self, x: &[f64]) -> Result<f64, EvalError> {
        (self.f)(x)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        (self.grad)(x, g)
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) -> Result<(), EvalError> {
        (self.cons)(x, c)
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.m())
            .flat_map(|i| (0..self.n).map(move |j| (i, j)))
            .collect()
    }
    fn jacobian_values(&self, x: &[f64], vals: &mut [f64]) -> Result<(), EvalError> {
        (self.jac)(x, vals)
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.n)
            .flat_map(|i| (i..self.n).map(move |j| (i, j)))
            .collect()
    }
    fn hessian_values(
        &self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        vals: &mut [f64],
    ) -> Result<(), EvalError> {
        let n = self.n;
        let mut full = vec![0.0; n * n];
        (self.hess)(x, sigma, lambda, &mut full)?;
        let mut k = 0;
        for i in 0..n {
            for j in i..n {
                vals[k] = full[i * n + j];
                k += 1;
            }
        }
        Ok(())
    }
}

/// Checks gradient, Jacobian and Hessian of `nlp` at `x` against central differences of the
/// lower-order functions, so a wrong hand-written derivative cannot pass a test silently.
pub fn check_derivatives(nlp: &dyn Nlp, x: &[f64], weights: &[f64]) {
    let (n, m) = (nlp.n_vars(), nlp.n_eq() + nlp.n_ineq());
    let h = 1e-6;
    let mut g = vec![0.0; n];
    nlp.gradient(x, &mut g).unwrap();
    let js = nlp.jacobian_structure();
    let mut jv = vec![0.0; js.len()];
    nlp.jacobian_values(x, &mut jv).unwrap();
    let mut jd = vec![0.0; m * n];
    for (k, &(r, c)) in js.iter().enumerate() {
        jd[r * n + c] += jv[k];
    }
    let hs = nlp.hessian_structure();
    let mut hv = vec![0.0; hs.len()];
    nlp.hessian_values(x, 1.0, weights, &mut hv).unwrap();
    let mut hd = vec![0.0; n * n];
    for (k, &(r, c)) in hs.iter().enumerate() {
        hd[r * n + c] += hv[k];
        if r != c {
            hd[c * n + r] += hv[k];
        }
    }
    // Lagrangian-like scalar and its gradient for the Hessian check.
    let lag_grad = |y: &[f64]| -> Vec<f64> {
        let mut gg = vec![0.0; n];
        nlp.gradient(y, &mut gg).unwrap();
        let mut jj = vec![0.0; js.len()];
        nlp.jacobian_values(y, &mut jj).unwrap();
        for (k, &(r, c)) in js.iter().enumerate() {
            gg[c] += weights[r] * jj[k];
        }
        gg
    };
    for j in 0..n {
        let mut xp = x.to_vec();
        let mut xm = x.to_vec();
        xp[j] += h;
        xm[j] -= h;
        let fd = (nlp.objective(&xp).unwrap() - nlp.objective(&xm).unwrap()) / (2.0 * h);
        assert!(
            (fd - g[j]).abs() <= 1e-5 * (1.0 + g[j].abs()),
            "gradient {j}: {fd} vs {}",
            g[j]
        );
        let (mut cp, mut cm) = (vec![0.0; m], vec![0.0; m]);
        nlp.constraints(&xp, &mut cp).unwrap();
        nlp.constraints(&xm, &mut cm).unwrap();
        for i in 0..m {
            let fd = (cp[i] - cm[i]) / (2.0 * h);
            let a = jd[i * n + j];
            assert!(
                (fd - a).abs() <= 1e-5 * (1.0 + a.abs()),
                "jacobian ({i},{j}): {fd} vs {a}"
            );
        }
        let (gp, gm) = (lag_grad(&xp), lag_grad(&xm));
        for i in 0..n {
            let fd = (gp[i] - gm[i]) / (2.0 * h);
            let a = hd[i * n + j];
            assert!(
                (fd - a).abs() <= 1e-4 * (1.0 + a.abs()),
                "hessian ({i},{j}): {fd} vs {a}"
            );
        }
    }
}

/// Independent KKT check of a returned solution, from the NLP functions only:
/// feasibility, stationarity `grad f - J' lambda - nu`, multiplier signs and complementarity.
pub fn assert_kkt(nlp: &dyn Nlp, sol: &SqpSolution, tol_feas: f64, tol_opt: f64) {
    let (n, me, mi) = (nlp.n_vars(), nlp.n_eq(), nlp.n_ineq());
    let x = &sol.x;
    let (lam, nu) = (&sol.lambda, &sol.bound_multipliers);
    assert_eq!(lam.len(), me + mi);
    assert_eq!(nu.len(), n);
    let (mut lb, mut ub) = (vec![0.0; n], vec![0.0; n]);
    nlp.bounds(&mut lb, &mut ub);
    let mut c = vec![0.0; me + mi];
    nlp.constraints(x, &mut c).unwrap();
    for i in 0..me {
        assert!(c[i].abs() <= tol_feas, "equality {i} violated: {}", c[i]);
    }
    for j in me..me + mi {
        assert!(c[j] >= -tol_feas, "inequality {j} violated: {}", c[j]);
        assert!(
            lam[j] >= -tol_opt,
            "inequality multiplier {j} negative: {}",
            lam[j]
        );
        assert!(
            (lam[j] * c[j]).abs() <= tol_opt,
            "complementarity {j}: {} * {}",
            lam[j],
            c[j]
        );
    }
    for i in 0..n {
        assert!(x[i] >= lb[i] - tol_feas && x[i] <= ub[i] + tol_feas, "bound {i}");
        if lb[i] != ub[i] {
            if nu[i] > tol_opt {
                assert!((x[i] - lb[i]) * nu[i] <= tol_opt, "lower compl {i}");
            }
            if nu[i] < -tol_opt {
                assert!((ub[i] - x[i]) * -nu[i] <= tol_opt, "upper compl {i}");
            }
        }
    }
    let mut g = vec![0.0; n];
    nlp.gradient(x, &mut g).unwrap();
    let gscale = g.iter().fold(1.0f64, |a, v| a.max(v.abs()));
    let js = nlp.jacobian_structure();
    let mut jv = vec![0.0; js.len()];
    nlp.jacobian_values(x, &mut jv).unwrap();
    let mut r = g.clone();
    for (k, &(row, col)) in js.iter().enumerate() {
        r[col] -= jv[k] * lam[row];
    }
    for i in 0..n {
        r[i] -= nu[i];
    }
    let res = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(res <= tol_opt * gscale, "stationarity residual {res}");
}

pub fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tol {tol})");
}
