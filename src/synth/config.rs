//! The simulator's configuration: scene, crowd, camera and detector knobs with their defaults,
//! the default scene-size rule and the validation that turns a bad configuration into an
//! [`Error::Invalid`] naming the field.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

pub use super::knobs::{CrowdConfig, DetectorConfig};
use crate::{Error, Result};

/// Scene size used up to [`DEFAULT_SIZE_OBJECTS`] people.
pub const DEFAULT_WIDTH: u32 = 1920;
/// Scene height used up to [`DEFAULT_SIZE_OBJECTS`] people.
pub const DEFAULT_HEIGHT: u32 = 1080;
/// Above this many people the default scene grows by `sqrt(objects / 300)` per side, so that
/// the density stays that of 300 people in 1920x1080.
pub const DEFAULT_SIZE_OBJECTS: usize = 300;
/// The most people a scene may hold, as the summed box area over the scene area (people
/// stacked this many deep on average).
pub const MAX_COVERAGE: f64 = 30.0;
/// The most people a simulation may hold, whatever the scene size.
pub const MAX_OBJECTS: usize = 10_000_000;

/// The most embedding values (`objects * embedding_dim`) a frame may hold (1 GB of `f32`).
pub const MAX_EMBEDDING_VALUES: usize = 250_000_000;

/// Global camera motion: one 3x3 warp per frame (frame `k - 1` to `k`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CameraMotion {
    /// A fixed camera (every warp is the identity).
    #[default]
    None,
    /// A hand-held camera: smooth random translation of a few pixels, tiny rotation and zoom.
    Shake,
    /// A slow horizontal and vertical pan back and forth with a gentle zoom.
    Pan,
}

impl CameraMotion {
    /// Every mode, in a fixed order.
    pub const ALL: [CameraMotion; 3] = [CameraMotion::None, CameraMotion::Shake, CameraMotion::Pan];

    /// The lowercase name (`none`, `shake`, `pan`).
    pub fn name(self) -> &'static str {
        match self {
            CameraMotion::None => "none",
            CameraMotion::Shake => "shake",
            CameraMotion::Pan => "pan",
        }
    }
}

impl fmt::Display for CameraMotion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for CameraMotion {
    type Err = Error;

    /// Parses `none`, `shake` or `pan` (case-insensitive).
    fn from_str(s: &str) -> Result<Self> {
        CameraMotion::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| {
                Error::Invalid(format!(
                    "unknown camera motion {s:?} (expected none, shake or pan)"
                ))
            })
    }
}

/// Everything the simulator needs. `SynthConfig { objects, frames, seed, ..Default::default() }`
/// is the usual form; unknown TOML/JSON keys are an error.
///
/// Scene size: when `width` and `height` are not given, the scene is 1920x1080 up to 300
/// people and grows by `sqrt(objects / 300)` per side above that, so the density (people per
/// pixel) stays constant as `objects` grows. Give both to study density at a fixed size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SynthConfig {
    /// People in view per frame, on average (default 300). The world around the view (an entry
    /// margin, plus the pan range) is populated at the same density.
    pub objects: usize,
    /// Number of frames (default 300); frames are numbered `1..=frames`.
    pub frames: u32,
    /// Seed of every random choice (default 0).
    pub seed: u64,
    /// Image width in pixels (both or neither of `width` and `height`).
    pub width: Option<u32>,
    /// Image height in pixels.
    pub height: Option<u32>,
    /// Frames per second (default 30).
    pub fps: f64,
    /// Camera motion (default none).
    pub camera: CameraMotion,
    /// Appearance embedding length (default 0: no embeddings).
    pub embedding_dim: usize,
    /// Crowd knobs.
    pub crowd: CrowdConfig,
    /// Detector knobs.
    pub detector: DetectorConfig,
}

impl Default for SynthConfig {
    fn default() -> Self {
        Self {
            objects: 300,
            frames: 300,
            seed: 0,
            width: None,
            height: None,
            fps: 30.0,
            camera: CameraMotion::None,
            embedding_dim: 0,
            crowd: CrowdConfig::default(),
            detector: DetectorConfig::default(),
        }
    }
}

