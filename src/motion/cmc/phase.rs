//! Phase correlation (Kuglin & Hines 1975, "The phase correlation image alignment method"),
//! the second camera-motion estimator next to ECC.
//!
//! Why this one: ECC is a local Gauss-Newton search that starts at the identity, so it
//! fails or converges to a wrong optimum once the per-frame shift exceeds a few pixels of the
//! downscaled frame (fast pans, aerial footage, low frame rates). Phase correlation finds
//! any translation up to half the (padded) frame in one shot, costs two FFTs of the padded
//! small frame per frame (the previous spectrum is kept; with this plain radix-2 FFT about
//! what ECC's few iterations cost on a 1920x1080 frame at scale 0.1) and has no iteration to
//! diverge. It only measures
//! translation, so [`super::CameraMotion`] can hand its shift to ECC as the initial warp
//! (`phase_refine`), which recovers rotation/scale and sub-pixel accuracy from a start that
//! lies inside ECC's convergence basin. Corner tracking with RANSAC would also cope with
//! large motion, but costs far more per frame and needs feature detection tuned per scene.
//!
//! Steps: subtract the mean, apply a Hann window (suppressing the wrap-around edges),
//! zero-pad to powers of two, FFT; the normalised cross-power spectrum
//! `F_cur conj(F_prev) / |.|` transforms back to a surface peaking at the shift `d` with
//! `cur(p + d) = prev(p)`; the peak is refined to sub-pixel by a parabola through it and its
//! neighbours on each axis.

use super::prepare::GreyImage;

type Complex = [f32; 2];

/// A radix-2 FFT plan of one length.
#[derive(Debug, Clone)]
struct Fft {
    n: usize,
    /// `exp(-2 pi i k / n)` for `k < n / 2`.
    twiddle: Vec<Complex>,
    /// Bit-reversed index of each position.
    rev: Vec<usize>,
}

impl Fft {
    fn new(n: usize) -> Self {
        let bits = n.trailing_zeros();
        let rev = (0..n)
            .map(|i| {
                if n == 1 {
                    0
                } else {
                    i.reverse_bits() >> (usize::BITS - bits)
                }
            })
            .collect();
        let twiddle = (0..n / 2)
            .map(|k| {
                let a = -2.0 * std::f64::consts::PI * k as f64 / n as f64;
                [a.cos() as f32, a.sin() as f32]
            })
            .collect();
        Self { n, twiddle, rev }
    }

    /// In-place transform of `x` (length `n`); `inverse` conjugates the twiddles (unscaled).
    fn run(&self, x: &mut [Complex], inverse: bool) {
        for i in 0..self.n {
            let j = self.rev[i];
            if i < j {
                x.swap(i, j);
            }
        }
        let mut len = 2;
        while len <= self.n {
            let step = self.n / len;
            let sign = if inverse { -1.0 } else { 1.0 };
            for block in x.chunks_exact_mut(len) {
                let (lo, hi) = block.split_at_mut(len / 2);
                for (k, (a, b)) in lo.iter_mut().zip(hi.iter_mut()).enumerate() {
                    let [wr, wi] = self.twiddle[k * step];
                    let wi = sign * wi;
                    let t = [b[0] * wr - b[1] * wi, b[0] * wi + b[1] * wr];
                    *b = [a[0] - t[0], a[1] - t[1]];
                    *a = [a[0] + t[0], a[1] + t[1]];
                }
            }
            len *= 2;
        }
    }
}

/// A translation found by phase correlation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseShift {
    /// Shift `(dx, dy)` of the current frame relative to the previous one, in the pixels of
    /// the images given (`cur(p + d) = prev(p)`).
    pub shift: [f32; 2],
    /// Height of the correlation peak (`1` for a pure circular shift, near `0` when the
    /// frames are unrelated).
    pub response: f32,
}

/// Streaming phase correlation: keeps the spectrum of the previous frame.
#[derive(Debug, Clone)]
pub struct PhaseCorrelator {
    size: (usize, usize),
    fx: Fft,
    fy: Fft,
    /// Hann window, `width * height`.
    window: Vec<f32>,
    prev: Vec<Complex>,
    cur: Vec<Complex>,
    column: Vec<Complex>,
}

impl PhaseCorrelator {
    /// A correlator for `width x height` frames (both at least 1).
    pub fn new(width: usize, height: usize) -> Self {
        let (pw, ph) = (width.next_power_of_two(), height.next_power_of_two());
        let hann = |n: usize| -> Vec<f32> {
            (0..n)
                .map(|i| {
                    if n < 2 {
                        1.0
                    } else {
                        let a = 2.0 * std::f64::consts::PI * i as f64 / (n - 1) as f64;
                        (0.5 * (1.0 - a.cos())) as f32
                    }
                })
                .collect()
        };
        let (wx, wy) = (hann(width), hann(height));
        let window = wy
            .iter()
            .flat_map(|a| wx.iter().map(move |b| a * b))
            .collect();
        Self {
            size: (width, height),
            fx: Fft::new(pw),
            fy: Fft::new(ph),
            window,
            prev: Vec::new(),
            cur: vec![[0.0; 2]; pw * ph],
            column: vec![[0.0; 2]; ph],
        }
    }

    /// The frame size this correlator was made for.
    pub fn size(&self) -> (usize, usize) {
        self.size
    }

    /// Forgets the previous frame.
    pub fn reset(&mut self) {
        self.prev.clear();
    }

