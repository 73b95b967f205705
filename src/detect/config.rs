//! Detector configuration and class names.
//!
//! Defaults follow Ultralytics YOLOv8 prediction (`imgsz=640`, `conf=0.25`, `iou=0.7`,
//! `max_det=300`). Class names come from the model's `names` metadata, which Ultralytics writes
//! as a Python dict repr (`{0: 'person', 1: 'bicycle', ...}`); models without it fall back to
//! the 80 COCO names.

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// The 80 COCO class names in Ultralytics' order (person = 0).
pub const COCO_NAMES: [&str; 80] = [
    "person",
    "bicycle",
    "car",
    "motorcycle",
    "airplane",
    "bus",
    "train",
    "truck",
    "boat",
    "traffic light",
    "fire hydrant",
    "stop sign",
    "parking meter",
    "bench",
    "bird",
    "cat",
    "dog",
    "horse",
    "sheep",
    "cow",
    "elephant",
    "bear",
    "zebra",
    "giraffe",
    "backpack",
    "umbrella",
    "handbag",
    "tie",
    "suitcase",
    "frisbee",
    "skis",
    "snowboard",
    "sports ball",
    "kite",
    "baseball bat",
    "baseball glove",
    "skateboard",
    "surfboard",
    "tennis racket",
    "bottle",
    "wine glass",
    "cup",
    "fork",
    "knife",
    "spoon",
    "bowl",
    "banana",
    "apple",
    "sandwich",
    "orange",
    "broccoli",
    "carrot",
    "hot dog",
    "pizza",
    "donut",
    "cake",
    "chair",
    "couch",
    "potted plant",
    "bed",
    "dining table",
    "toilet",
    "tv",
    "laptop",
    "mouse",
    "remote",
    "keyboard",
    "cell phone",
    "microwave",
    "oven",
    "toaster",
    "sink",
    "refrigerator",
    "book",
    "clock",
    "vase",
    "scissors",
    "teddy bear",
    "hair drier",
    "toothbrush",
];

/// ONNX Runtime graph optimisation level.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GraphOptimization {
    /// No graph optimisation.
    Disable,
    /// Constant folding and redundant-node elimination.
    Basic,
    /// Basic plus complex node fusions.
    Extended,
    /// Everything, including layout optimisations (ONNX Runtime's default).
    #[default]
    All,
}

/// One entry of a class filter: a class id or a class name.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ClassSelector {
    /// A class id (index into the model's class list).
    Id(usize),
    /// A class name as listed by the model (`person`).
    Name(String),
}

/// Detector settings; loadable from TOML.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectConfig {
    /// Square network input size in pixels, used when the model's input has dynamic height and
    /// width (a model with a fixed input size must agree with it). Default 640.
    pub input_size: u32,
    /// Confidence threshold: a box is kept when its best class score is strictly above this.
    /// Default 0.25.
    pub conf: f32,
    /// IoU threshold of the per-class non-maximum suppression: a box whose IoU with a
    /// higher-scoring box of the same class is above this is dropped. Default 0.7.
    pub iou: f32,
    /// Keep only these classes (ids or names); `None` keeps all. Default `None`.
    pub classes: Option<Vec<ClassSelector>>,
    /// Maximum number of detections per image, after NMS. Default 300.
    pub max_det: usize,
    /// ONNX Runtime intra-op threads; 0 lets ONNX Runtime choose. Default 0.
    pub intra_threads: usize,
    /// ONNX Runtime graph optimisation level. Default `all`.
    pub graph_optimization: GraphOptimization,
}

impl Default for DetectConfig {
    fn default() -> Self {
        Self {
            input_size: 640,
            conf: 0.25,
            iou: 0.7,
            classes: None,
            max_det: 300,
            intra_threads: 0,
            graph_optimization: GraphOptimization::All,
        }
    }
}

impl DetectConfig {
    /// Checks value ranges: thresholds in `[0, 1]`, an input size that is a positive multiple
    /// of 32 (the YOLO stride), at least one detection.
    pub fn validate(&self) -> Result<()> {
        let bad = |msg: String| Err(Error::Invalid(format!("detector config: {msg}")));
        if !(0.0..=1.0).contains(&self.conf) {
            return bad(format!("conf must lie in [0, 1], got {}", self.conf));
        }
        if !(0.0..=1.0).contains(&self.iou) {
            return bad(format!("iou must lie in [0, 1], got {}", self.iou));
        }
        if self.input_size == 0 || !self.input_size.is_multiple_of(32) || self.input_size > 8192 {
            return bad(format!(
                "input_size must be a multiple of 32 in 32..=8192, got {}",
                self.input_size
            ));
        }
        if self.max_det == 0 {
            return bad("max_det must be at least 1".into());
        }
        Ok(())
    }

    /// Turns the class filter into a per-class mask over `names` (`None`: keep all). Unknown
    /// names and out-of-range ids are errors.
    pub fn class_mask(&self, names: &[String]) -> Result<Option<Vec<bool>>> {
        let Some(selectors) = &self.classes else {
            return Ok(None);
        };
        let mut mask = vec![false; names.len()];
        for sel in selectors {
            let id = match sel {
                ClassSelector::Id(id) => *id,
                ClassSelector::Name(name) => match name.parse::<usize>() {
                    Ok(id) => id,
                    Err(_) => names.iter().position(|n| n == name).ok_or_else(|| {
                        Error::Invalid(format!("unknown class '{name}' (the model has {names:?})"))
                    })?,
                },
            };
            *mask.get_mut(id).ok_or_else(|| {
                Error::Invalid(format!(
                    "class id {id} out of range (the model has {} classes)",
                    names.len()
                ))
            })? = true;
        }
        Ok(Some(mask))
    }
}

