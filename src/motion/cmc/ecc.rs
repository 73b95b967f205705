//! Enhanced Correlation Coefficient image alignment (Evangelidis & Psarakis 2008, "Parametric
//! Image Alignment Using Enhanced Correlation Coefficient Maximization"), following the
//! forwards-additive Gauss-Newton scheme of OpenCV's `findTransformECC` (`modules/video`,
//! reimplemented from its description), which StrongSORT (Du 2023) runs on every frame pair.
//!
//! The template is the previous frame and the input the current one; the warp `W` maps
//! template pixels to input pixels (`input(W(p)) ~ template(p)`), i.e. boxes of the previous
//! frame into the current one. Per iteration:
//!
//! 1. the input image and its gradients (kernel `[-0.5, 0, 0.5]` in x and y, reflect-101
//!    borders) are sampled at `W(p)` for every template pixel `p` (bilinear, `f32`
//!    coordinates, constant-zero border, as OpenCV 4.11+'s `warpAffine`), and an all-ones mask
//!    is sampled with nearest rounding;
//! 2. masked means and standard deviations give zero-mean template and input, the correlation
//!    `rho`, and (with the Jacobian of the motion model) the Gauss-Newton Hessian and the
//!    projections; outside the mask the input keeps its raw warped value, as in OpenCV;
//! 3. the illumination factor `lambda = (|i|^2 - i^T J H^-1 J^T i) / (t^T i - t^T J H^-1
//!    J^T i)` scales the template, `delta_p = H^-1 J^T (lambda t - i)`, and the parameters
//!    are updated (euclidean: the angle `asin(W10) + delta` rebuilds the rotation);
//! 4. iteration stops when `|rho - rho_prev| < eps` or after the maximum count.
//!
//! All sums of one iteration come from a single pass over the template (the zero-mean
//! products are expanded algebraically), with row sums in `f32` and totals in `f64`; no
//! buffer is allocated per iteration. A non-positive `lambda` denominator or a NaN
//! correlation is [`EccError::NotConverged`], as OpenCV's `StsNoConv`.

use std::fmt;
use std::str::FromStr;

use glam::{Affine2, Mat2, Vec2};
use serde::{Deserialize, Serialize};

use super::prepare::GreyImage;

/// The motion model whose parameters ECC estimates (OpenCV's `MOTION_*`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EccMotion {
    /// Translation only (2 parameters).
    Translation,
    /// Rotation and translation (3 parameters; StrongSORT's choice).
    #[default]
    Euclidean,
    /// Full 2x3 affine (6 parameters).
    Affine,
}

impl EccMotion {
    const NAMES: [(&'static str, EccMotion); 3] = [
        ("translation", EccMotion::Translation),
        ("euclidean", EccMotion::Euclidean),
        ("affine", EccMotion::Affine),
    ];
}

impl fmt::Display for EccMotion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = Self::NAMES.iter().find(|(_, m)| m == self).map(|(n, _)| *n);
        f.write_str(name.unwrap_or("?"))
    }
}

impl FromStr for EccMotion {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::NAMES
            .iter()
            .find(|(n, _)| *n == s)
            .map(|(_, m)| *m)
            .ok_or_else(|| format!("unknown ECC motion {s:?} (translation, euclidean, affine)"))
    }
}

