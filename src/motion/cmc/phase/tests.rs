//! Phase correlation against a naive DFT and against the module's steps written afresh on
//! numpy's FFT (`scripts/phase_reference.py`).

use super::*;
use crate::synth::rng::Rng;

/// A smooth sine texture moved by `(dx, dy)`.
fn pattern(w: usize, h: usize, dx: f32, dy: f32) -> GreyImage {
    let f = |x: f32, y: f32| {
        128.0
            + 60.0 * (0.31 * x + 0.2 * y).sin() * (0.17 * y - 0.05 * x).cos()
            + 40.0 * (0.083 * x * x / 40.0 + 0.11 * y).sin()
    };
    let pixels = (0..h)
        .flat_map(|y| (0..w).map(move |x| f(x as f32 - dx, y as f32 - dy)))
        .collect();
    GreyImage {
        width: w,
        height: h,
        pixels,
    }
}

/// 64 bumps `(cx, cy, r, a)` over twice the frame, centred on it, from a 31-bit LCG (the
/// script's `bumps`).
fn bumps(w: usize, h: usize, seed: u64) -> Vec<[f64; 4]> {
    let mut state = seed;
    let mut unit = || {
        state = (state * 1103515245 + 12345) % (1 << 31);
        state as f64 / (1u64 << 31) as f64
    };
    (0..64)
        .map(|_| {
            let (cx, cy) = (
                (2.0 * unit() - 0.5) * w as f64,
                (2.0 * unit() - 0.5) * h as f64,
            );
            [cx, cy, 3.0 + 10.0 * unit(), 80.0 * unit() - 40.0]
        })
        .collect()
}

/// The script's bump image moved by `(dx, dy)`: only `+ - * /` in f64, so both sides read
/// bit-equal grey levels.
fn bump_image(w: usize, h: usize, dx: f64, dy: f64, seed: u64) -> GreyImage {
    let bumps = bumps(w, h, seed);
    let pixels = (0..h * w)
        .map(|i| {
            let (u, v) = ((i % w) as f64 - dx, (i / w) as f64 - dy);
            let mut f = 128.0;
            for &[cx, cy, r, a] in &bumps {
                let t = 1.0 - ((u - cx) * (u - cx) + (v - cy) * (v - cy)) / (r * r);
                f += if t > 0.0 { a * (t * t * t) } else { 0.0 };
            }
            f as f32
        })
        .collect();
    GreyImage {
        width: w,
        height: h,
        pixels,
    }
}

/// `sum_k x[k] exp(-+2 pi i j k / n)` in f64.
fn naive_dft(x: &[Complex], inverse: bool) -> Vec<[f64; 2]> {
    let n = x.len();
    let sign = if inverse { 1.0 } else { -1.0 };
    (0..n)
        .map(|j| {
            x.iter().enumerate().fold([0.0; 2], |acc, (k, v)| {
                let a = sign * 2.0 * std::f64::consts::PI * (j * k % n) as f64 / n as f64;
                let (s, c) = a.sin_cos();
                let (re, im) = (f64::from(v[0]), f64::from(v[1]));
                [acc[0] + re * c - im * s, acc[1] + re * s + im * c]
            })
        })
        .collect()
}

/// Seeded values in [-1, 1) (the simulator's generator).
fn noise(n: usize, seed: u64) -> Vec<f32> {
    let mut rng = Rng::new(seed, 0, 0);
    (0..n).map(|_| rng.range(-1.0, 1.0) as f32).collect()
}

fn assert_close(got: &[Complex], want: &[[f64; 2]], tol: f64, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        let err = (f64::from(g[0]) - w[0]).hypot(f64::from(g[1]) - w[1]);
        assert!(err < tol, "{what} [{k}]: {g:?} against {w:?}");
    }
}

#[test]
fn fft_matches_a_naive_dft_both_ways() {
    for n in [1, 2, 4, 8, 16, 64] {
        let v = noise(2 * n, n as u64);
        let x: Vec<Complex> = v.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
        for inverse in [false, true] {
            let mut got = x.clone();
            Fft::new(n).run(&mut got, inverse);
            // f32 butterflies against f64 sums: measured 1.2e-6 at most.
            assert_close(&got, &naive_dft(&x, inverse), 1e-5, &format!("n {n}"));
        }
    }
}

/// The zero-padded `w x h` image `img` in a correlator's layout, and its naive 2-D DFT.
fn padded_and_dft(pc: &PhaseCorrelator, img: &[f32], w: usize) -> (Vec<Complex>, Vec<[f64; 2]>) {
    let (pw, ph) = (pc.fx.n, pc.fy.n);
    let mut z = vec![[0.0f32; 2]; pw * ph];
    for (i, &v) in img.iter().enumerate() {
        z[(i / w) * pw + i % w] = [v, 0.0];
    }
    let rows: Vec<Vec<[f64; 2]>> = z.chunks_exact(pw).map(|r| naive_dft(r, false)).collect();
    let mut out = vec![[0.0; 2]; pw * ph];
    for x in 0..pw {
        let col: Vec<Complex> = (0..ph)
            .map(|y| [rows[y][x][0] as f32, rows[y][x][1] as f32])
            .collect();
        for (y, v) in naive_dft(&col, false).into_iter().enumerate() {
            out[y * pw + x] = v;
        }
    }
    (z, out)
}

