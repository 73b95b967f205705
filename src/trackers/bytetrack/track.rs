//! ByteTrack's track storage (Zhang et al. 2022, `yolox/tracker/byte_tracker.py`): one record per
//! track beside its slot in the Kalman [`TrackBatch`], and the official `tracked_stracks` and
//! `lost_stracks` lists kept as ordered slot lists, because the order of the rows of every cost
//! matrix decides how the assignment breaks ties.

use crate::Result;
use crate::compute::SharedBackend;
use crate::geometry::tlwh_to_xyxy;
use crate::motion::{MotionModel, TrackBatch};
use crate::trackers::kernels;
use crate::trackers::lifecycle::Lifecycle;

/// Hits that confirm a tentative track: ByteTrack activates a track on its first match after
/// the frame it was born in.
const N_INIT: u32 = 2;

/// What ByteTrack knows about one track besides its Kalman state.
#[derive(Debug, Clone, Copy)]
pub(super) struct Track {
    /// Track id.
    pub id: u64,
    /// Life-cycle state and frame bookkeeping.
    pub life: Lifecycle,
    /// Score of the last matched detection.
    pub score: f32,
}

/// All tracks: records and Kalman states share slot indices.
#[derive(Debug, Clone)]
pub(super) struct Store {
    /// Kalman states, slot `i` belonging to `tracks[i]`.
    pub batch: TrackBatch,
    /// Track records.
    pub tracks: Vec<Track>,
    /// `tracked_stracks`: tentative and confirmed tracks, in the official order.
    pub tracked: Vec<usize>,
    /// `lost_stracks`, in the official order.
    pub lost: Vec<usize>,
}

impl Store {
    pub fn new(model: MotionModel) -> Self {
        Self {
            batch: TrackBatch::new(model),
            tracks: Vec::new(),
            tracked: Vec::new(),
            lost: Vec::new(),
        }
    }

    /// Forgets every track.
    pub fn clear(&mut self) {
        *self = Self::new(*self.batch.model());
    }

    /// Starts a track from a detection box; returns its slot (not yet in either list).
    pub fn push(&mut self, tlwh: [f32; 4], track: Track) -> usize {
        let slot = self.batch.push(tlwh);
        self.tracks.push(track);
        slot
    }

    /// Records a match of `slot` at `frame` (the caller runs the Kalman update, batched on
    /// the compute backend).
    pub fn hit(&mut self, slot: usize, frame: u32, score: f32) {
        let t = &mut self.tracks[slot];
        t.life.hit(frame, N_INIT);
        t.score = score;
    }

    /// The current Kalman boxes of `slots` as `xyxy`.
    pub fn xyxy(&self, slots: &[usize]) -> Vec<[f32; 4]> {
        slots
            .iter()
            .map(|&s| tlwh_to_xyxy(self.batch.tlwh(s)))
            .collect()
    }

    /// ByteTrack's `remove_duplicate_stracks`: of each tracked/lost pair with `1 - IoU` below
    /// `thresh`, the lost track leaves its list when the tracked one was tracked for strictly
    /// more frames, otherwise the tracked one leaves.
    /// `backend` is the compute backend and whether to take the sparse path (only the
    /// overlapping pairs: any other pair costs 1, never below a threshold of at most 1).
    pub fn remove_duplicates(
        &mut self,
        backend: (&SharedBackend, bool),
        thresh: f64,
        plus_one: bool,
    ) -> Result<()> {
        if self.tracked.is_empty() || self.lost.is_empty() {
            return Ok(());
        }
        let (a, b) = (self.xyxy(&self.tracked), self.xyxy(&self.lost));
        let pairs: Vec<(usize, usize, f32)> = if backend.1 && thresh <= 1.0 {
            kernels::iou_cost_pairs(backend.0, &a, &b, plus_one)?
                .into_iter()
                .map(|(p, q, c)| (p as usize, q as usize, c))
                .collect()
        } else {
            let cols = self.lost.len();
            let cost = kernels::iou_cost(backend.0, &a, &b, plus_one)?;
            cost.into_iter()
                .enumerate()
                .map(|(k, c)| (k / cols, k % cols, c))
                .collect()
        };
        let mut drop_tracked = vec![false; self.tracked.len()];
        let mut drop_lost = vec![false; self.lost.len()];
        for (p, q, c) in pairs {
            if f64::from(c) < thresh {
                let span_p = self.tracks[self.tracked[p]].life.tracked_span();
                let span_q = self.tracks[self.lost[q]].life.tracked_span();
                if span_p > span_q {
                    drop_lost[q] = true;
                } else {
                    drop_tracked[p] = true;
                }
            }
        }
        retain_unmarked(&mut self.tracked, &drop_tracked);
        retain_unmarked(&mut self.lost, &drop_lost);
        Ok(())
    }

