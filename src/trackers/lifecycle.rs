//! Track life cycle shared by the Kalman trackers: ByteTrack (Zhang et al. 2022,
//! `yolox/tracker/basetrack.py` and `byte_tracker.py`) and DeepSORT / StrongSORT (Wojke et al.
//! 2017, `deep_sort/track.py`; Du et al. 2023).
//!
//! A track is born [`TrackState::Tentative`] (or directly [`TrackState::Confirmed`]), becomes
//! confirmed after `n_init` hits, turns [`TrackState::Lost`] when a confirmed track misses a frame,
//! and [`TrackState::Removed`] when a tentative track misses or a lost one has gone unmatched for
//! more than `max_age` frames. How the official trackers map onto it:
//!
//! | official | here |
//! |---|---|
//! | ByteTrack `Tracked` + `is_activated = False` (born after frame 1) | `Tentative`, `n_init = 2` |
//! | ByteTrack `Tracked` + `is_activated` | `Confirmed` |
//! | ByteTrack `Lost` / `Removed` | `Lost` / `Removed` |
//! | ByteTrack `max_time_lost = int(frame_rate / 30 * track_buffer)` | [`max_frames_lost`] |
//! | DeepSORT `Tentative` / `Confirmed` / `Deleted` | `Tentative` / `Confirmed` / `Removed` |
//! | DeepSORT confirmed with `time_since_update > 0` | `Lost` (still matched by the cascade) |
//! | DeepSORT `time_since_update > max_age` → deleted | [`Lifecycle::expire`] |

/// Where a track is in its life cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TrackState {
    /// Started but not yet confirmed: not reported, removed on its first miss.
    Tentative,
    /// Matched in the current frame (or its last update) and reported.
    Confirmed,
    /// Confirmed earlier, unmatched since; kept for re-identification until it expires.
    Lost,
    /// Finished; never reported again.
    Removed,
}

/// ByteTrack's lost-track buffer in frames: `int(frame_rate / 30.0 * track_buffer)`, computed in
/// `f64` with the same operation order, so that e.g. 14 fps with a buffer of 30 gives 14 exactly
/// as in Python. Non-finite or non-positive products give 0.
pub fn max_frames_lost(track_buffer: u32, frame_rate: f64) -> u32 {
    let frames = frame_rate / 30.0 * f64::from(track_buffer);
    if frames.is_finite() && frames > 0.0 {
        // Truncation toward zero, as Python's int(); `as` saturates above u32::MAX.
        frames as u32
    } else {
        0
    }
}

/// The life-cycle bookkeeping of one track. Frame numbers are the tracker's own frame counter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Lifecycle {
    state: TrackState,
    start_frame: u32,
    last_update: u32,
    hits: u32,
    first_removed: Option<u32>,
}

impl Lifecycle {
    /// A track started from a detection at `frame` (one hit). `confirmed` skips the tentative
    /// phase (ByteTrack does so for tracks born in the first frame).
    pub fn new(frame: u32, confirmed: bool) -> Self {
        Self {
            state: if confirmed {
                TrackState::Confirmed
            } else {
                TrackState::Tentative
            },
            start_frame: frame,
            last_update: frame,
            hits: 1,
            first_removed: None,
        }
    }

    /// The current state.
    pub fn state(&self) -> TrackState {
        self.state
    }

    /// Frame the track was started in.
    pub fn start_frame(&self) -> u32 {
        self.start_frame
    }

    /// Frame of the last matched detection (ByteTrack's `end_frame`).
    pub fn last_update(&self) -> u32 {
        self.last_update
    }

    /// Number of detections matched so far, the first included.
    pub fn hits(&self) -> u32 {
        self.hits
    }

    /// Frames between the start and the last update (ByteTrack's `frame_id - start_frame`, used
    /// to decide which of two duplicate tracks to keep).
    pub fn tracked_span(&self) -> u32 {
        self.last_update - self.start_frame
    }

    /// Frames since the last update (DeepSORT's `time_since_update` when predicting every frame).
    pub fn frames_since_update(&self, frame: u32) -> u32 {
        frame.saturating_sub(self.last_update)
    }