    /// Column transforms of `self.cur` in place.
    fn columns(&mut self, inverse: bool) {
        let (pw, ph) = (self.fx.n, self.fy.n);
        for x in 0..pw {
            for y in 0..ph {
                self.column[y] = self.cur[y * pw + x];
            }
            self.fy.run(&mut self.column, inverse);
            for y in 0..ph {
                self.cur[y * pw + x] = self.column[y];
            }
        }
    }

    /// Forward 2-D FFT of the real image in `self.cur` (imaginary parts zero, rows from
    /// `rows` on all zero). Two real rows share one complex row transform: with
    /// `z = a + i b`, `A[f] = (Z[f] + conj Z[-f]) / 2` and `B[f] = (Z[f] - conj Z[-f]) / 2i`.
    fn forward_real(&mut self, rows: usize) {
        let (pw, ph) = (self.fx.n, self.fy.n);
        if ph < 2 {
            for row in self.cur.chunks_exact_mut(pw) {
                self.fx.run(row, false);
            }
        } else {
            for pair in self.cur.chunks_exact_mut(2 * pw).take(rows.div_ceil(2)) {
                let (a, b) = pair.split_at_mut(pw);
                for (za, zb) in a.iter_mut().zip(b.iter()) {
                    za[1] = zb[0];
                }
                self.fx.run(a, false);
                for f in 0..pw {
                    let (z, zn) = (a[f], a[(pw - f) % pw]);
                    b[f] = [0.5 * (z[1] + zn[1]), 0.5 * (zn[0] - z[0])];
                }
                for f in 0..=pw / 2 {
                    let g = (pw - f) % pw;
                    let (z, zn) = (a[f], a[g]);
                    let (af, ag) = (
                        [0.5 * (z[0] + zn[0]), 0.5 * (z[1] - zn[1])],
                        [0.5 * (zn[0] + z[0]), 0.5 * (zn[1] - z[1])],
                    );
                    a[f] = af;
                    a[g] = ag;
                }
            }
        }
        self.columns(false);
    }

    /// Inverse 2-D FFT of `self.cur` whose result is real (unscaled; the real values land in
    /// the real parts): after the columns, two rows share one complex row transform, since
    /// `IFFT(A + i B) = a + i b` for real `a`, `b`.
    fn inverse_real(&mut self) {
        let (pw, ph) = (self.fx.n, self.fy.n);
        self.columns(true);
        if ph < 2 {
            for row in self.cur.chunks_exact_mut(pw) {
                self.fx.run(row, true);
            }
            return;
        }
        for pair in self.cur.chunks_exact_mut(2 * pw) {
            let (a, b) = pair.split_at_mut(pw);
            for (za, zb) in a.iter_mut().zip(b.iter()) {
                *za = [za[0] - zb[1], za[1] + zb[0]];
            }
            self.fx.run(a, true);
            for (za, zb) in a.iter_mut().zip(b.iter_mut()) {
                *zb = [za[1], 0.0];
                za[1] = 0.0;
            }
        }
    }

    /// Adds frame `img` (of [`PhaseCorrelator::size`]) and returns its shift from the previous
    /// one (`None` for the first frame, or when `img` has another size).
    pub fn push(&mut self, img: &GreyImage) -> Option<PhaseShift> {
        let (w, h) = self.size;
        if (img.width, img.height) != (w, h) {
            return None;
        }
        let (pw, ph) = (self.fx.n, self.fy.n);
        let mean = img.pixels.iter().map(|&v| f64::from(v)).sum::<f64>() / (w * h) as f64;
        self.cur.fill([0.0; 2]);
        for y in 0..h {
            for x in 0..w {
                let v = (img.pixels[y * w + x] - mean as f32) * self.window[y * w + x];
                self.cur[y * pw + x] = [v, 0.0];
            }
        }
        self.forward_real(h);
        if self.prev.is_empty() {
            std::mem::swap(&mut self.prev, &mut self.cur);
            self.cur = vec![[0.0; 2]; pw * ph];
            return None;
        }
        // Cross-power spectrum of (cur, prev), normalised; keep cur's spectrum for next time.
        for (c, p) in self.cur.iter_mut().zip(self.prev.iter_mut()) {
            let f = *c;
            let r = [f[0] * p[0] + f[1] * p[1], f[1] * p[0] - f[0] * p[1]];
            let m = (r[0] * r[0] + r[1] * r[1]).sqrt();
            *p = f;
            *c = if m > 0.0 {
                [r[0] / m, r[1] / m]
            } else {
                [0.0; 2]
            };
        }
        self.inverse_real();
        let norm = 1.0 / (pw * ph) as f32;
        let at = |x: usize, y: usize| self.cur[(y % ph) * pw + (x % pw)][0] * norm;
        let (mut peak, mut best) = (0, f32::NEG_INFINITY);
        for (i, c) in self.cur.iter().enumerate() {
            if c[0] > best {
                (peak, best) = (i, c[0]);
            }
        }
        let (bx, by, best) = (peak % pw, peak / pw, best * norm);
        let sub = |l: f32, c: f32, r: f32| {
            let d = l - 2.0 * c + r;
            if d < 0.0 {
                (0.5 * (l - r) / d).clamp(-0.5, 0.5)
            } else {
                0.0
            }
        };
        let dx = sub(at(bx + pw - 1, by), best, at(bx + 1, by));
        let dy = sub(at(bx, by + ph - 1), best, at(bx, by + 1));
        let wrap = |i: usize, n: usize| {
            if i > n / 2 {
                i as f32 - n as f32
            } else {
                i as f32
            }
        };
        Some(PhaseShift {
            shift: [wrap(bx, pw) + dx, wrap(by, ph) + dy],
            response: best,
        })
    }
}

#[cfg(test)]
mod tests;
