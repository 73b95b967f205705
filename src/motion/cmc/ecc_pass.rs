//! The per-frame and per-iteration pixel work of [`super::ecc`]: the input image with its
//! gradients (OpenCV `filter2D` with `[-0.5, 0, 0.5]`, reflect-101 borders), its bilinear
//! sampling at warped positions (`f32` coordinates, constant-zero border, as OpenCV 4.11+'s
//! `warpAffine` with `WARP_INVERSE_MAP | INTER_LINEAR`; the mask uses nearest rounding), and
//! the single pass per iteration that gathers every sum Evangelidis & Psarakis' (2008) update
//! needs: Gauss-Newton Hessian `J^T J`, projections of the raw warped input, of the mask and of
//! the template onto the Jacobian, and the masked moments of template and input. Row sums are
//! `f32` (as OpenCV's per-row dot products), totals `f64`.

use super::prepare::GreyImage;

/// The input image prepared once per frame: grey level and its two gradients per pixel.
#[derive(Debug, Clone, Default)]
pub struct EccInput {
    width: usize,
    height: usize,
    /// `[value, d/dx, d/dy, 0]` per pixel, row-major.
    data: Vec<[f32; 4]>,
}

impl EccInput {
    /// Fills `self` from `img` (reusing the buffer): the gradients are OpenCV's `filter2D`
    /// with `[-0.5, 0, 0.5]` and its transpose, reflect-101 borders (zero on the edges).
    pub fn prepare(&mut self, img: &GreyImage) {
        let (w, h) = (img.width, img.height);
        (self.width, self.height) = (w, h);
        self.data.clear();
        self.data.reserve(w * h);
        let p = &img.pixels;
        // Reflect-101: index -1 reads 1 and index n reads n - 2 (itself when n == 1), so the
        // central difference is zero on the first and last row and column.
        let diff = |a: usize, b: usize| -0.5 * p[a] + 0.5 * p[b];
        for y in 0..h {
            let row = y * w;
            let vertical = y > 0 && y + 1 < h;
            for x in 0..w {
                let gx = if x > 0 && x + 1 < w {
                    diff(row + x - 1, row + x + 1)
                } else {
                    0.0
                };
                let gy = if vertical {
                    diff(row - w + x, row + w + x)
                } else {
                    0.0
                };
                self.data.push([p[row + x], gx, gy, 0.0]);
            }
        }
    }

    /// Whether no image has been prepared (or it has no pixels).
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Bilinear sample of `[value, gx, gy]` at `(sx, sy)`, zero outside the image.
    #[inline(always)]
    fn sample(&self, sx: f32, sy: f32) -> [f32; 3] {
        let (fx, fy) = (floor(sx), floor(sy));
        let (ax, ay) = (sx - fx, sy - fy);
        let (wf, hf) = (self.width as f32, self.height as f32);
        let inner = fx >= 0.0 && fx + 1.0 < wf && fy >= 0.0 && fy + 1.0 < hf;
        // One float-to-index conversion, exact while the image has fewer than 2^24 pixels.
        let (p00, p01, p10, p11) = if inner && self.data.len() < 1 << 24 {
            let i = (fy * wf + fx) as usize;
            let j = i + self.width;
            (
                self.data[i],
                self.data[i + 1],
                self.data[j],
                self.data[j + 1],
            )
        } else {
            let (x0, y0) = (fx as i64, fy as i64);
            let (w, h) = (self.width as i64, self.height as i64);
            let tap = |x: i64, y: i64| -> [f32; 4] {
                if x >= 0 && x < w && y >= 0 && y < h {
                    self.data[(y * w + x) as usize]
                } else {
                    [0.0; 4]
                }
            };
            (
                tap(x0, y0),
                tap(x0 + 1, y0),
                tap(x0, y0 + 1),
                tap(x0 + 1, y0 + 1),
            )
        };
        let mut out = [0.0; 4];
        for c in 0..4 {
            let top = p00[c] + ax * (p01[c] - p00[c]);
            let bottom = p10[c] + ax * (p11[c] - p10[c]);
            out[c] = top + ay * (bottom - top);
        }
        [out[0], out[1], out[2]]
    }
}

/// `v` rounded to the nearest integer, ties to even, for `|v| < 2^22` (larger values come
/// back within 1, far outside any image): two additions instead of a libm call on CPUs
/// without SSE4.1's `roundss`.
#[inline(always)]
fn round_ne(v: f32) -> f32 {
    const MAGIC: f32 = 12_582_912.0; // 1.5 * 2^23
    (v + MAGIC) - MAGIC
}

/// `floor(v)` by [`round_ne`] (same range).
#[inline(always)]
fn floor(v: f32) -> f32 {
    let r = round_ne(v);
    if r > v { r - 1.0 } else { r }
}

/// Per-iteration sums for `P` parameters (upper triangle of the Hessian first).
pub(super) struct Sums<const P: usize> {
    /// `sum J_a J_b` over all pixels, `a <= b`, row-major upper triangle (`P (P + 1) / 2`).
    pub hess: [f64; 21],
    /// `sum J i` over all pixels (raw warped input).
    pub j_img: [f64; P],
    /// `sum J` over the mask.
    pub j_mask: [f64; P],
    /// `sum J t` over the mask.
    pub j_tmp: [f64; P],
    /// Masked `sum i, sum i^2, sum t, sum t^2, sum t i`.
    pub moments: [f64; 5],
    /// Mask pixel count.
    pub count: u64,
}

