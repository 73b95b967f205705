//! DeepSORT's matching cascade (Wojke et al. 2017, official `matching_cascade` in
//! `deep_sort/linear_assignment.py`): tracks are matched in order of their age since the last
//! update, `time_since_update = 1, 2, ..., cascade_depth`, each level seeing only the
//! detections the earlier levels left. StrongSORT's `--woC` replaces it with a single
//! [`global_matching`] over all tracks (Du et al. 2023).

use super::stage::StageResult;
use crate::Result;

/// The matching cascade. `time_since_update(k)` gives the age of track `k`; tracks older than
/// `cascade_depth` take no part. `stage(level_tracks, detections)` runs one gated stage
/// (DeepSORT's `min_cost_matching`, dense or sparse) on the tracks of a level and the
/// detections the earlier levels left. Unmatched tracks come back in the order of `tracks`.
pub fn matching_cascade(
    cascade_depth: u32,
    tracks: &[usize],
    time_since_update: impl Fn(usize) -> u32,
    detections: &[usize],
    mut stage: impl FnMut(&[usize], &[usize]) -> Result<StageResult>,
) -> Result<StageResult> {
    let mut unmatched_detections = detections.to_vec();
    let mut matches = Vec::new();
    for level in 1..=cascade_depth {
        if unmatched_detections.is_empty() {
            break;
        }
        let level_tracks: Vec<usize> = tracks
            .iter()
            .copied()
            .filter(|&k| time_since_update(k) == level)
            .collect();
        if level_tracks.is_empty() {
            continue;
        }
        let r = stage(&level_tracks, &unmatched_detections)?;
        matches.extend(r.matches);
        unmatched_detections = r.unmatched_detections;
    }
    Ok(finish(tracks, matches, unmatched_detections))
}

/// One stage over all `tracks` at once (StrongSORT `--woC`). Unmatched tracks come back in the
/// order of `tracks`.
pub fn global_matching(
    tracks: &[usize],
    detections: &[usize],
    stage: impl FnOnce(&[usize], &[usize]) -> Result<StageResult>,
) -> Result<StageResult> {
    let r = stage(tracks, detections)?;
    Ok(finish(tracks, r.matches, r.unmatched_detections))
}

fn finish(
    tracks: &[usize],
    matches: Vec<(usize, usize)>,
    unmatched_detections: Vec<usize>,
) -> StageResult {
    let mut matched: Vec<usize> = matches.iter().map(|m| m.0).collect();
    matched.sort_unstable();
    let unmatched_tracks = tracks
        .iter()
        .copied()
        .filter(|k| matched.binary_search(k).is_err())
        .collect();
    StageResult {
        matches,
        unmatched_tracks,
        unmatched_detections,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::association::assignment::Solver;
    use crate::association::stage::min_cost_matching;

    /// Cost of track `t` to detection `d` in a hand example: tracks 0 (age 1) and 1 (age 2)
    /// both fit detection 0 best; track 1 also fits detection 1 a little worse.
    fn cost(t: &[usize], d: &[usize]) -> Result<Vec<f32>> {
        let table = [[0.30, 0.90], [0.10, 0.25]];
        Ok(t.iter()
            .flat_map(|&i| d.iter().map(move |&j| table[i][j]))
            .collect())
    }

    #[test]
    fn cascade_gives_younger_tracks_priority() {
        let ages = [1, 2];
        let mut solver = Solver::new();
        let mut stage = |t: &[usize], d: &[usize]| min_cost_matching(&mut solver, t, d, 0.5, cost);
        let r = matching_cascade(30, &[0, 1], |k| ages[k], &[0, 1], &mut stage).unwrap();
        // Level 1: track 0 takes detection 0; level 2: track 1 gets detection 1.
        assert_eq!(r.matches, vec![(0, 0), (1, 1)]);
        assert!(r.unmatched_tracks.is_empty() && r.unmatched_detections.is_empty());
        // Global matching minimises the clipped total (0.55 < 0.50001 + 0.10): the same pairs
        // here. With depth 1 the older track takes no part.
        let r = global_matching(&[0, 1], &[0, 1], &mut stage).unwrap();
        assert_eq!(r.matches, vec![(0, 0), (1, 1)]);
        let r = matching_cascade(1, &[0, 1], |k| ages[k], &[0, 1], &mut stage).unwrap();
        assert_eq!(r.matches, vec![(0, 0)]);
        assert_eq!(
            (r.unmatched_tracks, r.unmatched_detections),
            (vec![1], vec![1])
        );
    }

    #[test]
    fn cascade_runs_a_stage_only_for_levels_with_tracks_and_detections_left() {
        // Ages 1, 3 and 4: level 2 has no track; once level 3 takes the last detection, level
        // 4's track never sees a stage (as in the official loop).
        let ages = [1, 3, 4];
        let table = [[0.1, 0.9], [0.9, 0.2], [0.3, 0.3]];
        let mut calls = Vec::new();
        let mut stage = |t: &[usize], d: &[usize]| {
            calls.push((t.to_vec(), d.to_vec()));
            let cost = t
                .iter()
                .flat_map(|&i| d.iter().map(move |&j| table[i][j]))
                .collect();
            min_cost_matching(&mut Solver::new(), t, d, 0.5, |_, _| Ok(cost))
        };
        let r = matching_cascade(30, &[0, 1, 2], |k| ages[k], &[0, 1], &mut stage).unwrap();
        assert_eq!(r.matches, vec![(0, 0), (1, 1)]);
        assert_eq!(r.unmatched_tracks, vec![2]);
        assert_eq!(calls, vec![(vec![0], vec![0, 1]), (vec![1], vec![1])]);
    }

    #[test]
    fn cascade_and_global_differ_when_priority_matters() {
        // Track 1 (age 2) is a near-perfect fit for detection 0, track 0 (age 1) a weak one.
        let table = [[0.40, 0.60], [0.05, 0.45]];
        let cost = |t: &[usize], d: &[usize]| -> Result<Vec<f32>> {
            Ok(t.iter()
                .flat_map(|&i| d.iter().map(move |&j| table[i][j]))
                .collect())
        };
        let ages = [1, 2];
        let mut solver = Solver::new();
        let mut stage = |t: &[usize], d: &[usize]| min_cost_matching(&mut solver, t, d, 0.5, cost);
        let c = matching_cascade(30, &[0, 1], |k| ages[k], &[0, 1], &mut stage).unwrap();
        assert_eq!(c.matches, vec![(0, 0), (1, 1)]);
        let g = global_matching(&[0, 1], &[0, 1], &mut stage).unwrap();
        assert_eq!(g.matches, vec![(1, 0)]);
        assert_eq!(
            (g.unmatched_tracks, g.unmatched_detections),
            (vec![0], vec![1])
        );
    }
}
