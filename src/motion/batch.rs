//! [`TrackBatch`]: every track's Kalman state, struct-of-arrays, and the bookkeeping that lets
//! a compute backend keep the state on its device between calls ([`Residency`]): which device
//! slot holds each slot's content (so that pushes, removals and moves need no re-upload of
//! the rest) and whose covariance is newer on the device than on the host (so that reading
//! it on the host without fetching it first is caught in debug builds).

use std::sync::Arc;

use super::MotionModel;

/// In [`Residency::origin`]: the host wrote this slot since the device last held it.
pub(crate) const HOST: u32 = u32::MAX;

/// Where a [`TrackBatch`]'s state lives besides the host (see the module docs). The CPU
/// backend never sets anything here; a device-resident GPU backend keeps it.
#[derive(Debug)]
pub(crate) struct Residency {
    /// The batch's identity for the device (a fresh one for every new or cloned batch; the
    /// device keeps a weak reference and drops its copy when the batch is gone).
    pub token: Arc<()>,
    /// Per slot, the device slot holding its content, or [`HOST`].
    pub origin: Vec<u32>,
    /// Per slot, whether the device holds a newer covariance than the host.
    pub stale: Vec<bool>,
    /// Per slot, whether the host edited the mean while the covariance is on the device (the
    /// mean alone goes up).
    pub patched: Vec<bool>,
}

impl Residency {
    fn new(len: usize) -> Self {
        Self {
            token: Arc::new(()),
            origin: vec![HOST; len],
            stale: vec![false; len],
            patched: vec![false; len],
        }
    }

    /// Marks slot `i` as written by the host (its covariance must be current).
    fn touch(&mut self, i: usize) {
        debug_assert!(
            !self.stale[i],
            "slot {i}: covariance is on the device (fetch it first)"
        );
        self.origin[i] = HOST;
    }

    /// Marks every slot as computed on the host.
    fn touch_all(&mut self) {
        debug_assert!(
            !self.stale.contains(&true),
            "covariances are on the device (fetch them first)"
        );
        self.origin.fill(HOST);
    }
}

/// All tracks' Kalman states, struct-of-arrays, one [`MotionModel`] for the batch.
///
/// Slots are dense `0..len()`; [`TrackBatch::swap_remove`] moves the last slot into the
/// removed one, so callers keep their own index bookkeeping. Methods that take a slot
/// index do nothing (or return an empty/zero value) when it is out of range, except the
/// reference accessors, which panic like slice indexing.
///
/// On a device-resident GPU backend the covariances of the tracks live on the device: the
/// host's copy of a slot is current only after [`crate::compute::Backend::fetch`] (the
/// means always are). Reading a covariance that is not is a bug caught by a debug assertion.
#[derive(Debug)]
pub struct TrackBatch {
    model: MotionModel,
    means: Vec<[f32; 8]>,
    covs: Vec<[f32; 64]>,
    res: Residency,
}

impl Clone for TrackBatch {
    /// A host-only copy (a new identity for the device).
    fn clone(&self) -> Self {
        debug_assert!(
            !self.res.stale.contains(&true),
            "cloning a batch whose covariances are on the device"
        );
        Self {
            model: self.model,
            means: self.means.clone(),
            covs: self.covs.clone(),
            res: Residency::new(self.means.len()),
        }
    }
}

impl TrackBatch {
    /// Empty batch running `model`.
    pub fn new(model: MotionModel) -> Self {
        Self {
            model,
            means: Vec::new(),
            covs: Vec::new(),
            res: Residency::new(0),
        }
    }

    /// Number of tracks.
    pub fn len(&self) -> usize {
        self.means.len()
    }

    /// `true` when the batch holds no tracks.
    pub fn is_empty(&self) -> bool {
        self.means.is_empty()
    }

    /// The motion model of this batch.
    pub fn model(&self) -> &MotionModel {
        &self.model
    }

    /// Initiate a track from a `tlwh` measurement; returns its slot index.
    pub fn push(&mut self, tlwh: [f32; 4]) -> usize {
        let (m, c) = self.model.initiate(tlwh);
        self.means.push(m);
        self.covs.push(c);
        self.res.origin.push(HOST);
        self.res.stale.push(false);
        self.res.patched.push(false);
        self.means.len() - 1
    }

    /// Remove slot `i`; the last slot moves into `i`. Out-of-range `i` is ignored.
    pub fn swap_remove(&mut self, i: usize) {
        if i < self.len() {
            self.means.swap_remove(i);
            self.covs.swap_remove(i);
            self.res.origin.swap_remove(i);
            self.res.stale.swap_remove(i);
            self.res.patched.swap_remove(i);
        }
    }

