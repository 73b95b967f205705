//! Mutual occlusion as in MOTChallenge ground truth: the visibility of a box is the fraction of
//! its area that lies inside the image and is not covered by boxes nearer the camera (nearer =
//! larger bottom edge `y + h`; ties go to the later box). Occluders are found through a uniform
//! grid, never by testing all pairs, and the covered area is the exact area of the union of the
//! occluders (a sweep over x slabs), so the result equals [`visibility_brute_force`].

/// `[x0, y0, x1, y1]`.
type Xyxy = [f32; 4];

fn xyxy(b: &[f32; 4]) -> Xyxy {
    [b[0], b[1], b[0] + b[2], b[1] + b[3]]
}

fn intersect(a: &Xyxy, b: &Xyxy) -> Option<Xyxy> {
    let r = [
        a[0].max(b[0]),
        a[1].max(b[1]),
        a[2].min(b[2]),
        a[3].min(b[3]),
    ];
    (r[0] < r[2] && r[1] < r[3]).then_some(r)
}

fn area(b: &Xyxy) -> f64 {
    (b[2] - b[0]) as f64 * (b[3] - b[1]) as f64
}

/// Whether box `j` is nearer the camera than box `i`.
fn nearer(boxes: &[Xyxy], j: usize, i: usize) -> bool {
    let (bj, bi) = (boxes[j][3], boxes[i][3]);
    bj > bi || (bj == bi && j > i)
}

/// Scratch buffers of the union-area sweep.
#[derive(Default)]
struct Scratch {
    rects: Vec<Xyxy>,
    xs: Vec<f32>,
    spans: Vec<(f32, f32)>,
}

/// Exact area of the union of `rects`.
fn union_area(rects: &[Xyxy], xs: &mut Vec<f32>, spans: &mut Vec<(f32, f32)>) -> f64 {
    match rects {
        [] => return 0.0,
        [r] => return area(r),
        _ => {}
    }
    xs.clear();
    for r in rects {
        xs.extend([r[0], r[2]]);
    }
    xs.sort_unstable_by(f32::total_cmp);
    xs.dedup();
    let mut total = 0.0;
    for slab in xs.windows(2) {
        let (xa, xb) = (slab[0], slab[1]);
        spans.clear();
        spans.extend(
            rects
                .iter()
                .filter(|r| r[0] <= xa && r[2] >= xb)
                .map(|r| (r[1], r[3])),
        );
        if spans.is_empty() {
            continue;
        }
        spans.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let (mut len, mut cur) = (0.0f64, spans[0]);
        for &(y0, y1) in &spans[1..] {
            if y0 > cur.1 {
                len += (cur.1 - cur.0) as f64;
                cur = (y0, y1);
            } else {
                cur.1 = cur.1.max(y1);
            }
        }
        len += (cur.1 - cur.0) as f64;
        total += len * (xb - xa) as f64;
    }
    total
}

/// The visibility of box `i` given its occluders' boxes clipped to it (`scratch.rects`).
fn finish(b: &Xyxy, clip: Option<Xyxy>, s: &mut Scratch) -> f32 {
    let full = area(b);
    let Some(clip) = clip else { return 0.0 };
    if full <= 0.0 {
        return 0.0;
    }
    let covered = union_area(&s.rects, &mut s.xs, &mut s.spans);
    ((area(&clip) - covered) / full).clamp(0.0, 1.0) as f32
}

/// A box in a grid cell: its corners (kept beside the index so that a cell's boxes are read
/// from contiguous memory) and its index.
#[derive(Clone, Copy)]
struct Item {
    b: Xyxy,
    i: u32,
}

/// A uniform grid over the image: for each cell, the boxes overlapping it (CSR layout).
struct Grid {
    cell: f32,
    nx: usize,
    ny: usize,
    starts: Vec<u32>,
    items: Vec<Item>,
}

