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
