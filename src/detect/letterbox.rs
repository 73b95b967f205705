//! Letterbox pre-processing, exactly as Ultralytics YOLOv8's `LetterBox` (with `auto=False`,
//! `scaleup=True`, `center=True`) followed by its `preprocess` (RGB, `/255`, HWC to CHW).
//!
//! The gain is `r = min(H/h, W/w)`, the content is resized to `(round(w r), round(h r))`
//! (Python's round, ties to even) with OpenCV's `INTER_LINEAR`: half-pixel centres
//! (`src = (dst + 0.5) / scale - 0.5`), indices clamped at the borders, no antialiasing.
//! The arithmetic is OpenCV's 8-bit fixed point (`resize.cpp`: 11-bit weights
//! `round(2048 w)`, integer horizontal pass, and the SIMD vertical pass
//! `((h0 >> 4) * b0 >> 16) + ((h1 >> 4) * b1 >> 16) + 2 >> 2`), which reproduces
//! `cv2.resize` bit for bit on downscales (upscales may differ by one grey level in a few
//! pixels where OpenCV's scalar tail rounds differently). Padding is grey 114, split as
//! `top = round(d - 0.1)`, `bottom = round(d + 0.1)` where `d` is half the padding (same for
//! left/right).
//!
//! The work is one independent function per output pixel ([`Letterbox::pixel`]), so that a
//! compute shader can mirror it one invocation per pixel.

use crate::{Error, Result};

/// Grey level of the letterbox padding.
pub const PAD_VALUE: u8 = 114;

/// Geometry of one letterbox: source image size, network input size, resized content size and
/// padding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Letterbox {
    /// Source image width in pixels.
    pub src_w: u32,
    /// Source image height in pixels.
    pub src_h: u32,
    /// Network input width.
    pub dst_w: u32,
    /// Network input height.
    pub dst_h: u32,
    /// Width of the resized content, `round(src_w * gain)`.
    pub new_w: u32,
    /// Height of the resized content, `round(src_h * gain)`.
    pub new_h: u32,
    /// Padding columns on the left (`right = dst_w - new_w - left`).
    pub left: u32,
    /// Padding rows on the top (`bottom = dst_h - new_h - top`).
    pub top: u32,
    /// Scale factor from source to network pixels, `min(dst_h / src_h, dst_w / src_w)`.
    pub gain: f64,
}

/// The two source samples of one output coordinate and their 11-bit weights (`round(2048 w)`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Tap {
    /// First source index.
    pub i0: usize,
    /// Second source index (`i0 + 1`, clamped).
    pub i1: usize,
    /// Weight of `i0`.
    pub w0: i32,
    /// Weight of `i1`.
    pub w1: i32,
}

impl Tap {
    /// The tap as the `vec4<i32>` the WGSL resize kernels read (`i0, i1, w0, w1`).
    pub(crate) fn words(self) -> [i32; 4] {
        [self.i0 as i32, self.i1 as i32, self.w0, self.w1]
    }
}

/// Python's `round` (ties to even) of `v`, as an integer clamped to `0..=max`.
fn py_round(v: f64, max: u32) -> u32 {
    v.round_ties_even().clamp(0.0, f64::from(max)) as u32
}

impl Letterbox {
    /// Letterbox geometry for a `src_w` x `src_h` image into a `dst_w` x `dst_h` input.
    pub fn new(src_w: u32, src_h: u32, dst_w: u32, dst_h: u32) -> Result<Self> {
        if src_w == 0 || src_h == 0 || dst_w == 0 || dst_h == 0 {
            return Err(Error::Invalid(format!(
                "letterbox: empty size {src_w}x{src_h} -> {dst_w}x{dst_h}"
            )));
        }
        let gain = (f64::from(dst_h) / f64::from(src_h)).min(f64::from(dst_w) / f64::from(src_w));
        let new_w = py_round(f64::from(src_w) * gain, dst_w).max(1);
        let new_h = py_round(f64::from(src_h) * gain, dst_h).max(1);
        let half_w = f64::from(dst_w - new_w) / 2.0;
        let half_h = f64::from(dst_h - new_h) / 2.0;
        Ok(Self {
            src_w,
            src_h,
            dst_w,
            dst_h,
            new_w,
            new_h,
            left: py_round(half_w - 0.1, dst_w - new_w),
            top: py_round(half_h - 0.1, dst_h - new_h),
            gain,
        })
    }

    /// Padding columns on the right.
    pub fn right(&self) -> u32 {
        self.dst_w - self.new_w - self.left
    }

    /// Padding rows at the bottom.
    pub fn bottom(&self) -> u32 {
        self.dst_h - self.new_h - self.top
    }

