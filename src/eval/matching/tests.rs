//! Tests of the metrics' matcher on sparse matrices as preprocessing builds them (explicit zero
//! entries where a score was cut below 0.5, and negative entries that only a caller's bug could
//! give): the result is SciPy's positive pairs, and the exact shortcuts decide every frame whose
//! optimum is unique, each by the path built for it, so that no crowd frame falls back to the
//! dense solver (`n x n` memory and cubic time).

use super::*;
use crate::association::assignment::linear_sum_assignment_max;
use crate::eval::tests_reference::lcg;

/// A dense row-major matrix in CSR form, storing the values that `keep` accepts (zeros
/// included, where it accepts them).
pub(super) struct Csr {
    cols: usize,
    pub(super) row_ends: Vec<u32>,
    col_idx: Vec<u32>,
    values: Vec<f64>,
}

impl Csr {
    pub(super) fn new(dense: &[f64], cols: usize, keep: impl Fn(f64) -> bool) -> Self {
        let (mut row_ends, mut col_idx, mut values) = (Vec::new(), Vec::new(), Vec::new());
        for row in dense.chunks_exact(cols) {
            for (j, &v) in row.iter().enumerate().filter(|&(_, &v)| keep(v)) {
                col_idx.push(j as u32);
                values.push(v);
            }
            row_ends.push(values.len() as u32);
        }
        Csr {
            cols,
            row_ends,
            col_idx,
            values,
        }
    }

    pub(super) fn view(&self) -> Sparse<'_> {
        Sparse {
            cols: self.cols,
            row_ends: &self.row_ends,
            col_idx: &self.col_idx,
            values: &self.values,
        }
    }

    /// `(row, entry)` pairs as `(row, col)`.
    pub(super) fn cols_of(&self, pairs: &Pairs) -> Vec<(usize, usize)> {
        pairs
            .iter()
            .map(|&(r, k)| (r, self.col_idx[k] as usize))
            .collect()
    }
}

/// The pairs of positive score in SciPy's max assignment of `dense`, sorted.
pub(in crate::eval) fn scipy_positive(
    dense: &[f64],
    rows: usize,
    cols: usize,
) -> Vec<(usize, usize)> {
    let mut p: Vec<(usize, usize)> = linear_sum_assignment_max(dense, rows, cols)
        .unwrap()
        .into_iter()
        .filter(|&(r, c)| dense[r * cols + c] > 0.0)
        .collect();
    p.sort_unstable();
    p
}

#[test]
fn the_pairs_are_scipys_positive_pairs_with_zeros_and_negatives_stored() {
    let mut next = lcg(0x0123_4567_89ab_cdef);
    let mut matcher = Matcher::default();
    let mut negative_differs = 0;
    for case in 0..3000 {
        let (rows, cols) = (1 + (next() * 7.0) as usize, 1 + (next() * 7.0) as usize);
        let negatives = case % 3 == 0;
        let dense: Vec<f64> = (0..rows * cols)
            .map(|_| match (next() * 10.0) as u32 {
                0..=4 if negatives => -0.1 - 2.0 * next(),
                0..=3 => 0.0,
                5 => [0.5, 1.0][(next() * 2.0) as usize],
                _ => 0.5 + next(),
            })
            .collect();
        // Every zero is stored explicitly in half the cases.
        let csr = Csr::new(&dense, cols, |v| case % 2 == 0 || v != 0.0);
        let mut out = Vec::new();
        matcher.solve_max(csr.view(), &mut out).unwrap();
        let want = scipy_positive(&dense, rows, cols);
        assert_eq!(csr.cols_of(&out), want, "case {case}: {dense:?}");
        if negatives {
            let clipped: Vec<f64> = dense.iter().map(|&v| v.max(0.0)).collect();
            negative_differs += usize::from(scipy_positive(&clipped, rows, cols) != want);
        }
    }
    // Negative entries change SciPy's choice (it must still fill every row or column).
    assert!(negative_differs > 30, "{negative_differs}");
}