impl SynthConfig {
    /// The scene size: the explicit `width` x `height`, or the default rule (1920x1080 up to
    /// 300 people, scaled by `sqrt(objects / 300)` per side above). Errors when only one of the
    /// two is given or either is outside `16..=1_000_000`.
    pub fn scene_size(&self) -> Result<(u32, u32)> {
        match (self.width, self.height) {
            (Some(w), Some(h)) => {
                for (name, v) in [("width", w), ("height", h)] {
                    if !(16..=1_000_000).contains(&v) {
                        return Err(invalid(format!(
                            "{name} must be in 16..=1000000 pixels, got {v}"
                        )));
                    }
                }
                Ok((w, h))
            }
            (None, None) => {
                let k = (self.objects.max(DEFAULT_SIZE_OBJECTS) as f64
                    / DEFAULT_SIZE_OBJECTS as f64)
                    .sqrt();
                Ok((
                    (DEFAULT_WIDTH as f64 * k).round() as u32,
                    (DEFAULT_HEIGHT as f64 * k).round() as u32,
                ))
            }
            _ => Err(invalid(
                "give both width and height, or neither (the default size keeps the density)"
                    .into(),
            )),
        }
    }

    /// Packs `density` times as many people a pixel into the scene: its sides (the explicit
    /// ones, or the default rule's) divided by `sqrt(density)`, at least 16 pixels. Errors on
    /// a density that is not a positive number.
    pub fn pack(&mut self, density: f64) -> Result<()> {
        if !(density.is_finite() && density > 0.0) {
            return Err(invalid(format!(
                "density must be a positive number, got {density}"
            )));
        }
        let (w, h) = self.scene_size()?;
        let side = |v: u32| Some((f64::from(v) / density.sqrt()).round().max(16.0) as u32);
        (self.width, self.height) = (side(w), side(h));
        Ok(())
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        if self.frames == 0 {
            return Err(invalid("frames must be at least 1".into()));
        }
        if self.objects > MAX_OBJECTS {
            return Err(invalid(format!(
                "objects must be at most {MAX_OBJECTS}, got {}",
                self.objects
            )));
        }
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= 1000.0) {
            return Err(invalid(format!(
                "fps must be in (0, 1000], got {}",
                self.fps
            )));
        }
        if self.embedding_dim > 65_536 {
            return Err(invalid(format!(
                "embedding_dim must be at most 65536, got {}",
                self.embedding_dim
            )));
        }
        if self.objects.saturating_mul(self.embedding_dim) > MAX_EMBEDDING_VALUES {
            return Err(invalid(format!(
                "{} objects with {}-d embeddings make more than {MAX_EMBEDDING_VALUES} embedding \
                 values per frame",
                self.objects, self.embedding_dim
            )));
        }
        let c = &self.crowd;
        finite_in("crowd.min_height", c.min_height, 1.0, 10_000.0)?;
        finite_in("crowd.max_height", c.max_height, c.min_height, 10_000.0)?;
        finite_in("crowd.aspect", c.aspect, 0.05, 4.0)?;
        finite_in("crowd.perspective", c.perspective, 0.0, 0.95)?;
        finite_in("crowd.speed", c.speed, 0.0, 100.0)?;
        finite_in("crowd.speed_std", c.speed_std, 0.0, 100.0)?;
        finite_in("crowd.mean_group_size", c.mean_group_size, 1.0, 6.0)?;
        finite_in("crowd.flow_fraction", c.flow_fraction, 0.0, 1.0)?;
        finite_in("crowd.static_fraction", c.static_fraction, 0.0, 1.0)?;
        finite_in("crowd.hotspot_fraction", c.hotspot_fraction, 0.0, 1.0)?;
        finite_in("crowd.hotspots", c.hotspots, 0.0, 1000.0)?;
        finite_in("crowd.hotspot_radius", c.hotspot_radius, 1.0, 1e6)?;
        finite_in("crowd.hotspot_dwell", c.hotspot_dwell, 0.0, 1e6)?;
        let fractions = c.flow_fraction + c.static_fraction + c.hotspot_fraction;
        if fractions > 1.0 + 1e-6 {
            return Err(invalid(format!(
                "crowd.flow_fraction + static_fraction + hotspot_fraction must be at most 1, \
                 got {fractions}"
            )));
        }
        if c.flow_fraction > 0.0 && !(1..=64).contains(&c.flows) {
            return Err(invalid(format!(
                "crowd.flows must be in 1..=64 when flow_fraction > 0, got {}",
                c.flows
            )));
        }
        let d = &self.detector;
        finite_in("detector.recall", d.recall, 0.0, 1.0)?;
        finite_in("detector.miss_visibility", d.miss_visibility, 0.0, 1.0)?;
        finite_in("detector.miss_softness", d.miss_softness, 1e-4, 10.0)?;
        finite_in("detector.jitter", d.jitter, 0.0, 1.0)?;
        finite_in("detector.score_visible", d.score_visible, 0.0, 1.0)?;
        finite_in("detector.score_occluded", d.score_occluded, 0.0, 1.0)?;
        finite_in("detector.score_std", d.score_std, 0.0, 5.0)?;
        finite_in("detector.false_positives", d.false_positives, 0.0, 100.0)?;
        finite_in("detector.min_score", d.min_score, 0.0, 1.0)?;
        finite_in("detector.embedding_noise", d.embedding_noise, 0.0, 100.0)?;
        finite_in(
            "detector.embedding_occlusion_noise",
            d.embedding_occlusion_noise,
            0.0,
            100.0,
        )?;
        finite_in(
            "detector.embedding_similarity",
            d.embedding_similarity,
            0.0,
            0.99,
        )?;
        let (w, h) = self.scene_size()?;
        let coverage = self.objects as f64 * self.mean_box_area() / (w as f64 * h as f64);
        if coverage > MAX_COVERAGE {
            return Err(invalid(format!(
                "{} people do not fit a {w}x{h} scene: their boxes would cover it {coverage:.0} \
                 times over (at most {MAX_COVERAGE}); give a larger width/height or fewer objects",
                self.objects
            )));
        }
        Ok(())
    }

    /// Mean box area in pixels (heights uniform in `min_height..=max_height`).
    pub fn mean_box_area(&self) -> f64 {
        let (a, b) = (self.crowd.min_height as f64, self.crowd.max_height as f64);
        self.crowd.aspect as f64 * (a * a + a * b + b * b) / 3.0
    }
}

