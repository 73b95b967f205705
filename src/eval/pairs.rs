//! Sparse (gt id, tracker id) pair tables shared by the Identity and HOTA metrics.
//!
//! TrackEval keeps dense `num_gt_ids x num_tracker_ids` matrices per sequence (and one per HOTA
//! alpha); for trackers with tens of thousands of ids those are gigabytes, while only pairs that
//! ever overlap can be non-zero. This table gives each such pair a dense index, in first-seen
//! order so that every later pass over the pairs is deterministic.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Multiplicative hasher for the packed `u64` pair keys (FxHash's mixing step).
#[derive(Default)]
struct PairHasher(u64);

impl Hasher for PairHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }

    fn write_u64(&mut self, word: u64) {
        self.0 = (self.0.rotate_left(5) ^ word).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

/// Dense indices for the (gt id, tracker id) pairs seen so far.
#[derive(Default)]
pub(crate) struct PairTable {
    index: HashMap<u64, u32, BuildHasherDefault<PairHasher>>,
    pairs: Vec<(u32, u32)>,
}

impl PairTable {
    /// The index of pair `(gt, tracker)`, allocating the next one if it is new.
    pub(crate) fn index_of(&mut self, gt: u32, tracker: u32) -> usize {
        let key = (u64::from(gt) << 32) | u64::from(tracker);
        let next = self.pairs.len() as u32;
        let idx = *self.index.entry(key).or_insert(next);
        if idx == next {
            self.pairs.push((gt, tracker));
        }
        idx as usize
    }

    /// All pairs, by index.
    pub(crate) fn pairs(&self) -> &[(u32, u32)] {
        &self.pairs
    }

    /// Number of distinct pairs.
    pub(crate) fn len(&self) -> usize {
        self.pairs.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::hash::BuildHasher;

    /// A degenerate hash would keep every result right but make the table quadratic, which at
    /// tens of thousands of ids is a hang: distinct keys must get distinct hashes.
    #[test]
    fn the_hasher_spreads_pair_keys_and_bytes() {
        let build = BuildHasherDefault::<PairHasher>::default();
        let mut hashes: Vec<u64> = (0..64u64)
            .flat_map(|g| (0..64u64).map(move |t| (g << 32) | t))
            .map(|key| build.hash_one(key))
            .collect();
        hashes.sort_unstable();
        hashes.dedup();
        assert_eq!(hashes.len(), 64 * 64);
        let bytes = |b: &[u8]| {
            let mut h = build.build_hasher();
            h.write(b);
            h.finish()
        };
        assert_ne!(bytes(&[1, 2]), bytes(&[2, 1]));
    }

    #[test]
    fn pairs_get_dense_indices_in_first_seen_order() {
        let mut table = PairTable::default();
        assert_eq!(table.index_of(3, 1), 0);
        assert_eq!(table.index_of(1, 3), 1);
        assert_eq!(table.index_of(3, 1), 0);
        assert_eq!(table.index_of(u32::MAX, 0), 2);
        assert_eq!(table.index_of(0, u32::MAX), 3);
        assert_eq!(
            table.pairs(),
            &[(3, 1), (1, 3), (u32::MAX, 0), (0, u32::MAX)]
        );
        assert_eq!(table.len(), 4);
    }
}
