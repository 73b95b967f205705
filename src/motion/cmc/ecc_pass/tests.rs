//! The ECC pass's pixel work against naive `f64` sums written from OpenCV's definitions.

use super::*;
use crate::synth::rng::Rng;

#[test]
fn gradients_are_central_differences_with_zero_edges() {
    // Values x^2 + 10 y on a 4x3 grid.
    let img = GreyImage {
        width: 4,
        height: 3,
        pixels: (0..3)
            .flat_map(|y| (0..4).map(move |x| (x * x + 10 * y) as f32))
            .collect(),
    };
    let mut inp = EccInput::default();
    inp.prepare(&img);
    // Interior x = 1: (4 - 0) / 2 = 2; edges reflect to zero.
    assert_eq!(inp.data[4 + 1], [11.0, 2.0, 10.0, 0.0]);
    assert_eq!(inp.data[0][1..3], [0.0, 0.0]);
    assert_eq!(inp.data[11][1..3], [0.0, 0.0]);
    // Sampling: exact at pixels, bilinear between, zero beyond the border.
    assert_eq!(inp.sample(1.0, 1.0), [11.0, 2.0, 10.0]);
    assert_eq!(inp.sample(1.5, 1.0)[0], 12.5);
    assert_eq!(inp.sample(-1.0, 0.0), [0.0; 3]);
    assert_eq!(inp.sample(3.5, 0.0)[0], 4.5);
    for v in [
        -2.5f32,
        -0.5,
        -0.4,
        0.0,
        0.5,
        1.5,
        2.5,
        3.7,
        -3.7,
        1e5 + 0.5,
    ] {
        assert_eq!(round_ne(v), v.round_ties_even(), "{v}");
        assert_eq!(floor(v), v.floor(), "{v}");
    }
}

/// A `w x h` image of seeded grey levels in [0, 255) (the simulator's generator).
fn noise(w: usize, h: usize, seed: u64) -> GreyImage {
    let mut rng = Rng::new(seed, 0, 0);
    GreyImage {
        width: w,
        height: h,
        pixels: (0..w * h).map(|_| rng.range(0.0, 255.0) as f32).collect(),
    }
}

/// [`Sums`] in `f64`, pixel by pixel: central differences with zero edges, bilinear taps
/// reading zero outside, the mask where the nearest pixel is inside, OpenCV's Jacobians
/// (`image_jacobian_*_ECC`). Each sum comes with the sum of its terms' magnitudes.
fn naive_sums(tmpl: &GreyImage, img: &GreyImage, map: &[f32; 6], p: usize) -> Vec<[f64; 2]> {
    let (w, h) = (img.width as i64, img.height as i64);
    let px = |x: i64, y: i64| f64::from(img.pixels[(y * w + x) as usize]);
    let value = |x: i64, y: i64, c: usize| -> f64 {
        if x < 0 || y < 0 || x >= w || y >= h {
            return 0.0;
        }
        match c {
            0 => px(x, y),
            1 if x > 0 && x + 1 < w => (px(x + 1, y) - px(x - 1, y)) / 2.0,
            2 if y > 0 && y + 1 < h => (px(x, y + 1) - px(x, y - 1)) / 2.0,
            _ => 0.0,
        }
    };
    let m = map.map(f64::from);
    let mut out = Vec::new();
    let mut rows = Vec::new();
    for y in 0..tmpl.height {
        for x in 0..tmpl.width {
            let (xf, yf) = (x as f64, y as f64);
            let (sx, sy) = (m[0] * xf + m[1] * yf + m[2], m[3] * xf + m[4] * yf + m[5]);
            let (x0, y0) = (sx.floor(), sy.floor());
            let (ax, ay) = (sx - x0, sy - y0);
            let (x0, y0) = (x0 as i64, y0 as i64);
            let g: Vec<f64> = (0..3)
                .map(|c| {
                    let top = value(x0, y0, c) * (1.0 - ax) + value(x0 + 1, y0, c) * ax;
                    let bottom = value(x0, y0 + 1, c) * (1.0 - ax) + value(x0 + 1, y0 + 1, c) * ax;
                    top * (1.0 - ay) + bottom * ay
                })
                .collect();
            let (gx, gy) = (g[1], g[2]);
            let (c, s) = (m[0], m[3]);
            let j = match p {
                2 => vec![gx, gy],
                3 => vec![gx * (-xf * s - yf * c) + gy * (xf * c - yf * s), gx, gy],
                _ => vec![gx * xf, gy * xf, gx * yf, gy * yf, gx, gy],
            };
            let (nx, ny) = (sx.round_ties_even(), sy.round_ties_even());
            let mask = f64::from(u8::from(
                nx >= 0.0 && ny >= 0.0 && nx < w as f64 && ny < h as f64,
            ));
            let t = f64::from(tmpl.pixels[y * tmpl.width + x]);
            let mut row = Vec::new();
            for a in 0..p {
                row.extend((a..p).map(|b| j[a] * j[b]));
            }
            row.extend(j.iter().map(|v| v * g[0]));
            row.extend(j.iter().map(|v| v * mask));
            row.extend(j.iter().map(|v| v * t * mask));
            let i = g[0];
            row.extend([
                i * mask,
                i * i * mask,
                t * mask,
                t * t * mask,
                t * i * mask,
                mask,
            ]);
            rows.push(row);
        }
    }
    out.resize(rows[0].len(), [0.0; 2]);
    for r in rows {
        for (o, v) in out.iter_mut().zip(r) {
            *o = [o[0] + v, o[1] + v.abs()];
        }
    }
    out
}

