//! One gated association stage, `min_cost_matching` of DeepSORT (Wojke et al. 2017, official
//! `deep_sort/linear_assignment.py`, reused unchanged by StrongSORT): costs above
//! `max_distance` are raised to `max_distance + 1e-5`, the matrix is solved exactly (SciPy's
//! `linear_sum_assignment`), and assigned pairs whose cost exceeds `max_distance` are dropped.
//! The output orders follow the official code, because later stages and track creation
//! depend on them.

use super::assignment::Solver;
use crate::Result;

/// Amount added to `max_distance` for pairs that may not match (official `1e-5`).
const GATE_MARGIN: f64 = 1e-5;

/// Matches and leftovers of a stage, as indices into the caller's track and detection lists.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct StageResult {
    /// Matched `(track, detection)` pairs, in row order of the stage's cost matrix.
    pub matches: Vec<(usize, usize)>,
    /// Tracks left unmatched: unassigned rows in row order, then the tracks of rejected pairs.
    pub unmatched_tracks: Vec<usize>,
    /// Detections left unmatched: unassigned columns in column order, then the detections of
    /// rejected pairs (row order).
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
    let mut row_used = vec![false; tracks.len()];
    let mut col_used = vec![false; detections.len()];
    for &(r, c) in &pairs {
        row_used[r] = true;
        col_used[c] = true;
    }
    let mut out = StageResult {
        matches: Vec::with_capacity(pairs.len()),
        unmatched_tracks: (0..tracks.len())
            .filter(|&r| !row_used[r])
            .map(|r| tracks[r])
            .collect(),
        unmatched_detections: (0..detections.len())
            .filter(|&c| !col_used[c])
            .map(|c| detections[c])
            .collect(),
    };
    let cols = detections.len();
    for (r, c) in pairs {
        if clipped[r * cols + c] > limit {
            out.unmatched_tracks.push(tracks[r]);
            out.unmatched_detections.push(detections[c]);
        } else {
            out.matches.push((tracks[r], detections[c]));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gates_and_orders_like_the_official_code() {
        let mut solver = Solver::new();
        // Track 10 takes detection 6; track 11 is left the gated detection 7 and is rejected.
        let cost = vec![0.1, 0.9, 0.2, 0.9];
        let r = min_cost_matching(&mut solver, &[10, 11], &[6, 7], 0.5, |t, d| {
            assert_eq!((t, d), (&[10, 11][..], &[6, 7][..]));
            Ok(cost)
        })
        .unwrap();
        assert_eq!(r.matches, vec![(10, 6)]);
        assert_eq!(
            (r.unmatched_tracks, r.unmatched_detections),
            (vec![11], vec![7])
        );
        // Unassigned columns come back in column order.
        let r = min_cost_matching(&mut solver, &[3], &[1, 2, 4], 0.5, |_, _| {
            Ok(vec![0.9, 0.1, 0.7])
        })
        .unwrap();
        assert_eq!(r.matches, vec![(3, 2)]);
        assert_eq!(r.unmatched_detections, vec![1, 4]);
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
