//! One gated association stage, `min_cost_matching` of DeepSORT (Wojke et al. 2017, official
//! `deep_sort/linear_assignment.py`, reused unchanged by StrongSORT): costs above
//! `max_distance` are raised to `max_distance + 1e-5`, the matrix is solved exactly (SciPy's
//! `linear_sum_assignment`), and assigned pairs whose cost exceeds `max_distance` are dropped.
//! Outputs are in a canonical order: matches by track, unmatched tracks and detections in the
//! order of their lists (the official code lists rejected pairs last, an order that depends on
//! how the solver breaks ties among gated pairs; here only the numbering of new tracks can
//! differ). [`min_cost_matching_sparse`] solves the same stage from candidate pairs.

use super::assignment::Solver;
use super::sparse::{SparseCosts, unmatched};
use crate::{Error, Result};

/// Amount added to `max_distance` for pairs that may not match (official `1e-5`).
const GATE_MARGIN: f64 = 1e-5;

/// Matches and leftovers of a stage, as indices into the caller's track and detection lists.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct StageResult {
    /// Matched `(track, detection)` pairs, in row order of the stage's cost matrix.
    pub matches: Vec<(usize, usize)>,
    /// Tracks left unmatched, in the order of the stage's track list.
    pub unmatched_tracks: Vec<usize>,
    /// Detections left unmatched, in the order of the stage's detection list.
    pub unmatched_detections: Vec<usize>,
}

/// Runs one stage over `tracks` x `detections` (the rows and columns of the cost matrix).
/// `cost` is called with both lists only when neither is empty, and must return the
/// row-major `tracks.len() x detections.len()` matrix; NaN costs count as not matchable.
pub fn min_cost_matching(
    solver: &mut Solver,
    tracks: &[usize],
    detections: &[usize],
    max_distance: f32,
    cost: impl FnOnce(&[usize], &[usize]) -> Result<Vec<f32>>,
) -> Result<StageResult> {
    if tracks.is_empty() || detections.is_empty() {
        return Ok(StageResult {
            matches: Vec::new(),
            unmatched_tracks: tracks.to_vec(),
            unmatched_detections: detections.to_vec(),
        });
    }
    let limit = max_distance as f64;
    let clipped: Vec<f64> = cost(tracks, detections)?
        .into_iter()
        .map(|c| {
            let c = c as f64;
            if c <= limit { c } else { limit + GATE_MARGIN }
        })
        .collect();
    let mut pairs = Vec::new();
    solver.solve(&clipped, tracks.len(), detections.len(), &mut pairs)?;
    let cols = detections.len();
    pairs.retain(|&(r, c)| clipped[r * cols + c] <= limit);
    Ok(finish(tracks, detections, &pairs))
}

/// [`min_cost_matching`] on candidate pairs only: `costs` holds the pairs (as positions in
/// `tracks` and `detections`) whose cost may be at most `max_distance`; every other pair
/// counts as gated. Each connected component is solved on its own (see
/// [`super::sparse`]); the result equals the dense one whenever its optimum is unique.
pub fn min_cost_matching_sparse(
    solver: &mut Solver,
    tracks: &[usize],
    detections: &[usize],
    max_distance: f32,
    mut costs: SparseCosts,
) -> Result<StageResult> {
    if costs.rows != tracks.len() || costs.cols != detections.len() {
        return Err(Error::Invalid(format!(
            "sparse stage: {} x {} costs for {} tracks and {} detections",
            costs.rows,
            costs.cols,
            tracks.len(),
            detections.len()
        )));
    }
    let limit = max_distance as f64;
    costs.entries.retain(|e| e.cost <= limit);
    let pairs: Vec<(usize, usize)> = costs
        .solve_components(limit + GATE_MARGIN, solver)?
        .iter()
        .map(|e| (e.row as usize, e.col as usize))
        .collect();
    Ok(finish(tracks, detections, &pairs))
}

