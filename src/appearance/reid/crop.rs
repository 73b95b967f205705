//! ReID crops, the CPU reference of `shaders/reid_crop.wgsl`: each box is clipped to the
//! image with its corners rounded outwards to whole pixels (`floor` of the top-left, `ceil` of
//! the bottom-right, as the crops `img[y0:y1, x0:x1]` of BoxMOT and StrongSORT's OSNet
//! pipelines), resized to the model's `W x H` with OpenCV's `INTER_LINEAR` in its 8-bit fixed
//! point (the taps of [`crate::detect::Letterbox`], so `cv2.resize` of the crop is
//! reproduced) and normalised per channel, `(v / 255 - mean) / std` (torchreid's ImageNet
//! statistics by default), into one `[3, H, W]` block of the batch tensor per box.
//!
//! The normalisation goes through a 256-entry table per channel ([`NormTable`]) that the GPU
//! kernel receives as is, so both paths produce the same floats from the same 8-bit samples.

use crate::detect::letterbox::{Letterbox, Tap, bilinear};
use crate::{Error, Result};

/// torchreid's ImageNet mean, RGB.
pub const IMAGENET_MEAN: [f32; 3] = [0.485, 0.456, 0.406];
/// torchreid's ImageNet standard deviation, RGB.
pub const IMAGENET_STD: [f32; 3] = [0.229, 0.224, 0.225];

/// The pixels `[x0, x1) x [y0, y1)` a box is cropped from; never empty.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CropRect {
    /// First column.
    pub x0: u32,
    /// First row.
    pub y0: u32,
    /// One past the last column.
    pub x1: u32,
    /// One past the last row.
    pub y1: u32,
}

impl CropRect {
    /// The crop of box `tlwh` (top-left x, y, width, height in pixels) in a `width x height`
    /// image: clipped to the image, `floor` of the top-left and `ceil` of the bottom-right
    /// corner. A box that is degenerate or wholly outside still gets the (at least 1 x 1)
    /// strip of the image nearest to it, so that every detection has an embedding; a
    /// non-finite box or an empty image is an error naming the box.
    pub fn new(tlwh: [f32; 4], width: u32, height: u32) -> Result<Self> {
        if width == 0 || height == 0 || tlwh.iter().any(|v| !v.is_finite()) {
            return Err(Error::Invalid(format!(
                "ReID crop: box {tlwh:?} in a {width}x{height} image"
            )));
        }
        let axis = |start: f32, len: f32, size: u32| {
            let max = f64::from(size);
            let lo = f64::from(start).floor().clamp(0.0, max - 1.0);
            let hi = f64::from(start + len.max(0.0)).ceil().clamp(lo + 1.0, max);
            (lo as u32, hi as u32)
        };
        let (x0, x1) = axis(tlwh[0], tlwh[2], width);
        let (y0, y1) = axis(tlwh[1], tlwh[3], height);
        Ok(Self { x0, y0, x1, y1 })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }

    /// Resize taps of output column `d` of `out_w`, in image columns.
    pub(crate) fn x_tap(&self, d: u32, out_w: u32) -> Tap {
        offset(Letterbox::taps(d, self.width(), out_w), self.x0)
    }

    /// Resize taps of output row `d` of `out_h`, in image rows.
    pub(crate) fn y_tap(&self, d: u32, out_h: u32) -> Tap {
        offset(Letterbox::taps(d, self.height(), out_h), self.y0)
    }
}

fn offset(t: Tap, by: u32) -> Tap {
    Tap {
        i0: t.i0 + by as usize,
        i1: t.i1 + by as usize,
        ..t
    }
}

/// `(v / 255 - mean[c]) / std[c]` for every 8-bit value `v` of each channel `c`.
#[derive(Debug, Clone, PartialEq)]
pub struct NormTable(pub [[f32; 256]; 3]);

impl NormTable {
    /// The table for per-channel `mean` and `std` (RGB, on the `0..=1` scale).
    pub fn new(mean: [f32; 3], std: [f32; 3]) -> Self {
        let mut t = [[0.0f32; 256]; 3];
        for (c, row) in t.iter_mut().enumerate() {
            for (v, e) in row.iter_mut().enumerate() {
                *e = (v as f32 / 255.0 - mean[c]) / std[c];
            }
        }
        Self(t)
    }
}

impl Default for NormTable {
    /// torchreid's ImageNet statistics.
    fn default() -> Self {
        Self::new(IMAGENET_MEAN, IMAGENET_STD)
    }
}

/// Checks that `rgb` holds a tightly packed `width x height` RGB8 image.
pub(crate) fn check_frame(rgb: &[u8], width: u32, height: u32) -> Result<()> {
    let want = width as usize * height as usize * 3;
    if rgb.len() != want || want == 0 {
        return Err(Error::Invalid(format!(
            "ReID crop: frame buffer of {} bytes, expected {want} (RGB {width}x{height})",
            rgb.len()
        )));
    }
    Ok(())
}