    /// The first frame in which the track was marked removed, if ever (a removed track can still
    /// be revived by ByteTrack in the following frame, see [`Lifecycle::hit`]).
    pub fn first_removed(&self) -> Option<u32> {
        self.first_removed
    }

    /// Records a detection matched at `frame`. A tentative track is confirmed once it has
    /// `n_init` hits; a lost track is confirmed again. A removed track is revived too: ByteTrack
    /// keeps an expired track in its lost list for one more frame, where it can still match.
    pub fn hit(&mut self, frame: u32, n_init: u32) {
        self.hits = self.hits.saturating_add(1);
        self.last_update = frame;
        self.state = match self.state {
            TrackState::Tentative if self.hits < n_init => TrackState::Tentative,
            _ => TrackState::Confirmed,
        };
    }

    /// Records that the track found no detection in `frame`: a tentative track is removed, a
    /// confirmed one becomes lost.
    pub fn miss(&mut self, frame: u32) {
        match self.state {
            TrackState::Tentative => self.remove(frame),
            TrackState::Confirmed => self.state = TrackState::Lost,
            TrackState::Lost | TrackState::Removed => {}
        }
    }

    /// Removes a lost track that has gone more than `max_age` frames without an update; returns
    /// whether it did.
    pub fn expire(&mut self, frame: u32, max_age: u32) -> bool {
        let expired = self.state == TrackState::Lost && self.frames_since_update(frame) > max_age;
        if expired {
            self.remove(frame);
        }
        expired
    }

    /// Marks the track removed in `frame`.
    pub fn remove(&mut self, frame: u32) {
        self.state = TrackState::Removed;
        self.first_removed.get_or_insert(frame);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffer_follows_python_int() {
        assert_eq!(max_frames_lost(30, 30.0), 30);
        assert_eq!(max_frames_lost(30, 14.0), 14);
        assert_eq!(max_frames_lost(30, 25.0), 25);
        assert_eq!(max_frames_lost(30, 7.0), 7);
        assert_eq!(max_frames_lost(25, 25.0), 20);
        assert_eq!(max_frames_lost(14, 14.0), 6);
        assert_eq!(max_frames_lost(30, f64::NAN), 0);
        assert_eq!(max_frames_lost(30, -5.0), 0);
        // An infinite rate keeps nothing rather than saturating at u32::MAX.
        assert_eq!(max_frames_lost(30, f64::INFINITY), 0);
        assert_eq!(max_frames_lost(u32::MAX, 1e300), u32::MAX);
    }

    #[test]
    fn bytetrack_cycle() {
        let mut l = Lifecycle::new(5, false);
        assert_eq!(l.state(), TrackState::Tentative);
        assert_eq!((l.start_frame(), l.last_update()), (5, 5));
        l.hit(6, 2);
        assert_eq!(l.state(), TrackState::Confirmed);
        assert_eq!((l.start_frame(), l.last_update()), (5, 6));
        l.miss(7);
        assert_eq!(l.state(), TrackState::Lost);
        assert!(!l.expire(36, 30));
        assert!(l.expire(37, 30));
        assert_eq!(l.state(), TrackState::Removed);
        assert_eq!(l.first_removed(), Some(37));
        l.hit(38, 2);
        assert_eq!(l.state(), TrackState::Confirmed);
        assert_eq!(l.first_removed(), Some(37));
        assert_eq!(l.tracked_span(), 33);
        assert_eq!((l.start_frame(), l.last_update()), (5, 38));
    }

    #[test]
    fn tentative_miss_removes_and_n_init_counts_hits() {
        let mut l = Lifecycle::new(1, false);
        l.miss(2);
        assert_eq!(l.state(), TrackState::Removed);
        let mut d = Lifecycle::new(1, false);
        d.hit(2, 3);
        assert_eq!(d.state(), TrackState::Tentative);
        d.hit(3, 3);
        assert_eq!(d.state(), TrackState::Confirmed);
        assert_eq!(d.hits(), 3);
        assert_eq!(Lifecycle::new(1, true).state(), TrackState::Confirmed);
    }
}
