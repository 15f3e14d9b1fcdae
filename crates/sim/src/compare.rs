//! Simulation against a bound, in one place: the per-interval maxima of a group of
//! disturbance models ([`IntervalMaxima`]) and the cells where a simulated torque is not
//! below its bound ([`exceedances`]). `deform --simulate` and the soundness campaign both
//! compare through these, on plain per-interval bound arrays (a row of per-joint values per
//! grid interval: `[f64; 3]` for planar3, `Vec<f64>` for a chain), so that `sim` needs nothing
//! of the checker's types.

/// One row of per-joint values: `[f64; 3]` for planar3's closed form, `Vec<f64>` of n for a
/// chain. Anything that is a cloneable slice of joints qualifies.
pub trait Row: Clone + AsRef<[f64]> + AsMut<[f64]> {}
impl<R: Clone + AsRef<[f64]> + AsMut<[f64]>> Row for R {}

/// Per grid interval and joint, the largest simulated |tau_i| over a group of disturbance
/// models, measured on half-open intervals ([`crate::interval_maxima`],
/// [`crate::joint_space::joint_interval_maxima`]), with the model that reached it; and the largest maximum
/// plus interpolation slack, with its slack and model. Rows are `[f64; 3]` (planar3, the
/// default) or `Vec<f64>` of n joints ([`IntervalMaxima::with_dof`]).
///
/// A NaN (an interval the record does not reach, a diverged run) wins every comparison and
/// stays: it must show as a violation, never be hidden by a later model's number.
#[derive(Debug, Clone, PartialEq)]
pub struct IntervalMaxima<R = [f64; 3]> {
    /// Per interval and joint, the largest simulated |tau_i| (N m).
    pub max: Vec<R>,
    /// Index into [`IntervalMaxima::names`] of the model that reached `max`.
    pub model: Vec<Vec<usize>>,
    /// Per interval and joint, the largest simulated |tau_i| plus that model's interpolation
    /// slack (N m): what a bound must cover with the sampling's possible miss.
    pub with_slack: Vec<R>,
    /// The slack of the model that reached `with_slack`.
    pub slack: Vec<R>,
    /// Index into [`IntervalMaxima::names`] of the model that reached `with_slack`.
    pub slack_model: Vec<Vec<usize>>,
    /// The models folded in, in order.
    pub names: Vec<String>,
    /// A row of zeros (the torque's magnitude floor), the start of every fold.
    zero: R,
}

/// Raises `m` to `v` when `v` is larger or not a number (a NaN already there stays unless
/// `v` is NaN too); true when it did.
fn raise(m: &mut f64, v: f64) -> bool {
    if v > *m || v.is_nan() {
        *m = v;
        true
    } else {
        false
    }
}

impl IntervalMaxima<[f64; 3]> {
    /// No model yet over `intervals` grid intervals of planar3 (every maximum 0, the
    /// torque's magnitude floor).
    pub fn new(intervals: usize) -> Self {
        Self::from_zero(intervals, [0.0; 3])
    }
}

impl IntervalMaxima<Vec<f64>> {
    /// No model yet over `intervals` grid intervals of a chain with `dof` joints.
    pub fn with_dof(intervals: usize, dof: usize) -> Self {
        Self::from_zero(intervals, vec![0.0; dof])
    }
}

impl<R: Row> IntervalMaxima<R> {
    fn from_zero(intervals: usize, zero: R) -> Self {
        let n = zero.as_ref().len();
        Self {
            max: vec![zero.clone(); intervals],
            model: vec![vec![0; n]; intervals],
            with_slack: vec![zero.clone(); intervals],
            slack: vec![zero.clone(); intervals],
            slack_model: vec![vec![0; n]; intervals],
            names: Vec::new(),
            zero,
        }
    }

    /// Number of grid intervals.
    pub fn intervals(&self) -> usize {
        self.max.len()
    }

    /// Number of joints per row.
    pub fn dof(&self) -> usize {
        self.zero.as_ref().len()
    }

    /// Folds in one model's per-interval maxima and slacks ([`crate::interval_maxima`]);
    /// on a tie the earlier model keeps the cell.
    pub fn add<S: AsRef<[f64]>>(&mut self, name: &str, max: &[S], slack: &[S]) {
        let k = self.names.len();
        self.names.push(name.to_string());
        for n in 0..self.max.len() {
            let (mx, sl) = (max[n].as_ref(), slack[n].as_ref());
            for i in 0..self.dof() {
                if raise(&mut self.max[n].as_mut()[i], mx[i]) {
                    self.model[n][i] = k;
                }
                if raise(&mut self.with_slack[n].as_mut()[i], mx[i] + sl[i]) {
                    self.slack[n].as_mut()[i] = sl[i];
                    self.slack_model[n][i] = k;
                }
            }
        }
    }

