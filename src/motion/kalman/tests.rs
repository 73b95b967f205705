use super::*;

/// Solve `L L^T x = b` for the full 4x4 factor: forward then backward substitution.
fn chol_solve4(l: &[f32; 16], b: [f32; 4]) -> [f32; 4] {
    let y = forward_solve4(l, b, 4);
    let mut x = [0.0f32; 4];
    for i in (0..4).rev() {
        let mut v = y[i];
        for k in (i + 1)..4 {
            v -= l[k * 4 + i] * x[k];
        }
        x[i] = v / l[i * 4 + i];
    }
    x
}

#[test]
fn gain_rows_are_bitwise_one_row_solves() {
    let s = [
        4.0, 2.0, 0.4, 0.0, 2.0, 5.0, 0.0, 1.0, 0.4, 0.0, 3.0, 0.5, 0.0, 1.0, 0.5, 2.0,
    ];
    let l = cholesky4(&s, 4);
    let cov: [f32; 64] = std::array::from_fn(|n| ((n * 37 % 23) as f32 - 11.0) / 7.0);
    let k_t = gain_t(&cov, &l);
    for i in 0..8 {
        let b = [cov[i * 8], cov[i * 8 + 1], cov[i * 8 + 2], cov[i * 8 + 3]];
        let row = chol_solve4(&l, b);
        assert!((0..4).all(|j| row[j].to_bits() == k_t[j][i].to_bits()));
    }
}

#[test]
fn cholesky_reconstructs_and_solves() {
    let s = [
        4.0, 2.0, 0.4, 0.0, 2.0, 5.0, 0.0, 1.0, 0.4, 0.0, 3.0, 0.5, 0.0, 1.0, 0.5, 2.0,
    ];
    let l = cholesky4(&s, 4);
    for i in 0..4 {
        for j in 0..4 {
            let v: f32 = (0..4).map(|k| l[i * 4 + k] * l[j * 4 + k]).sum();
            assert!((v - s[i * 4 + j]).abs() < 1e-5);
        }
    }
    let x = chol_solve4(&l, [1.0, 2.0, 3.0, 4.0]);
    for i in 0..4 {
        let v: f32 = (0..4).map(|k| s[i * 4 + k] * x[k]).sum();
        assert!((v - [1.0, 2.0, 3.0, 4.0][i]).abs() < 1e-5);
    }
}

