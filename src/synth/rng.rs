//! A small deterministic pseudo-random generator (SplitMix64, Steele et al. 2014) with the
//! distributions the simulator draws from. Independent streams come from mixing the seed with
//! a stream number, so adding draws to one part never changes another.

/// SplitMix64's finaliser: a bijective 64-bit mix.
pub(crate) fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Stream numbers of the simulator's independent random streams.
pub(crate) mod stream {
    pub const CROWD: u64 = 1;
    pub const CAMERA: u64 = 2;
    pub const DETECTOR: u64 = 3;
    pub const IDENTITY: u64 = 4;
    pub const EMBEDDING: u64 = 5;
}

/// SplitMix64 generator.
#[derive(Debug, Clone)]
pub(crate) struct Rng {
    state: u64,
    spare: Option<f64>,
}

impl Rng {
    /// A generator for `stream` of `seed` (sub-stream `sub`, e.g. a frame number).
    pub fn new(seed: u64, stream: u64, sub: u64) -> Self {
        Self {
            state: mix64(seed ^ mix64(stream.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ mix64(sub))),
            spare: None,
        }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix64(self.state)
    }

    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Uniform integer in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (((self.next_u64() >> 32) * n as u64) >> 32) as usize
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.uniform() < p
    }

    /// Standard normal (Box-Muller, the second value kept for the next call).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }

    /// An approximately standard normal value, cheaply: the sum of four 16-bit uniforms
    /// (Irwin-Hall), centred and scaled to unit variance (range +-3.46). For embedding noise,
    /// where millions are drawn per frame.
    pub fn fast_normal(&mut self) -> f32 {
        let r = self.next_u64();
        let sum = (r & 0xFFFF) + ((r >> 16) & 0xFFFF) + ((r >> 32) & 0xFFFF) + (r >> 48);
        (sum as f32 * (1.0 / 65536.0) - 2.0) * 1.732_050_8
    }

    /// Exponential with mean `mean`.
    pub fn exponential(&mut self, mean: f64) -> f64 {
        -mean * (1.0 - self.uniform()).ln()
    }

    /// Poisson with mean `lambda` (Knuth's method below 30, a rounded normal above).
    pub fn poisson(&mut self, lambda: f64) -> usize {
        if lambda <= 0.0 {
            return 0;
        }
        if lambda > 30.0 {
            return (lambda + lambda.sqrt() * self.normal()).round().max(0.0) as usize;
        }
        let limit = (-lambda).exp();
        let (mut k, mut p) = (0usize, self.uniform());
        while p > limit {
            k += 1;
            p *= self.uniform();
        }
        k
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_deterministic_and_distinct() {
        let draw = |seed, s, sub| {
            let mut r = Rng::new(seed, s, sub);
            (0..4).map(|_| r.next_u64()).collect::<Vec<_>>()
        };
        assert_eq!(draw(7, 1, 0), draw(7, 1, 0));
        assert_ne!(draw(7, 1, 0), draw(8, 1, 0));
        assert_ne!(draw(7, 1, 0), draw(7, 2, 0));
        assert_ne!(draw(7, 1, 0), draw(7, 1, 1));
    }

    #[test]
    fn moments_are_right() {
        let mut r = Rng::new(1, 1, 1);
        let n = 200_000;
        let (mut s, mut s2, mut p) = (0.0, 0.0, 0usize);
        for _ in 0..n {
            let z = r.normal();
            s += z;
            s2 += z * z;
            p += r.poisson(3.0);
        }
        let mean = s / n as f64;
        assert!(mean.abs() < 0.01, "{mean}");
        assert!((s2 / n as f64 - 1.0).abs() < 0.02);
        assert!((p as f64 / n as f64 - 3.0).abs() < 0.03);
        assert!((0..1000).all(|_| r.below(5) < 5));
        let (mut f, mut f2) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let z = r.fast_normal() as f64;
            f += z;
            f2 += z * z;
        }
        assert!((f / n as f64).abs() < 0.01 && (f2 / n as f64 - 1.0).abs() < 0.02);
    }
}
