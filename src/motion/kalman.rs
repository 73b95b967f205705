//! Constant-velocity Kalman kernels on an 8-dimensional state, `f32`, fixed-size loops.
//!
//! One kernel serves both filters: the xyah filter of Wojke 2017 (DeepSORT), Zhang 2022
//! (ByteTrack) and Du 2023 (StrongSORT), and the 7-dimensional xysr filter of Bewley 2016
//! (SORT) / Cao 2023 (OC-SORT), which is stored padded to 8 with a zero last dimension.
//! Both use `F = [[I4, I4], [0, I4]]` (the padding makes `x[3] += x[7]` a no-op) and
//! `H = [I4, 0]`, so products with `F` and `H` are written as index arithmetic.
//!
//! Operation order (a WGSL twin must follow it exactly):
//! * predict: `mean[j] += mean[j + 4]` (j < 4); `A = F P` (rows j < 4: `P[j] + P[j + 4]`);
//!   `P' = A F^T` (columns j < 4: `A[:, j] + A[:, j + 4]`); `P'[i][i] += q[i]`.
//! * update: `S = P[:4, :4] + diag(r)`; `L = chol(S)` (lower); for each state row `i`,
//!   `K[i] = chol_solve(L, P[i, :4])`; `mean += K (z - mean[:4])`; then either
//!   `P -= K S K^T` (`(K S) K^T`, DeepSORT form) or the Joseph form
//!   `P = (I - K H) P (I - K H)^T + K diag(r) K^T` (filterpy, used by SORT).
//!
//! Guards: a Cholesky pivot that is not above [`PIVOT_FLOOR`] (zero-height boxes, NaN)
//! is replaced by the floor, and an update whose result is not finite is discarded,
//! leaving the predicted state untouched. No NaN is ever written into a state.

/// Smallest Cholesky pivot (before the square root) accepted by the solver.
pub const PIVOT_FLOOR: f32 = 1e-12;

/// Lower Cholesky factor of the leading `n x n` block (`n <= 4`) of a row-major 4x4
/// symmetric matrix. Pivots not above [`PIVOT_FLOOR`] are clamped to it.
pub fn cholesky4(s: &[f32; 16], n: usize) -> [f32; 16] {
    let n = n.min(4);
    let mut l = [0.0f32; 16];
    for j in 0..n {
        let mut d = s[j * 4 + j];
        for k in 0..j {
            d -= l[j * 4 + k] * l[j * 4 + k];
        }
        let d = if d > PIVOT_FLOOR { d } else { PIVOT_FLOOR };
        let ljj = d.sqrt();
        l[j * 4 + j] = ljj;
        for i in (j + 1)..n {
            let mut v = s[i * 4 + j];
            for k in 0..j {
                v -= l[i * 4 + k] * l[j * 4 + k];
            }
            l[i * 4 + j] = v / ljj;
        }
    }
    l
}

/// Forward substitution `L y = b` on the leading `n` entries (`n <= 4`).
pub fn forward_solve4(l: &[f32; 16], b: [f32; 4], n: usize) -> [f32; 4] {
    let n = n.min(4);
    let mut y = [0.0f32; 4];
    for i in 0..n {
        let mut v = b[i];
        for k in 0..i {
            v -= l[i * 4 + k] * y[k];
        }
        y[i] = v / l[i * 4 + i];
    }
    y
}

/// The Kalman gain `K` (8x4; row `i` solves `L L^T k = P[i, :4]` for the full 4x4 factor, by
/// forward then backward substitution), transposed to `[j][i]`: the eight rows are solved side by
/// side, each with the operations of a one-row solve in the same order.
fn gain_t(cov: &[f32; 64], l: &[f32; 16]) -> [[f32; 8]; 4] {
    let mut y = [[0.0f32; 8]; 4];
    for j in 0..4 {
        let mut v: [f32; 8] = std::array::from_fn(|i| cov[i * 8 + j]);
        for k in 0..j {
            for i in 0..8 {
                v[i] -= l[j * 4 + k] * y[k][i];
            }
        }
        y[j] = v.map(|x| x / l[j * 4 + j]);
    }
    let mut x = [[0.0f32; 8]; 4];
    for j in (0..4).rev() {
        let mut v = y[j];
        for k in (j + 1)..4 {
            for i in 0..8 {
                v[i] -= l[k * 4 + j] * x[k][i];
            }
        }
        x[j] = v.map(|x| x / l[j * 4 + j]);
    }
    x
}

/// Diagonal covariance (row-major 8x8) from variances: `P[i][i] = var[i]`.
pub fn diag_from_var(var: [f32; 8]) -> [f32; 64] {
    let mut p = [0.0f32; 64];
    for i in 0..8 {
        p[i * 8 + i] = var[i];
    }
    p
}

/// Diagonal covariance (row-major 8x8) from standard deviations: `P[i][i] = std[i]^2`.
pub fn diag_from_std(std: [f32; 8]) -> [f32; 64] {
    diag_from_var(std.map(|v| v * v))
}

/// Constant-velocity predict in place: `x = F x`, `P = F P F^T + diag(q)`.
pub fn propagate(mean: &mut [f32; 8], cov: &mut [f32; 64], q: [f32; 8]) {
    for j in 0..4 {
        mean[j] += mean[j + 4];
    }
    let mut a = *cov;
    for i in 0..4 {
        for k in 0..8 {
            a[i * 8 + k] = cov[i * 8 + k] + cov[(i + 4) * 8 + k];
        }
    }
    for i in 0..8 {
        for j in 0..4 {
            cov[i * 8 + j] = a[i * 8 + j] + a[i * 8 + j + 4];
        }
        for j in 4..8 {
            cov[i * 8 + j] = a[i * 8 + j];
        }
    }
    for i in 0..8 {
        cov[i * 8 + i] += q[i];
    }
}