impl Grid {
    fn build(boxes: &[Xyxy], image: &Xyxy) -> Grid {
        let tallest = boxes
            .iter()
            .filter(|b| intersect(b, image).is_some())
            .map(|b| (b[3] - b[1]).max(b[2] - b[0]))
            .fold(0.0f32, f32::max);
        let cell = tallest.clamp(8.0, image[2].max(image[3]).max(8.0));
        let nx = ((image[2] / cell).ceil() as usize).max(1);
        let ny = ((image[3] / cell).ceil() as usize).max(1);
        let mut g = Grid {
            cell,
            nx,
            ny,
            starts: vec![0; nx * ny + 1],
            items: Vec::new(),
        };
        for b in boxes.iter().filter(|b| intersect(b, image).is_some()) {
            let (x0, y0, x1, y1) = g.range(b);
            for cy in y0..=y1 {
                for cx in x0..=x1 {
                    g.starts[cy * nx + cx + 1] += 1;
                }
            }
        }
        for k in 0..nx * ny {
            g.starts[k + 1] += g.starts[k];
        }
        g.items = vec![Item { b: [0.0; 4], i: 0 }; g.starts[nx * ny] as usize];
        let mut fill: Vec<u32> = g.starts[..nx * ny].to_vec();
        for (i, b) in boxes.iter().enumerate() {
            if intersect(b, image).is_none() {
                continue;
            }
            let (x0, y0, x1, y1) = g.range(b);
            for cy in y0..=y1 {
                for cx in x0..=x1 {
                    let slot = &mut fill[cy * nx + cx];
                    g.items[*slot as usize] = Item { b: *b, i: i as u32 };
                    *slot += 1;
                }
            }
        }
        g
    }

    fn cell_of(&self, x: f32, y: f32) -> (usize, usize) {
        // Truncation is floor for the non-negative values kept (and avoids a libm call).
        let c = |v: f32, n: usize| ((v / self.cell).max(0.0) as usize).min(n - 1);
        (c(x, self.nx), c(y, self.ny))
    }

    fn range(&self, b: &Xyxy) -> (usize, usize, usize, usize) {
        let (x0, y0) = self.cell_of(b[0], b[1]);
        let (x1, y1) = self.cell_of(b[2], b[3]);
        (x0, y0, x1, y1)
    }

    fn cell(&self, cx: usize, cy: usize) -> &[Item] {
        let k = cy * self.nx + cx;
        &self.items[self.starts[k] as usize..self.starts[k + 1] as usize]
    }
}

fn visibility_of(i: usize, boxes: &[Xyxy], image: &Xyxy, grid: &Grid, s: &mut Scratch) -> f32 {
    let b = &boxes[i];
    let nearer_than_b = |it: &Item| it.b[3] > b[3] || (it.b[3] == b[3] && it.i as usize > i);
    let clip = intersect(b, image);
    s.rects.clear();
    if let Some(clip) = clip {
        let (x0, y0, x1, y1) = grid.range(b);
        for cy in y0..=y1 {
            for cx in x0..=x1 {
                for it in grid.cell(cx, cy) {
                    if it.i as usize == i || !nearer_than_b(it) {
                        continue;
                    }
                    let o = &it.b;
                    // Count each pair once: in the cell holding the top-left corner of the overlap.
                    if grid.cell_of(b[0].max(o[0]), b[1].max(o[1])) != (cx, cy) {
                        continue;
                    }
                    if let Some(r) = intersect(&clip, o) {
                        s.rects.push(r);
                    }
                }
            }
        }
    }
    finish(b, clip, s)
}

/// The visibility in `[0, 1]` of each box (`[x, y, w, h]`) in an image of `width` x `height`
/// pixels: the fraction of the box inside the image and not covered by nearer boxes. Boxes with
/// no area inside the image get 0. Linear in the number of boxes for a bounded density; uses up
/// to all cores for large inputs (the result does not depend on the thread count).
pub fn visibility(tlwh: &[[f32; 4]], width: u32, height: u32) -> Vec<f32> {
    let boxes: Vec<Xyxy> = tlwh.iter().map(xyxy).collect();
    let image = [0.0, 0.0, width as f32, height as f32];
    let grid = Grid::build(&boxes, &image);
    let mut out = vec![0.0f32; boxes.len()];
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(8);
    let chunk = boxes.len().div_ceil(threads).max(4096);
    std::thread::scope(|scope| {
        for (c, part) in out.chunks_mut(chunk).enumerate() {
            let (boxes, grid, image) = (&boxes, &grid, &image);
            let mut work = move || {
                let mut s = Scratch::default();
                for (k, v) in part.iter_mut().enumerate() {
                    *v = visibility_of(c * chunk + k, boxes, image, grid, &mut s);
                }
            };
            if boxes.len() <= chunk {
                work();
            } else {
                scope.spawn(work);
            }
        }
    });
    out
}

