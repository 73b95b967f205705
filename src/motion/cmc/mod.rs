//! Camera-motion compensation (CMC): estimating one global warp per frame from the pixels and
//! applying it to track states.
//!
//! * [`apply`]: StrongSORT's `camera_update` (Du 2023), warping Kalman means by a 3x3 matrix.
//! * [`CameraMotion`]: the per-frame estimator the CLI drives. With [`CmcMethod::Ecc`] it
//!   reproduces StrongSORT's ECC helper: grey, resize by `scale` ([`prepare`]), OpenCV-style
//!   `findTransformECC` from the identity with the previous frame as template ([`ecc`]),
//!   translation divided by `scale` (the official conversion to full resolution, which ignores
//!   the half-pixel offset of the resize), last row `0 0 1`. [`CmcMethod::Phase`] measures the
//!   translation by phase correlation ([`phase`]) and, with `phase_refine`, starts ECC from it
//!   (for large per-frame motion). When ECC does not converge (OpenCV raises `StsNoConv`;
//!   StrongSORT's helper then returns no matrix and the tracks stay unwarped) the warp is the
//!   identity and [`CameraMotion::failures`] counts it.

pub mod apply;
pub mod ecc;
pub mod ecc_pass;
pub mod frames;
pub mod phase;
pub mod prepare;

use std::fmt;
use std::str::FromStr;

use glam::{Affine2, Mat3, Vec2};
use serde::{Deserialize, Serialize};

pub use apply::{apply_warp, apply_warp_all, warp_or_identity, warp_tlwh};
pub use ecc::EccMotion;
use ecc::{EccCriteria, EccError, EccInput, find_transform_ecc};
pub use frames::{corner_error, sequence_warps};
use phase::PhaseCorrelator;
pub use prepare::Resize;
use prepare::{GreyImage, prepare_grey};

use crate::{Error, Result};

/// How camera motion is estimated from the frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CmcMethod {
    /// No estimation (every warp is absent).
    None,
    /// ECC on the downscaled grey frames (StrongSORT).
    #[default]
    Ecc,
    /// Phase correlation (translation), optionally refined by ECC.
    Phase,
}

impl CmcMethod {
    /// Every method with its lower-case name.
    pub const ALL: [(&'static str, CmcMethod); 3] = [
        ("none", CmcMethod::None),
        ("ecc", CmcMethod::Ecc),
        ("phase", CmcMethod::Phase),
    ];
}

impl fmt::Display for CmcMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = Self::ALL.iter().find(|(_, m)| m == self).map(|(n, _)| *n);
        f.write_str(name.unwrap_or("?"))
    }
}

impl FromStr for CmcMethod {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        Self::ALL
            .iter()
            .find(|(n, _)| *n == s)
            .map(|(_, m)| *m)
            .ok_or_else(|| format!("unknown camera-motion method {s:?} (none, ecc, phase)"))
    }
}

/// Settings of [`CameraMotion`]; the defaults are StrongSORT's ECC settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CmcConfig {
    /// Resize factor before estimation, in `(0, 1]` (StrongSORT: `0.1`).
    pub scale: f64,
    /// ECC motion model (StrongSORT: euclidean).
    pub motion: EccMotion,
    /// ECC iteration limit (StrongSORT: 100).
    pub max_iterations: u32,
    /// ECC stops when the correlation changes by less than this (StrongSORT: `1e-5`).
    pub eps: f64,
    /// How frames are reduced to `scale` (StrongSORT: `linear`, OpenCV's `INTER_LINEAR`;
    /// `area` is anti-aliased and more accurate on sharp footage).
    pub resize: Resize,
    /// [`CmcMethod::Phase`]: refine the phase-correlation shift by ECC (`motion`) started
    /// from it.
    pub phase_refine: bool,
}