#[test]
fn the_shortcuts_decide_unique_optima_each_by_its_path() {
    let mut next = lcg(0x0fed_cba9_8765_4321);
    let mut matcher = Matcher::default();
    let mut searched = 0;
    for case in 0..600 {
        // Bands of overlaps: components of one pair, of a few rows, and (every fourth case)
        // of 30 to 60 rows, beyond the exhaustive search; zeros stored between them.
        let rows = [5, 12, 30, 60][case % 4];
        let cols = rows + 2;
        let mut dense = vec![0.0; rows * cols];
        for r in 0..rows {
            let density = [0.2, 0.4, 0.9, 0.9][case % 4];
            for c in r..(r + 3).min(cols) {
                if next() < density {
                    // Continuous scores: the optimum is unique (a tie has probability 0).
                    dense[r * cols + c] = 0.5 + next();
                }
            }
        }
        let csr = Csr::new(&dense, cols, |_| true);
        let mut out = Vec::new();
        assert!(
            matcher.by_components(csr.view(), &mut out).unwrap(),
            "case {case}: the shortcut must decide"
        );
        out.sort_unstable();
        assert_eq!(
            csr.cols_of(&out),
            scipy_positive(&dense, rows, cols),
            "case {case}"
        );
        // Five rows (one or more components) are decided by the search alone.
        if rows == 5 {
            let positive = Csr::new(&dense, cols, |v| v != 0.0);
            let group = one_group(&positive);
            let mut alone = Vec::new();
            if !group.is_empty() {
                let decided = search_component(&group, positive.view(), &mut alone);
                assert!(decided, "case {case}");
                assert_eq!(positive.cols_of(&alone), scipy_positive(&dense, rows, cols));
                searched += 1;
            }
        }
    }
    assert!(searched > 140, "{searched}");
}

#[test]
fn ties_go_to_the_solver_and_near_ties_do_not() {
    let mut matcher = Matcher::default();
    let mut out = Vec::new();
    // Two optimal matchings of total 2 (the diagonal and the cross): SciPy's tie-breaking.
    let tie = [1.0, 1.0, 1.0, 1.0];
    let csr = Csr::new(&tie, 2, |v| v != 0.0);
    assert!(!matcher.by_components(csr.view(), &mut out).unwrap());
    matcher.solve_max(csr.view(), &mut out).unwrap();
    assert_eq!(csr.cols_of(&out), scipy_positive(&tie, 2, 2));
    // One part in a million apart: well above the tie margin, decided by the search.
    let near = [1.0, 1.0, 1.0, 1.0 + 1e-6];
    let csr = Csr::new(&near, 2, |v| v != 0.0);
    let mut alone = Vec::new();
    assert!(search_component(&one_group(&csr), csr.view(), &mut alone));
    assert_eq!(csr.cols_of(&alone), vec![(0, 0), (1, 1)]);
    assert!(matcher.by_components(csr.view(), &mut out).unwrap());
    // A single pair is its own component's matching.
    let single = [0.0, 0.7, 0.0, 0.0];
    let csr = Csr::new(&single, 2, |_| true);
    assert!(matcher.by_components(csr.view(), &mut out).unwrap());
    assert_eq!(csr.cols_of(&out), vec![(0, 1)]);
}

/// The positive pairs of a matrix that is one component, as `search_component` takes them.
fn one_group(csr: &Csr) -> Vec<(usize, usize, usize)> {
    (0..csr.values.len())
        .map(|k| (0, csr.row_ends.partition_point(|&e| e as usize <= k), k))
        .collect()
}