/// Class names for a model with `num_classes` classes: parsed from its `names` metadata when
/// present, else COCO's names (80 classes) or `class0`, `class1`, ... for other class counts.
/// Metadata that does not parse, or lists a different number of classes, is an error.
pub fn class_names(metadata: Option<&str>, num_classes: usize) -> Result<Vec<String>> {
    let meta_err = |msg: String| Error::Model {
        tensor: "names (metadata)".into(),
        msg,
    };
    match metadata {
        Some(text) => {
            let names = parse_names(text).ok_or_else(|| {
                meta_err(format!(
                    "not a dict of consecutive ids to quoted names: {text:.80}"
                ))
            })?;
            if names.len() != num_classes {
                return Err(meta_err(format!(
                    "lists {} classes but the output has {num_classes}",
                    names.len()
                )));
            }
            Ok(names)
        }
        None if num_classes == COCO_NAMES.len() => {
            Ok(COCO_NAMES.iter().map(|s| s.to_string()).collect())
        }
        None => Ok((0..num_classes).map(|i| format!("class{i}")).collect()),
    }
}

/// Parses Ultralytics' `names` metadata, a Python dict repr with ids `0..n` in order and names
/// quoted with `'` or `"` (backslash escapes allowed). Returns `None` for anything else.
pub fn parse_names(text: &str) -> Option<Vec<String>> {
    let mut chars = text.trim().chars().peekable();
    let skip_ws = |c: &mut std::iter::Peekable<std::str::Chars>| {
        while c.next_if(|ch| ch.is_whitespace()).is_some() {}
    };
    if chars.next()? != '{' {
        return None;
    }
    let mut names = Vec::new();
    loop {
        skip_ws(&mut chars);
        if names.is_empty() && chars.next_if_eq(&'}').is_some() {
            break;
        }
        let mut digits = String::new();
        while let Some(d) = chars.next_if(|ch| ch.is_ascii_digit()) {
            digits.push(d);
        }
        if digits.parse::<usize>().ok()? != names.len() {
            return None;
        }
        skip_ws(&mut chars);
        if chars.next()? != ':' {
            return None;
        }
        skip_ws(&mut chars);
        let quote = chars.next().filter(|q| *q == '\'' || *q == '"')?;
        let mut name = String::new();
        loop {
            match chars.next()? {
                '\\' => name.push(chars.next()?),
                ch if ch == quote => break,
                ch => name.push(ch),
            }
        }
        names.push(name);
        skip_ws(&mut chars);
        match chars.next()? {
            ',' => continue,
            '}' => break,
            _ => return None,
        }
    }
    skip_ws(&mut chars);
    chars.next().is_none().then_some(names)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_ultralytics_names() {
        let names = parse_names("{0: 'person', 1: \"dog's\", 2: 'traffic light'}").unwrap();
        assert_eq!(names, ["person", "dog's", "traffic light"]);
        assert_eq!(parse_names("{}").unwrap(), Vec::<String>::new());
        assert_eq!(parse_names("{0: 'a\\'b'}").unwrap(), ["a'b"]);
    }

    #[test]
    fn rejects_malformed_names() {
        for bad in [
            "",
            "[0, 1]",
            "{1: 'a'}",
            "{0: a}",
            "{0: 'a' 1: 'b'}",
            "{0: 'a'",
            "{0:'a'}x",
        ] {
            assert!(parse_names(bad).is_none(), "{bad}");
        }
    }

    #[test]
    fn names_fallbacks_and_mismatch() {
        assert_eq!(class_names(None, 80).unwrap()[0], "person");
        assert_eq!(class_names(None, 2).unwrap(), ["class0", "class1"]);
        let err = class_names(Some("{0: 'a'}"), 2).unwrap_err().to_string();
        assert!(err.contains("names") && err.contains("2"), "{err}");
    }

    #[test]
    fn class_mask_by_name_and_id() {
        let names: Vec<String> = ["person", "car", "bus"].map(String::from).into();
        let cfg = DetectConfig {
            classes: Some(vec![
                ClassSelector::Name("bus".into()),
                ClassSelector::Id(0),
            ]),
            ..Default::default()
        };
        assert_eq!(
            cfg.class_mask(&names).unwrap(),
            Some(vec![true, false, true])
        );
        let cfg = DetectConfig {
            classes: Some(vec![ClassSelector::Name("1".into())]),
            ..Default::default()
        };
        assert_eq!(
            cfg.class_mask(&names).unwrap(),
            Some(vec![false, true, false])
        );
        for sel in [ClassSelector::Name("dog".into()), ClassSelector::Id(3)] {
            let cfg = DetectConfig {
                classes: Some(vec![sel]),
                ..Default::default()
            };
            assert!(cfg.class_mask(&names).is_err());
        }
    }

    #[test]
    fn config_from_toml_and_validation() {
        let cfg: DetectConfig =
            toml::from_str("conf = 0.1\nclasses = [\"person\", 2]\ngraph_optimization = \"basic\"")
                .unwrap();
        assert_eq!(cfg.conf, 0.1);
        assert_eq!(cfg.iou, 0.7);
        assert_eq!(cfg.graph_optimization, GraphOptimization::Basic);
        assert!(toml::from_str::<DetectConfig>("confidence = 0.1").is_err());
        assert!(DetectConfig::default().validate().is_ok());
        for bad in [
            DetectConfig {
                conf: 1.5,
                ..Default::default()
            },
            DetectConfig {
                iou: f32::NAN,
                ..Default::default()
            },
            DetectConfig {
                input_size: 100,
                ..Default::default()
            },
            DetectConfig {
                max_det: 0,
                ..Default::default()
            },
        ] {
            assert!(bad.validate().is_err());
        }
    }
}