/// [`visibility`] by testing every pair and marking the cells of a compressed coordinate grid:
/// quadratic, for tests on small scenes.
pub fn visibility_brute_force(tlwh: &[[f32; 4]], width: u32, height: u32) -> Vec<f32> {
    let boxes: Vec<Xyxy> = tlwh.iter().map(xyxy).collect();
    let image = [0.0, 0.0, width as f32, height as f32];
    (0..boxes.len())
        .map(|i| {
            let b = &boxes[i];
            let Some(clip) = intersect(b, &image) else {
                return 0.0;
            };
            let rects: Vec<Xyxy> = (0..boxes.len())
                .filter(|&j| j != i && nearer(&boxes, j, i))
                .filter_map(|j| intersect(&clip, &boxes[j]))
                .collect();
            let mut xs: Vec<f32> = rects.iter().flat_map(|r| [r[0], r[2]]).collect();
            let mut ys: Vec<f32> = rects.iter().flat_map(|r| [r[1], r[3]]).collect();
            for v in [&mut xs, &mut ys] {
                v.sort_by(f32::total_cmp);
                v.dedup();
            }
            let mut covered = 0.0;
            for xw in xs.windows(2) {
                for yw in ys.windows(2) {
                    let (mx, my) = ((xw[0] + xw[1]) / 2.0, (yw[0] + yw[1]) / 2.0);
                    if rects
                        .iter()
                        .any(|r| r[0] <= mx && mx <= r[2] && r[1] <= my && my <= r[3])
                    {
                        covered += (xw[1] - xw[0]) as f64 * (yw[1] - yw[0]) as f64;
                    }
                }
            }
            ((area(&clip) - covered) / area(b)).clamp(0.0, 1.0) as f32
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::rng::Rng;

    #[test]
    fn two_people_hand_made() {
        // A (behind, bottom at 180) is half covered on its right by B (bottom at 200).
        let a = [100.0, 100.0, 40.0, 80.0];
        let b = [120.0, 110.0, 40.0, 90.0];
        let v = visibility(&[a, b], 640, 480);
        // Overlap: x 120..140, y 110..180 = 20 * 70 = 1400 of A's 3200.
        assert!((v[0] - (1.0 - 1400.0 / 3200.0)).abs() < 1e-6, "{v:?}");
        assert_eq!(v[1], 1.0);
        // Apart, both fully visible; B moved fully in front of A hides A.
        assert_eq!(
            visibility(&[a, [300.0, 110.0, 40.0, 90.0]], 640, 480),
            [1.0, 1.0]
        );
        let v = visibility(&[a, [90.0, 90.0, 80.0, 120.0]], 640, 480);
        assert_eq!(v, [0.0, 1.0]);
        // Half outside the image on the left: 0.5 visible.
        assert_eq!(visibility(&[[-20.0, 10.0, 40.0, 80.0]], 640, 480), [0.5]);
        assert_eq!(visibility(&[[-50.0, 10.0, 40.0, 80.0]], 640, 480), [0.0]);
    }

    #[test]
    fn union_counts_overlaps_once() {
        let (mut xs, mut spans) = (Vec::new(), Vec::new());
        let rects = [
            [0.0, 0.0, 2.0, 2.0],
            [1.0, 1.0, 3.0, 3.0],
            [0.0, 0.0, 1.0, 1.0],
        ];
        assert_eq!(union_area(&rects, &mut xs, &mut spans), 7.0);
    }

    #[test]
    fn grid_equals_brute_force() {
        let mut rng = Rng::new(5, 9, 0);
        for (n, w, h) in [(300, 640, 480), (600, 1920, 1080), (50, 200, 200)] {
            let boxes: Vec<[f32; 4]> = (0..n)
                .map(|_| {
                    let bh = rng.range(20.0, 130.0) as f32;
                    let bw = bh * rng.range(0.3, 0.5) as f32;
                    let x = rng.range(-60.0, w as f64) as f32;
                    let y = rng.range(-100.0, h as f64) as f32;
                    // Some shared bottoms to exercise the depth tie-break.
                    let y = if rng.chance(0.1) { 100.0 - bh } else { y };
                    [x, y, bw, bh]
                })
                .collect();
            let fast = visibility(&boxes, w, h);
            let slow = visibility_brute_force(&boxes, w, h);
            let mut occluded = 0;
            for (i, (a, b)) in fast.iter().zip(&slow).enumerate() {
                assert!((a - b).abs() < 1e-4, "box {i}: grid {a} vs brute force {b}");
                occluded += usize::from(*b < 0.99);
            }
            assert!(
                occluded > n / 10,
                "the scene must have occlusion ({occluded})"
            );
        }
    }
}