fn invalid(msg: String) -> Error {
    Error::Invalid(format!("synth config: {msg}"))
}

fn finite_in(name: &str, v: f32, lo: f32, hi: f32) -> Result<()> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(invalid(format!("{name} must be in [{lo}, {hi}], got {v}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_size_keeps_density() {
        let size = |n| {
            SynthConfig {
                objects: n,
                ..Default::default()
            }
            .scene_size()
            .unwrap()
        };
        assert_eq!(size(10), (1920, 1080));
        assert_eq!(size(300), (1920, 1080));
        assert_eq!(size(1200), (3840, 2160));
        let (w, h) = size(100_000);
        let density = 100_000.0 / (w as f64 * h as f64);
        assert!((density / (300.0 / (1920.0 * 1080.0)) - 1.0).abs() < 0.01);
    }

    #[test]
    fn bad_configs_are_errors() {
        let base = SynthConfig::default();
        let cases: Vec<(SynthConfig, &str)> = vec![
            (
                SynthConfig {
                    frames: 0,
                    ..base.clone()
                },
                "frames",
            ),
            (
                SynthConfig {
                    fps: f64::NAN,
                    ..base.clone()
                },
                "fps",
            ),
            (
                SynthConfig {
                    objects: 100_000,
                    embedding_dim: 4096,
                    ..base.clone()
                },
                "embedding values",
            ),
            (
                SynthConfig {
                    width: Some(640),
                    ..base.clone()
                },
                "both width",
            ),
            (
                SynthConfig {
                    width: Some(640),
                    height: Some(0),
                    ..base.clone()
                },
                "height",
            ),
            (
                SynthConfig {
                    objects: 100_000,
                    width: Some(640),
                    height: Some(480),
                    ..base.clone()
                },
                "do not fit",
            ),
            (
                SynthConfig {
                    crowd: CrowdConfig {
                        min_height: -3.0,
                        ..Default::default()
                    },
                    ..base.clone()
                },
                "crowd.min_height",
            ),
            (
                SynthConfig {
                    crowd: CrowdConfig {
                        flow_fraction: 0.9,
                        static_fraction: 0.5,
                        ..Default::default()
                    },
                    ..base.clone()
                },
                "at most 1",
            ),
            (
                SynthConfig {
                    detector: DetectorConfig {
                        jitter: f32::NAN,
                        ..Default::default()
                    },
                    ..base.clone()
                },
                "detector.jitter",
            ),
        ];
        for (cfg, want) in cases {
            let e = cfg.validate().unwrap_err().to_string();
            assert!(e.contains(want), "{e} (wanted {want})");
        }
        base.validate().unwrap();
    }

    #[test]
    fn camera_names_round_trip() {
        for m in CameraMotion::ALL {
            assert_eq!(m.name().parse::<CameraMotion>().unwrap(), m);
        }
        assert!("zoom".parse::<CameraMotion>().is_err());
        let cfg: SynthConfig = toml::from_str("camera = \"pan\"\n[crowd]\nflows = 3\n").unwrap();
        assert_eq!(cfg.camera, CameraMotion::Pan);
        assert_eq!(cfg.crowd.flows, 3);
        assert!(toml::from_str::<SynthConfig>("bogus = 1\n").is_err());
    }
}