impl Default for CmcConfig {
    fn default() -> Self {
        Self {
            scale: 0.1,
            motion: EccMotion::Euclidean,
            max_iterations: 100,
            eps: 1e-5,
            resize: Resize::Linear,
            phase_refine: true,
        }
    }
}

impl CmcConfig {
    /// Errors on a scale outside `(0, 1]`, no iterations, or a negative or NaN `eps`.
    pub fn validate(&self) -> Result<()> {
        if self.scale == 0.0 || !(0.0..=1.0).contains(&self.scale) {
            return Err(Error::Invalid(format!(
                "cmc: scale {} is outside (0, 1]",
                self.scale
            )));
        }
        if self.max_iterations == 0 || self.eps.is_nan() || self.eps < 0.0 {
            return Err(Error::Invalid(format!(
                "cmc: max_iterations must be positive and eps non-negative (got {} and {})",
                self.max_iterations, self.eps
            )));
        }
        Ok(())
    }
}

/// Streaming camera-motion estimator: feed it every frame in order.
#[derive(Debug, Clone)]
pub struct CameraMotion {
    method: CmcMethod,
    cfg: CmcConfig,
    /// The previous prepared frame (empty before the first).
    prev: GreyImage,
    cur: GreyImage,
    input: EccInput,
    phase: Option<PhaseCorrelator>,
    frame: u32,
    failures: u32,
}

impl CameraMotion {
    /// An estimator using `method` with `cfg` (checked by [`CmcConfig::validate`]).
    pub fn new(method: CmcMethod, cfg: &CmcConfig) -> Result<Self> {
        cfg.validate()?;
        Ok(Self {
            method,
            cfg: *cfg,
            prev: GreyImage::default(),
            cur: GreyImage::default(),
            input: EccInput::default(),
            phase: None,
            frame: 0,
            failures: 0,
        })
    }

    /// The method in use.
    pub fn method(&self) -> CmcMethod {
        self.method
    }

    /// Frames so far where the estimate failed and the identity was returned.
    pub fn failures(&self) -> u32 {
        self.failures
    }

    /// Forgets the previous frame (the next [`CameraMotion::push`] returns `None`).
    pub fn reset(&mut self) {
        self.prev.pixels.clear();
        self.phase = None;
        self.frame = 0;
    }

    /// Adds the next frame (tightly packed RGB8, `width * height * 3` bytes) and returns the
    /// warp mapping the previous frame's pixels into this one's (StrongSORT's `ecc.json`
    /// convention): `None` for the first frame and for [`CmcMethod::None`]. Errors (naming the
    /// frame) on a buffer of the wrong size or a frame size that differs from the previous.
    pub fn push(&mut self, rgb: &[u8], width: u32, height: u32) -> Result<Option<Mat3>> {
        self.frame += 1;
        if self.method == CmcMethod::None {
            return Ok(None);
        }
        let frame = self.frame;
        let (w, h) = (width as usize, height as usize);
        prepare_grey(rgb, w, h, self.cfg.scale, self.cfg.resize, &mut self.cur)
            .map_err(|e| Error::Invalid(format!("frame {frame}: {e}")))?;
        if self.prev.pixels.is_empty() {
            std::mem::swap(&mut self.prev, &mut self.cur);
            if self.method == CmcMethod::Phase {
                let mut pc = PhaseCorrelator::new(self.prev.width, self.prev.height);
                pc.push(&self.prev);
                self.phase = Some(pc);
            }
            return Ok(None);
        }
        if (self.cur.width, self.cur.height) != (self.prev.width, self.prev.height) {
            return Err(Error::Invalid(format!(
                "camera motion, frame {frame}: {width}x{height} differs from the previous frame's size"
            )));
        }
        let warp = self.estimate();
        std::mem::swap(&mut self.prev, &mut self.cur);
        let warp = match warp {
            Ok(a) => a,
            Err(EccError::NotConverged { .. }) => {
                self.failures += 1;
                Affine2::IDENTITY
            }
            Err(e) => return Err(Error::Invalid(format!("camera motion, frame {frame}: {e}"))),
        };
        let t = warp.translation.as_dvec2() / self.cfg.scale;
        let mut m = Mat3::from(warp);
        m.z_axis = t.as_vec2().extend(1.0);
        Ok(Some(m))
    }