#[test]
fn real_transforms_match_a_naive_dft() {
    // Odd and even row counts, two rows, one row, one column, a single pixel.
    for (w, h) in [(6, 5), (5, 4), (3, 2), (7, 1), (1, 6), (1, 1), (3, 3)] {
        let mut pc = PhaseCorrelator::new(w, h);
        let img = noise(w * h, (w * 31 + h) as u64);
        let (z, want) = padded_and_dft(&pc, &img, w);
        pc.cur = z.clone();
        pc.forward_real(h);
        // Measured: 7.1e-7 forward, 1.2e-7 n back.
        assert_close(&pc.cur, &want, 1e-5, &format!("{w}x{h} forward"));
        // Back: the unscaled inverse of a real image's spectrum is n times the image; paired
        // rows leave exact zeros in the imaginary parts, a single row its rounding.
        pc.inverse_real();
        let n = (pc.fx.n * pc.fy.n) as f64;
        let back: Vec<[f64; 2]> = z.iter().map(|v| [f64::from(v[0]) * n, 0.0]).collect();
        assert_close(&pc.cur, &back, 1e-6 * n, &format!("{w}x{h} inverse"));
        assert!(h < 2 || pc.cur.iter().all(|v| v[1] == 0.0), "{w}x{h}");
    }
}

#[test]
fn shifts_and_responses_match_the_reference() {
    // (size, shift, seed of the second frame), then the script's shift and response.
    let cases: [(_, _, [f64; 3]); 6] = [
        ((160, 100), (3.4, -2.7, 7), [3.316999, -2.808374, 0.582828]),
        (
            (160, 100),
            (40.0, 17.0, 7),
            [39.982429, 16.985095, 0.569085],
        ),
        ((37, 21), (-5.6, 3.2, 7), [-5.445369, 2.998040, 0.411172]),
        ((50, 1), (4.3, 0.0, 7), [4.175443, 0.0, 0.718815]),
        ((1, 40), (0.0, -6.2, 7), [0.0, -6.008004, 0.826724]),
        ((64, 48), (0.0, 0.0, 8), [6.240315, 8.973947, 0.189861]),
    ];
    for ((w, h), (dx, dy, seed), [sx, sy, resp]) in cases {
        let mut pc = PhaseCorrelator::new(w, h);
        assert!(pc.push(&bump_image(w, h, 0.0, 0.0, 7)).is_none());
        let s = pc.push(&bump_image(w, h, dx, dy, seed)).unwrap();
        // f32 transforms against numpy's f64: measured within 2.4e-6, and 1.5e-5 on the
        // unrelated frames' flat peak.
        let tol = 5e-5;
        assert!(
            (f64::from(s.shift[0]) - sx).abs() < tol
                && (f64::from(s.shift[1]) - sy).abs() < tol
                && (f64::from(s.response) - resp).abs() < tol,
            "{w}x{h} ({dx}, {dy}): {s:?}"
        );
    }
}

#[test]
fn finds_integer_and_large_shifts() {
    for (dx, dy) in [(0.0, 0.0), (3.0, -2.0), (-21.0, 9.0), (40.0, 17.0)] {
        let mut pc = PhaseCorrelator::new(160, 100);
        assert!(pc.push(&pattern(160, 100, 0.0, 0.0)).is_none());
        let s = pc.push(&pattern(160, 100, dx, dy)).unwrap();
        assert!(
            (s.shift[0] - dx).abs() < 0.3 && (s.shift[1] - dy).abs() < 0.3,
            "({dx}, {dy}): {s:?}"
        );
        assert!(s.response > 0.1, "{s:?}");
    }
}

#[test]
fn frames_chain_and_reset_forgets() {
    // Each shift is against the frame before: 0 -> 3 -> 1 gives +3, then -2.
    let mut pc = PhaseCorrelator::new(160, 100);
    assert!(pc.push(&pattern(160, 100, 0.0, 0.0)).is_none());
    for (at, want) in [(3.0, 3.0), (1.0, -2.0)] {
        let s = pc.push(&pattern(160, 100, at, 0.0)).unwrap();
        assert!((s.shift[0] - want).abs() < 0.3, "{s:?}");
    }
    pc.reset();
    assert!(pc.push(&pattern(160, 100, 5.0, 0.0)).is_none());
}

#[test]
fn flat_frames_give_no_shift() {
    // Nothing to correlate: every bin of the cross-power spectrum is dropped, the surface is
    // zero, and the first of its tied maxima (no shift) stands.
    let flat = GreyImage {
        width: 24,
        height: 10,
        pixels: vec![90.0; 240],
    };
    let mut pc = PhaseCorrelator::new(24, 10);
    assert!(pc.push(&flat).is_none());
    let s = pc.push(&flat).unwrap();
    assert_eq!((s.shift, s.response), ([0.0, 0.0], 0.0));
}

#[test]
fn wrong_size_gives_none() {
    let mut pc = PhaseCorrelator::new(16, 16);
    assert!(pc.push(&pattern(8, 8, 0.0, 0.0)).is_none());
    assert_eq!(pc.size(), (16, 16));
}
