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

pub use super::ecc_pass::EccInput;
use super::ecc_pass::accumulate;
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
        EccMotion::Translation => run::<2, 16>(template, input, init, criteria),
        EccMotion::Euclidean => run::<3, 24>(template, input, init, criteria),
        EccMotion::Affine => run::<6, 48>(template, input, init, criteria),
    }
}

fn run<const P: usize, const N: usize>(
    tmpl: &GreyImage,
    input: &EccInput,
    init: Affine2,
    criteria: EccCriteria,
) -> Result<EccOutcome, EccError> {
    if tmpl.pixels.is_empty() || input.is_empty() {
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
        let s = accumulate::<P, N>(tmpl, input, &map);
        let n = s.count as f64;
        let [si, sii, st, stt, sti] = s.moments;
        let (mean_i, mean_t) = (si / n, st / n);
        let var_i = (sii / n - mean_i * mean_i).max(0.0);
        let var_t = (stt / n - mean_t * mean_t).max(0.0);
        let (img_norm, tmp_norm) = ((n * var_i).sqrt(), (n * var_t).sqrt());
        // Row `a` of the upper triangle starts at `a P - a (a - 1) / 2`.
        let tri = |a: usize, b: usize| {
            let (a, b) = (a.min(b), a.max(b));
            a * P - a * a.saturating_sub(1) / 2 + (b - a)
        };
        let hess: [[f32; P]; P] =
            std::array::from_fn(|a| std::array::from_fn(|b| s.hess[tri(a, b)] as f32));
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

#[cfg(test)]
mod tests;