    /// The offsets that Ultralytics' `scale_boxes` subtracts before dividing by the gain:
    /// `round((dst - src * gain) / 2 - 0.1)` per axis (equal to `left`/`top` except in rare
    /// rounding cases, where Ultralytics also uses these).
    pub fn unpad_offsets(&self) -> (f32, f32) {
        let off = |dst: u32, src: u32| {
            ((f64::from(dst) - f64::from(src) * self.gain) / 2.0 - 0.1).round_ties_even() as f32
        };
        (off(self.dst_w, self.src_w), off(self.dst_h, self.src_h))
    }

    /// Maps an `xyxy` box from network-input pixels back to source pixels (subtract the
    /// padding, divide by the gain, clip to the image), as Ultralytics' `scale_boxes`.
    pub fn to_source(&self, b: [f32; 4]) -> [f32; 4] {
        let (ox, oy) = self.unpad_offsets();
        let g = self.gain as f32;
        let (w, h) = (self.src_w as f32, self.src_h as f32);
        [
            ((b[0] - ox) / g).clamp(0.0, w),
            ((b[1] - oy) / g).clamp(0.0, h),
            ((b[2] - ox) / g).clamp(0.0, w),
            ((b[3] - oy) / g).clamp(0.0, h),
        ]
    }

    /// OpenCV `INTER_LINEAR` taps for output coordinate `d` of an axis resized from `src` to
    /// `dst` samples: the two source indices and their 11-bit fixed-point weights.
    pub(crate) fn taps(d: u32, src: u32, dst: u32) -> Tap {
        Self::taps_with_scale(d, src, 1.0 / (f64::from(dst) / f64::from(src)))
    }

    /// [`Letterbox::taps`] for an explicit source-per-output `scale`, as `cv2.resize` uses
    /// when called with factors (`fx = 0.1` resizes with scale `1 / 0.1 = 10`, whatever the
    /// rounded output size).
    pub(crate) fn taps_with_scale(d: u32, src: u32, scale: f64) -> Tap {
        let f = ((f64::from(d) + 0.5) * scale - 0.5) as f32;
        let i = f.floor();
        let last = src as i64 - 1;
        let (i0, frac) = match i as i64 {
            i if i < 0 => (0, 0.0),
            i if i >= last => (last, 0.0),
            i => (i, f - f.floor()),
        };
        Tap {
            i0: i0 as usize,
            i1: (i0 + 1).min(last) as usize,
            w0: ((1.0 - frac) * 2048.0).round_ties_even() as i32,
            w1: (frac * 2048.0).round_ties_even() as i32,
        }
    }

    /// Content coordinates of network-input pixel `(x, y)`, `None` in the padding.
    fn content(&self, x: u32, y: u32) -> Option<(u32, u32)> {
        let (cx, cy) = (x.checked_sub(self.left)?, y.checked_sub(self.top)?);
        (cx < self.new_w && cy < self.new_h).then_some((cx, cy))
    }

    /// The RGB value of network-input pixel `(x, y)`: grey padding outside the content, else
    /// the bilinear sample of the tightly packed RGB8 source `rgb` (`src_w * src_h * 3` bytes,
    /// checked by [`Letterbox::fill_chw`]) in OpenCV's fixed-point arithmetic.
    pub fn pixel(&self, rgb: &[u8], x: u32, y: u32) -> [u8; 3] {
        match self.content(x, y) {
            Some((cx, cy)) => self.sample(
                rgb,
                Self::taps(cx, self.src_w, self.new_w),
                Self::taps(cy, self.src_h, self.new_h),
            ),
            None => [PAD_VALUE; 3],
        }
    }

    /// The fixed-point bilinear sample at column taps `tx` and row taps `ty`.
    fn sample(&self, rgb: &[u8], tx: Tap, ty: Tap) -> [u8; 3] {
        bilinear(rgb, self.src_w as usize * 3, tx, ty)
    }

    /// Letterboxes the RGB8 image `rgb` into `out`, the network input in CHW order
    /// (`3 * dst_h * dst_w` floats in `0..=1`, plane `c` holding channel `c` of RGB). Equal to
    /// [`Letterbox::pixel`] at every pixel; the taps are computed once per row and column.
    pub fn fill_chw(&self, rgb: &[u8], out: &mut [f32]) -> Result<()> {
        let src_len = self.src_w as usize * self.src_h as usize * 3;
        let plane = self.dst_w as usize * self.dst_h as usize;
        if rgb.len() != src_len || out.len() != 3 * plane {
            return Err(Error::Invalid(format!(
                "letterbox: buffers of {} and {} values, expected {src_len} (RGB {}x{}) and {}",
                rgb.len(),
                out.len(),
                self.src_w,
                self.src_h,
                3 * plane
            )));
        }
        let xs: Vec<Tap> = (0..self.new_w)
            .map(|d| Self::taps(d, self.src_w, self.new_w))
            .collect();
        let ys: Vec<Tap> = (0..self.new_h)
            .map(|d| Self::taps(d, self.src_h, self.new_h))
            .collect();
        for y in 0..self.dst_h {
            for x in 0..self.dst_w {
                let px = match self.content(x, y) {
                    Some((cx, cy)) => self.sample(rgb, xs[cx as usize], ys[cy as usize]),
                    None => [PAD_VALUE; 3],
                };
                let i = y as usize * self.dst_w as usize + x as usize;
                for (c, v) in px.iter().enumerate() {
                    out[c * plane + i] = f32::from(*v) / 255.0;
                }
            }
        }
        Ok(())
    }
}

