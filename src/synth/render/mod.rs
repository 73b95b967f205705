//! Draws simulated frames as pictures: a paved ground (tiles with grout and grain) fixed in the
//! scene, so it moves with the camera, and every person as a simple figure (shadow, legs, shirt,
//! arms, head) drawn back to front (smaller bottom edge first), legs swinging as they walk. The figures fill their
//! ground-truth boxes, so trackers' annotated output can be shown on the frames.

use std::collections::HashMap;

use image::RgbImage;

mod figure;

use super::SynthFrame;
use super::camera::Affine;
use super::rng::mix64;
use crate::{Error, Result};
use figure::figure;

/// Largest image drawn (pixels).
pub const MAX_PIXELS: u64 = 50_000_000;
/// Paving tile size in scene pixels.
const TILE: f64 = 48.0;

/// Frame renderer: follows the camera through the frames' warps.
#[derive(Debug, Clone)]
pub struct Renderer {
    width: u32,
    height: u32,
    quality: u8,
    pose: Affine,
    /// Per person: distance walked (scene pixels) and last scene position, for the gait.
    gait: HashMap<u64, (f64, [f64; 2])>,
}

/// A value in `0..n` from the high bits of `h`.
fn below(h: u64, n: u64) -> u64 {
    ((h >> 32) * n) >> 32
}

/// `v.floor()` as an integer, without a libm call.
fn floor(v: f64) -> i64 {
    let i = v as i64;
    if (i as f64) > v { i - 1 } else { i }
}

