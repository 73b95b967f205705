//! A uniform grid over axis-aligned boxes for candidate search at crowd scale: instead of
//! testing every track against every detection (n² pairs), each box is binned into the cells
//! its extent covers, and a query visits only the cells of its own (padded) extent.
//!
//! Queries return a superset of the boxes whose extent intersects the query rectangle, each
//! once and in ascending order: callers compute the exact cost of every candidate with the
//! same function as the dense path, so the candidate set never changes a result, only how
//! many pairs are looked at.
//! Boxes with a non-finite coordinate are never returned (their overlap with anything is 0 in
//! [`super::iou()`]'s guards).
//!
//! Layout: compressed rows (`start[cell]..start[cell + 1]` into `items`), built in two passes
//! (count, then fill), so the grid costs `O(n + cells)` memory with no per-cell allocation.
//! A box binned in several cells is met once per cell by a query that covers them; the query
//! keeps it only in the first cell (lowest row, then lowest column) that both cover, so there
//! are no repeats to sort out, and only the boxes a caller keeps are sorted.

/// Cells per box allowed before the cell size is enlarged (bounds memory for odd layouts).
const MAX_CELLS_PER_BOX: usize = 4;

/// Boxes binned into a uniform grid; see the module docs.
#[derive(Debug, Clone, Default)]
pub struct BoxGrid {
    origin: [f32; 2],
    inv_cell: [f32; 2],
    dims: [usize; 2],
    start: Vec<u32>,
    items: Vec<u32>,
    /// First cell column and row of each box's extent (unused for a non-finite box).
    first: Vec<[u32; 2]>,
}

/// `[lo, hi]` of a box's extent on one axis, whichever way round its corners are.
fn span(b: &[f32; 4], axis: usize) -> (f32, f32) {
    let (p, q) = (b[axis], b[axis + 2]);
    (p.min(q), p.max(q))
}

fn finite(b: &[f32; 4]) -> bool {
    b.iter().all(|v| v.is_finite())
}

impl BoxGrid {
    /// Bins `boxes` (`xyxy`). The cell size is the mean box extent (at least 1 unit), enlarged
    /// when the grid would need more than `MAX_CELLS_PER_BOX` (4) cells per box.
    pub fn new(boxes: &[[f32; 4]]) -> Self {
        let mut g = Self::default();
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        let (mut sum, mut n) = ([0f64; 2], 0usize);
        for b in boxes.iter().filter(|b| finite(b)) {
            for axis in 0..2 {
                let (p, q) = span(b, axis);
                lo[axis] = lo[axis].min(p);
                hi[axis] = hi[axis].max(q);
                sum[axis] += f64::from(q - p);
            }
            n += 1;
        }
        if n == 0 {
            g.start = vec![0; 2];
            g.dims = [1, 1];
            return g;
        }
        let extent = [
            f64::from(hi[0]) - f64::from(lo[0]),
            f64::from(hi[1]) - f64::from(lo[1]),
        ];
        let mut cell = [0f64; 2];
        for axis in 0..2 {
            cell[axis] = (sum[axis] / n as f64).max(1.0);
        }
        let budget = (MAX_CELLS_PER_BOX * n).max(64) as f64;
        let count = |cell: [f64; 2]| {
            ((extent[0] / cell[0]).floor() + 1.0) * ((extent[1] / cell[1]).floor() + 1.0)
        };
        while count(cell) > budget {
            cell = [cell[0] * 1.5, cell[1] * 1.5];
        }
        for axis in 0..2 {
            g.dims[axis] = (extent[axis] / cell[axis]).floor() as usize + 1;
            g.inv_cell[axis] = (1.0 / cell[axis]) as f32;
        }
        g.origin = lo;
        let cells = g.dims[0] * g.dims[1];
        let mut start = vec![0u32; cells + 1];
        for b in boxes.iter().filter(|b| finite(b)) {
            g.each_cell(b, |c| start[c + 1] += 1);
        }
        for c in 0..cells {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; start[cells] as usize];
        let mut first = vec![[0u32; 2]; boxes.len()];
        for (i, b) in boxes.iter().enumerate().filter(|(_, b)| finite(b)) {
            let Some(([x0, _], [y0, _])) = g.cell_ranges(b, 0.0) else {
                continue;
            };
            first[i] = [x0 as u32, y0 as u32];
            g.each_cell(b, |c| {
                items[fill[c] as usize] = i as u32;
                fill[c] += 1;
            });
        }
        g.start = start;
        g.items = items;
        g.first = first;
        g
    }