#[test]
fn each_budget_hands_over_where_the_module_says() {
    let mut next = lcg(7);
    let mut matcher = Matcher::default();
    let mut out = Vec::new();
    // A cycle of 32 nodes (16 rows, 16 columns, row r meeting columns r and r + 1 mod 16), with
    // continuous scores: its unique optimum takes the exhaustive search over its 2,000 steps,
    // so the search gives up and the component solver decides.
    let mut cycle = vec![0.0; 16 * 16];
    for r in 0..16 {
        cycle[r * 16 + r] = 0.5 + next();
        cycle[r * 16 + (r + 1) % 16] = 0.5 + next();
    }
    let csr = Csr::new(&cycle, 16, |v| v != 0.0);
    assert!(!search_component(&one_group(&csr), csr.view(), &mut out));
    assert!(matcher.by_components(csr.view(), &mut out).unwrap());
    out.sort_unstable();
    assert_eq!(csr.cols_of(&out), scipy_positive(&cycle, 16, 16));
    // One component of 100 rows: row r meets the columns from r * cols / 100 to the next row's
    // first. `rows x cols x (matched + 1)` is 100 x 396 x 101 = 3,999,600, within the budget of
    // 4,000,000, and 100 x 400 x 101 = 4,040,000, beyond it (the whole matrix is solved).
    for (cols, decided) in [(396, true), (400, false)] {
        let mut dense = vec![0.0; 100 * cols];
        for r in 0..100 {
            for c in r * cols / 100..=((r + 1) * cols / 100).min(cols - 1) {
                dense[r * cols + c] = 0.5 + next();
            }
        }
        let csr = Csr::new(&dense, cols, |v| v != 0.0);
        assert_eq!(
            matcher.by_components(csr.view(), &mut out).unwrap(),
            decided
        );
        matcher.solve_max(csr.view(), &mut out).unwrap();
        assert_eq!(
            csr.cols_of(&out),
            scipy_positive(&dense, 100, cols),
            "{cols}"
        );
    }
}

#[test]
fn near_ties_follow_the_margin_and_the_bound_keeps_the_best() {
    let mut matcher = Matcher::default();
    let mut out = Vec::new();
    // Totals 2 + 1e-9 and 2: within the margin `1e-9 x best` (2e-9), so a tie for the search.
    let near = [1.0, 1.0, 1.0, 1.0 + 1e-9];
    let csr = Csr::new(&near, 2, |v| v != 0.0);
    assert!(!search_component(&one_group(&csr), csr.view(), &mut out));
    // A path of 17 rows (beyond the search): row r meets column r (1) and r + 1 (1 + 1e-9).
    // The best (all right) beats the next (row 0 left) by 1e-9, within the margin (1.7e-8),
    // so the component solver hands the frame to the whole-matrix solver.
    let mut path = vec![0.0; 17 * 18];
    for r in 0..17 {
        path[r * 18 + r] = 1.0;
        path[r * 18 + r + 1] = 1.0 + 1e-9;
    }
    let csr = Csr::new(&path, 18, |v| v != 0.0);
    assert!(!matcher.by_components(csr.view(), &mut out).unwrap());
    matcher.solve_max(csr.view(), &mut out).unwrap();
    assert_eq!(csr.cols_of(&out), scipy_positive(&path, 17, 18));
    // Four rows whose best total leads by a few parts in a billion, where the search meets
    // near-best matchings first: its bound (the rows' best scores, with a slack of 4e-9 up)
    // must not prune the best, which a bound 4e-9 below the sums does.
    let m = [
        [0.0, 1.000000005, 0.0, 1.000000009],
        [1.000000002, 1.0, 1.000000004, 1.000000012],
        [1.00000001, 1.000000003, 1.00000001, 1.000000006],
        [1.0, 1.0, 0.0, 1.0],
    ]
    .concat();
    let csr = Csr::new(&m, 4, |v| v != 0.0);
    out.clear();
    assert!(search_component(&one_group(&csr), csr.view(), &mut out));
    assert_eq!(csr.cols_of(&out), scipy_positive(&m, 4, 4));
    assert_eq!(csr.cols_of(&out), vec![(0, 1), (1, 3), (2, 2), (3, 0)]);
}
