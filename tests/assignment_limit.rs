//! The cost-limited assignment (`lap.lapjv(extend_cost=True, cost_limit=L)` semantics, as
//! ByteTrack uses it) against brute force: every partial matching of small random matrices is
//! enumerated; the solver's total (matched costs + L/2 per unmatched row and per unmatched
//! column) must equal the best one, and no matched pair may cost more than L.

use crowdsort::association::limited::assign_with_limit;

fn rng(state: &mut u64) -> f64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

/// Best objective over all partial matchings (rows in order, each takes a free column or none).
fn brute(cost: &[f64], rows: usize, cols: usize, limit: f64) -> f64 {
    fn go(
        r: usize,
        used: &mut Vec<bool>,
        cost: &[f64],
        rows: usize,
        cols: usize,
        limit: f64,
    ) -> f64 {
        if r == rows {
            return used.iter().filter(|u| !**u).count() as f64 * limit / 2.0;
        }
        let mut best = limit / 2.0 + go(r + 1, used, cost, rows, cols, limit);
        for c in 0..cols {
            if !used[c] && cost[r * cols + c] <= limit {
                used[c] = true;
                best = best.min(cost[r * cols + c] + go(r + 1, used, cost, rows, cols, limit));
                used[c] = false;
            }
        }
        best
    }
    go(0, &mut vec![false; cols], cost, rows, cols, limit)
}

#[test]
fn cost_limited_assignment_is_optimal() {
    let mut state = 0x1234_5678u64;
    for case in 0..2000 {
        let rows = (rng(&mut state) * 6.0) as usize;
        let cols = (rng(&mut state) * 6.0) as usize;
        let integer = case % 3 == 0; // many ties
        let cost: Vec<f64> = (0..rows * cols)
            .map(|_| {
                if integer {
                    (rng(&mut state) * 4.0).floor() / 4.0
                } else {
                    rng(&mut state)
                }
            })
            .collect();
        let limit = 0.05 + rng(&mut state) * 0.9;
        let (m, ur, uc) = assign_with_limit(&cost, rows, cols, limit).unwrap();
        assert!(
            m.iter().all(|&(r, c)| cost[r * cols + c] <= limit),
            "case {case}"
        );
        assert_eq!(m.len() + ur.len(), rows, "case {case}");
        assert_eq!(m.len() + uc.len(), cols, "case {case}");
        let total: f64 = m.iter().map(|&(r, c)| cost[r * cols + c]).sum::<f64>()
            + (ur.len() + uc.len()) as f64 * limit / 2.0;
        let best = brute(&cost, rows, cols, limit);
        assert!(
            (total - best).abs() < 1e-9,
            "case {case}: {total} vs brute force {best}"
        );
    }
}
