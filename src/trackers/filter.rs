//! Opt-in filter on reported tracks, as applied by the MOT17 evaluation scripts of ByteTrack
//! (Zhang et al. 2022, `yolox/evaluators/mot_evaluator.py`) and OC-SORT (Cao et al. 2023): boxes
//! with `w * h <= min_box_area` or `w / h > max_aspect` are not written. Those scripts use 100 and
//! 1.6, an assumption about upright pedestrians, so both tests are off by default here. The filter
//! only hides outputs; the tracker state is untouched.

use serde::{Deserialize, Serialize};

use super::TrackOutput;

/// Which reported boxes to drop. Both tests are off by default.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputFilter {
    /// Drop boxes whose area `w * h` is at most this value (pixels²). Default: off; the
    /// official MOT17 scripts use 100.
    pub min_box_area: Option<f32>,
    /// Drop boxes whose aspect ratio `w / h` exceeds this value. Default: off; the official
    /// MOT17 scripts use 1.6.
    pub max_aspect: Option<f32>,
}

impl OutputFilter {
    /// True when a `[x, y, w, h]` box passes the filter.
    pub fn keeps(&self, tlwh: [f32; 4]) -> bool {
        let [_, _, w, h] = tlwh;
        let too_small = self.min_box_area.is_some_and(|a| w * h <= a);
        let too_wide = self.max_aspect.is_some_and(|r| w / h > r);
        !too_small && !too_wide
    }

    /// Drops the outputs that do not pass, keeping the order of the rest.
    pub fn apply(&self, outputs: &mut Vec<TrackOutput>) {
        outputs.retain(|t| self.keeps(t.tlwh));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn out(id: u64, w: f32, h: f32) -> TrackOutput {
        TrackOutput {
            id,
            tlwh: [0.0, 0.0, w, h],
            score: 1.0,
        }
    }

    #[test]
    fn off_by_default() {
        let f = OutputFilter::default();
        assert!(f.keeps([0.0, 0.0, 1.0, 1.0]));
        assert!(f.keeps([0.0, 0.0, 100.0, 10.0]));
    }

    #[test]
    fn mot17_script_values() {
        let f = OutputFilter {
            min_box_area: Some(100.0),
            max_aspect: Some(1.6),
        };
        let mut v = vec![
            out(1, 10.0, 10.0), // area 100: dropped (<=)
            out(2, 10.0, 10.1),
            out(3, 16.0, 10.0), // aspect 1.6: kept (>)
            out(4, 16.1, 10.0),
            out(5, 20.0, 50.0),
        ];
        f.apply(&mut v);
        let ids: Vec<u64> = v.iter().map(|t| t.id).collect();
        assert_eq!(ids, [2, 3, 5]);
    }

    #[test]
    fn from_toml() {
        let f: OutputFilter = toml::from_str("min_box_area = 100.0").unwrap();
        assert_eq!(f.min_box_area, Some(100.0));
        assert_eq!(f.max_aspect, None);
        assert!(toml::from_str::<OutputFilter>("min_area = 1.0").is_err());
    }
}
