//! Gaussian-smoothed interpolation (GSI) of StrongSORT++ (Du et al. 2023, official `GSI.py`):
//! an offline pass over a whole sequence's results. Per track, gaps shorter than `interval`
//! frames are first filled by linear interpolation; then each coordinate (`x`, `y`, `w`, `h`)
//! is replaced by the posterior mean of a Gaussian-process regression on the frame number with
//! a fixed RBF kernel `k(t, t') = exp(-(t - t')^2 / (2 l^2))`, noise `1e-10` (scikit-learn's
//! `GaussianProcessRegressor` default, no target normalisation), evaluated at the track's own
//! frames. The length scale adapts to the track length `n` (after interpolation):
//! `l = clip(tau * ln(tau^3 / n), 1 / tau, tau^2)`.

use serde::{Deserialize, Serialize};

use crate::io::MotRecord;
use crate::{Error, Result};

/// GSI parameters (StrongSORT++ uses `interval = 20`, `tau = 10`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GsiConfig {
    /// Gaps are filled when the frame difference between consecutive boxes of a track is
    /// greater than 1 and strictly smaller than this value (default 20: up to 18 missing frames).
    pub interval: u32,
    /// Smoothness `tau` of the adaptive RBF length scale (default 10).
    pub tau: f64,
}

impl Default for GsiConfig {
    fn default() -> Self {
        Self {
            interval: 20,
            tau: 10.0,
        }
    }
}

/// GP observation noise added to the kernel diagonal (scikit-learn's `alpha` default).
const GP_NOISE: f64 = 1e-10;

/// Runs linear interpolation then Gaussian smoothing; rows come back sorted by id, then
/// frame, with `conf = 1` and `class = visibility = -1` as the official script writes them.
pub fn gsi(rows: &[MotRecord], cfg: &GsiConfig) -> Result<Vec<MotRecord>> {
    gaussian_smooth(&linear_interpolation(rows, cfg.interval), cfg.tau)
}

/// Fills the gaps of every track by linear interpolation of all columns: between consecutive
/// boxes of one id at frames `f0 < f1 < f0 + interval`, one row per missing frame is added
/// (none where `f1 = f0 + 1`). Output is sorted by id, then frame.
pub fn linear_interpolation(rows: &[MotRecord], interval: u32) -> Vec<MotRecord> {
    let mut sorted = rows.to_vec();
    sorted.sort_by_key(|r| (r.id, r.frame));
    let mut out = Vec::with_capacity(sorted.len());
    for (k, cur) in sorted.iter().enumerate() {
        if let Some(prev) = k.checked_sub(1).map(|p| &sorted[p])
            && prev.id == cur.id
            && (cur.frame as u64) < prev.frame as u64 + interval as u64
        {
            let span = (cur.frame - prev.frame) as f64;
            for step in 1..cur.frame - prev.frame {
                let t = step as f64 / span;
                let lerp = |a: f64, b: f64| a + (b - a) * t;
                out.push(MotRecord {
                    frame: prev.frame + step,
                    id: cur.id,
                    x: lerp(prev.x, cur.x),
                    y: lerp(prev.y, cur.y),
                    w: lerp(prev.w, cur.w),
                    h: lerp(prev.h, cur.h),
                    conf: lerp(prev.conf, cur.conf),
                    class: cur.class,
                    visibility: lerp(prev.visibility, cur.visibility),
                });
            }
        }
        out.push(*cur);
    }
    out
}

/// Smooths every track's `x`, `y`, `w`, `h` with a Gaussian process on the frame number
/// (see the module docs). Output is sorted by id, then frame.
pub fn gaussian_smooth(rows: &[MotRecord], tau: f64) -> Result<Vec<MotRecord>> {
    if !(tau.is_finite() && tau > 0.0) {
        return Err(Error::Invalid(format!(
            "GSI tau must be a positive number, got {tau}"
        )));
    }
    let mut sorted = rows.to_vec();
    sorted.sort_by_key(|r| (r.id, r.frame));
    let mut out = Vec::with_capacity(sorted.len());
    for track in sorted.chunk_by(|a, b| a.id == b.id) {
        let n = track.len();
        // The official clip to [1 / tau, tau^2]: its top never binds, since
        // `tau ln(tau^3 / n) > tau^2` needs `n < tau^3 exp(-tau)`, at most 1.34 (tau = 3),
        // and one row's mean is its value at any scale.
        let scale = (tau * (tau.powi(3) / n as f64).ln()).max(1.0 / tau);
        let t: Vec<f64> = track.iter().map(|r| r.frame as f64 / scale).collect();
        let kernel = |i: usize, j: usize| (-0.5 * (t[i] - t[j]).powi(2)).exp();
        let mut l: Vec<f64> = (0..n * n).map(|k| kernel(k / n, k % n)).collect();
        for i in 0..n {
            l[i * n + i] += GP_NOISE;
        }
        cholesky_in_place(&mut l, n).ok_or_else(|| {
            Error::Invalid(format!(
                "GSI: the GP kernel of track {} is not positive definite",
                track[0].id
            ))
        })?;
        let coords: [fn(&MotRecord) -> f64; 4] = [|r| r.x, |r| r.y, |r| r.w, |r| r.h];
        let smoothed = coords.map(|get| {
            let weights = cho_solve(&l, n, track.iter().map(get).collect());
            (0..n)
                .map(|i| (0..n).map(|j| kernel(i, j) * weights[j]).sum::<f64>())
                .collect::<Vec<f64>>()
        });
        out.extend(track.iter().enumerate().map(|(i, r)| MotRecord {
            frame: r.frame,
            id: r.id,
            x: smoothed[0][i],
            y: smoothed[1][i],
            w: smoothed[2][i],
            h: smoothed[3][i],
            conf: 1.0,
            class: -1,
            visibility: -1.0,
        }));
    }
    Ok(out)
}