    /// Keeps the slots whose `keep` flag is true (missing flags keep), in their order, wherever
    /// their content lives (a device-resident track moves without a transfer): each run of
    /// kept slots moves down at once, with its marks.
    pub fn retain(&mut self, keep: &[bool]) {
        let n = self.len();
        let kept = |r: usize| keep.get(r).copied().unwrap_or(true);
        let (mut w, mut r) = (0, 0);
        while r < n {
            if !kept(r) {
                r += 1;
                continue;
            }
            let start = r;
            while r < n && kept(r) {
                r += 1;
            }
            if w != start {
                self.means.copy_within(start..r, w);
                self.move_host_covs(start..r, w);
                self.res.origin.copy_within(start..r, w);
                self.res.stale.copy_within(start..r, w);
                self.res.patched.copy_within(start..r, w);
            }
            w += r - start;
        }
        self.truncate(w);
    }

    /// Moves the covariances of the slots `from` down to start at slot `to` (`to <
    /// from.start`), only those current on the host: a covariance the device holds newer is
    /// never read on the host before a fetch overwrites it, so moving it would be wasted (on
    /// a device-resident backend nearly every slot's is). Reads the stale marks at `from`,
    /// so it runs before they move.
    fn move_host_covs(&mut self, from: std::ops::Range<usize>, to: usize) {
        let stale = &self.res.stale;
        let mut a = from.start;
        while a < from.end {
            if stale[a] {
                a += 1;
                continue;
            }
            let run = stale[a..from.end].iter().position(|&s| s);
            let b = a + run.unwrap_or(from.end - a);
            self.covs.copy_within(a..b, to + (a - from.start));
            a = b;
        }
    }

    /// Replaces the whole state of slot `i` (in range) on the host, wherever it was.
    pub fn set_state(&mut self, i: usize, mean: [f32; 8], cov: [f32; 64]) {
        self.res.stale[i] = false;
        self.res.patched[i] = false;
        self.res.origin[i] = HOST;
        self.means[i] = mean;
        self.covs[i] = cov;
    }

    /// Keeps the first `len` slots.
    pub fn truncate(&mut self, len: usize) {
        self.means.truncate(len);
        self.covs.truncate(len);
        self.res.origin.truncate(len);
        self.res.stale.truncate(len);
        self.res.patched.truncate(len);
    }

    /// True when the host's covariance of slot `i` is current (always on the CPU backend).
    pub fn cov_on_host(&self, i: usize) -> bool {
        self.res.stale.get(i).is_none_or(|s| !s)
    }

    /// The residency bookkeeping and the state, for a compute backend.
    pub(crate) fn resident_parts(&mut self) -> (&mut Residency, &mut [[f32; 8]], &mut [[f32; 64]]) {
        (&mut self.res, &mut self.means, &mut self.covs)
    }

    /// Mean of slot `i`. Panics if `i >= len()`.
    pub fn mean(&self, i: usize) -> &[f32; 8] {
        &self.means[i]
    }

    /// Mutable mean of slot `i` (means are always current on the host; on a device-resident
    /// backend the edit goes up before the next kernel). Panics if `i >= len()`.
    pub fn mean_mut(&mut self, i: usize) -> &mut [f32; 8] {
        if self.res.stale[i] {
            self.res.patched[i] = true;
        } else {
            self.res.touch(i);
        }
        &mut self.means[i]
    }

    /// Covariance (row-major 8x8) of slot `i` (see [`TrackBatch::cov_on_host`]). Panics if
    /// `i >= len()`.
    pub fn cov(&self, i: usize) -> &[f32; 64] {
        debug_assert!(
            self.cov_on_host(i),
            "slot {i}: covariance is on the device (fetch it first)"
        );
        &self.covs[i]
    }

    /// Mutable covariance of slot `i` (which must be on the host). Panics if `i >= len()`.
    pub fn cov_mut(&mut self, i: usize) -> &mut [f32; 64] {
        self.res.touch(i);
        &mut self.covs[i]
    }

    /// All means, slot order (the SoA buffer a GPU kernel reads).
    pub fn means(&self) -> &[[f32; 8]] {
        &self.means
    }

    /// All covariances, slot order (all must be on the host).
    pub fn covs(&self) -> &[[f32; 64]] {
        debug_assert!(
            !self.res.stale.contains(&true),
            "covariances are on the device"
        );
        &self.covs
    }

    /// All means and covariances, mutable (a compute backend writes results back here).
    pub fn state_mut(&mut self) -> (&mut [[f32; 8]], &mut [[f32; 64]]) {
        self.res.touch_all();
        (&mut self.means, &mut self.covs)
    }

