//! Linear interpolation of the gaps inside each track, as Zhang et al. 2022 (ByteTrack) do in
//! `tools/interpolation.py` (`dti`): for every track with enough rows, the frames missing
//! between two consecutive rows are filled with boxes interpolated linearly in `tlwh`, when
//! the gap is short enough.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::io::MotRecord;

/// Parameters of the interpolation; `Default` matches ByteTrack's script (`n_min = 5`,
/// `n_dti = 20`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinearInterpolation {
    /// Only tracks with more than this many rows are interpolated (ByteTrack's `n_min`).
    /// Default 5.
    pub min_track_len: usize,
    /// Largest frame difference bridged: between consecutive rows of a track at frames
    /// `a < b`, frames `a+1..b` are filled when `1 < b - a <= max_gap`. Default 19, which is
    /// ByteTrack's `n_dti = 20` with its strict `b - a < n_dti`.
    pub max_gap: u32,
}

impl Default for LinearInterpolation {
    fn default() -> Self {
        Self {
            min_track_len: 5,
            max_gap: 19,
        }
    }
}

/// Returns `rows` plus the interpolated rows, sorted by frame then id. Interpolated rows have
/// confidence 1 (ByteTrack's value) and class and visibility -1.
pub fn interpolate(rows: &[MotRecord], cfg: &LinearInterpolation) -> Vec<MotRecord> {
    let mut tracks: BTreeMap<i64, Vec<MotRecord>> = BTreeMap::new();
    for r in rows {
        tracks.entry(r.id).or_default().push(*r);
    }
    let mut out = Vec::with_capacity(rows.len());
    for (id, mut track) in tracks {
        track.sort_by_key(|r| r.frame);
        if track.len() > cfg.min_track_len {
            for pair in track.windows(2) {
                fill_gap(&pair[0], &pair[1], id, cfg.max_gap, &mut out);
            }
        }
        out.extend(track);
    }
    out.sort_by_key(|r| (r.frame, r.id));
    out
}

/// Appends the rows strictly between `left` and `right` when their gap qualifies.
fn fill_gap(left: &MotRecord, right: &MotRecord, id: i64, max_gap: u32, out: &mut Vec<MotRecord>) {
    let gap = right.frame.saturating_sub(left.frame);
    if gap <= 1 || gap > max_gap {
        return;
    }
    let (l, r) = (left.tlwh(), right.tlwh());
    for j in 1..gap {
        let b: [f64; 4] =
            std::array::from_fn(|k| f64::from(j) * (r[k] - l[k]) / f64::from(gap) + l[k]);
        out.push(MotRecord {
            frame: left.frame + j,
            id,
            x: b[0],
            y: b[1],
            w: b[2],
            h: b[3],
            conf: 1.0,
            class: -1,
            visibility: -1.0,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(frame: u32, id: i64, x: f64) -> MotRecord {
        MotRecord {
            frame,
            id,
            x,
            y: 2.0 * x,
            w: 10.0,
            h: 20.0 + x,
            conf: 0.9,
            class: 1,
            visibility: 0.5,
        }
    }

    fn long_track(id: i64, frames: &[u32]) -> Vec<MotRecord> {
        frames.iter().map(|&f| row(f, id, f as f64)).collect()
    }

    #[test]
    fn fills_short_gaps_linearly() {
        let rows = long_track(3, &[1, 2, 3, 4, 5, 10]);
        let out = interpolate(&rows, &LinearInterpolation::default());
        assert_eq!(out.len(), 10);
        for (k, r) in out.iter().enumerate() {
            assert_eq!(r.frame, k as u32 + 1);
            assert_eq!(r.id, 3);
            assert!((r.x - r.frame as f64).abs() < 1e-9);
            assert!((r.h - (20.0 + r.frame as f64)).abs() < 1e-9);
        }
        // An interpolated row, field by field: confidence 1, class and visibility -1.
        let want = MotRecord {
            frame: 7,
            id: 3,
            x: 7.0,
            y: 14.0,
            w: 10.0,
            h: 27.0,
            conf: 1.0,
            class: -1,
            visibility: -1.0,
        };
        assert_eq!(out[6], want);
        // The rows given are kept as they were (their class and visibility too).
        assert_eq!(out[9], rows[5]);
    }

    #[test]
    fn long_gaps_and_short_tracks_are_left_alone() {
        let cfg = LinearInterpolation::default();
        let rows = long_track(1, &[1, 2, 3, 4, 5, 25]);
        assert_eq!(interpolate(&rows, &cfg).len(), 6);
        let rows = long_track(1, &[1, 2, 3, 4, 5, 24]);
        assert_eq!(interpolate(&rows, &cfg).len(), 24);
        let rows = long_track(1, &[1, 2, 3, 4, 9]);
        assert_eq!(interpolate(&rows, &cfg).len(), 5);
    }

    #[test]
    fn tracks_are_independent_and_output_sorted() {
        let mut rows = long_track(2, &[7, 1, 2, 3, 4, 5]);
        rows.extend(long_track(1, &[1, 2, 3, 4, 5, 6]));
        let out = interpolate(&rows, &LinearInterpolation::default());
        assert_eq!(out.len(), 13);
        assert!(
            out.windows(2)
                .all(|w| (w[0].frame, w[0].id) < (w[1].frame, w[1].id))
        );
        assert!(out.iter().any(|r| r.frame == 6 && r.id == 2));
        assert!(interpolate(&[], &LinearInterpolation::default()).is_empty());
    }
}