/// Why ECC gave no warp.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EccError {
    /// OpenCV's `StsNoConv`: the correlation became NaN (a flat image or no overlap) or the
    /// `lambda` denominator was not positive (the images are uncorrelated).
    #[error("ECC did not converge at iteration {iteration}: {reason}")]
    NotConverged {
        /// 1-based iteration where it stopped.
        iteration: u32,
        /// What happened.
        reason: &'static str,
    },
    /// Empty images or a non-finite initial warp.
    #[error("ECC: {0}")]
    Input(String),
}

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
        // Reflect-101: index -1 reads 1 and index n reads n - 2 (itself when n == 1).
        let refl = |i: isize, n: usize| -> usize {
            let n = n as isize;
            let r = if i < 0 {
                -i
            } else if i >= n {
                2 * n - 2 - i
            } else {
                i
            };
            r.clamp(0, n - 1) as usize
        };
        for y in 0..h {
            let (up, down) = (refl(y as isize - 1, h), refl(y as isize + 1, h));
            for x in 0..w {
                let (l, r) = (refl(x as isize - 1, w), refl(x as isize + 1, w));
                let gx = -0.5 * p[y * w + l] + 0.5 * p[y * w + r];
                let gy = -0.5 * p[up * w + x] + 0.5 * p[down * w + x];
                self.data.push([p[y * w + x], gx, gy, 0.0]);
            }
        }
    }

    /// Bilinear sample of `[value, gx, gy]` at `(sx, sy)`, zero outside the image.
    #[inline(always)]
    fn sample(&self, sx: f32, sy: f32) -> [f32; 3] {
        let (fx, fy) = (sx.floor(), sy.floor());
        let (ax, ay) = (sx - fx, sy - fy);
        let (x0, y0) = (fx as i64, fy as i64);
        let (w, h) = (self.width as i64, self.height as i64);
        let tap = |x: i64, y: i64| -> [f32; 4] {
            if x >= 0 && x < w && y >= 0 && y < h {
                self.data[(y * w + x) as usize]
            } else {
                [0.0; 4]
            }
        };
        let (p00, p01, p10, p11) = if x0 >= 0 && x0 + 1 < w && y0 >= 0 && y0 + 1 < h {
            let i = (y0 * w + x0) as usize;
            let j = i + self.width;
            (
                self.data[i],
                self.data[i + 1],
                self.data[j],
                self.data[j + 1],
            )
        } else {
            (
                tap(x0, y0),
                tap(x0 + 1, y0),
                tap(x0, y0 + 1),
                tap(x0 + 1, y0 + 1),
            )
        };
        let mut out = [0.0; 3];
        for c in 0..3 {
            let top = p00[c] + ax * (p01[c] - p00[c]);
            let bottom = p10[c] + ax * (p11[c] - p10[c]);
            out[c] = top + ay * (bottom - top);
        }
        out
    }
}

/// When ECC stops: after `max_iterations`, or once the correlation changes by less than `eps`
/// (OpenCV `TermCriteria(COUNT | EPS, max_iterations, eps)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EccCriteria {
    /// Iteration limit (StrongSORT: 100).
    pub max_iterations: u32,
    /// Correlation change below which it stops (StrongSORT: `1e-5`).
    pub eps: f64,
}

/// A converged (or iteration-limited) ECC alignment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EccOutcome {
    /// Template-to-input warp, in the pixels of the images given.
    pub warp: Affine2,
    /// The correlation coefficient of the last iteration.
    pub rho: f64,
    /// Iterations run.
    pub iterations: u32,
}