fn hash2(a: i64, b: i64, salt: u64) -> u64 {
    mix64((a as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ mix64(b as u64 ^ salt))
}

impl Renderer {
    /// A renderer for `width` x `height` frames, JPEG `quality` 1..=100.
    pub fn new(width: u32, height: u32, quality: u8) -> Result<Renderer> {
        if width as u64 * height as u64 > MAX_PIXELS {
            return Err(Error::Invalid(format!(
                "cannot render {width}x{height} frames (more than {MAX_PIXELS} pixels)"
            )));
        }
        if !(1..=100).contains(&quality) {
            return Err(Error::Invalid(format!(
                "JPEG quality must be in 1..=100, got {quality}"
            )));
        }
        Ok(Renderer {
            width,
            height,
            quality,
            pose: Affine::IDENTITY,
            gait: HashMap::new(),
        })
    }

    /// Draws frame `f` (frames must come in order: the camera pose accumulates their warps;
    /// use [`Renderer::advance`] for frames that are not drawn).
    pub fn render(&mut self, f: &SynthFrame) -> RgbImage {
        let phases = self.advance(f);
        let mut img = RgbImage::new(self.width, self.height);
        self.background(&mut img);
        let mut order: Vec<usize> = (0..f.gt.len()).collect();
        let bottom = |i: usize| f.gt[i].tlwh[1] + f.gt[i].tlwh[3];
        order.sort_by(|&a, &b| bottom(a).total_cmp(&bottom(b)).then(a.cmp(&b)));
        for i in order {
            let g = &f.gt[i];
            figure(&mut img, g.id, g.tlwh, phases[i]);
        }
        img
    }

    /// Follows frame `f` without drawing it (camera pose and gaits), as [`Renderer::render`]
    /// does before it draws; returns each person's leg phase in `f.gt` order.
    pub fn advance(&mut self, f: &SynthFrame) -> Vec<f32> {
        self.pose = if f.frame <= 1 {
            Affine::IDENTITY
        } else {
            Affine::from_warp(&f.warp).after(&self.pose)
        };
        // Legs swing with the distance walked: one stride per 0.5 body height.
        let inv = self.pose.inverse();
        let scale = self.pose.scale().max(1e-9);
        let mut gait = HashMap::with_capacity(f.gt.len());
        let mut phases = Vec::with_capacity(f.gt.len());
        for g in &f.gt {
            let [x, y, w, h] = g.tlwh.map(f64::from);
            let pos = {
                let (wx, wy) = inv.apply(x + w / 2.0, y + h);
                [wx, wy]
            };
            let walked = self
                .gait
                .get(&g.id)
                .map_or(0.0, |&(d, p)| d + (pos[0] - p[0]).hypot(pos[1] - p[1]));
            gait.insert(g.id, (walked, pos));
            let offset = (mix64(g.id) >> 40) as f64 / (1u64 << 24) as f64;
            let phase = std::f64::consts::PI * (walked * scale / (0.5 * h.max(1.0)) + offset);
            phases.push(phase.sin().abs() as f32);
        }
        self.gait = gait;
        phases
    }

    /// [`Renderer::render`] encoded as JPEG (libjpeg-turbo through `mozjpeg`, baseline,
    /// 4:2:0).
    pub fn render_jpeg(&mut self, f: &SynthFrame) -> Result<Vec<u8>> {
        let img = self.render(f);
        encode_jpeg(&img, self.quality).map_err(|msg| Error::Image {
            path: format!("frame {}", f.frame).into(),
            msg,
        })
    }

    fn background(&self, img: &mut RgbImage) {
        let inv = self.pose.inverse().0;
        let w = self.width as usize;
        for (y, row) in img.chunks_exact_mut(w * 3).enumerate() {
            let yc = y as f64 + 0.5;
            let (mut wx, mut wy) = (
                inv[0][0] * 0.5 + inv[0][1] * yc + inv[0][2],
                inv[1][0] * 0.5 + inv[1][1] * yc + inv[1][2],
            );
            let mut tile = ((i64::MIN, i64::MIN), 0u64);
            let mut grain = ((i64::MIN, i64::MIN), 0u64);
            for px in row.chunks_exact_mut(3) {
                let ty = floor(wy / TILE);
                let shift = if ty & 1 == 1 { TILE / 2.0 } else { 0.0 };
                let tx = floor((wx + shift) / TILE);
                let fx = wx + shift - tx as f64 * TILE;
                let fy = wy - ty as f64 * TILE;
                let c = if fx < 2.5 || fy < 2.5 {
                    [92, 90, 86]
                } else {
                    // Hashes change only from tile to tile and from grain cell to grain cell.
                    if (tx, ty) != tile.0 {
                        tile = ((tx, ty), below(hash2(tx, ty, 1), 40));
                    }
                    let cell = (floor(wx * 0.25), floor(wy * 0.25));
                    if cell != grain.0 {
                        grain = (cell, below(hash2(cell.0, cell.1, 2), 17));
                    }
                    let base = 142 + tile.1 + grain.1;
                    [base + 12, base + 6, base - 6].map(|v| v.min(255) as u8)
                };
                px.copy_from_slice(&c);
                wx += inv[0][0];
                wy += inv[1][0];
            }
        }
    }
}

/// Encodes `img` as a baseline JPEG with libjpeg's fastest settings. Fatal libjpeg errors
/// unwind out of the C code (`mozjpeg-sys` is built with `-fexceptions`) and are caught here.
fn encode_jpeg(img: &RgbImage, quality: u8) -> std::result::Result<Vec<u8>, String> {
    let run = || -> std::io::Result<Vec<u8>> {
        let mut comp = mozjpeg::Compress::new(mozjpeg::ColorSpace::JCS_RGB);
        comp.set_size(img.width() as usize, img.height() as usize);
        comp.set_fastest_defaults();
        comp.set_quality(f32::from(quality));
        let mut started = comp.start_compress(Vec::new())?;
        started.write_scanlines(img.as_raw())?;
        started.finish()
    };
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(run)) {
        Ok(result) => result.map_err(|e| format!("libjpeg: {e}")),
        Err(payload) => Err(payload
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "libjpeg failed".into())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::GtBox;

    #[test]
    fn figures_cover_their_boxes_and_the_ground_moves() {
        let frame = |n: u32, dx: f32| SynthFrame {
            frame: n,
            gt: vec![GtBox {
                id: 3,
                tlwh: [100.0, 50.0, 40.0, 100.0],
                visibility: 1.0,
            }],
            det_tlwh: vec![],
            det_scores: vec![],
            det_ids: vec![],
            embeddings: vec![],
            warp: glam::Mat3::from_translation(glam::vec2(dx, 0.0)),
        };
        let mut r = Renderer::new(320, 240, 90).unwrap();
        let a = r.render(&frame(1, 0.0));
        let b = r.render(&frame(2, 7.0));
        // The shirt is not the ground colour; the ground shifts by the warp's 7 pixels.
        assert_ne!(a.get_pixel(120, 80), a.get_pixel(250, 200));
        for (x, y) in [(200, 200), (250, 30), (10, 230)] {
            assert_eq!(a.get_pixel(x, y), b.get_pixel(x + 7, y));
        }
        let jpeg = r.render_jpeg(&frame(3, 0.0)).unwrap();
        let back = crate::io::images::decode_image(&jpeg, crate::io::JpegDecoder::Image).unwrap();
        let drawn = r.render(&frame(4, 0.0));
        assert_eq!(back.dimensions(), (320, 240));
        let err: f64 = back
            .as_raw()
            .iter()
            .zip(drawn.as_raw())
            .map(|(&a, &b)| (a as f64 - b as f64).abs())
            .sum::<f64>()
            / back.as_raw().len() as f64;
        assert!(err < 6.0, "mean JPEG error {err}");
        assert!(Renderer::new(100_000, 100_000, 90).is_err());
    }
}
