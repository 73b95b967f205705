//! Frame preparation for camera-motion estimation, as StrongSORT's ECC helper does it
//! (Du 2023, `ECC()` in its `opts`/`ecc` script): grey conversion by OpenCV's
//! `cvtColor(BGR2GRAY)` fixed point (`(4899 R + 9617 G + 1868 B + 8192) >> 14`), then
//! `cv2.resize(grey, (0, 0), fx=scale, fy=scale, INTER_LINEAR)`: output size
//! `round(w * scale)` (ties to even) and source-per-output scale `1 / scale`, with the
//! 8-bit fixed-point taps of [`crate::detect::letterbox`] (bit-exact with OpenCV on
//! downscales).
//!
//! Only the source pixels that the bilinear taps read are converted to grey, so a 1920x1080
//! frame costs about 80 000 grey conversions at scale 0.1 instead of two million.
//!
//! That resize reads 2 of every 10 source pixels per axis at scale 0.1, so the small image
//! aliases: a sub-pixel camera shift changes it unevenly and ECC is biased by up to about a
//! full-resolution pixel on sharp footage. [`Resize::Area`] averages the whole footprint of
//! each output pixel instead (box filter with fractional edge weights over OpenCV's
//! `INTER_AREA` footprints, in `f32`: not bit-exact), at the cost of converting every pixel.

use crate::detect::letterbox::{Letterbox, Tap};
use crate::{Error, Result};

/// A single-channel `f32` image, row-major, values `0..=255` (grey levels).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GreyImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` grey levels.
    pub pixels: Vec<f32>,
}

/// How the grey frame is reduced to the estimation scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Resize {
    /// `cv2.resize(.., INTER_LINEAR)`, bit-exact (StrongSORT).
    #[default]
    Linear,
    /// Area averaging (anti-aliased).
    Area,
}

impl std::fmt::Display for Resize {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Resize::Linear => "linear",
            Resize::Area => "area",
        })
    }
}

impl std::str::FromStr for Resize {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "linear" => Ok(Resize::Linear),
            "area" => Ok(Resize::Area),
            _ => Err(format!("unknown resize {s:?} (linear, area)")),
        }
    }
}

/// OpenCV's fixed-point BT.601 luma of one RGB pixel.
#[inline]
fn grey(rgb: &[u8], i: usize) -> i32 {
    (i32::from(rgb[i]) * 4899 + i32::from(rgb[i + 1]) * 9617 + i32::from(rgb[i + 2]) * 1868 + 8192)
        >> 14
}

/// The size `cv2.resize(.., fx=scale, fy=scale)` gives a `len`-sample axis, at least 1.
fn scaled_len(len: usize, scale: f64) -> usize {
    ((len as f64) * scale).round_ties_even().max(1.0) as usize
}

/// Converts the tightly packed RGB8 frame `rgb` (`width * height * 3` bytes) to grey and
/// resizes it by `scale` (`1.0` keeps the size) with `resize`, writing the result into `out`
/// (its buffer is reused). Errors on a buffer of the wrong length, an empty frame, or a scale
/// outside `(0, 1]`.
pub fn prepare_grey(
    rgb: &[u8],
    width: usize,
    height: usize,
    scale: f64,
    resize: Resize,
    out: &mut GreyImage,
) -> Result<()> {
    if width == 0 || height == 0 || rgb.len() != width * height * 3 {
        return Err(Error::Invalid(format!(
            "camera motion: an RGB frame of {width}x{height} needs {} bytes, got {}",
            width * height * 3,
            rgb.len()
        )));
    }
    if scale == 0.0 || !(0.0..=1.0).contains(&scale) {
        return Err(Error::Invalid(format!(
            "camera motion: scale {scale} is outside (0, 1]"
        )));
    }
    out.pixels.clear();
    if scale == 1.0 {
        (out.width, out.height) = (width, height);
        out.pixels
            .extend((0..width * height).map(|i| grey(rgb, 3 * i) as f32));
        return Ok(());
    }
    if resize == Resize::Area {
        area(rgb, (width, height), scale, out);
        return Ok(());
    }
    let (nw, nh) = (scaled_len(width, scale), scaled_len(height, scale));
    let axis = |n: usize, len: usize| -> Vec<Tap> {
        (0..n as u32)
            .map(|d| Letterbox::taps_with_scale(d, len as u32, 1.0 / scale))
            .collect()
    };
    let (xs, ys) = (axis(nw, width), axis(nh, height));
    let stride = width * 3;
    (out.width, out.height) = (nw, nh);
    out.pixels.reserve(nw * nh);
    for ty in &ys {
        let (r0, r1) = (ty.i0 * stride, ty.i1 * stride);
        for tx in &xs {
            let (c0, c1) = (tx.i0 * 3, tx.i1 * 3);
            let h0 = grey(rgb, r0 + c0) * tx.w0 + grey(rgb, r0 + c1) * tx.w1;
            let h1 = grey(rgb, r1 + c0) * tx.w0 + grey(rgb, r1 + c1) * tx.w1;
            let v = (((h0 >> 4) * ty.w0) >> 16) + (((h1 >> 4) * ty.w1) >> 16);
            out.pixels.push(((v + 2) >> 2).clamp(0, 255) as f32);
        }
    }
    Ok(())
}