/// Per-iteration sums for `P` parameters (upper triangle of the Hessian first).
struct Sums<const P: usize> {
    /// `sum J_a J_b` over all pixels, `a <= b`, row-major upper triangle (`P (P + 1) / 2`).
    hess: [f64; 21],
    /// `sum J i` over all pixels (raw warped input).
    j_img: [f64; P],
    /// `sum J` over the mask.
    j_mask: [f64; P],
    /// `sum J t` over the mask.
    j_tmp: [f64; P],
    /// Masked `sum i, sum i^2, sum t, sum t^2, sum t i`.
    moments: [f64; 5],
    /// Mask pixel count.
    count: u64,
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

/// One pass over the template under `map` (row-major 2x3).
fn accumulate<const P: usize>(tmpl: &GreyImage, input: &EccInput, map: &[f32; 6]) -> Sums<P> {
    let mut s = Sums::<P> {
        hess: [0.0; 21],
        j_img: [0.0; P],
        j_mask: [0.0; P],
        j_tmp: [0.0; P],
        moments: [0.0; 5],
        count: 0,
    };
    let m: [f64; 6] = map.map(f64::from);
    let (m0, m3) = (map[0], map[3]);
    let (h0, h1) = (map[0], map[3]);
    let (wi, hi) = (input.width as f32, input.height as f32);
    for y in 0..tmpl.height {
        let yf = y as f64;
        let row_x = (yf * m[1] + m[2]) as f32;
        let row_y = (yf * m[4] + m[5]) as f32;
        let mut hess = [0.0f32; 21];
        let (mut j_img, mut j_mask, mut j_tmp) = ([0.0f32; P], [0.0f32; P], [0.0f32; P]);
        let mut mom = [0.0f32; 5];
        let mut count = 0u64;
        let trow = &tmpl.pixels[y * tmpl.width..(y + 1) * tmpl.width];
        for (x, &t) in trow.iter().enumerate() {
            let xf = x as f32;
            let (sx, sy) = (m0 * xf + row_x, m3 * xf + row_y);
            let g = input.sample(sx, sy);
            let j = jacobian::<P>(g, xf, y as f32, h0, h1);
            let mut k = 0;
            for a in 0..P {
                for b in a..P {
                    hess[k] += j[a] * j[b];
                    k += 1;
                }
                j_img[a] += j[a] * g[0];
            }
            let (nx, ny) = (sx.round_ties_even(), sy.round_ties_even());
            if nx >= 0.0 && nx < wi && ny >= 0.0 && ny < hi {
                count += 1;
                for a in 0..P {
                    j_mask[a] += j[a];
                    j_tmp[a] += j[a] * t;
                }
                let i = g[0];
                for (acc, v) in mom.iter_mut().zip([i, i * i, t, t * t, t * i]) {
                    *acc += v;
                }
            }
        }
        for (acc, v) in s.hess.iter_mut().zip(hess) {
            *acc += f64::from(v);
        }
        for a in 0..P {
            s.j_img[a] += f64::from(j_img[a]);
            s.j_mask[a] += f64::from(j_mask[a]);
            s.j_tmp[a] += f64::from(j_tmp[a]);
        }
        for (acc, v) in s.moments.iter_mut().zip(mom) {
            *acc += f64::from(v);
        }
        s.count += count;
    }
    s
}

/// Inverse of the symmetric `P x P` matrix `a` (Gauss-Jordan with partial pivoting in `f64`),
/// rounded to `f32`; all zeros when singular (as OpenCV's `Mat::inv`).
fn invert<const P: usize>(a: &[[f32; P]; P]) -> [[f32; P]; P] {
    let mut m = a.map(|r| r.map(f64::from));
    let mut inv = [[0.0f64; P]; P];
    for (i, row) in inv.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for c in 0..P {
        let piv = (c..P)
            .max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))
            .unwrap_or(c);
        if m[piv][c] == 0.0 || !m[piv][c].is_finite() {
            return [[0.0; P]; P];
        }
        m.swap(c, piv);
        inv.swap(c, piv);
        let d = m[c][c];
        for k in 0..P {
            m[c][k] /= d;
            inv[c][k] /= d;
        }
        for r in 0..P {
            if r != c {
                let f = m[r][c];
                for k in 0..P {
                    m[r][k] -= f * m[c][k];
                    inv[r][k] -= f * inv[c][k];
                }
            }
        }
    }
    inv.map(|r| r.map(|v| v as f32))
}

/// `a * v` in `f64`, rounded to `f32` (OpenCV keeps these vectors in `f32`).
fn mat_vec<const P: usize>(a: &[[f32; P]; P], v: &[f32; P]) -> [f32; P] {
    a.map(|row| {
        row.iter()
            .zip(v)
            .map(|(x, y)| f64::from(*x) * f64::from(*y))
            .sum::<f64>() as f32
    })
}

fn dot<const P: usize>(a: &[f32; P], b: &[f32; P]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| f64::from(*x) * f64::from(*y))
        .sum()
}

/// Applies `delta` to the row-major 2x3 `map` (OpenCV's parameter order).
fn update<const P: usize>(map: &mut [f32; 6], delta: &[f32; P]) {
    match P {
        2 => {
            map[2] += delta[0];
            map[5] += delta[1];
        }
        3 => {
            let theta = f64::from(delta[0]) + f64::from(map[3]).asin();
            map[2] += delta[1];
            map[5] += delta[2];
            map[0] = theta.cos() as f32;
            map[4] = map[0];
            map[3] = theta.sin() as f32;
            map[1] = -map[3];
        }
        _ => {
            for (i, d) in [0, 3, 1, 4, 2, 5].into_iter().zip(delta) {
                map[i] += d;
            }
        }
    }
}

