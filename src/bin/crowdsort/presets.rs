//! The YOLOv8 presets (`assets/configs/<tracker>_yolov8.toml`) and the hint `track --source`
//! prints when the tracker's score threshold drops most of the detections it is given (the
//! papers' defaults were chosen for detectors that score people higher than YOLOv8n does).

use crowdsort::trackers::TrackerKind;

/// The preset file of `kind`, relative to the repository root.
pub fn preset_path(kind: TrackerKind) -> String {
    format!("assets/configs/{}_yolov8.toml", kind.name())
}

/// The presets as `track --help` lists them.
pub fn help() -> String {
    let mut s = String::from(
        "YOLOv8 presets (--config FILE): score thresholds from yolov8n's score distribution on \
         MOT17 frames (see the file headers and README); the papers' values stay the defaults:\n",
    );
    for kind in TrackerKind::ALL {
        s.push_str(&format!("  {:<11} {}\n", kind.name(), preset_path(kind)));
    }
    s
}

/// The score threshold below which `kind` keeps a detection out of its first association or
/// drops it (key, value, what it does), from `config` or the defaults; `None` for SORT, which
/// takes every box.
pub fn score_threshold(
    kind: TrackerKind,
    config: Option<&str>,
) -> Option<(&'static str, f64, &'static str)> {
    let (key, effect) = match kind {
        TrackerKind::Sort => return None,
        TrackerKind::ByteTrack => ("track_thresh", "cannot start tracks"),
        TrackerKind::OcSort => ("det_thresh", "are not associated"),
        TrackerKind::DeepSort | TrackerKind::StrongSort => ("min_confidence", "are ignored"),
    };
    let value = |text: &str| {
        let table: toml::Table = toml::from_str(text).ok()?;
        table
            .get(key)
            .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
    };
    let v = config
        .and_then(value)
        .or_else(|| value(&kind.default_config_toml()))?;
    Some((key, v, effect))
}

/// The one-line hint when more than half of `scores` fall below the tracker's threshold.
pub fn hint(
    kind: TrackerKind,
    config: Option<&str>,
    config_path: Option<&std::path::Path>,
    scores: &[f32],
) -> Option<String> {
    let (key, thresh, effect) = score_threshold(kind, config)?;
    let below = scores.iter().filter(|&&s| f64::from(s) < thresh).count();
    if scores.is_empty() || 2 * below <= scores.len() {
        return None;
    }
    let preset = preset_path(kind);
    let advice = if config_path.is_some_and(|p| p.ends_with(&preset)) {
        "lower it in your configuration".to_string()
    } else {
        format!("for YOLOv8 detections try --config {preset}")
    };
    Some(format!(
        "hint: {:.0}% of the {} detections score below {}'s {key} = {} and {effect}; {advice}",
        100.0 * below as f64 / scores.len() as f64,
        scores.len(),
        kind.name(),
        thresh as f32,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hint_names_the_threshold_and_the_share_it_drops() {
        let scores = [0.3, 0.4, 0.5, 0.9];
        let h = hint(TrackerKind::OcSort, None, None, &scores).unwrap();
        assert_eq!(
            h,
            "hint: 75% of the 4 detections score below ocsort's det_thresh = 0.6 and are not \
             associated; for YOLOv8 detections try --config assets/configs/ocsort_yolov8.toml"
        );
        // Half or fewer below: no hint; SORT has no threshold.
        assert!(
            hint(
                TrackerKind::OcSort,
                Some("det_thresh = 0.45"),
                None,
                &scores
            )
            .is_none()
        );
        assert!(hint(TrackerKind::Sort, None, None, &scores).is_none());
        assert!(hint(TrackerKind::ByteTrack, None, None, &[]).is_none());
        let h = hint(
            TrackerKind::ByteTrack,
            Some("track_thresh = 0.95"),
            None,
            &scores,
        )
        .unwrap();
        assert!(h.starts_with("hint: 100% of the 4 detections score below bytetrack's track_thresh = 0.95 and cannot start tracks"), "{h}");
    }

    #[test]
    fn every_preset_exists_and_builds() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        for kind in TrackerKind::ALL {
            let text = std::fs::read_to_string(root.join(preset_path(kind))).unwrap();
            let backend = crowdsort::compute::SharedBackend::cpu();
            crowdsort::trackers::build(kind, Some(&text), 30.0, &backend).unwrap();
            // The presets lower the papers' thresholds to 0.25 (SORT has none).
            match score_threshold(kind, Some(&text)) {
                Some((_, v, _)) => assert_eq!(v, 0.25, "{}", kind.name()),
                None => assert_eq!(kind, TrackerKind::Sort),
            }
            let default = score_threshold(kind, None).map(|t| t.1);
            assert!(
                default.is_none_or(|d| d >= 0.6),
                "{}: {default:?}",
                kind.name()
            );
        }
        assert!(help().contains("assets/configs/strongsort_yolov8.toml"));
    }
}
