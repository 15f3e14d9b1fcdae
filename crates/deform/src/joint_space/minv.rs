//! A sound bound on the row sums of |M(q)^-1| over a box of configurations, never sampled:
//! the interval CRBA gives an enclosure [M] of M(q) over the box, and a preconditioned
//! residual turns a float approximate inverse into a rigorous bound (a Neumann-series
//! argument).
//!
//! With R ~ mid([M])^-1 (any float matrix) and E = I - R [M] in interval arithmetic, if
//! ||E||_inf < 1 then for every M in [M]: M^-1 = (R M)^-1 R = (I - E_M)^-1 R with E_M in E,
//! so M^-1 = R + E_M (I - E_M)^-1 R and, row by row,
//! sum_j |(M^-1)_ij| <= ||R_i||_1 + ||E_i||_1 ||R||_inf / (1 - ||E||_inf)
//! (||E_i||_1 the i-th row sum of the magnitudes of E, ||.||_inf the largest row sum).
//!
//! The same holds in any diagonally scaled norm: with X = diag(x), x > 0, and
//! E_X = X^-1 E X, X^-1 M^-1 = X^-1 R + E_X (I - E_X)^-1 X^-1 R, so if ||E_X||_inf < 1,
//! sum_j |(M^-1)_ij| <= ||R_i||_1 + x_i ||(E_X)_i||_1 ||X^-1 R||_inf / (1 - ||E_X||_inf).
//! An arm's M is badly scaled (the base's inertia is tens of times the wrist's), and the
//! plain norm of E then exceeds 1 on boxes a few hundredths of a radian wide while its
//! spectral radius is far below: x is taken as an approximate Perron vector of |E| (a few
//! power iterations in f64), for which ||E_X||_inf approaches that spectral radius. The
//! bound holds for every x > 0, so the approximation costs only tightness. Every sum,
//! product and quotient is rounded upwards.

use robot::Interval;

/// The float workspace of [`row_sums`] for n joints (allocated once).
#[derive(Debug, Clone)]
pub(crate) struct MinvWork {
    n: usize,
    /// Gauss-Jordan tableau [A | I], n x 2n.
    aug: Vec<f64>,
    /// R, n x n.
    r: Vec<f64>,
    /// Row sums of the scaled |E|.
    e_row: Vec<f64>,
    /// The scaling x.
    x: Vec<f64>,
    /// The unscaled bound while the scaled one is computed.
    best: Vec<f64>,
}

/// Power iterations for the scaling x.
const PERRON_ITERATIONS: usize = 12;
/// Smallest entry of x relative to its largest (x > 0 keeps the scaled norm finite).
const PERRON_FLOOR: f64 = 1e-6;

/// a + b rounded up.
#[inline]
fn add_up(a: f64, b: f64) -> f64 {
    (Interval::point(a) + b).hi()
}

impl MinvWork {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            n,
            aug: vec![0.0; 2 * n * n],
            r: vec![0.0; n * n],
            e_row: vec![0.0; n],
            x: vec![1.0; n],
            best: vec![0.0; n],
        }
    }

    /// R = mid(m)^-1 by Gauss-Jordan with partial pivoting (an approximation: the bound does
    /// not depend on its accuracy, only its tightness does); `false` if a pivot vanishes.
    fn approximate_inverse(&mut self, m: &[Interval]) -> bool {
        let n = self.n;
        let w = 2 * n;
        for i in 0..n {
            for j in 0..n {
                self.aug[i * w + j] = m[i * n + j].mid();
                self.aug[i * w + n + j] = if i == j { 1.0 } else { 0.0 };
            }
        }
        for c in 0..n {
            let p = (c..n)
                .max_by(|&a, &b| self.aug[a * w + c].abs().total_cmp(&self.aug[b * w + c].abs()))
                .unwrap_or(c);
            let piv = self.aug[p * w + c];
            if !(piv.abs() > 0.0 && piv.is_finite()) {
                return false;
            }
            if p != c {
                for k in 0..w {
                    self.aug.swap(p * w + k, c * w + k);
                }
            }
            for k in 0..w {
                self.aug[c * w + k] /= piv;
            }
            for i in 0..n {
                if i != c {
                    let f = self.aug[i * w + c];
                    if f != 0.0 {
                        for k in 0..w {
                            self.aug[i * w + k] -= f * self.aug[c * w + k];
                        }
                    }
                }
            }
        }
        for i in 0..n {
            for j in 0..n {
                self.r[i * n + j] = self.aug[i * w + n + j];
            }
        }
        self.r.iter().all(|v| v.is_finite())
    }
}

