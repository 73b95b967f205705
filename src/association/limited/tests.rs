use super::*;
use crate::association::sparse::Entry;

/// Deterministic splitmix64 values in `[0, 1)`.
fn rng(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let z = (*state ^ (*state >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    let z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// The reference: lapjv's padded problem solved in one piece on the whole matrix (real costs
/// in the top-left block, `limit / 2` off the diagonal blocks, `0` bottom right).
fn whole_extended(cost: &[f64], rows: usize, cols: usize, limit: f64) -> LimitedAssignment {
    let done = |m: Pairs| {
        let (r, c) = unmatched(&m, rows, cols);
        (m, r, c)
    };
    if rows == 0 || cols == 0 {
        return done(Vec::new());
    }
    let n = rows + cols;
    let mut ext = vec![limit / 2.0; n * n];
    for r in 0..n {
        for c in 0..n {
            if r < rows && c < cols {
                ext[r * n + c] = cost[r * cols + c];
            } else if r >= rows && c >= cols {
                ext[r * n + c] = 0.0;
            }
        }
    }
    let pairs = linear_sum_assignment(&ext, n, n).unwrap();
    done(
        pairs
            .into_iter()
            .filter(|&(r, c)| r < rows && c < cols)
            .collect(),
    )
}

#[test]
fn examples_and_errors() {
    assert!(assign_with_limit(&[0.1], 1, 1, f64::NAN).is_err());
    assert!(assign_with_limit(&[0.1], 1, 1, f64::NEG_INFINITY).is_err());
    assert!(assign_with_limit(&[f64::NAN], 1, 1, 0.5).is_err());
    assert!(assign_with_limit(&[0.1; 3], 2, 2, 0.5).is_err());
    // Row 0 takes col 1; row 1's remaining options exceed the limit.
    let cost = [0.9, 0.2, 0.95, 0.85, 0.7, 0.99];
    let got = assign_with_limit(&cost, 2, 3, 0.8).unwrap();
    assert_eq!(got, (vec![(0, 1)], vec![1], vec![0, 2]));
    assert_eq!(
        assign_with_limit(&[], 0, 2, 0.8).unwrap(),
        (vec![], vec![], vec![0, 1])
    );
    assert_eq!(
        assign_with_limit(&cost, 2, 3, f64::INFINITY).unwrap().0,
        vec![(0, 1), (1, 0)]
    );
    // An empty side, with an infinite limit too, leaves the other side unmatched.
    for limit in [f64::INFINITY, f64::NEG_INFINITY] {
        let none = (vec![], vec![], vec![0, 1]);
        assert_eq!(assign_with_limit(&[], 0, 2, limit).unwrap(), none);
        let none = (vec![], vec![0, 1, 2], vec![]);
        assert_eq!(assign_with_limit(&[], 3, 0, limit).unwrap(), none);
    }
    // The sparse form refuses an infinite limit only on a problem with both sides.
    let mut solver = Solver::new();
    let inf = f64::INFINITY;
    assert!(assign_with_limit_sparse(&SparseCosts::new(0, 2), inf, &mut solver).is_ok());
    assert!(assign_with_limit_sparse(&SparseCosts::new(2, 0), inf, &mut solver).is_ok());
    assert!(assign_with_limit_sparse(&SparseCosts::new(2, 2), inf, &mut solver).is_err());
    // A pair costing exactly the limit is never matched (lapjv's `cost < limit`).
    let mut at = SparseCosts::new(1, 1);
    at.entries.push(Entry {
        row: 0,
        col: 0,
        cost: 0.5,
    });
    let none = (vec![], vec![0], vec![0]);
    assert_eq!(
        assign_with_limit_sparse(&at, 0.5, &mut solver).unwrap(),
        none
    );
    assert_eq!(assign_with_limit(&[0.5], 1, 1, 0.5).unwrap(), none);
}

#[test]
fn respects_the_limit() {
    let mut state = 7u64;
    for _ in 0..300 {
        let rows = (rng(&mut state) * 5.0) as usize;
        let cols = (rng(&mut state) * 5.0) as usize;
        let cost: Vec<f64> = (0..rows * cols).map(|_| rng(&mut state)).collect();
        let limit = rng(&mut state);
        let (m, ur, uc) = assign_with_limit(&cost, rows, cols, limit).unwrap();
        assert!(m.iter().all(|&(r, c)| cost[r * cols + c] <= limit));
        assert_eq!((m.len() + ur.len(), m.len() + uc.len()), (rows, cols));
        // No pair below the limit is left with both sides unmatched.
        assert!(
            ur.iter()
                .all(|&r| uc.iter().all(|&c| cost[r * cols + c] >= limit))
        );
    }
}

/// Total weight `limit - cost` of the matched pairs (what the padded problem maximises).
fn weight(m: &LimitedAssignment, cost: &[f64], cols: usize, limit: f64) -> f64 {
    m.0.iter().map(|&(r, c)| limit - cost[r * cols + c]).sum()
}

/// The per-component solve equals the padded problem solved whole, pair for pair, on random
/// matrices with distinct costs (sparse ones that split into several components, dense ones,
/// ones with `+inf` entries). On coarse matrices full of ties both pick an optimum of the same
/// total, not always the same one: which optimum the solver finds depends on the whole padded
/// matrix (lapjv itself breaks such ties in yet another way).
#[test]
fn components_equal_the_whole_padded_problem() {
    let mut state = 11u64;
    for case in 0..20_000 {
        let rows = (rng(&mut state) * 9.0) as usize;
        let cols = (rng(&mut state) * 9.0) as usize;
        let ties = case % 4 == 3;
        let cost: Vec<f64> = (0..rows * cols)
            .map(|_| match (case % 4, rng(&mut state)) {
                // Mostly above the limit, so the pairs below it form small components.
                (0, x) if x < 0.7 => 1.0 + x,
                (1, x) if x < 0.4 => f64::INFINITY,
                (3, x) => (x * 5.0).floor() / 5.0,
                (_, x) => x,
            })
            .collect();
        let limit = [0.8, 0.5, 0.7, 0.5][case % 4];
        let want = whole_extended(&cost, rows, cols, limit);
        let got = assign_with_limit(&cost, rows, cols, limit).unwrap();
        if ties {
            let (w, g) = (
                weight(&want, &cost, cols, limit),
                weight(&got, &cost, cols, limit),
            );
            assert!((w - g).abs() < 1e-9, "case {case}: {g} vs {w}");
            assert!(got.0.iter().all(|&(r, c)| cost[r * cols + c] < limit));
        } else {
            assert_eq!(got, want, "case {case}: {rows} x {cols} {cost:?}");
        }
    }
}