/// The Jacobian row of one pixel for the motion, at template position `(x, y)`; `(h0, h1)`
/// are `(cos, sin)` of the euclidean angle.
#[inline(always)]
fn jacobian<const P: usize>(g: [f32; 3], x: f32, y: f32, h0: f32, h1: f32) -> [f32; P] {
    let (gx, gy) = (g[1], g[2]);
    let mut j = [0.0; P];
    let mut fill = |v: &[f32]| j.iter_mut().zip(v).for_each(|(d, v)| *d = *v);
    match P {
        2 => fill(&[gx, gy]),
        3 => {
            let hat_x = -(x * h1) - (y * h0);
            let hat_y = x * h0 - y * h1;
            fill(&[gx * hat_x + gy * hat_y, gx, gy]);
        }
        _ => fill(&[gx * x, gy * x, gx * y, gy * y, gx, gy]),
    }
    j
}

/// Pixels processed side by side (lanes of the row accumulators).
const LANES: usize = 4;

/// One pass over the template under `map` (row-major 2x3). `N` is the number of sums, at
/// least `P (P + 1) / 2 + 3 P + 6`, laid out as: Hessian upper triangle, `J i`, `J m`,
/// `J t m`, `m i`, `m i^2`, `m t`, `m t^2`, `m t i`, `m`, with the mask `m` in `{0, 1}`.
/// Pixels are sampled one at a time and their products accumulated [`LANES`] at a time, in
/// `f32` per row and lane, then added to `f64` totals.
pub(super) fn accumulate<const P: usize, const N: usize>(
    tmpl: &GreyImage,
    input: &EccInput,
    map: &[f32; 6],
) -> Sums<P> {
    let tri = P * (P + 1) / 2;
    assert!(N >= tri + 3 * P + 6, "accumulator too short");
    let mut total = [0.0f64; N];
    let m: [f64; 6] = map.map(f64::from);
    let (m0, m3) = (map[0], map[3]);
    let (h0, h1) = (map[0], map[3]);
    let (wi, hi) = (input.width as f32, input.height as f32);
    let w = tmpl.width;
    for y in 0..tmpl.height {
        let (yf, yf32) = (y as f64, y as f32);
        let row_x = (yf * m[1] + m[2]) as f32;
        let row_y = (yf * m[4] + m[5]) as f32;
        let mut acc = [[0.0f32; LANES]; N];
        let trow = &tmpl.pixels[y * w..(y + 1) * w];
        for (c, tchunk) in trow.chunks(LANES).enumerate() {
            // Lanes past the row end stay zero and add nothing.
            let mut j = [[0.0f32; LANES]; P];
            let (mut iw, mut mask, mut tm) = ([0.0f32; LANES], [0.0f32; LANES], [0.0f32; LANES]);
            for (l, &t) in tchunk.iter().enumerate() {
                let xf = (c * LANES + l) as f32;
                let (sx, sy) = (m0 * xf + row_x, m3 * xf + row_y);
                let g = input.sample(sx, sy);
                let jl = jacobian::<P>(g, xf, yf32, h0, h1);
                for a in 0..P {
                    j[a][l] = jl[a];
                }
                let (nx, ny) = (round_ne(sx), round_ne(sy));
                let inside = nx >= 0.0 && nx < wi && ny >= 0.0 && ny < hi;
                mask[l] = if inside { 1.0 } else { 0.0 };
                iw[l] = g[0];
                tm[l] = t * mask[l];
            }
            let mut k = 0;
            for a in 0..P {
                for b in a..P {
                    for l in 0..LANES {
                        acc[k][l] += j[a][l] * j[b][l];
                    }
                    k += 1;
                }
            }
            for a in 0..P {
                for l in 0..LANES {
                    acc[tri + a][l] += j[a][l] * iw[l];
                    acc[tri + P + a][l] += j[a][l] * mask[l];
                    acc[tri + 2 * P + a][l] += j[a][l] * tm[l];
                }
            }
            let o = tri + 3 * P;
            for l in 0..LANES {
                let im = iw[l] * mask[l];
                acc[o][l] += im;
                acc[o + 1][l] += im * iw[l];
                acc[o + 2][l] += tm[l];
                acc[o + 3][l] += tm[l] * tchunk.get(l).copied().unwrap_or(0.0);
                acc[o + 4][l] += tm[l] * iw[l];
                acc[o + 5][l] += mask[l];
            }
        }
        for (t, a) in total.iter_mut().zip(&acc) {
            *t += f64::from(a.iter().sum::<f32>());
        }
    }
    let mut s = Sums::<P> {
        hess: [0.0; 21],
        j_img: std::array::from_fn(|a| total[tri + a]),
        j_mask: std::array::from_fn(|a| total[tri + P + a]),
        j_tmp: std::array::from_fn(|a| total[tri + 2 * P + a]),
        moments: [0.0; 5],
        count: total[tri + 3 * P + 5] as u64,
    };
    s.hess[..tri].copy_from_slice(&total[..tri]);
    s.moments
        .copy_from_slice(&total[tri + 3 * P..tri + 3 * P + 5]);
    s
}

#[cfg(test)]
mod tests;