/// OpenCV's 8-bit fixed-point bilinear sample of the RGB8 image `rgb` (rows `stride` bytes
/// apart) at column taps `tx` and row taps `ty`: the letterbox's and the ReID crops' resize.
pub(crate) fn bilinear(rgb: &[u8], stride: usize, tx: Tap, ty: Tap) -> [u8; 3] {
    let at = |yy: usize, xx: usize, c: usize| i32::from(rgb[yy * stride + xx * 3 + c]);
    let mut out = [0u8; 3];
    for (c, o) in out.iter_mut().enumerate() {
        let h0 = at(ty.i0, tx.i0, c) * tx.w0 + at(ty.i0, tx.i1, c) * tx.w1;
        let h1 = at(ty.i1, tx.i0, c) * tx.w0 + at(ty.i1, tx.i1, c) * tx.w1;
        let v = (((h0 >> 4) * ty.w0) >> 16) + (((h1 >> 4) * ty.w1) >> 16);
        *o = ((v + 2) >> 2).clamp(0, 255) as u8;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_hd_geometry() {
        let lb = Letterbox::new(1920, 1080, 640, 640).unwrap();
        assert_eq!((lb.new_w, lb.new_h, lb.left, lb.top), (640, 360, 0, 140));
        assert_eq!((lb.right(), lb.bottom()), (0, 140));
        assert_eq!(lb.unpad_offsets(), (0.0, 140.0));
    }

    #[test]
    fn odd_padding_goes_bottom_right() {
        // 810x1080 (bus.jpg): gain 640/1080, content 480x640, 80 columns each side.
        let lb = Letterbox::new(810, 1080, 640, 640).unwrap();
        assert_eq!(
            (lb.new_w, lb.new_h, lb.left, lb.right()),
            (480, 640, 80, 80)
        );
        // 100x51 -> gain 6.4, content 640x326.4 -> 326, padding 314 = 157 + 157.
        let lb = Letterbox::new(100, 51, 640, 640).unwrap();
        assert_eq!((lb.new_h, lb.top, lb.bottom()), (326, 157, 157));
        // 100x53 -> content 339.2 -> 339, padding 301: top 150, bottom 151.
        let lb = Letterbox::new(100, 53, 640, 640).unwrap();
        assert_eq!((lb.new_h, lb.top, lb.bottom()), (339, 150, 151));
    }

    #[test]
    fn content_size_rounds_half_to_even() {
        // Gain 64 / 128 = 0.5: 5 * 0.5 = 2.5 rounds to 2 (ties to even), as in Python.
        let lb = Letterbox::new(128, 5, 64, 64).unwrap();
        assert_eq!((lb.new_w, lb.new_h), (64, 2));
    }

    #[test]
    fn empty_sizes_and_bad_buffers_are_errors() {
        assert!(Letterbox::new(0, 10, 640, 640).is_err());
        let lb = Letterbox::new(4, 4, 8, 8).unwrap();
        assert!(lb.fill_chw(&[0; 47], &mut [0.0; 192]).is_err());
        assert!(lb.fill_chw(&[0; 48], &mut [0.0; 191]).is_err());
    }

    #[test]
    fn grey_padding_and_identity_copy() {
        // A 4x2 image into 4x4: gain 1, one grey row above and below, exact copy inside.
        let rgb: Vec<u8> = (0..24).map(|v| v * 10).collect();
        let lb = Letterbox::new(4, 2, 4, 4).unwrap();
        assert_eq!((lb.top, lb.bottom(), lb.new_w), (1, 1, 4));
        let mut out = vec![0.0; 48];
        lb.fill_chw(&rgb, &mut out).unwrap();
        assert_eq!(out[0], 114.0 / 255.0); // R of (0, 0): padding
        assert_eq!(out[16 + 15], 114.0 / 255.0); // G of (3, 3): padding
        assert_eq!(out[4 + 1], 30.0 / 255.0); // R of (1, 1) = source (1, 0) red
        assert_eq!(out[32 + 8 + 3], 230.0 / 255.0); // B of (3, 2) = source (3, 1) blue
    }

    #[test]
    fn bilinear_matches_hand_computation() {
        // A 3x3 single-value-per-pixel image (R = G = B) downscaled to 2x2 in a 2x2 input.
        let vals = [0u8, 30, 60, 90, 120, 150, 180, 210, 240];
        let rgb: Vec<u8> = vals.iter().flat_map(|v| [*v; 3]).collect();
        let lb = Letterbox::new(3, 3, 2, 2).unwrap();
        // Output (0, 0): src = (0 + 0.5) * 1.5 - 0.5 = 0.25 on both axes.
        // top = 0 * 0.75 + 30 * 0.25 = 7.5, bottom = 90 * 0.75 + 120 * 0.25 = 97.5,
        // value = 7.5 * 0.75 + 97.5 * 0.25 = 30 -> 30.
        assert_eq!(lb.pixel(&rgb, 0, 0), [30; 3]);
        // Output (1, 1): src = 1.75 -> taps 1 and 2 with weight 0.75:
        // top = 120 * 0.25 + 150 * 0.75 = 142.5, bottom = 210 * 0.25 + 240 * 0.75 = 232.5,
        // value = 142.5 * 0.25 + 232.5 * 0.75 = 210.
        assert_eq!(lb.pixel(&rgb, 1, 1), [210; 3]);
        // Output (1, 0): x = 1.75, y = 0.25: top = 52.5, bottom = 142.5 -> 75.
        assert_eq!(lb.pixel(&rgb, 1, 0), [75; 3]);
    }

    #[test]
    fn matches_cv2_resize_bit_for_bit() {
        // cv2.resize(img, (4, 2), interpolation=cv2.INTER_LINEAR) on a 5x3 RGB image
        // (opencv-python 4.x), where float bilinear would give 107, 71 and 108 for the
        // 13th, 17th and 18th values.
        let rgb: Vec<u8> = (0..45u32).map(|i| (i * 37 % 251) as u8).collect();
        let cv2: [u8; 24] = [
            27, 64, 101, 142, 109, 146, 124, 91, 128, 192, 174, 47, 106, 120, 157, 151, 70, 107,
            133, 170, 89, 107, 89, 103,
        ];
        let lb = Letterbox::new(5, 3, 4, 4).unwrap();
        assert_eq!((lb.new_w, lb.new_h, lb.top), (4, 2, 1));
        let mut got = Vec::new();
        for y in 0..2 {
            for x in 0..4 {
                got.extend(lb.pixel(&rgb, x, y + 1));
            }
        }
        assert_eq!(got, cv2);
    }

    #[test]
    fn fill_chw_equals_pixel_everywhere() {
        let rgb: Vec<u8> = (0..37 * 23 * 3u32).map(|i| (i * 97 % 256) as u8).collect();
        for (dw, dh) in [(64, 64), (32, 96), (20, 10)] {
            let lb = Letterbox::new(37, 23, dw, dh).unwrap();
            let mut out = vec![0.0; 3 * (dw * dh) as usize];
            lb.fill_chw(&rgb, &mut out).unwrap();
            let plane = (dw * dh) as usize;
            for y in 0..dh {
                for x in 0..dw {
                    let i = (y * dw + x) as usize;
                    let px = lb.pixel(&rgb, x, y);
                    for c in 0..3 {
                        assert_eq!(out[c * plane + i], f32::from(px[c]) / 255.0);
                    }
                }
            }
        }
    }

    #[test]
    fn upscale_clamps_at_borders() {
        // 2x1 image [10, 50] upscaled x4 into 8x8: row 0 of the content samples
        // src x = (d + 0.5) / 4 - 0.5: -0.375 (clamped: 10), 0.125 -> 15, 0.375 -> 25,
        // 1.375 (clamped: 50).
        let rgb = [10u8, 10, 10, 50, 50, 50];
        let lb = Letterbox::new(2, 1, 8, 8).unwrap();
        assert_eq!((lb.new_w, lb.new_h, lb.top), (8, 4, 2));
        assert_eq!(lb.pixel(&rgb, 0, 2), [10; 3]);
        assert_eq!(lb.pixel(&rgb, 1, 2), [10; 3]);
        assert_eq!(lb.pixel(&rgb, 2, 2), [15; 3]);
        assert_eq!(lb.pixel(&rgb, 3, 2), [25; 3]);
        assert_eq!(lb.pixel(&rgb, 7, 5), [50; 3]);
        assert_eq!(lb.pixel(&rgb, 7, 6), [PAD_VALUE; 3]);
    }

    #[test]
    fn boxes_back_to_source() {
        let lb = Letterbox::new(1920, 1080, 640, 640).unwrap();
        let b = lb.to_source([10.0, 150.0, 20.0, 600.0]);
        let want = [30.0, 30.0, 60.0, 1080.0];
        assert!(
            b.iter().zip(want).all(|(a, w)| (a - w).abs() < 1e-3),
            "{b:?}"
        );
    }
}