#[test]
fn singular_matrix_is_floored_not_nan() {
    let l = cholesky4(&[0.0; 16], 4);
    assert!(l.iter().all(|v| v.is_finite()));
    let mut mean = [1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let mut cov = [0.0f32; 64];
    correct(
        &mut mean,
        &mut cov,
        [3.0, 4.0, 0.0, 0.0],
        [0.0; 4],
        CovUpdate::Simple,
    );
    assert!(mean.iter().chain(cov.iter()).all(|v| v.is_finite()));
}

#[test]
fn non_finite_update_marks_the_mean() {
    for form in [CovUpdate::Joseph, CovUpdate::Simple] {
        let mut mean = [1.0; 8];
        let mut cov = diag_from_std([1.0; 8]);
        cov[9] = f32::NAN;
        let finite = correct(&mut mean, &mut cov, [2.0; 4], [1.0; 4], form);
        assert!(!finite);
        assert!(mean.iter().all(|v| v.is_nan()), "{form:?}: {mean:?}");
        let mut mean = [1.0; 8];
        let mut cov = diag_from_std([1.0; 8]);
        assert!(correct(&mut mean, &mut cov, [2.0; 4], [1.0; 4], form));
        assert!(mean.iter().all(|v| v.is_finite()));
        // A bad measurement leaves the state as it was.
        let before = (mean, cov);
        assert!(!correct(&mut mean, &mut cov, [f32::NAN; 4], [1.0; 4], form));
        assert_eq!((mean, cov), before);
    }
}

#[test]
fn propagate_matches_dense_product() {
    let mut cov = [0.0f32; 64];
    for i in 0..8 {
        for j in 0..8 {
            cov[i * 8 + j] =
                1.0 / (1.0 + (i as f32 - j as f32).abs()) + if i == j { 1.0 } else { 0.0 };
        }
    }
    let mut f = [0.0f32; 64];
    for i in 0..8 {
        f[i * 8 + i] = 1.0;
        if i < 4 {
            f[i * 8 + i + 4] = 1.0;
        }
    }
    let mut dense = [0.0f32; 64];
    for i in 0..8 {
        for j in 0..8 {
            dense[i * 8 + j] = (0..8)
                .flat_map(|a| (0..8).map(move |b| (a, b)))
                .map(|(a, b)| f[i * 8 + a] * cov[a * 8 + b] * f[j * 8 + b])
                .sum();
        }
    }
    let mut mean = [1.0, 2.0, 3.0, 4.0, 0.5, 0.5, 0.5, 0.5];
    propagate(&mut mean, &mut cov, [0.0; 8]);
    assert_eq!(mean[..4], [1.5, 2.5, 3.5, 4.5]);
    for (a, b) in cov.iter().zip(dense.iter()) {
        assert!((a - b).abs() < 1e-5);
    }
}

/// The Joseph form as a dense product, the order [`joseph_cov`] must reproduce bit for bit.
fn dense_joseph(cov: &[f32; 64], k: &[f32; 32], r: [f32; 4]) -> [f32; 64] {
    let mut ikh = diag_from_var([1.0; 8]);
    for i in 0..8 {
        for j in 0..4 {
            ikh[i * 8 + j] -= k[i * 4 + j];
        }
    }
    let mul = |a: &[f32; 64], b: &[f32; 64], bt: bool| {
        let mut o = [0.0f32; 64];
        for i in 0..8 {
            for j in 0..8 {
                let mut v = 0.0f32;
                for t in 0..8 {
                    v += a[i * 8 + t] * if bt { b[j * 8 + t] } else { b[t * 8 + j] };
                }
                o[i * 8 + j] = v;
            }
        }
        o
    };
    let mut out = mul(&mul(&ikh, cov, false), &ikh, true);
    for i in 0..8 {
        for j in 0..8 {
            let mut krk = 0.0f32;
            for t in 0..4 {
                krk += k[i * 4 + t] * r[t] * k[j * 4 + t];
            }
            out[i * 8 + j] += krk;
        }
    }
    out
}

#[test]
fn joseph_form_is_bitwise_the_dense_product() {
    let mut state = 3u32;
    let mut next = || {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        // Some exact zeros and negative zeros among the values.
        match state >> 29 {
            0 => 0.0,
            1 => -0.0,
            _ => (state >> 8) as f32 / (1u32 << 24) as f32 * 20.0 - 10.0,
        }
    };
    for _ in 0..2000 {
        let cov: [f32; 64] = std::array::from_fn(|_| next());
        let k: [f32; 32] = std::array::from_fn(|_| next());
        let r = [next(), next(), next(), next()];
        let (got, want) = (joseph_cov(&cov, &k, r), dense_joseph(&cov, &k, r));
        assert!(
            got.iter()
                .zip(&want)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
    }
}

/// Inverse of a 4x4 matrix by Gauss-Jordan elimination with partial pivoting, float64.
fn inverse4(s: &[f64; 16]) -> [f64; 16] {
    let mut a = *s;
    let mut inv: [f64; 16] = std::array::from_fn(|n| if n % 5 == 0 { 1.0 } else { 0.0 });
    for c in 0..4 {
        let p = (c..4).max_by(|&x, &y| a[x * 4 + c].abs().total_cmp(&a[y * 4 + c].abs()));
        let p = p.unwrap();
        for k in 0..4 {
            a.swap(c * 4 + k, p * 4 + k);
            inv.swap(c * 4 + k, p * 4 + k);
        }
        let d = a[c * 4 + c];
        for k in 0..4 {
            a[c * 4 + k] /= d;
            inv[c * 4 + k] /= d;
        }
        for r in (0..4).filter(|&r| r != c) {
            let f = a[r * 4 + c];
            for k in 0..4 {
                a[r * 4 + k] -= f * a[c * 4 + k];
                inv[r * 4 + k] -= f * inv[c * 4 + k];
            }
        }
    }
    inv
}

/// The textbook update in float64 with an explicit inverse: `S = H P H^T + R`,
/// `K = P H^T S^-1`, `x += K (z - H x)`, `P -= K S K^T` (which the Joseph form equals for
/// this optimal gain).
fn textbook_update(mean: &[f32; 8], cov: &[f32; 64], z: [f32; 4], r: [f32; 4]) -> Vec<f64> {
    let p = |i: usize, j: usize| cov[i * 8 + j] as f64;
    let s: [f64; 16] =
        std::array::from_fn(|n| p(n / 4, n % 4) + if n % 5 == 0 { r[n / 4] as f64 } else { 0.0 });
    let si = inverse4(&s);
    let k: [f64; 32] =
        std::array::from_fn(|n| (0..4).map(|m| p(n / 4, m) * si[m * 4 + n % 4]).sum());
    let y: [f64; 4] = std::array::from_fn(|j| z[j] as f64 - mean[j] as f64);
    let mut out: Vec<f64> = (0..8)
        .map(|i| mean[i] as f64 + (0..4).map(|j| k[i * 4 + j] * y[j]).sum::<f64>())
        .collect();
    for i in 0..8 {
        for j in 0..8 {
            let ksk: f64 = (0..4)
                .flat_map(|a| (0..4).map(move |b| (a, b)))
                .map(|(a, b)| k[i * 4 + a] * s[a * 4 + b] * k[j * 4 + b])
                .sum();
            out.push(p(i, j) - ksk);
        }
    }
    out
}

/// Both covariance forms of [`correct`] agree with the float64 textbook update on seeded
/// dense covariances (`P = A A^T + I`): each entry of the mean to `1e-4` of the mean's largest
/// entry, of the covariance to `1e-4` of the covariance's largest (measured worst: `5.1e-7`).
#[test]
fn correct_matches_a_float64_textbook_update() {
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f32 / (1u64 << 53) as f32 * 2.0 - 1.0
    };
    for case in 0..20 {
        let a: [f32; 64] = std::array::from_fn(|_| next() * 3.0);
        let cov: [f32; 64] = std::array::from_fn(|n| {
            let (i, j) = (n / 8, n % 8);
            (0..8).map(|k| a[i * 8 + k] * a[j * 8 + k]).sum::<f32>()
                + if i == j { 1.0 } else { 0.0 }
        });
        let mean: [f32; 8] = std::array::from_fn(|_| next() * 50.0);
        let z: [f32; 4] = std::array::from_fn(|j| mean[j] + next() * 5.0);
        let r: [f32; 4] = std::array::from_fn(|_| 0.5 + next().abs() * 4.0);
        let want = textbook_update(&mean, &cov, z, r);
        let max = |v: &[f64]| v.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let (mean_scale, cov_scale) = (max(&want[..8]), max(&want[8..]));
        for form in [CovUpdate::Simple, CovUpdate::Joseph] {
            let (mut m, mut c) = (mean, cov);
            assert!(correct(&mut m, &mut c, z, r, form));
            let got = m.iter().chain(c.iter()).map(|&v| v as f64);
            for (n, (g, w)) in got.zip(&want).enumerate() {
                let scale = if n < 8 { mean_scale } else { cov_scale };
                assert!(
                    (g - w).abs() <= 1e-4 * scale,
                    "case {case} {form:?} entry {n}: {g} vs {w}"
                );
            }
        }
    }
}
