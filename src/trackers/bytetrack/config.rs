//! ByteTrack's settings (Zhang et al. 2022; defaults of the official `tools/track.py` and
//! `yolox/tracker/byte_tracker.py`, ifzhang/ByteTrack).

use serde::{Deserialize, Serialize};

use crate::trackers::filter::OutputFilter;
use crate::{Error, Result};

/// ByteTrack configuration; `Default` is the official MOT17 setting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ByteTrackConfig {
    /// Detections scoring above this are "high" and take part in the first association; those
    /// strictly between `low_thresh` and it in the second (a score equal to it takes part in
    /// neither, as in the official code). Default 0.6 (`--track_thresh`).
    pub track_thresh: f64,
    /// Detections scoring at or below this are ignored. Default 0.1.
    pub low_thresh: f64,
    /// A new track starts only from an unmatched high detection scoring at least
    /// `track_thresh + new_track_margin` (official `det_thresh`). Default 0.1.
    pub new_track_margin: f64,
    /// Cost limit of the first association (high detections vs confirmed and lost tracks).
    /// Default 0.9 (`--match_thresh`, the MOT17 value).
    pub match_thresh: f64,
    /// Cost limit of the second association (low detections vs still unmatched tracked tracks,
    /// plain `1 - IoU`). Default 0.5.
    pub second_match_thresh: f64,
    /// Cost limit of the association of tentative tracks with the high detections left over.
    /// Default 0.7.
    pub unconfirmed_match_thresh: f64,
    /// Lost tracks are kept `int(frame_rate / 30 * track_buffer)` frames. Default 30.
    pub track_buffer: u32,
    /// Frame rate that scales `track_buffer`. Default: none, i.e. the sequence's own
    /// (`seqinfo.ini` frameRate). The official MOT17 evaluation builds every tracker at 30 fps;
    /// set 30 to reproduce its figures exactly (HOTA 47.275 instead of 47.307 on MOT17 FRCNN).
    pub frame_rate: Option<f64>,
    /// A tracked and a lost track whose `1 - IoU` is below this are duplicates; the one tracked
    /// for fewer frames is dropped. Default 0.15.
    pub duplicate_thresh: f64,
    /// MOT20 mode: costs are plain `1 - IoU`, not fused with the detection score. Default false.
    pub mot20: bool,
    /// IoU with `cython_bbox`'s "+1 pixel" extents, as the official code computes it. `false`
    /// gives the continuous IoU. Default true.
    pub iou_plus_one: bool,
    /// Kalman position noise relative to the box height. Default 1/20.
    pub std_weight_position: f32,
    /// Kalman velocity noise relative to the box height. Default 1/160.
    pub std_weight_velocity: f32,
    /// Camera-motion compensation, BoT-SORT style: after the predict, the boxes of the
    /// confirmed, lost and tentative tracks are moved by the frame's camera warp (`--cmc`,
    /// `--warps-file`; StrongSORT's `camera_update` on the box). Default false: the official
    /// ByteTrack has none.
    pub cmc: bool,
    /// Which reported boxes to hide (off by default; see [`OutputFilter`]).
    pub filter: OutputFilter,
}

impl Default for ByteTrackConfig {
    fn default() -> Self {
        Self {
            track_thresh: 0.6,
            low_thresh: 0.1,
            new_track_margin: 0.1,
            match_thresh: 0.9,
            second_match_thresh: 0.5,
            unconfirmed_match_thresh: 0.7,
            track_buffer: 30,
            frame_rate: None,
            duplicate_thresh: 0.15,
            mot20: false,
            iou_plus_one: true,
            std_weight_position: 1.0 / 20.0,
            std_weight_velocity: 1.0 / 160.0,
            cmc: false,
            filter: OutputFilter::default(),
        }
    }
}

/// Score thresholds rounded once to the `f32` of the detection scores. They are summed in `f64`
/// first, as Python does, so a score written `0.7` in a file is not below a `det_thresh` of
/// `0.6 + 0.1` (an `f32` sum would round up past `0.7f32`).
#[derive(Debug, Clone, Copy)]
pub(super) struct ScoreThresholds {
    pub high: f32,
    pub low: f32,
    pub new_track: f32,
}

impl ByteTrackConfig {
    /// Checks that every number is usable.
    pub fn validate(&self) -> Result<()> {
        let fields = [
            ("track_thresh", self.track_thresh),
            ("low_thresh", self.low_thresh),
            ("new_track_margin", self.new_track_margin),
            ("match_thresh", self.match_thresh),
            ("second_match_thresh", self.second_match_thresh),
            ("unconfirmed_match_thresh", self.unconfirmed_match_thresh),
            ("duplicate_thresh", self.duplicate_thresh),
            ("std_weight_position", f64::from(self.std_weight_position)),
            ("std_weight_velocity", f64::from(self.std_weight_velocity)),
        ];
        for (name, v) in fields {
            if !v.is_finite() {
                return Err(Error::Invalid(format!(
                    "bytetrack: {name} must be finite, got {v}"
                )));
            }
        }
        if self.std_weight_position <= 0.0 || self.std_weight_velocity <= 0.0 {
            return Err(Error::Invalid(
                "bytetrack: Kalman noise weights must be positive".into(),
            ));
        }
        Ok(())
    }

    pub(super) fn score_thresholds(&self) -> ScoreThresholds {
        ScoreThresholds {
            high: self.track_thresh as f32,
            low: self.low_thresh as f32,
            new_track: (self.track_thresh + self.new_track_margin) as f32,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_defaults_and_unknown_fields() {
        let c: ByteTrackConfig = toml::from_str("match_thresh = 0.8").unwrap();
        assert_eq!(c.match_thresh, 0.8);
        assert_eq!(c.track_thresh, 0.6);
        assert!(toml::from_str::<ByteTrackConfig>("matchthresh = 0.8").is_err());
        let f: ByteTrackConfig = toml::from_str("[filter]\nmin_box_area = 100.0").unwrap();
        assert_eq!(f.filter.min_box_area, Some(100.0));
    }

    #[test]
    fn thresholds_round_like_python() {
        let t = ByteTrackConfig::default().score_thresholds();
        assert!(t.new_track <= 0.7f32, "a score of 0.7 must start a track");
        assert!(0.6f32 <= t.high, "a score of 0.6 is not high");
        let bad = ByteTrackConfig {
            match_thresh: f64::NAN,
            ..Default::default()
        };
        assert!(bad.validate().is_err());
    }

    #[test]
    fn each_kalman_weight_must_be_positive() {
        assert!(ByteTrackConfig::default().validate().is_ok());
        for (p, v) in [(0.0, 0.1), (0.1, 0.0), (-0.1, 0.1), (0.1, -1e-9)] {
            let c = ByteTrackConfig {
                std_weight_position: p,
                std_weight_velocity: v,
                ..Default::default()
            };
            let e = c.validate().unwrap_err().to_string();
            assert!(e.contains("noise weights must be positive"), "{p} {v}: {e}");
        }
        let tiny = ByteTrackConfig {
            std_weight_position: 1e-9,
            std_weight_velocity: 1e-9,
            ..Default::default()
        };
        assert!(tiny.validate().is_ok());
    }
}