    /// The warp of `self.cur` against `self.prev`, in prepared pixels.
    fn estimate(&mut self) -> std::result::Result<Affine2, EccError> {
        let criteria = EccCriteria {
            max_iterations: self.cfg.max_iterations,
            eps: self.cfg.eps,
        };
        let mut init = Affine2::IDENTITY;
        if let Some(pc) = &mut self.phase {
            let Some(s) = pc.push(&self.cur) else {
                return Err(EccError::Input(
                    "phase correlation: frame size changed".into(),
                ));
            };
            init = Affine2::from_translation(Vec2::from(s.shift));
            if !self.cfg.phase_refine {
                return Ok(init);
            }
        }
        self.input.prepare(&self.cur);
        match find_transform_ecc(&self.prev, &self.input, init, self.cfg.motion, criteria) {
            Ok(o) => Ok(o.warp),
            // The phase shift alone is still a sound estimate.
            Err(EccError::NotConverged { .. }) if self.phase.is_some() => Ok(init),
            Err(e) => Err(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_defaults_names_and_unknown_keys() {
        let cfg: CmcConfig = toml::from_str("motion = \"affine\"\nresize = \"area\"").unwrap();
        assert_eq!(cfg.motion, EccMotion::Affine);
        assert_eq!(cfg.resize, Resize::Area);
        assert_eq!((cfg.scale, cfg.max_iterations, cfg.eps), (0.1, 100, 1e-5));
        assert!(toml::from_str::<CmcConfig>("scael = 0.2").is_err());
        for (name, m) in CmcMethod::ALL {
            assert_eq!(name.parse::<CmcMethod>().unwrap(), m);
            assert_eq!(m.to_string(), name);
        }
        assert!("sift".parse::<CmcMethod>().is_err());
        for bad in [0.0, 1.5, f64::NAN] {
            let cfg = CmcConfig {
                scale: bad,
                ..Default::default()
            };
            assert!(CameraMotion::new(CmcMethod::Ecc, &cfg).is_err());
        }
        let with = |max_iterations, eps| CmcConfig {
            max_iterations,
            eps,
            ..Default::default()
        };
        for bad in [with(0, 1e-5), with(100, f64::NAN), with(100, -1e-12)] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
        let edges = CmcConfig {
            scale: 1.0,
            ..with(1, 0.0)
        };
        assert!(edges.validate().is_ok() && CmcConfig::default().validate().is_ok());
    }

    /// A `width` x 80 grey sine card moved left by `dx` px.
    pub(super) fn sine_card(dx: usize, width: u32) -> image::RgbImage {
        image::RgbImage::from_fn(width, 80, |x, y| {
            let (x, y) = ((x as usize + dx) as f32, y as f32);
            image::Rgb([(128.0 + 60.0 * (0.15 * x).sin() * (0.11 * y).cos()) as u8; 3])
        })
    }

    #[test]
    fn push_follows_the_frames_and_reports_bad_ones() {
        let frame = |dx: usize| sine_card(dx, 120).into_raw();
        let cfg = CmcConfig {
            scale: 0.5,
            ..Default::default()
        };
        for method in [CmcMethod::Ecc, CmcMethod::Phase] {
            let mut cmc = CameraMotion::new(method, &cfg).unwrap();
            assert!(cmc.push(&frame(0), 120, 80).unwrap().is_none());
            // The content moves left by 4 px: previous-frame points map 4 px to the left.
            let w = cmc.push(&frame(4), 120, 80).unwrap().unwrap();
            assert!(
                (w.z_axis.x + 4.0).abs() < 0.3 && w.z_axis.y.abs() < 0.3,
                "{method}: {w}"
            );
            let e = cmc.push(&frame(0), 100, 80).unwrap_err().to_string();
            assert!(e.contains("frame 3"), "{e}");
            let e = cmc.push(&frame(0)[..9600], 80, 40).unwrap_err().to_string();
            assert!(e.contains("frame 4") && e.contains("previous"), "{e}");
            cmc.reset();
            assert!(cmc.push(&frame(0)[..9600], 80, 40).unwrap().is_none());
            // Frames are counted afresh after a reset.
            let e = cmc.push(&frame(0), 120, 80).unwrap_err().to_string();
            assert!(e.contains("frame 2") && e.contains("previous"), "{e}");
            assert_eq!(cmc.failures(), 0);
        }
        let mut none = CameraMotion::new(CmcMethod::None, &cfg).unwrap();
        assert!(none.push(&[], 0, 0).unwrap().is_none());
        assert_eq!(none.method(), CmcMethod::None);
    }

    /// A 120 x 80 RGB card of four soft blobs, rotated by `angle` radians about its centre.
    fn rotated(angle: f32) -> Vec<u8> {
        const BLOBS: [(f32, f32, f32); 4] = [
            (-30.0, -15.0, 1.0),
            (25.0, -10.0, -0.8),
            (-10.0, 20.0, 0.7),
            (35.0, 22.0, -0.6),
        ];
        let (sin, cos) = angle.sin_cos();
        (0..120 * 80)
            .flat_map(|i| {
                let (x, y) = ((i % 120) as f32 - 60.0, (i / 120) as f32 - 40.0);
                let (u, v) = (cos * x + sin * y, -sin * x + cos * y);
                let g: f32 = BLOBS
                    .iter()
                    .map(|&(bx, by, a)| a * (-((u - bx).powi(2) + (v - by).powi(2)) / 120.0).exp())
                    .sum();
                [(128.0 + 100.0 * g) as u8; 3]
            })
            .collect()
    }

    #[test]
    fn phase_refinement_and_failures() {
        // A 2 degree rotation: phase correlation alone sees no rotation, its ECC refinement
        // does.
        for refine in [false, true] {
            let cfg = CmcConfig {
                scale: 1.0,
                phase_refine: refine,
                ..Default::default()
            };
            let mut cmc = CameraMotion::new(CmcMethod::Phase, &cfg).unwrap();
            cmc.push(&rotated(0.0), 120, 80).unwrap();
            let m = cmc
                .push(&rotated(2f32.to_radians()), 120, 80)
                .unwrap()
                .unwrap();
            if refine {
                // Measured: sine 0.035113 against 0.034899.
                assert!((m.x_axis.y - 2f32.to_radians().sin()).abs() < 1e-3, "{m}");
            } else {
                assert_eq!((m.x_axis, m.y_axis), (glam::Vec3::X, glam::Vec3::Y), "{m}");
            }
        }
        // Flat frames: ECC cannot converge. Alone it gives the identity and counts a failure;
        // after phase correlation the phase shift stands and nothing is counted.
        let flat = vec![90u8; 120 * 80 * 3];
        let cfg = CmcConfig::default();
        let mut ecc = CameraMotion::new(CmcMethod::Ecc, &cfg).unwrap();
        let mut phase = CameraMotion::new(CmcMethod::Phase, &cfg).unwrap();
        for cmc in [&mut ecc, &mut phase] {
            assert!(cmc.push(&flat, 120, 80).unwrap().is_none());
        }
        for k in 1..=2 {
            assert_eq!(ecc.push(&flat, 120, 80).unwrap(), Some(Mat3::IDENTITY));
            assert_eq!(ecc.failures(), k);
            let m = phase.push(&flat, 120, 80).unwrap().unwrap();
            assert_eq!((m.x_axis, m.y_axis), (glam::Vec3::X, glam::Vec3::Y), "{m}");
            assert_eq!(phase.failures(), 0);
        }
    }
}