/// Estimates the warp aligning `input` to `template` from the initial `init` (identity in
/// StrongSORT), by [`EccMotion`] `motion` until `criteria`.
pub fn find_transform_ecc(
    template: &GreyImage,
    input: &EccInput,
    init: Affine2,
    motion: EccMotion,
    criteria: EccCriteria,
) -> Result<EccOutcome, EccError> {
    match motion {
        EccMotion::Translation => run::<2>(template, input, init, criteria),
        EccMotion::Euclidean => run::<3>(template, input, init, criteria),
        EccMotion::Affine => run::<6>(template, input, init, criteria),
    }
}

fn run<const P: usize>(
    tmpl: &GreyImage,
    input: &EccInput,
    init: Affine2,
    criteria: EccCriteria,
) -> Result<EccOutcome, EccError> {
    if tmpl.width * tmpl.height == 0 || input.width * input.height == 0 {
        return Err(EccError::Input("empty image".into()));
    }
    let (c0, c1, t) = (init.matrix2.x_axis, init.matrix2.y_axis, init.translation);
    let mut map = [c0.x, c1.x, t.x, c0.y, c1.y, t.y];
    if !map.iter().all(|v| v.is_finite()) {
        return Err(EccError::Input(format!("non-finite initial warp {map:?}")));
    }
    let (mut rho, mut last_rho) = (-1.0f64, -criteria.eps);
    let mut iterations = 0;
    while iterations < criteria.max_iterations && (rho - last_rho).abs() >= criteria.eps {
        iterations += 1;
        let fail = |reason| EccError::NotConverged {
            iteration: iterations,
            reason,
        };
        let s = accumulate::<P>(tmpl, input, &map);
        let n = s.count as f64;
        let [si, sii, st, stt, sti] = s.moments;
        let (mean_i, mean_t) = (si / n, st / n);
        let var_i = (sii / n - mean_i * mean_i).max(0.0);
        let var_t = (stt / n - mean_t * mean_t).max(0.0);
        let (img_norm, tmp_norm) = ((n * var_i).sqrt(), (n * var_t).sqrt());
        let mut hess = [[0.0f32; P]; P];
        let mut k = 0;
        for a in 0..P {
            for b in a..P {
                hess[a][b] = s.hess[k] as f32;
                hess[b][a] = hess[a][b];
                k += 1;
            }
        }
        let hess_inv = invert(&hess);
        let correlation = sti - n * mean_t * mean_i;
        last_rho = rho;
        rho = correlation / (img_norm * tmp_norm);
        if rho.is_nan() {
            return Err(fail("NaN correlation"));
        }
        let img_proj64: [f64; P] = std::array::from_fn(|a| s.j_img[a] - mean_i * s.j_mask[a]);
        let tmp_proj64: [f64; P] = std::array::from_fn(|a| s.j_tmp[a] - mean_t * s.j_mask[a]);
        let img_proj = img_proj64.map(|v| v as f32);
        let tmp_proj = tmp_proj64.map(|v| v as f32);
        let img_proj_hess = mat_vec(&hess_inv, &img_proj);
        let lambda_n = img_norm * img_norm - dot(&img_proj, &img_proj_hess);
        let lambda_d = correlation - dot(&tmp_proj, &img_proj_hess);
        if lambda_d <= 0.0 || lambda_d.is_nan() {
            return Err(fail(
                "the correlation would be minimised (uncorrelated images)",
            ));
        }
        let lambda = lambda_n / lambda_d;
        let err_proj: [f32; P] =
            std::array::from_fn(|a| (lambda * tmp_proj64[a] - img_proj64[a]) as f32);
        update(&mut map, &mat_vec(&hess_inv, &err_proj));
    }
    let warp = Affine2::from_mat2_translation(
        Mat2::from_cols(Vec2::new(map[0], map[3]), Vec2::new(map[1], map[4])),
        Vec2::new(map[2], map[5]),
    );
    Ok(EccOutcome {
        warp,
        rho,
        iterations,
    })
}