/// `(source index, weight)` pairs of each of the `n` outputs of a `len`-sample axis reduced by
/// `scale`, as OpenCV's `INTER_AREA` forms them: output `d`'s footprint is
/// `[d, d + 1) / scale`, cut at `len`, and each source sample weighs its overlap with the
/// footprint divided by the footprint's (cut) length.
fn area_taps(len: usize, n: usize, scale: f64) -> Vec<Vec<(usize, f32)>> {
    let step = 1.0 / scale;
    (0..n)
        .map(|d| {
            let (a, b) = (d as f64 * step, ((d + 1) as f64 * step).min(len as f64));
            (a.floor() as usize..(b.ceil() as usize).min(len))
                // Every sample in the range overlaps the footprint: `i < b` and `a < i + 1`.
                .map(|i| {
                    let cover = b.min(i as f64 + 1.0) - a.max(i as f64);
                    (i, (cover / (b - a)) as f32)
                })
                .collect()
        })
        .collect()
}

/// Area-averaged grey image of the RGB frame at `scale` (separable: rows, then columns).
fn area(rgb: &[u8], (width, height): (usize, usize), scale: f64, out: &mut GreyImage) {
    let (nw, nh) = (scaled_len(width, scale), scaled_len(height, scale));
    let (xs, ys) = (area_taps(width, nw, scale), area_taps(height, nh, scale));
    (out.width, out.height) = (nw, nh);
    out.pixels.resize(nw * nh, 0.0);
    let mut row = vec![0.0f32; width];
    let mut acc = vec![0.0f32; nw];
    // Output rows in order; each source row feeds at most two output rows.
    let mut by_src: Vec<Vec<(usize, f32)>> = vec![Vec::new(); height];
    for (d, taps) in ys.iter().enumerate() {
        for &(i, w) in taps {
            by_src[i].push((d, w));
        }
    }
    for (y, outs) in by_src.iter().enumerate() {
        for (x, v) in row.iter_mut().enumerate() {
            *v = grey(rgb, (y * width + x) * 3) as f32;
        }
        for (a, taps) in acc.iter_mut().zip(&xs) {
            *a = taps.iter().map(|&(i, w)| row[i] * w).sum();
        }
        for &(d, w) in outs {
            let dst = &mut out.pixels[d * nw..(d + 1) * nw];
            for (o, a) in dst.iter_mut().zip(&acc) {
                *o += w * a;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grey_matches_opencv_fixed_point() {
        // cv2.cvtColor(np.array([[[B, G, R]]], np.uint8), cv2.COLOR_BGR2GRAY) for
        // RGB (255, 0, 0), (0, 255, 0), (0, 0, 255), (10, 200, 30), (255, 255, 255).
        let rgb = [255, 0, 0, 0, 255, 0, 0, 0, 255, 10, 200, 30, 255, 255, 255];
        let mut g = GreyImage::default();
        prepare_grey(&rgb, 5, 1, 1.0, Resize::Linear, &mut g).unwrap();
        assert_eq!(g.pixels, [76.0, 150.0, 29.0, 124.0, 255.0]);
    }

    #[test]
    fn sizes_follow_cv2_resize_with_factors() {
        for ((w, h), (nw, nh)) in [
            ((1920, 1080), (192, 108)),
            ((768, 576), (77, 58)),
            ((640, 480), (64, 48)),
            ((5, 5), (1, 1)),
        ] {
            let rgb = vec![7u8; w * h * 3];
            for resize in [Resize::Linear, Resize::Area] {
                let mut g = GreyImage::default();
                prepare_grey(&rgb, w, h, 0.1, resize, &mut g).unwrap();
                assert_eq!((g.width, g.height), (nw, nh));
                assert!(
                    g.pixels.iter().all(|&v| (v - 7.0).abs() < 1e-4),
                    "{resize:?}"
                );
            }
        }
    }

    #[test]
    fn resize_names() {
        for (name, r) in [("linear", Resize::Linear), ("area", Resize::Area)] {
            assert_eq!(r.to_string(), name);
            assert_eq!(name.parse::<Resize>(), Ok(r));
        }
        let e = "cubic".parse::<Resize>().unwrap_err();
        assert!(e.contains("\"cubic\"") && e.contains("linear, area"), "{e}");
    }

    #[test]
    fn bad_input_is_an_error() {
        let mut g = GreyImage::default();
        let lin = Resize::Linear;
        assert!(prepare_grey(&[0; 11], 2, 2, 0.1, lin, &mut g).is_err());
        for (w, h) in [(0, 0), (0, 3), (3, 0)] {
            assert!(
                prepare_grey(&[], w, h, 0.1, lin, &mut g).is_err(),
                "{w}x{h}"
            );
        }
        assert!(prepare_grey(&[0; 12], 2, 2, 0.0, lin, &mut g).is_err());
        assert!(prepare_grey(&[0; 12], 2, 2, f64::NAN, lin, &mut g).is_err());
    }

    #[test]
    fn area_averages_blocks() {
        // A 4x2 grey ramp (R = G = B) halved: each output is the mean of a 2x2 block.
        let vals = [0u8, 20, 40, 60, 100, 120, 140, 160];
        let rgb: Vec<u8> = vals.iter().flat_map(|v| [*v; 3]).collect();
        let mut g = GreyImage::default();
        prepare_grey(&rgb, 4, 2, 0.5, Resize::Area, &mut g).unwrap();
        assert_eq!((g.width, g.height), (2, 1));
        assert!((g.pixels[0] - 60.0).abs() < 1e-3 && (g.pixels[1] - 100.0).abs() < 1e-3);
        // 3 samples into 2: footprints [0, 1.5) and [1.5, 3).
        assert_eq!(
            area_taps(3, 2, 2.0 / 3.0),
            vec![
                vec![(0, 2.0 / 3.0), (1, 1.0 / 3.0)],
                vec![(1, 1.0 / 3.0), (2, 2.0 / 3.0)]
            ]
        );
        // Every tap weighs more than 0, and each output's weights sum to 1.
        for (len, scale) in [(23, 0.3), (768, 0.1), (577, 0.37), (10, 0.5)] {
            for taps in area_taps(len, scaled_len(len, scale), scale) {
                assert!(taps.iter().all(|t| t.1 > 0.0), "{len} {scale}: {taps:?}");
                let sum: f32 = taps.iter().map(|t| t.1).sum();
                assert!((sum - 1.0).abs() < 1e-6, "{len} {scale}: {taps:?}");
            }
        }
    }

    /// A 23 x 17 RGB test card with a different pattern in each channel.
    fn card() -> Vec<u8> {
        (0..17usize * 23)
            .flat_map(|i| {
                let (x, y) = (i % 23, i / 23);
                [
                    (x * 37 + y * 11) % 256,
                    (x * 13 + y * 29 + 7) % 256,
                    (x * x + 3 * y * y) % 256,
                ]
            })
            .map(|v| v as u8)
            .collect()
    }

    #[test]
    fn resizes_match_opencv() {
        // `scripts/cmc_prepare_reference.py` (OpenCV 5.1.0): cv2.cvtColor(BGR2GRAY), probed
        // at scale 1, then cv2.resize(fx = fy = 0.3) with INTER_LINEAR (exact) and, on the
        // grey as float32, INTER_AREA (not bit-exact: measured within 4.6e-5, below the 1e-4
        // that the reference's 4 printed decimals allow).
        let linear: [f32; 35] = [
            51., 115., 105., 175., 158., 66., 66., 125., 189., 117., 98., 73., 140., 123., 185.,
            82., 90., 138., 147., 201., 68., 116., 104., 171., 159., 119., 67., 102., 184., 172.,
            101., 67., 125., 122., 170.,
        ];
        let area: [f32; 35] = [
            52.1, 115.71, 113.2, 174.33, 141.86, 115.39, 86.1, 125.5, 171.1, 123.52, 132.13, 76.34,
            134.64, 124.0333, 143.1, 98.06, 95.68, 128.42, 146.3, 170.45, 114.2667, 117.69, 117.8,
            166.09, 154.6, 129.85, 82.9, 108.8333, 178.35, 136.44, 130.62, 68.06, 128.32, 120.39,
            175.6,
        ];
        let rgb = card();
        let mut g = GreyImage::default();
        // Scale 1: grey only (cv2's grey at the corners and the centre).
        prepare_grey(&rgb, 23, 17, 1.0, Resize::Linear, &mut g).unwrap();
        assert_eq!((g.width, g.height, g.pixels.len()), (23, 17, 391));
        let at = |x: usize, y: usize| g.pixels[y * 23 + x];
        let probes = [at(0, 0), at(22, 0), at(0, 16), at(22, 16), at(11, 8)];
        assert_eq!(probes, [4.0, 61.0, 179.0, 236.0, 152.0]);
        prepare_grey(&rgb, 23, 17, 0.3, Resize::Linear, &mut g).unwrap();
        assert_eq!((g.width, g.height), (7, 5));
        assert_eq!(g.pixels, linear);
        prepare_grey(&rgb, 23, 17, 0.3, Resize::Area, &mut g).unwrap();
        assert_eq!((g.width, g.height), (7, 5));
        for (k, (v, e)) in g.pixels.iter().zip(area).enumerate() {
            assert!((v - e).abs() < 1e-4, "pixel {k}: {v} vs {e}");
        }
    }
}