/// Lower Cholesky factor of the row-major `n x n` matrix `a`, in place (upper part left
/// as is). `None` when a pivot is not positive.
fn cholesky_in_place(a: &mut [f64], n: usize) -> Option<()> {
    for j in 0..n {
        let d = a[j * n + j] - (0..j).map(|k| a[j * n + k].powi(2)).sum::<f64>();
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        let ljj = d.sqrt();
        a[j * n + j] = ljj;
        for i in j + 1..n {
            let s: f64 = (0..j).map(|k| a[i * n + k] * a[j * n + k]).sum();
            a[i * n + j] = (a[i * n + j] - s) / ljj;
        }
    }
    Some(())
}

/// Solves `L L^T x = b` with the lower factor stored in `l`.
fn cho_solve(l: &[f64], n: usize, mut b: Vec<f64>) -> Vec<f64> {
    for i in 0..n {
        let s: f64 = (0..i).map(|k| l[i * n + k] * b[k]).sum();
        b[i] = (b[i] - s) / l[i * n + i];
    }
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|k| l[k * n + i] * b[k]).sum();
        b[i] = (b[i] - s) / l[i * n + i];
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(frame: u32, id: i64, x: f64) -> MotRecord {
        MotRecord {
            frame,
            id,
            x,
            y: 2.0 * x,
            w: 10.0,
            h: 20.0,
            conf: 0.5,
            class: -1,
            visibility: -1.0,
        }
    }

    #[test]
    fn interpolation_fills_short_gaps_only() {
        let rows = [
            rec(1, 1, 0.0),
            rec(5, 1, 40.0),
            rec(25, 1, 0.0),
            rec(3, 2, 7.0),
        ];
        let out = linear_interpolation(&rows, 20);
        let frames: Vec<(i64, u32)> = out.iter().map(|r| (r.id, r.frame)).collect();
        assert_eq!(
            frames,
            [(1, 1), (1, 2), (1, 3), (1, 4), (1, 5), (1, 25), (2, 3)]
        );
        assert_eq!(out[2].x, 20.0);
        assert_eq!(out[3].y, 60.0);
        // A gap of exactly `interval` frames is not filled.
        assert_eq!(
            linear_interpolation(&[rec(1, 1, 0.0), rec(21, 1, 1.0)], 20).len(),
            2
        );
        assert_eq!(
            linear_interpolation(&[rec(1, 1, 0.0), rec(20, 1, 1.0)], 20).len(),
            20
        );
    }

    #[test]
    fn smoothing_fills_gap_and_reduces_jitter() {
        let rows: Vec<MotRecord> = (1..=60)
            .filter(|f| !(20..30).contains(f))
            .map(|f| rec(f, 3, f as f64 + if f % 2 == 0 { 2.0 } else { -2.0 }))
            .collect();
        let out = gsi(&rows, &GsiConfig::default()).unwrap();
        assert_eq!(out.len(), 60);
        assert!(out.iter().all(|r| r.conf == 1.0 && r.id == 3));
        let rough: f64 = rows
            .windows(3)
            .map(|w| (w[0].x - 2.0 * w[1].x + w[2].x).abs())
            .sum();
        let smooth: f64 = out
            .windows(3)
            .map(|w| (w[0].x - 2.0 * w[1].x + w[2].x).abs())
            .sum();
        assert!(smooth < 0.2 * rough, "{smooth} vs {rough}");
        for r in &out[5..55] {
            assert!((r.x - r.frame as f64).abs() < 1.0, "{r:?}");
            assert!((r.w - 10.0).abs() < 1e-3, "{r:?}");
        }
    }

    #[test]
    fn long_tracks_use_the_smallest_scale_and_stay_put() {
        // n > tau^3 clips the length scale to 1/tau: the kernel is the identity.
        let rows: Vec<MotRecord> = (1..=1200).map(|f| rec(f, 1, (f % 7) as f64)).collect();
        let out = gaussian_smooth(&rows, 10.0).unwrap();
        // Neighbours weigh exp(-50) ~ 2e-22, so each value comes back divided by 1 + 1e-10
        // (the noise); a scale of 1 would move them by ~1e-9 of themselves.
        for (a, b) in rows.iter().zip(&out) {
            let want = a.x / (1.0 + GP_NOISE);
            assert!(
                (b.x - want).abs() <= 1e-14 * a.x.abs().max(1.0),
                "{a:?} {b:?}"
            );
        }
    }

    /// The script's `tracks()`: id 3 on frames 1..=60 but 20..=29, jittered; id 5 on frames
    /// 4..=9 and 35..=37.
    fn tracks() -> Vec<MotRecord> {
        let row = |frame: u32, id, [x, y, w, h]: [f64; 4]| MotRecord {
            frame,
            id,
            x,
            y,
            w,
            h,
            conf: 0.5,
            class: 1,
            visibility: 0.8,
        };
        let mut rows: Vec<MotRecord> = (1..=60u32)
            .filter(|f| !(20..30).contains(f))
            .map(|f| {
                let (ff, j) = (f64::from(f), if f % 2 == 0 { 2.0 } else { -2.0 });
                let w = 10.0 + f64::from(f % 3);
                row(f, 3, [ff + j, 2.0 * ff - j, w, 20.0 + 0.1 * ff])
            })
            .collect();
        rows.extend((4..10).chain(35..38).map(|f: u32| {
            let ff = f64::from(f);
            row(
                f,
                5,
                [
                    100.0 - 3.0 * ff,
                    50.0 + f64::from(f % 4),
                    30.0,
                    60.0 - 0.5 * ff,
                ],
            )
        }));
        rows
    }

    #[test]
    fn gsi_matches_scikit_learn() {
        // `scripts/gsi_reference.py`: frame, id, then x, y, w, h.
        let want: [(u32, i64, [f64; 4]); 4] = [
            (1, 3, [0.084320068, 2.915740967, 11.187575817, 20.099989331]),
            (
                24,
                3,
                [23.879638672, 48.120544434, 10.484091043, 22.399995663],
            ),
            (
                60,
                3,
                [61.105957031, 118.893798828, 10.557218552, 25.999980949],
            ),
            (
                35,
                5,
                [-4.999611915, 52.471545956, 29.999994879, 42.500057284],
            ),
        ];
        let out = gsi(&tracks(), &GsiConfig::default()).unwrap();
        assert_eq!(out.len(), 69);
        for (frame, id, v) in want {
            let r = out.iter().find(|r| (r.frame, r.id) == (frame, id)).unwrap();
            let got = [r.x, r.y, r.w, r.h];
            // Measured within 1.1e-4 on id 3 and 2.2e-7 on id 5: at id 3's length scale
            // (28 frames) the kernel's condition number near 1e10 costs both solvers digits.
            for (g, w) in got.iter().zip(v) {
                assert!(
                    (g - w).abs() < 5e-4,
                    "frame {frame} id {id}: {got:?} against {v:?}"
                );
            }
            assert_eq!((r.conf, r.class, r.visibility), (1.0, -1, -1.0));
        }
        // The filled gap's frames are smoothed like the rest.
        let frames: Vec<u32> = out.iter().filter(|r| r.id == 3).map(|r| r.frame).collect();
        assert_eq!(frames, (1..=60).collect::<Vec<_>>());
    }

    #[test]
    fn cholesky_by_hand() {
        // [[4, 2], [2, 3]] = L L^T with L = [[2, 0], [1, sqrt 2]]; L y = (2, 3) gives
        // y = (1, sqrt 2), then L^T x = y gives x = (0, 1).
        let mut a = [4.0, 2.0, 2.0, 3.0];
        assert_eq!(cholesky_in_place(&mut a, 2), Some(()));
        assert_eq!(a, [2.0, 2.0, 1.0, 2f64.sqrt()]);
        let x = cho_solve(&a, 2, vec![2.0, 3.0]);
        assert!(x[0].abs() < 1e-15 && (x[1] - 1.0).abs() < 1e-15, "{x:?}");
        // Not positive definite (second pivot 1 - 4), or NaN: no factor.
        assert_eq!(cholesky_in_place(&mut [1.0, 2.0, 2.0, 1.0], 2), None);
        assert_eq!(cholesky_in_place(&mut [f64::NAN], 1), None);
    }

    #[test]
    fn empty_and_bad_input() {
        assert!(gsi(&[], &GsiConfig::default()).unwrap().is_empty());
        let bad = GsiConfig {
            tau: 0.0,
            ..Default::default()
        };
        assert!(gsi(&[rec(1, 1, 0.0)], &bad).is_err());
        for tau in [f64::NAN, -1.0, f64::INFINITY] {
            let e = gaussian_smooth(&[rec(1, 1, 0.0)], tau).unwrap_err();
            assert!(e.to_string().contains("tau"), "{e}");
        }
        assert_eq!(
            gsi(&[rec(4, 9, 3.0)], &GsiConfig::default()).unwrap()[0].frame,
            4
        );
    }
}