    /// Cell index range `[first, last]` of `[lo, hi]` on `axis`, clamped to the grid.
    ///
    /// The cell of a coordinate is the floor of its offset in cells, written without `floor`
    /// (a library call on baseline x86-64, the hot spot of the search): `floor(b) < 0` exactly
    /// when `b < 0`, `floor(a)` exceeds the last cell exactly when `a` reaches `dims`, and a
    /// float cast truncates, which is the floor of a non-negative value.
    fn range(&self, axis: usize, lo: f32, hi: f32) -> Option<(usize, usize)> {
        let last = self.dims[axis] - 1;
        let a = (lo - self.origin[axis]) * self.inv_cell[axis];
        let b = (hi - self.origin[axis]) * self.inv_cell[axis];
        // Negated so that NaN finds nothing.
        if !(b >= 0.0 && a < self.dims[axis] as f32) {
            return None;
        }
        Some((a.max(0.0) as usize, (b as usize).min(last)))
    }

    /// The cell column and row ranges (`[first, last]`) that the rectangle `r` (`xyxy`, either
    /// corner order) grown by `margin` on every side covers, if it meets the grid.
    fn cell_ranges(&self, r: &[f32; 4], margin: f32) -> Option<([usize; 2], [usize; 2])> {
        let (x0, x1) = span(r, 0);
        let (y0, y1) = span(r, 1);
        let (cx0, cx1) = self.range(0, x0 - margin, x1 + margin)?;
        let (cy0, cy1) = self.range(1, y0 - margin, y1 + margin)?;
        Some(([cx0, cx1], [cy0, cy1]))
    }

    /// Calls `f` with every cell that the rectangle `r` (`xyxy`, either corner order) covers.
    fn each_cell(&self, r: &[f32; 4], mut f: impl FnMut(usize)) {
        let Some(([cx0, cx1], [cy0, cy1])) = self.cell_ranges(r, 0.0) else {
            return;
        };
        for cy in cy0..=cy1 {
            for cx in cx0..=cx1 {
                f(cy * self.dims[0] + cx);
            }
        }
    }

    /// Appends to `out` (not cleared) every binned box whose cells meet the rectangle `r`
    /// grown by `margin` on every side: a superset of the boxes whose extent intersects it,
    /// in ascending order without repeats. A non-finite `r` finds nothing.
    pub fn query(&self, r: &[f32; 4], margin: f32, out: &mut Vec<u32>) {
        self.query_kept(r, margin, |_| true, out);
    }

    /// As [`BoxGrid::query`], appending only the boxes for which `keep` holds (called once
    /// per box found, in no particular order).
    pub fn query_kept(
        &self,
        r: &[f32; 4],
        margin: f32,
        mut keep: impl FnMut(u32) -> bool,
        out: &mut Vec<u32>,
    ) {
        if !finite(r) || self.items.is_empty() {
            return;
        }
        let Some(([cx0, cx1], [cy0, cy1])) = self.cell_ranges(r, margin) else {
            return;
        };
        let first = out.len();
        for cy in cy0..=cy1 {
            let row = cy * self.dims[0];
            for cx in cx0..=cx1 {
                let (a, b) = (self.start[row + cx], self.start[row + cx + 1]);
                for &id in &self.items[a as usize..b as usize] {
                    // The first cell that the query and the box both cover.
                    let [fx, fy] = self.first[id as usize];
                    let (fx, fy) = ((fx as usize).max(cx0), (fy as usize).max(cy0));
                    if fx == cx && fy == cy && keep(id) {
                        out.push(id);
                    }
                }
            }
        }
        out[first..].sort_unstable();
    }
}

/// Every `(a, b)` pair of finite `xyxy` boxes whose intersection is positive under the `pad`
/// convention of [`super::iou()`] (0, or 1 for `cython_bbox`), sorted by `a` then `b`, found
/// through a [`BoxGrid`] over `b`. This includes every pair of finite boxes with a non-zero
/// IoU (and a few degenerate ones whose IoU is 0).
pub fn overlapping_pairs(a: &[[f32; 4]], b: &[[f32; 4]], pad: f32) -> Vec<(u32, u32)> {
    overlapping_map(a, b, pad, |i, j| Some((i, j)))
}