    /// Kalman predict for every track (in parallel over chunks of tracks for large batches;
    /// each track's arithmetic is the same whichever thread runs it).
    pub fn predict_all(&mut self) {
        self.res.touch_all();
        let model = self.model;
        crate::parallel::for_each_chunk_mut2(&mut self.means, &mut self.covs, 2048, |_, ms, cs| {
            for (m, c) in ms.iter_mut().zip(cs.iter_mut()) {
                model.predict(m, c);
            }
        });
    }

    /// Kalman predict of the slots in `slots` only (out-of-range ones skipped), in place;
    /// large batches in parallel over chunks of slots.
    pub fn predict_slots(&mut self, slots: &[usize]) {
        self.res.touch_all();
        let model = self.model;
        let mut chosen = vec![false; self.len()];
        for &s in slots {
            if let Some(c) = chosen.get_mut(s) {
                *c = true;
            }
        }
        let chosen = &chosen;
        crate::parallel::for_each_chunk_mut2(
            &mut self.means,
            &mut self.covs,
            2048,
            |start, ms, cs| {
                for (k, (m, c)) in ms.iter_mut().zip(cs.iter_mut()).enumerate() {
                    if chosen[start + k] {
                        model.predict(m, c);
                    }
                }
            },
        );
    }

    /// Kalman update of the `(slot, detection)` pairs `matches` (distinct, in-range slots;
    /// out-of-range slots and detections are skipped) with `tlwh` boxes and confidences
    /// `conf` (a missing entry counts as 0), in place; large batches in parallel over chunks
    /// of slots. A non-finite result leaves an all-NaN mean ([`Self::reset_non_finite`]).
    pub fn update_many(&mut self, matches: &[(usize, usize)], dets: &[[f32; 4]], conf: &[f32]) {
        self.res.touch_all();
        let model = self.model;
        let mut det_of = vec![u32::MAX; self.len()];
        for &(t, d) in matches {
            if t < det_of.len() && d < dets.len() {
                det_of[t] = d as u32;
            }
        }
        let det_of = &det_of;
        let min_chunk = if matches.len() >= 2048 {
            2048
        } else {
            usize::MAX
        };
        crate::parallel::for_each_chunk_mut2(
            &mut self.means,
            &mut self.covs,
            min_chunk,
            |start, ms, cs| {
                for (k, (m, c)) in ms.iter_mut().zip(cs.iter_mut()).enumerate() {
                    let d = det_of[start + k];
                    if d != u32::MAX {
                        let d = d as usize;
                        model.update(m, c, dets[d], conf.get(d).copied().unwrap_or(0.0));
                    }
                }
            },
        );
    }

    /// Re-initiates from its detection every slot of `matches` whose mean is no longer finite
    /// (a degenerate covariance turns the Kalman gain into NaN or infinity), so that the value
    /// does not spread to later frames and other tracks' costs; returns how many were reset.
    pub fn reset_non_finite(&mut self, matches: &[(usize, usize)], dets: &[[f32; 4]]) -> usize {
        let mut reset = 0;
        for &(t, d) in matches {
            let bad = self
                .means
                .get(t)
                .is_some_and(|m| m.iter().any(|v| !v.is_finite()));
            if let (true, Some(&det)) = (bad, dets.get(d)) {
                let (mean, cov) = self.model.initiate(det);
                self.set_state(t, mean, cov);
                reset += 1;
            }
        }
        reset
    }

    /// Kalman predict for slot `i` only.
    pub fn predict(&mut self, i: usize) {
        if i < self.len() {
            self.res.touch(i);
        }
        if let (Some(m), Some(c)) = (self.means.get_mut(i), self.covs.get_mut(i)) {
            self.model.predict(m, c);
        }
    }

    /// Kalman update of slot `i` with a `tlwh` detection. `confidence` matters only for
    /// xyah with NSA (StrongSORT). A non-finite result leaves an all-NaN mean.
    pub fn update(&mut self, i: usize, tlwh: [f32; 4], confidence: f32) {
        if i < self.len() {
            self.res.touch(i);
        }
        if let (Some(m), Some(c)) = (self.means.get_mut(i), self.covs.get_mut(i)) {
            self.model.update(m, c, tlwh, confidence);
        }
    }

    /// Current state of slot `i` as `tlwh` (`[0; 4]` if out of range).
    pub fn tlwh(&self, i: usize) -> [f32; 4] {
        self.means.get(i).map_or([0.0; 4], |m| self.model.tlwh(m))
    }
}

#[cfg(test)]
mod tests;
