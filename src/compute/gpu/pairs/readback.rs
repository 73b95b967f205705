//! The pair search's read-back, split into each problem's pairs: the device sends each row's
//! `(j, iou)` words beside the row starts (`shaders/iou_pairs.wgsl`, `pair_write`), sorted by
//! `j` up to [`DEVICE_SORT_MAX`] pairs a row; the host rebuilds `(i, j, iou)` in each problem's
//! own indices and sorts the longer rows.

use super::SegGrid;
use crate::compute::gpu::le_words;

/// Word `k` of little-endian `bytes` (0 past the end).
fn word_at(bytes: &[u8], k: usize) -> u32 {
    bytes
        .get(4 * k..4 * k + 4)
        .map_or(0, |w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
}

/// The longest row that `pair_sort` sorts on the device (`SORT_MAX` in `iou_pairs.wgsl`);
/// [`decode`] sorts longer ones.
const DEVICE_SORT_MAX: u32 = 64;

/// Splits the read-back pairs into each segment's `(i, j, iou)` in its own indices: row `i`
/// (global) holds the `(j, iou bits)` word pairs `starts[i]..starts[i + 1]`, sorted by `j` on
/// the device up to [`DEVICE_SORT_MAX`] pairs and here beyond; rows, and so segments, are
/// contiguous and ascending.
pub(super) fn decode(
    segs: &[SegGrid],
    starts: &[u8],
    pairs: &[u8],
    out: &mut [Vec<(u32, u32, f32)>],
) {
    let mut words = le_words(pairs);
    let rows = starts.len() / 4 - 1;
    for (k, (seg, o)) in segs.iter().zip(out.iter_mut()).enumerate() {
        let lo = seg.a_lo as usize;
        let hi = segs.get(k + 1).map_or(rows, |s| s.a_lo as usize);
        o.reserve((word_at(starts, hi) - word_at(starts, lo)) as usize);
        let mut at = word_at(starts, lo);
        for i in lo..hi {
            let end = word_at(starts, i + 1);
            let row = i as u32 - seg.a_lo;
            for _ in at..end {
                let (j, v) = (words.next().unwrap_or(0), words.next().unwrap_or(0));
                o.push((row, j - seg.b_lo, f32::from_bits(v)));
            }
            if end - at > DEVICE_SORT_MAX {
                let len = o.len();
                o[len - (end - at) as usize..].sort_unstable_by_key(|p| p.1);
            }
            at = end;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bytes(words: &[u32]) -> Vec<u8> {
        words.iter().flat_map(|w| w.to_le_bytes()).collect()
    }

    #[test]
    fn the_device_sorts_as_many_pairs_a_row_as_the_host_expects() {
        let src = crate::compute::gpu::pipelines::IOU_PAIRS_WGSL;
        let want = format!("const SORT_MAX: u32 = {DEVICE_SORT_MAX}u;");
        assert!(src.contains(&want), "iou_pairs.wgsl lacks `{want}`");
    }

    #[test]
    fn rows_go_to_their_segments_in_their_own_indices_and_long_rows_are_sorted() {
        // Two segments: rows 0-1 and columns 0-1, then rows 2-4 and columns from 2. Row 3 is
        // longer than the device sorts, in descending order; the short rows around it are out
        // of order on purpose, to show that the host leaves short rows as they came.
        let segs = [
            SegGrid::default(),
            SegGrid {
                a_lo: 2,
                b_lo: 2,
                ..Default::default()
            },
        ];
        let long = DEVICE_SORT_MAX + 1;
        let v = 0.5f32.to_bits();
        let mut pairs = vec![1, v, 0, v, 4, v, 3, v];
        pairs.extend((0..long).rev().flat_map(|j| [j + 2, v]));
        pairs.extend([6, v, 5, v]);
        let starts = [0, 2, 2, 4, 4 + long, 6 + long];
        let mut out = vec![Vec::new(), Vec::new()];
        decode(&segs, &bytes(&starts), &bytes(&pairs), &mut out);
        assert_eq!(out[0], vec![(0, 1, 0.5), (0, 0, 0.5)]);
        let mut want = vec![(0, 2, 0.5), (0, 1, 0.5)];
        want.extend((0..long).map(|j| (1, j, 0.5)));
        want.extend([(2, 4, 0.5), (2, 3, 0.5)]);
        assert_eq!(out[1], want);
    }
}