/// The stage result of the assigned `(row, col)` positions `pairs` (sorted by row): matches
/// in row order, unmatched tracks and detections in the order of their lists.
fn finish(tracks: &[usize], detections: &[usize], pairs: &[(usize, usize)]) -> StageResult {
    let (rows, cols) = unmatched(pairs, tracks.len(), detections.len());
    StageResult {
        matches: pairs
            .iter()
            .map(|&(r, c)| (tracks[r], detections[c]))
            .collect(),
        unmatched_tracks: rows.into_iter().map(|r| tracks[r]).collect(),
        unmatched_detections: cols.into_iter().map(|c| detections[c]).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::association::sparse::Entry;

    /// A `rows x cols` sparse problem of the `(row, col, cost)` candidates, in order.
    fn candidates(rows: usize, cols: usize, pairs: &[(u32, u32, f64)]) -> SparseCosts {
        let mut costs = SparseCosts::new(rows, cols);
        let entries = pairs
            .iter()
            .map(|&(row, col, cost)| Entry { row, col, cost });
        costs.entries.extend(entries);
        costs
    }

    #[test]
    fn gates_and_orders_like_the_official_code() {
        let mut solver = Solver::new();
        // Track 10 takes detection 6; track 11 is left the gated detection 7 and is rejected.
        // The sparse stage, given only the pairs within the gate, agrees.
        let cost = vec![0.1, 0.9, 0.2, 0.9];
        let r = min_cost_matching(&mut solver, &[10, 11], &[6, 7], 0.5, |t, d| {
            assert_eq!((t, d), (&[10, 11][..], &[6, 7][..]));
            Ok(cost)
        })
        .unwrap();
        assert_eq!(r.matches, vec![(10, 6)]);
        assert_eq!(
            (r.unmatched_tracks.clone(), r.unmatched_detections.clone()),
            (vec![11], vec![7])
        );
        let costs = candidates(2, 2, &[(0, 0, 0.1), (1, 0, 0.2)]);
        let s = min_cost_matching_sparse(&mut solver, &[10, 11], &[6, 7], 0.5, costs).unwrap();
        assert_eq!(s, r);
        let bad = SparseCosts::new(1, 2);
        assert!(min_cost_matching_sparse(&mut solver, &[10, 11], &[6, 7], 0.5, bad).is_err());
        // Unassigned columns come back in column order.
        let r = min_cost_matching(&mut solver, &[3], &[1, 2, 4], 0.5, |_, _| {
            Ok(vec![0.9, 0.1, 0.7])
        })
        .unwrap();
        assert_eq!(r.matches, vec![(3, 2)]);
        assert_eq!(r.unmatched_detections, vec![1, 4]);
    }

    #[test]
    fn a_cost_equal_to_the_limit_still_matches() {
        let mut solver = Solver::new();
        let r = min_cost_matching(&mut solver, &[2], &[5], 0.5, |_, _| Ok(vec![0.5])).unwrap();
        assert_eq!(r.matches, vec![(2, 5)]);
        let costs = candidates(1, 1, &[(0, 0, 0.5)]);
        let s = min_cost_matching_sparse(&mut solver, &[2], &[5], 0.5, costs).unwrap();
        assert_eq!(s, r);
    }

    #[test]
    fn gated_pairs_cost_more_than_the_gate_in_the_sparse_stage_too() {
        // (dense costs, the same costs as candidates without the gated pair, expected matches):
        // 1. pairing the two cross pairs (0.4) beats the best pair with a gated one (0.1 plus
        //    the gated cost above 0.5);
        // 2. three pairs at the gate: the diagonal (1.0) beats a cross pair plus the gated one
        //    only because the gated one costs more than the gate (`max_distance + 1e-5`).
        // Both stages must charge the gated pair that much.
        type Case = ([f32; 4], [(u32, u32, f64); 3], [(usize, usize); 2]);
        let cases: [Case; 2] = [
            (
                [0.1, 0.2, 0.2, 0.9],
                [(0, 0, 0.1), (0, 1, 0.2), (1, 0, 0.2)],
                [(0, 1), (1, 0)],
            ),
            (
                [0.5, 0.9, 0.5, 0.5],
                [(0, 0, 0.5), (1, 0, 0.5), (1, 1, 0.5)],
                [(0, 0), (1, 1)],
            ),
        ];
        let mut solver = Solver::new();
        for (dense, sparse, want) in cases {
            let r = min_cost_matching(
                &mut solver,
                &[0, 1],
                &[0, 1],
                0.5,
                |_, _| Ok(dense.to_vec()),
            )
            .unwrap();
            assert_eq!(r.matches, want);
            let costs = candidates(2, 2, &sparse);
            let s = min_cost_matching_sparse(&mut solver, &[0, 1], &[0, 1], 0.5, costs).unwrap();
            assert_eq!(s, r);
        }
    }

    #[test]
    fn empty_sides_skip_the_cost() {
        let mut solver = Solver::new();
        let r = min_cost_matching(&mut solver, &[], &[4, 5], 0.5, |_, _| unreachable!()).unwrap();
        assert_eq!(r.unmatched_detections, vec![4, 5]);
        let r = min_cost_matching(&mut solver, &[7], &[], 0.5, |_, _| unreachable!()).unwrap();
        assert_eq!(r.unmatched_tracks, vec![7]);
    }

    #[test]
    fn non_finite_costs_never_match() {
        let mut solver = Solver::new();
        let cost = vec![f32::NAN, f32::INFINITY];
        let r = min_cost_matching(&mut solver, &[0], &[0, 1], 0.5, |_, _| Ok(cost)).unwrap();
        assert!(r.matches.is_empty());
        assert_eq!(r.unmatched_detections.len(), 2);
    }
}