/// Upper bounds `out[i]` >= sum_j |(M^-1)_ij| for every M in the enclosure `m` (row-major
/// n x n, e.g. `Data::<Interval>::m` after `robot::chain::crba`); `false` (and `out`
/// unspecified) when the bound cannot be established (||E||_inf >= 1: the box is too wide,
/// bisect it).
pub(crate) fn row_sums(m: &[Interval], work: &mut MinvWork, out: &mut [f64]) -> bool {
    let n = work.n;
    if !work.approximate_inverse(m) {
        return false;
    }
    // |E| rounded up into work.aug's first n x n entries
    for i in 0..n {
        for j in 0..n {
            let mut acc = Interval::point(if i == j { 1.0 } else { 0.0 });
            for k in 0..n {
                acc -= m[k * n + j] * work.r[i * n + k];
            }
            work.aug[i * n + j] = acc.mag();
        }
    }
    if !work.aug[..n * n].iter().all(|v| v.is_finite()) {
        return false;
    }
    // the unscaled bound (x = 1), kept when it holds
    let plain = scaled_bound(work, out, false);
    if plain {
        work.best[..n].copy_from_slice(&out[..n]);
    }
    let scaled = scaled_bound(work, out, true);
    match (plain, scaled) {
        (false, false) => false,
        (true, false) => {
            out[..n].copy_from_slice(&work.best[..n]);
            true
        }
        (false, true) => true,
        (true, true) => {
            for i in 0..n {
                out[i] = out[i].min(work.best[i]);
            }
            true
        }
    }
}

/// The bound of the module docs with the scaling x (an approximate Perron vector of |E|,
/// held in work.aug, when `perron`; else x = 1) into `out`; `false` if ||E_X||_inf >= 1.
fn scaled_bound(work: &mut MinvWork, out: &mut [f64], perron: bool) -> bool {
    let n = work.n;
    let x = &mut work.x;
    x.iter_mut().for_each(|v| *v = 1.0);
    for _ in 0..if perron { PERRON_ITERATIONS } else { 0 } {
        let mut top = 0.0f64;
        for i in 0..n {
            let v: f64 = (0..n).map(|j| work.aug[i * n + j] * x[j]).sum();
            work.e_row[i] = v;
            top = top.max(v);
        }
        if !(top > 0.0) {
            break;
        }
        for i in 0..n {
            x[i] = (work.e_row[i] / top).max(PERRON_FLOOR);
        }
    }
    // ||(E_X)_i||_1 = (|E| x)_i / x_i and ||X^-1 R||_inf, rounded up
    let mut e_norm = 0.0f64;
    let mut xr_norm = 0.0f64;
    for i in 0..n {
        let mut ex = 0.0;
        let mut rr = 0.0;
        for j in 0..n {
            ex = add_up(ex, (Interval::point(work.aug[i * n + j]) * x[j]).hi());
            rr = add_up(rr, work.r[i * n + j].abs());
        }
        let ex = (Interval::point(ex) / x[i]).hi();
        work.e_row[i] = ex;
        e_norm = e_norm.max(ex);
        out[i] = rr;
        xr_norm = xr_norm.max((Interval::point(rr) / x[i]).hi());
    }
    if !(e_norm < 1.0) {
        return false;
    }
    let shrink = Interval::point(1.0) - e_norm;
    for i in 0..n {
        let tail = Interval::point(x[i]) * work.e_row[i] * xr_norm / shrink;
        out[i] = (Interval::point(out[i]) + tail).hi();
        if !out[i].is_finite() {
            return false;
        }
    }
    true
}

