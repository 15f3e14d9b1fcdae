//! Small helpers to build fixed CSC sparsity patterns from triplet structures.

use clarabel::algebra::CscMatrix;

/// Builds an `m x n` CSC pattern (values zero) from `(row, col)` entries, merging duplicates.
/// Returns the matrix and, for every input entry, the index of its slot in `nzval`, so values
/// can later be scattered (and summed for duplicates) without searching.
pub(crate) fn csc_pattern(m: usize, n: usize, entries: &[(usize, usize)]) -> (CscMatrix<f64>, Vec<usize>) {
    // Sort entry indices by (col, row); the permutation lets us map back to input order.
    let mut order: Vec<usize> = (0..entries.len()).collect();
    order.sort_unstable_by_key(|&k| (entries[k].1, entries[k].0));

    let mut colptr = vec![0usize; n + 1];
    let mut rowval = Vec::with_capacity(entries.len());
    let mut pos = vec![0usize; entries.len()];
    let mut last: Option<(usize, usize)> = None;
    for &k in &order {
        let (r, c) = entries[k];
        if last != Some((r, c)) {
            rowval.push(r);
            colptr[c + 1] += 1;
            last = Some((r, c));
        }
        pos[k] = rowval.len() - 1;
    }
    for j in 0..n {
        colptr[j + 1] += colptr[j];
    }
    let nnz = rowval.len();
    (CscMatrix::new(m, n, colptr, rowval, vec![0.0; nnz]), pos)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pattern_merges_duplicates_and_maps_entries() {
        let entries = [(1, 1), (0, 0), (0, 1), (1, 1), (2, 0)];
        let (a, pos) = csc_pattern(3, 2, &entries);
        assert_eq!(a.colptr, vec![0, 2, 4]);
        assert_eq!(a.rowval, vec![0, 2, 0, 1]);
        assert_eq!(pos, vec![3, 0, 2, 3, 1]);
        assert!(a.check_format().is_ok());
    }
}