/// `f(a, b)` for the pairs of [`overlapping_pairs`], in its order, keeping the `Some`s: the
/// pairs' own values (an IoU) are computed beside the search, over the cores.
pub fn overlapping_map<T: Send>(
    a: &[[f32; 4]],
    b: &[[f32; 4]],
    pad: f32,
    f: impl Fn(u32, u32) -> Option<T> + Sync,
) -> Vec<T> {
    let grid = BoxGrid::new(b);
    crate::parallel::flat_map_chunks(a, 512, |start, chunk| {
        let (mut out, mut found) = (Vec::new(), Vec::new());
        for (k, ra) in chunk.iter().enumerate() {
            found.clear();
            let meets = |j: u32| super::iou::intersects(*ra, b[j as usize], pad);
            grid.query_kept(ra, pad + 1.0, meets, &mut found);
            let i = (start + k) as u32;
            out.extend(found.iter().filter_map(|&j| f(i, j)));
        }
        out
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::iou::{intersects, iou as iou_fn, iou_plus_one};

    /// Deterministic splitmix64 values in `[0, 1)`.
    fn rng(state: &mut u64) -> f32 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let z = (*state ^ (*state >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        let z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }

    fn boxes(n: usize, state: &mut u64, extent: f32) -> Vec<[f32; 4]> {
        (0..n)
            .map(|k| {
                let (x, y) = (rng(state) * extent, rng(state) * extent);
                let (w, h) = (1.0 + rng(state) * 40.0, 1.0 + rng(state) * 80.0);
                match k % 17 {
                    0 => [x, y, x, y + h],            // zero width
                    1 => [x + w, y, x, y + h],        // corners swapped
                    2 => [x, y, x + 4000.0, y + h],   // much wider than the cell
                    3 => [f32::NAN, y, x + w, y + h], // never found
                    _ => [x, y, x + w, y + h],
                }
            })
            .collect()
    }

    #[test]
    fn finds_exactly_the_pairs_with_positive_overlap() {
        let mut state = 7;
        for (n, m, extent) in [
            (0, 5, 10.0),
            (5, 0, 10.0),
            (60, 80, 300.0),
            (300, 250, 1500.0),
        ] {
            let a = boxes(n, &mut state, extent);
            let b = boxes(m, &mut state, extent);
            for pad in [0.0, 1.0] {
                let (ok_a, ok_b) = (
                    |i: u32| finite(&a[i as usize]),
                    |j: u32| finite(&b[j as usize]),
                );
                let want: Vec<(u32, u32)> = (0..n as u32)
                    .flat_map(|i| (0..m as u32).map(move |j| (i, j)))
                    .filter(|&(i, j)| ok_a(i) && ok_b(j))
                    .filter(|&(i, j)| intersects(a[i as usize], b[j as usize], pad))
                    .collect();
                let got = overlapping_pairs(&a, &b, pad);
                assert_eq!(got, want, "n {n} m {m} pad {pad}");
                // Every pair of finite boxes with a positive IoU is among them.
                let iou = if pad > 0.0 { iou_plus_one } else { iou_fn };
                let positive = want
                    .iter()
                    .filter(|&&(i, j)| iou(a[i as usize], b[j as usize]) > 0.0);
                let all_positive = (0..n as u32)
                    .flat_map(|i| (0..m as u32).map(move |j| (i, j)))
                    .filter(|&(i, j)| ok_a(i) && ok_b(j))
                    .filter(|&(i, j)| iou(a[i as usize], b[j as usize]) > 0.0)
                    .count();
                assert_eq!(positive.count(), all_positive);
            }
        }
    }

    #[test]
    fn touching_boxes_count_only_with_the_pixel_pad() {
        let a = [[0.0, 0.0, 10.0, 10.0]];
        let b = [
            [10.0, 0.0, 20.0, 10.0],
            [10.5, 0.0, 20.0, 10.0],
            [11.0, 0.0, 20.0, 10.0],
        ];
        assert!(overlapping_pairs(&a, &b, 0.0).is_empty());
        assert_eq!(overlapping_pairs(&a, &b, 1.0), vec![(0, 0), (0, 1)]);
    }

    #[test]
    fn queries_visit_only_the_cells_they_cover() {
        // A 20 x 20 lattice of 10 x 10 boxes, 20 apart: cells of 10 (the mean extent; 40 x 40
        // cells is within the budget of 4 a box), so box (i, j) is binned in cells 2i and 2i + 1
        // of each axis (its far edge lies on a cell boundary). Candidates beyond the queried
        // cells would not change a result (costs are exact) but would undo the grid, so the
        // sets are asserted exactly.
        // Its origin is (1000, 500); the queries below are given relative to it.
        let (ox, oy) = (1000.0, 500.0);
        let lattice: Vec<[f32; 4]> = (0..400)
            .map(|k| {
                let (x, y) = (ox + (k % 20) as f32 * 20.0, oy + (k / 20) as f32 * 20.0);
                [x, y, x + 10.0, y + 10.0]
            })
            .collect();
        let g = BoxGrid::new(&lattice);
        let found = |r: [f32; 4], margin: f32| {
            let mut out = Vec::new();
            g.query(
                &[r[0] + ox, r[1] + oy, r[2] + ox, r[3] + oy],
                margin,
                &mut out,
            );
            out
        };
        let at = |i: u32, j: u32| j * 20 + i;
        assert_eq!(found([202.0, 202.0, 205.0, 205.0], 0.0), vec![at(10, 10)]);
        assert_eq!(found([212.0, 212.0, 215.0, 215.0], 0.0), vec![at(10, 10)]);
        assert_eq!(
            found([202.0, 202.0, 225.0, 205.0], 0.0),
            vec![at(10, 10), at(11, 10)]
        );
        assert_eq!(
            found([212.0, 212.0, 215.0, 215.0], 5.0),
            vec![at(10, 10), at(11, 10), at(10, 11), at(11, 11)]
        );
        assert_eq!(found([385.0, 385.0, 900.0, 900.0], 0.0), vec![at(19, 19)]);
        assert_eq!(found([395.0, 395.0, 900.0, 900.0], 0.0), vec![at(19, 19)]);
        // Wholly before the grid's origin, or past its far end, on either axis: nothing.
        for r in [
            [-50.0, 100.0, -20.0, 120.0],
            [100.0, -50.0, 120.0, -20.0],
            [400.0, 100.0, 420.0, 120.0],
            [100.0, 400.0, 120.0, 420.0],
            [900.0, 100.0, 920.0, 120.0],
            [100.0, 900.0, 120.0, 920.0],
        ] {
            assert_eq!(found(r, 0.0), Vec::<u32>::new(), "{r:?}");
        }
    }

    /// The cell ranges written without `floor` equal the floored ones, at cell boundaries,
    /// before the origin, past the far end and for non-finite ends.
    #[test]
    fn cell_ranges_equal_the_floored_formula() {
        let g = BoxGrid::new(&[[0.0, 0.0, 10.0, 10.0], [30.0, 20.0, 40.0, 30.0]]);
        let floored = |axis: usize, lo: f32, hi: f32| {
            let last = g.dims[axis] as f32 - 1.0;
            let a = ((lo - g.origin[axis]) * g.inv_cell[axis]).floor();
            let b = ((hi - g.origin[axis]) * g.inv_cell[axis]).floor();
            if b < 0.0 || a > last || a.is_nan() || b.is_nan() {
                return None;
            }
            Some((a.max(0.0) as usize, b.min(last) as usize))
        };
        let mut ends = vec![
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -0.0,
            1e30,
            -1e30,
        ];
        ends.extend((-40..=140).map(|k| k as f32 * 0.5));
        ends.extend((-40..=140).map(|k| k as f32 * 0.5 - 1e-3));
        for axis in 0..2 {
            for &lo in &ends {
                for &hi in &ends {
                    let want = floored(axis, lo, hi);
                    assert_eq!(g.range(axis, lo, hi), want, "axis {axis} [{lo}, {hi}]");
                }
            }
        }
    }

    #[test]
    fn queries_deduplicate_and_skip_non_finite() {
        let b = [[0.0, 0.0, 100.0, 100.0], [5.0, 5.0, 6.0, 6.0]];
        let g = BoxGrid::new(&b);
        let mut out = Vec::new();
        g.query(&[0.0, 0.0, 100.0, 100.0], 0.0, &mut out);
        assert_eq!(out, vec![0, 1]);
        out.clear();
        g.query(&[f32::NAN, 0.0, 1.0, 1.0], 0.0, &mut out);
        g.query(&[500.0, 500.0, 600.0, 600.0], 0.0, &mut out);
        assert!(out.is_empty());
    }
}