    /// The cellwise maximum of two groups over the same grid (`other`'s models after this
    /// one's).
    pub fn union(&self, other: &IntervalMaxima<R>) -> IntervalMaxima<R> {
        let mut u = self.clone();
        let off = u.names.len();
        u.names.extend(other.names.iter().cloned());
        for n in 0..u.max.len() {
            for i in 0..u.dof() {
                if raise(&mut u.max[n].as_mut()[i], other.max[n].as_ref()[i]) {
                    u.model[n][i] = other.model[n][i] + off;
                }
                if raise(&mut u.with_slack[n].as_mut()[i], other.with_slack[n].as_ref()[i]) {
                    u.slack[n].as_mut()[i] = other.slack[n].as_ref()[i];
                    u.slack_model[n][i] = other.slack_model[n][i] + off;
                }
            }
        }
        u
    }

    /// Per joint, the largest simulated |tau_i| over the whole motion.
    pub fn overall(&self) -> R {
        let mut m = self.zero.clone();
        for w in &self.max {
            for (a, &b) in m.as_mut().iter_mut().zip(w.as_ref()) {
                *a = a.max(b);
            }
        }
        m
    }
}

/// The (interval, joint) cells, in order, where `simulated` is not at or below `bounds`: a
/// simulated torque above its bound, or either of them not a number. Against a sound bound
/// each is a bug of the bound. Rows are any per-joint slices (`[f64; 3]`, `Vec<f64>`); a row
/// is compared over the joints both sides have.
// `!(s <= b)` is deliberate: it is true for NaN, so a NaN never passes.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub fn exceedances<'a, B: AsRef<[f64]>, S: AsRef<[f64]>>(
    bounds: &'a [B],
    simulated: &'a [S],
) -> impl Iterator<Item = (usize, usize)> + 'a {
    bounds.iter().zip(simulated).enumerate().flat_map(|(n, (b, s))| {
        let (b, s) = (b.as_ref(), s.as_ref());
        (0..b.len().min(s.len()))
            .filter(move |&i| !(s[i] <= b[i]))
            .map(move |i| (n, i))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_largest_model_wins_each_cell_and_a_nan_stays() {
        let mut m = IntervalMaxima::new(2);
        m.add("a", &[[1.0, 2.0, 3.0], [1.0, 1.0, 1.0]], &[[0.5; 3], [0.0; 3]]);
        m.add(
            "b",
            &[[2.0, 2.0, f64::NAN], [0.5, 3.0, 1.0]],
            &[[0.0; 3], [0.1; 3]],
        );
        m.add("c", &[[0.0, 0.0, 9.0], [0.0; 3]], &[[0.0; 3]; 2]);
        assert_eq!(m.max[0][0], 2.0);
        assert_eq!(m.model[0], [1, 0, 1]); // a tie keeps the first model
        assert!(m.max[0][2].is_nan(), "a NaN is never hidden by a later number");
        assert_eq!(m.with_slack[0][0], 2.0);
        assert_eq!(m.slack_model[0][1], 0);
        assert_eq!((m.with_slack[0][1], m.slack[0][1]), (2.5, 0.5));
        assert_eq!(m.max[1], [1.0, 3.0, 1.0]);
        assert_eq!(m.model[1], [0, 1, 0]);
        assert_eq!(m.names, ["a", "b", "c"]);

        let mut other = IntervalMaxima::new(2);
        other.add("d", &[[5.0, 0.0, 0.0], [0.0; 3]], &[[0.0; 3]; 2]);
        let u = m.union(&other);
        assert_eq!((u.max[0][0], u.model[0][0], u.names[3].as_str()), (5.0, 3, "d"));
        assert_eq!(u.model[1], m.model[1]);
    }

    #[test]
    fn a_cell_above_its_bound_or_not_a_number_is_an_exceedance() {
        let bounds = [[2.0, 1.0, 0.5], [2.0, 1.0, 0.5]];
        let sim = [[1.0, 1.0, 0.5], [2.5, 0.9, f64::NAN]];
        let found: Vec<(usize, usize)> = exceedances(&bounds, &sim).collect();
        assert_eq!(found, vec![(1, 0), (1, 2)]);
        let nan_bound = [[f64::NAN, 1.0, 1.0]];
        assert_eq!(exceedances(&nan_bound, &[[0.0; 3]]).count(), 1);
    }
}