/// `s` flattened in [`naive_sums`]' order.
fn flat<const P: usize>(s: &Sums<P>) -> Vec<f64> {
    let tri = P * (P + 1) / 2;
    let mut v = s.hess[..tri].to_vec();
    v.extend(
        s.j_img
            .iter()
            .chain(&s.j_mask)
            .chain(&s.j_tmp)
            .chain(&s.moments),
    );
    v.push(s.count as f64);
    v
}

#[test]
fn accumulate_matches_naive_sums_for_every_motion() {
    // Template rows of 13 (three full lanes and one of one), an input of another size, and
    // warps that leave part of the template outside it (zero taps, mask off), through the
    // fast and the per-tap border sampling.
    let (tmpl, img) = (noise(13, 9, 1), noise(15, 11, 2));
    let mut input = EccInput::default();
    input.prepare(&img);
    let (c, s) = (0.2f32.cos(), 0.2f32.sin());
    for (map, inside) in [
        ([1.0, 0.0, 0.0, 0.0, 1.0, 0.0], 117),
        ([c, -s, 3.3, s, c, -1.7], 0),
        ([1.1, 0.07, -2.4, -0.05, 0.93, 2.6], 0),
    ] {
        let sums = [
            flat(&accumulate::<2, 16>(&tmpl, &input, &map)),
            flat(&accumulate::<3, 24>(&tmpl, &input, &map)),
            flat(&accumulate::<6, 48>(&tmpl, &input, &map)),
        ];
        for (got, p) in sums.iter().zip([2, 3, 6]) {
            let want = naive_sums(&tmpl, &img, &map, p);
            assert_eq!(got.len(), want.len());
            // The identity keeps all 117 pixels inside; the others lose some, not most.
            let count = want.last().unwrap()[0];
            assert!(
                if inside > 0 {
                    count == 117.0
                } else {
                    count > 40.0 && count < 117.0
                },
                "{map:?}: {count} of 117 inside"
            );
            for (k, (g, [w, mag])) in got.iter().zip(&want).enumerate() {
                // f32 warped coordinates and row sums: measured within 3.1e-7 of the terms'
                // magnitude.
                let tol = 2e-6 * mag.max(1.0);
                assert!(
                    (g - w).abs() < tol,
                    "P {p} map {map:?} sum {k}: {g} against {w}"
                );
            }
        }
    }
}
