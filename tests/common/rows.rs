//! Seeded inputs of the device-rows tests: a splitmix64 generator, frames of embeddings and
//! the largest difference of two cost lists.

/// splitmix64.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let z = (self.0 ^ (self.0 >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        let z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    pub fn f(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// One frame's embeddings: `n` rows, some scaled far from unit length, one all zeros.
pub fn frame(rng: &mut Rng, n: usize, dim: usize) -> Vec<f32> {
    let mut f: Vec<f32> = (0..n * dim).map(|_| rng.f()).collect();
    for (k, row) in f.chunks_exact_mut(dim).enumerate() {
        match k % 13 {
            3 => row.iter_mut().for_each(|v| *v *= 1e3),
            7 => row.fill(0.0),
            _ => {}
        }
    }
    f
}

pub fn worst(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len(), "number of costs");
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}