    /// Frees the slots that are in neither list, keeping both lists pointing at their tracks.
    pub fn compact(&mut self) {
        let n = self.tracks.len();
        let mut alive = vec![false; n];
        for &s in self.tracked.iter().chain(&self.lost) {
            alive[s] = true;
        }
        // `origin[p]`: original slot now at position `p`; `moved[o]`: new position of slot `o`.
        let mut origin: Vec<usize> = (0..n).collect();
        let mut moved: Vec<usize> = (0..n).collect();
        for s in (0..n).rev().filter(|&s| !alive[s]) {
            // Slots above `s` were handled already, so the track at `s` is still the original.
            let last = self.tracks.len() - 1;
            self.tracks.swap_remove(s);
            self.batch.swap_remove(s);
            origin.swap_remove(s);
            if s != last {
                moved[origin[s]] = s;
            }
        }
        for s in self.tracked.iter_mut().chain(self.lost.iter_mut()) {
            *s = moved[*s];
        }
    }
}

/// Keeps the entries of `list` whose `marked` flag is false.
fn retain_unmarked(list: &mut Vec<usize>, marked: &[bool]) {
    let mut k = 0;
    list.retain(|_| {
        k += 1;
        !marked[k - 1]
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::XyahParams;

    fn store_with(n: usize) -> Store {
        let mut st = Store::new(MotionModel::Xyah(XyahParams::default()));
        for i in 0..n {
            let track = Track {
                id: i as u64 + 1,
                life: Lifecycle::new(1, true),
                score: 1.0,
            };
            st.push([10.0 * i as f32, 0.0, 5.0, 10.0], track);
        }
        st
    }

    #[test]
    fn compact_keeps_lists_on_their_tracks() {
        let mut st = store_with(6);
        st.tracked = vec![5, 0, 3];
        st.lost = vec![4];
        st.compact();
        assert_eq!(st.tracks.len(), 4);
        assert_eq!(st.batch.len(), 4);
        let ids = |l: &[usize]| l.iter().map(|&s| st.tracks[s].id).collect::<Vec<_>>();
        assert_eq!(ids(&st.tracked), [6, 1, 4]);
        assert_eq!(ids(&st.lost), [5]);
        for &s in st.tracked.iter().chain(&st.lost) {
            let x = st.batch.tlwh(s)[0];
            assert_eq!(x, 10.0 * (st.tracks[s].id - 1) as f32);
        }
    }

    #[test]
    fn duplicates_keep_the_longer_track() {
        let mut st = store_with(2);
        // Same box: track 1 started at frame 1, track 2 (lost) tracked longer.
        st.batch.update(1, [0.0, 0.0, 5.0, 10.0], 1.0);
        *st.batch.mean_mut(1) = *st.batch.mean(0);
        st.tracks[0].life = Lifecycle::new(3, true);
        st.tracks[1].life.hit(2, 2);
        st.tracked = vec![0];
        st.lost = vec![1];
        st.remove_duplicates((&SharedBackend::cpu(), false), 0.15, true)
            .unwrap();
        assert!(st.tracked.is_empty());
        assert_eq!(st.lost, [1]);
    }

    #[test]
    fn a_duplicate_is_strictly_below_the_threshold() {
        // IoU exactly 1/2 (overlap 20 x 10 of two 30 x 10 boxes): a cost of exactly 0.5.
        for sparse in [false, true] {
            for (thresh, removed) in [(0.5, false), (0.500_001, true)] {
                let mut st = store_with(0);
                for (i, x) in [0.0, 10.0].into_iter().enumerate() {
                    let track = Track {
                        id: i as u64 + 1,
                        life: Lifecycle::new(1, true),
                        score: 1.0,
                    };
                    st.push([x, 0.0, 30.0, 10.0], track);
                }
                st.tracked = vec![0];
                st.lost = vec![1];
                st.remove_duplicates((&SharedBackend::cpu(), sparse), thresh, false)
                    .unwrap();
                let left = st.tracked.len() + st.lost.len();
                assert_eq!(left, if removed { 1 } else { 2 }, "{sparse} {thresh}");
            }
        }
    }
}
