//! The streaming simulator: advances the crowd and the camera one frame at a time, projects the
//! people into the image, computes their visibility and runs the detector. Memory holds the
//! current state only, never past frames.

use super::camera::{Affine, Camera};
use super::config::SynthConfig;
use super::crowd::{Body, Crowd};
use super::detector::{Detector, FrameDetections};
use super::{GtBox, SynthFrame, occlusion};
use crate::Result;

/// Produces frames `1..=cfg.frames` of a configuration, one per [`Simulator::next_frame`].
#[derive(Debug, Clone)]
pub struct Simulator {
    cfg: SynthConfig,
    width: u32,
    height: u32,
    frame: u32,
    crowd: Crowd,
    camera: Camera,
    detector: Detector,
    prev_pose: Affine,
    bodies: Vec<Body>,
}

impl Simulator {
    /// Validates `cfg` (see [`SynthConfig::validate`]) and sets up the scene at frame 0.
    pub fn new(cfg: &SynthConfig) -> Result<Self> {
        cfg.validate()?;
        let (width, height) = cfg.scene_size()?;
        let camera = Camera::new(cfg.camera, cfg.seed, cfg.fps, width, height);
        let crowd = Crowd::new(
            &cfg.crowd,
            cfg.objects,
            cfg.seed,
            cfg.fps,
            [width as f64, height as f64],
            camera.reach(),
        );
        let detector = Detector::new(
            &cfg.detector,
            cfg.seed,
            cfg.embedding_dim,
            (cfg.crowd.min_height, cfg.crowd.max_height),
            cfg.crowd.aspect,
        );
        Ok(Self {
            cfg: cfg.clone(),
            width,
            height,
            frame: 0,
            crowd,
            camera,
            detector,
            prev_pose: Affine::IDENTITY,
            bodies: Vec::new(),
        })
    }

    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The configuration being simulated.
    pub fn config(&self) -> &SynthConfig {
        &self.cfg
    }

    /// The number of the last frame produced (0 before the first).
    pub fn frame(&self) -> u32 {
        self.frame
    }

    /// The next frame, or `None` after frame `cfg.frames`.
    pub fn next_frame(&mut self) -> Option<SynthFrame> {
        if self.frame >= self.cfg.frames {
            return None;
        }
        self.frame += 1;
        if self.frame > 1 {
            self.crowd.step();
        }
        let pose = self.camera.next_pose();
        let warp = if self.frame == 1 {
            Affine::IDENTITY
        } else {
            pose.after(&self.prev_pose.inverse())
        };
        self.prev_pose = pose;
        self.crowd.bodies(&mut self.bodies);
        let (w, h) = (self.width as f32, self.height as f32);
        let s = pose.scale();
        let mut seen: Vec<(u64, usize, [f32; 4])> = self
            .bodies
            .iter()
            .filter_map(|b| {
                let (cx, cy) = pose.apply(b.centre[0], b.centre[1]);
                let (bw, bh) = (b.size[0] * s, b.size[1] * s);
                let tlwh = [
                    (cx - bw / 2.0) as f32,
                    (cy - bh / 2.0) as f32,
                    bw as f32,
                    bh as f32,
                ];
                let inside = tlwh[0] < w
                    && tlwh[1] < h
                    && tlwh[0] + tlwh[2] > 0.0
                    && tlwh[1] + tlwh[3] > 0.0;
                inside.then_some((b.id, b.slot, tlwh))
            })
            .collect();
        seen.sort_unstable_by_key(|p| p.0);
        let boxes: Vec<[f32; 4]> = seen.iter().map(|p| p.2).collect();
        let vis = occlusion::visibility(&boxes, self.width, self.height);
        let gt: Vec<GtBox> = seen
            .iter()
            .zip(&vis)
            .map(|(p, &v)| GtBox {
                id: p.0,
                tlwh: p.2,
                visibility: v,
            })
            .collect();
        let slots: Vec<usize> = seen.iter().map(|p| p.1).collect();
        let mut dets = FrameDetections::default();
        self.detector.detect(
            self.frame,
            &gt,
            &slots,
            [self.width, self.height],
            &mut dets,
        );
        Some(SynthFrame {
            frame: self.frame,
            gt,
            det_tlwh: dets.tlwh,
            det_scores: dets.scores,
            det_ids: dets.ids,
            embeddings: dets.embeddings,
            warp: warp.to_warp(),
        })
    }
}

impl Iterator for Simulator {
    type Item = SynthFrame;

    fn next(&mut self) -> Option<SynthFrame> {
        self.next_frame()
    }
}