/// Crops `rect` out of the RGB8 image `rgb` (`width` pixels per row), resizes it to
/// `out_w x out_h` and writes it normalised into `out` (`3 * out_h * out_w` floats, CHW).
pub fn fill_crop(
    rgb: &[u8],
    width: u32,
    rect: &CropRect,
    (out_w, out_h): (u32, u32),
    table: &NormTable,
    out: &mut [f32],
) {
    let stride = width as usize * 3;
    let plane = out_w as usize * out_h as usize;
    let xs: Vec<Tap> = (0..out_w).map(|d| rect.x_tap(d, out_w)).collect();
    for y in 0..out_h {
        let ty = rect.y_tap(y, out_h);
        let row = y as usize * out_w as usize;
        for (x, &tx) in xs.iter().enumerate() {
            let px = bilinear(rgb, stride, tx, ty);
            for c in 0..3 {
                out[c * plane + row + x] = table.0[c][usize::from(px[c])];
            }
        }
    }
}

/// The batch tensor `[boxes, 3, out_h, out_w]` of the crops of `boxes` (tlwh) in the RGB8
/// frame `rgb`, written into `out` (resized to fit).
pub fn fill_batch(
    rgb: &[u8],
    (width, height): (u32, u32),
    boxes: &[[f32; 4]],
    out_size: (u32, u32),
    table: &NormTable,
    out: &mut Vec<f32>,
) -> Result<()> {
    check_frame(rgb, width, height)?;
    let per_box = 3 * out_size.0 as usize * out_size.1 as usize;
    let rects = boxes
        .iter()
        .map(|&b| CropRect::new(b, width, height))
        .collect::<Result<Vec<_>>>()?;
    out.resize(per_box * boxes.len(), 0.0);
    for (rect, chunk) in rects.iter().zip(out.chunks_exact_mut(per_box)) {
        fill_crop(rgb, width, rect, out_size, table, chunk);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rects_round_outwards_and_clip() {
        let r = CropRect::new([10.2, 5.7, 20.1, 30.0], 100, 50).unwrap();
        assert_eq!((r.x0, r.y0, r.x1, r.y1), (10, 5, 31, 36));
        let r = CropRect::new([-5.0, -3.0, 200.0, 80.0], 100, 50).unwrap();
        assert_eq!((r.x0, r.y0, r.x1, r.y1), (0, 0, 100, 50));
        // Degenerate and outside boxes keep one pixel.
        let r = CropRect::new([40.5, 20.5, 0.0, -3.0], 100, 50).unwrap();
        assert_eq!((r.x0, r.y0, r.x1, r.y1), (40, 20, 41, 21));
        let r = CropRect::new([150.0, 70.0, 10.0, 10.0], 100, 50).unwrap();
        assert_eq!((r.x0, r.y0, r.x1, r.y1), (99, 49, 100, 50));
        assert!(CropRect::new([f32::NAN, 0.0, 1.0, 1.0], 100, 50).is_err());
        assert!(CropRect::new([0.0, 0.0, 1.0, 1.0], 0, 50).is_err());
    }

    #[test]
    fn norm_table_is_imagenet() {
        let t = NormTable::default();
        assert!((t.0[0][0] - (-0.485 / 0.229)).abs() < 1e-6);
        assert!((t.0[2][255] - (1.0 - 0.406) / 0.225).abs() < 1e-6);
    }

    #[test]
    fn identity_crop_copies_pixels() {
        // A 4x2 crop resized to 4x2 is a copy of the pixels.
        let (w, h) = (6u32, 3u32);
        let rgb: Vec<u8> = (0..w * h * 3).map(|i| (i * 7 % 256) as u8).collect();
        let rect = CropRect::new([1.0, 1.0, 4.0, 2.0], w, h).unwrap();
        let t = NormTable::new([0.0; 3], [1.0; 3]);
        let mut out = vec![0.0; 3 * 8];
        fill_crop(&rgb, w, &rect, (4, 2), &t, &mut out);
        for y in 0..2 {
            for x in 0..4 {
                for c in 0..3 {
                    let src = rgb[((y + 1) * w as usize + x + 1) * 3 + c];
                    assert_eq!(out[c * 8 + y * 4 + x], f32::from(src) / 255.0);
                }
            }
        }
    }

    #[test]
    fn upscale_of_one_pixel_is_flat() {
        let (w, h) = (3u32, 3u32);
        let mut rgb = vec![0u8; 27];
        rgb[12..15].copy_from_slice(&[10, 200, 77]);
        let rect = CropRect::new([1.0, 1.0, 1.0, 1.0], w, h).unwrap();
        let t = NormTable::new([0.0; 3], [1.0; 3]);
        let mut out = vec![0.0; 3 * 16 * 8];
        fill_crop(&rgb, w, &rect, (8, 16), &t, &mut out);
        for (c, want) in [10u8, 200, 77].into_iter().enumerate() {
            assert!(
                out[c * 128..(c + 1) * 128]
                    .iter()
                    .all(|&v| v == f32::from(want) / 255.0)
            );
        }
    }

    #[test]
    fn batch_checks_the_frame() {
        let mut out = Vec::new();
        let t = NormTable::default();
        let err = fill_batch(&[0; 5], (2, 2), &[[0.0; 4]], (4, 8), &t, &mut out);
        assert!(err.unwrap_err().to_string().contains("expected 12"));
        fill_batch(&[0; 12], (2, 2), &[], (4, 8), &t, &mut out).unwrap();
        assert!(out.is_empty());
    }
}