/// The global bound of every row sum of |M(q)^-1| from the armature alone, for every q:
/// M = M_rigid(q) + A with M_rigid positive semidefinite and A = diag(a), so M >= A, hence
/// (M^-1)_ii <= 1/a_i and ||M^-1||_2 <= 1/a_min; the i-th row r of M^-1 has
/// |r|_2^2 = (M^-2)_ii <= ||M^-1||_2 (M^-1)_ii <= 1/(a_min a_i), and its 1-norm is at most
/// sqrt(n) times that. `None` when some armature is zero (M need not be bounded below).
pub(crate) fn armature_bound(armature: &[f64]) -> Option<Vec<f64>> {
    let n = armature.len();
    let a_min = armature.iter().fold(f64::INFINITY, |m, v| m.min(*v));
    if !(a_min > 0.0 && a_min.is_finite()) {
        return None;
    }
    Some(
        armature
            .iter()
            .map(|a| {
                (Interval::point(n as f64) / (Interval::point(a_min) * *a))
                    .sqrt()
                    .hi()
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encloses_the_exact_inverse_of_every_corner() {
        // a 2x2 box [[2 +- 0.1, 0.5 +- 0.05], [0.5 +- 0.05, 1 +- 0.1]]
        let c = |v: f64, r: f64| Interval::new(v - r, v + r);
        let m = [c(2.0, 0.1), c(0.5, 0.05), c(0.5, 0.05), c(1.0, 0.1)];
        let mut w = MinvWork::new(2);
        let mut out = [0.0; 2];
        assert!(row_sums(&m, &mut w, &mut out));
        for a in [1.9f64, 2.1] {
            for b in [0.45f64, 0.55] {
                for d in [0.9f64, 1.1] {
                    let det = a * d - b * b;
                    let inv = [d / det, -b / det, -b / det, a / det];
                    assert!(inv[0].abs() + inv[1].abs() <= out[0]);
                    assert!(inv[2].abs() + inv[3].abs() <= out[1]);
                }
            }
        }
        // and it is not vacuous: within 40 % of the corners' worst
        assert!(out[1] < 1.4 * (2.1 + 0.55) / (1.9 * 0.9 - 0.55 * 0.55));
    }

    #[test]
    fn refuses_a_box_holding_a_singular_matrix() {
        let m = [
            Interval::new(-1.0, 1.0),
            Interval::point(0.0),
            Interval::point(0.0),
            Interval::point(1.0),
        ];
        let mut w = MinvWork::new(2);
        let mut out = [0.0; 2];
        assert!(!row_sums(&m, &mut w, &mut out));
    }
}

#[cfg(test)]
mod panda {
    use super::*;
    use rand::{Rng, SeedableRng};
    use robot::chain::{self, Data};

    /// The row sums of |M(q)^-1| at a point, by nalgebra's inverse.
    fn exact(model: &robot::chain::Model, q: &[f64]) -> Vec<f64> {
        let mut d = Data::<f64>::new(model);
        chain::crba(model, &mut d, q);
        let n = q.len();
        let inv = nalgebra::DMatrix::from_row_slice(n, n, &d.m)
            .try_inverse()
            .unwrap();
        (0..n).map(|i| (0..n).map(|j| inv[(i, j)].abs()).sum()).collect()
    }

    #[test]
    fn box_and_armature_bounds_hold_on_the_panda() {
        let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots/panda.toml");
        let model = robot::Chain::from_file(&path).unwrap().model;
        let centre = [0.5, -0.5, 0.0, -2.4, 0.0, 1.7, 0.78];
        let mut di = Data::<Interval>::new(&model);
        let mut w = MinvWork::new(7);
        let mut out = [0.0; 7];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let global = armature_bound(&model.joints.iter().map(|j| j.armature).collect::<Vec<_>>()).unwrap();
        for r in [0.0, 0.002, 0.005, 0.01] {
            let qi: Vec<Interval> = centre.iter().map(|v| Interval::new(v - r, v + r)).collect();
            chain::crba(&model, &mut di, &qi);
            assert!(row_sums(&di.m, &mut w, &mut out), "radius {r}");
            for _ in 0..200 {
                let q: Vec<f64> = centre
                    .iter()
                    .map(|v| v + r * rng.random_range(-1.0..=1.0))
                    .collect();
                let e = exact(&model, &q);
                for i in 0..7 {
                    assert!(e[i] <= out[i], "radius {r} row {i}: {} > bound {}", e[i], out[i]);
                    assert!(e[i] <= global[i]);
                }
            }
        }
        // the armature bound over the whole joint range
        for _ in 0..2000 {
            let q: Vec<f64> = model
                .joints
                .iter()
                .map(|j| rng.random_range(j.q_min..=j.q_max))
                .collect();
            let e = exact(&model, &q);
            assert!((0..7).all(|i| e[i] <= global[i]));
        }
    }
}
