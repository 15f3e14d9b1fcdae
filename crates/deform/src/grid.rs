//! The superimposed time grid of the paper's Fig. 3: the (scaled) optimal nodes plus the knots
//! of K equal deformation segments.

use crate::lte::Deformed;

/// Knots closer than this fraction of t_h to an optimal node (or to the previous grid point)
/// are merged into it, so that no sliver interval appears where the two grids almost
/// coincide (K = 16 and N = 40 share every eighth of a second).
pub const MERGE_TOLERANCE: f64 = 1e-9;

/// One interval of the superimposed grid (Fig. 3). On it x_d is one cubic, xdot_d a quadratic
/// and xddot_d linear (§V-A.1).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GridInterval {
    /// Start time (s).
    pub t0: f64,
    /// End time (s).
    pub t1: f64,
    /// Index j of the stored (optimal) interval it lies in.
    pub piece: usize,
    /// Index k of the deformation segment [k t_h / K, (k+1) t_h / K] it lies in.
    pub segment: usize,
}

/// Iterator over the superimposed grid of a deformed trajectory with K segments, in time
/// order; allocation-free. See [`superimposed_grid`].
#[derive(Debug, Clone)]
pub struct SuperimposedGrid<'d, 'a> {
    d: &'d Deformed<'a>,
    segments: usize,
    /// Current grid point.
    a: f64,
    /// Piece holding [a, next).
    piece: usize,
    /// Index of the next knot k t_h / K to consider.
    knot: usize,
    eps: f64,
    done: bool,
}

impl<'d, 'a> SuperimposedGrid<'d, 'a> {
    /// The grid of `d` with `segments` = K >= 1 equal deformation segments.
    pub fn new(d: &'d Deformed<'a>, segments: usize) -> Self {
        let segments = segments.max(1);
        Self {
            d,
            segments,
            a: 0.0,
            piece: 0,
            knot: 1,
            eps: MERGE_TOLERANCE * d.t_h,
            done: false,
        }
    }

    /// Knot time k t_h / K.
    #[inline]
    fn knot_time(&self, k: usize) -> f64 {
        if k >= self.segments {
            self.d.t_h
        } else {
            self.d.t_h * (k as f64 / self.segments as f64)
        }
    }
}

impl Iterator for SuperimposedGrid<'_, '_> {
    type Item = GridInterval;

    fn next(&mut self) -> Option<GridInterval> {
        if self.done {
            return None;
        }
        let n = self.d.stored.intervals();
        let node = self.d.node_time(self.piece + 1);
        // skip knots at or within eps after the current point
        while self.knot < self.segments && self.knot_time(self.knot) <= self.a + self.eps {
            self.knot += 1;
        }
        let kt = self.knot_time(self.knot);
        let t0 = self.a;
        let piece = self.piece;
        let t1 = if kt < node - self.eps {
            self.knot += 1;
            kt
        } else {
            self.piece += 1;
            node
        };
        if self.piece >= n {
            self.done = true;
        }
        self.a = t1;
        let mid = 0.5 * (t0 + t1);
        let segment = ((mid / self.d.t_h * self.segments as f64) as usize).min(self.segments - 1);
        Some(GridInterval {
            t0,
            t1,
            piece,
            segment,
        })
    }
}

/// The superimposed grid of Fig. 3 for K = `segments` deformation segments: every interval
/// between consecutive points of {tau_j} (the scaled optimal nodes) united with
/// {k t_h / K}, with near-coincident points merged (`MERGE_TOLERANCE`).
pub fn superimposed_grid(d: &Deformed<'_>, segments: usize) -> Vec<GridInterval> {
    SuperimposedGrid::new(d, segments).collect()
}