/// Projected innovation covariance `S = H P H^T + diag(r) = P[:4, :4] + diag(r)`, row-major 4x4.
pub fn innovation_cov(cov: &[f32; 64], r: [f32; 4]) -> [f32; 16] {
    let mut s = [0.0f32; 16];
    for i in 0..4 {
        for j in 0..4 {
            s[i * 4 + j] = cov[i * 8 + j];
        }
        s[i * 4 + i] += r[i];
    }
    s
}

/// Covariance form of the measurement update.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CovUpdate {
    /// `P - K S K^T` (DeepSORT / ByteTrack / StrongSORT).
    Simple,
    /// `(I - K H) P (I - K H)^T + K R K^T` (filterpy, SORT / OC-SORT).
    Joseph,
}

/// Kalman measurement update in place with measurement `z` and diagonal noise `r`; returns
/// whether the state was updated with finite values.
///
/// A non-finite `z` or `r` (a bad measurement) leaves the state unchanged. A non-finite
/// result from finite inputs (a broken covariance) is not kept: the mean becomes all NaN, the
/// mark every backend leaves for the host, which re-initiates such a track from its detection
/// ([`crate::motion::TrackBatch::reset_non_finite`]) rather than let it go on silently.
pub fn correct(
    mean: &mut [f32; 8],
    cov: &mut [f32; 64],
    z: [f32; 4],
    r: [f32; 4],
    form: CovUpdate,
) -> bool {
    if !z.iter().chain(r.iter()).all(|v| v.is_finite()) {
        return false;
    }
    let s = innovation_cov(cov, r);
    let l = cholesky4(&s, 4);
    // Kalman gain K (8x4): row i solves S k = P[i, :4] (S symmetric).
    let k_t = gain_t(cov, &l);
    let k: [f32; 32] = std::array::from_fn(|n| k_t[n % 4][n / 4]);
    let mut y = [0.0f32; 4];
    for j in 0..4 {
        y[j] = z[j] - mean[j];
    }
    let mut new_mean = *mean;
    for i in 0..8 {
        for j in 0..4 {
            new_mean[i] += k[i * 4 + j] * y[j];
        }
    }
    let new_cov = match form {
        CovUpdate::Simple => simple_cov(cov, &k, &s),
        CovUpdate::Joseph => joseph_cov(cov, &k, r),
    };
    let finite = new_mean.iter().chain(new_cov.iter()).all(|v| v.is_finite());
    *mean = if finite { new_mean } else { [f32::NAN; 8] };
    *cov = new_cov;
    finite
}

/// `P - (K S) K^T`.
fn simple_cov(cov: &[f32; 64], k: &[f32; 32], s: &[f32; 16]) -> [f32; 64] {
    let mut ks = [0.0f32; 32];
    for i in 0..8 {
        for j in 0..4 {
            let mut v = 0.0f32;
            for m in 0..4 {
                v += k[i * 4 + m] * s[m * 4 + j];
            }
            ks[i * 4 + j] = v;
        }
    }
    let mut out = *cov;
    for i in 0..8 {
        for j in 0..8 {
            let mut v = 0.0f32;
            for m in 0..4 {
                v += ks[i * 4 + m] * k[j * 4 + m];
            }
            out[i * 8 + j] -= v;
        }
    }
    out
}

/// `(I - K H) P (I - K H)^T + K diag(r) K^T`, with `(I - K H)[i][j] = delta_ij - K[i][j]` for `j < 4`.
///
/// The right half of `I - K H` is the identity, so its products are written out: the skipped
/// terms are exact zeros (finite covariance), and adding `+-0` to a sum that starts at `+0`
/// changes no bit. The sums keep the dense product's order; a non-finite covariance still gives
/// a non-finite result, so the update is discarded as before.
fn joseph_cov(cov: &[f32; 64], k: &[f32; 32], r: [f32; 4]) -> [f32; 64] {
    // Left 8x4 block of `I - K H` and `K`, transposed (`[t][j]`) so that a whole output row
    // accumulates at once; every entry still sums its terms in ascending `t`.
    let (mut ikh_t, mut k_t) = ([[0.0f32; 8]; 4], [[0.0f32; 8]; 4]);
    for j in 0..8 {
        for t in 0..4 {
            let delta = if j == t { 1.0 } else { 0.0 };
            ikh_t[t][j] = delta - k[j * 4 + t];
            k_t[t][j] = k[j * 4 + t];
        }
    }
    // `M = (I - K H) P`.
    let mut m = [[0.0f32; 8]; 8];
    for (i, row) in m.iter_mut().enumerate() {
        for t in 0..4 {
            let c = ikh_t[t][i];
            for j in 0..8 {
                row[j] += c * cov[t * 8 + j];
            }
        }
        if i >= 4 {
            for j in 0..8 {
                row[j] += cov[i * 8 + j];
            }
        }
    }
    // `M (I - K H)^T + K diag(r) K^T`.
    let mut out = [0.0f32; 64];
    for (i, mi) in m.iter().enumerate() {
        let (mut row, mut krk) = ([0.0f32; 8], [0.0f32; 8]);
        for t in 0..4 {
            let (mt, kr) = (mi[t], k[i * 4 + t] * r[t]);
            for j in 0..8 {
                row[j] += mt * ikh_t[t][j];
                krk[j] += kr * k_t[t][j];
            }
        }
        for j in 4..8 {
            row[j] += mi[j];
        }
        for j in 0..8 {
            out[i * 8 + j] = row[j] + krk[j];
        }
    }
    out
}

#[cfg(test)]
mod tests;
