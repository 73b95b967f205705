//! The device pair search (`Backend::iou_pairs` on the GPU, `shaders/iou_pairs.wgsl`) against
//! the CPU's `association::cost::iou_pairs`: the same pairs in the same order, IoU values within
//! 1e-6 relative (a few ULP: Vulkan allows 2.5 ULP on a division, and the shader compiler may
//! fuse a multiply-add; measured: at most 1 ULP), on seeded crowds and on degenerate boxes (zero and negative
//! extents, reversed corners, NaN and infinite coordinates, boxes far away and boxes covering
//! the whole scene), both IoU conventions, empty inputs and 10,000 x 10,000 boxes; and that
//! only the pairs and the row starts come back (the bytes read back are counted). Many streams
//! (`Backend::iou_pairs_many`) are searched together, in the round trips of one search.

mod common;

use crowdsort::association::cost::iou_pairs;
use crowdsort::compute::{Backend, BoxPair, GpuBackend, GpuOptions};

type Boxes = Vec<[f32; 4]>;

fn gpu() -> Option<GpuBackend> {
    match GpuBackend::new(&GpuOptions::default()) {
        Ok(g) => {
            assert_eq!(g.adapter_info().backend, wgpu::Backend::Vulkan);
            Some(g)
        }
        Err(e) => {
            common::skip(&format!("no Vulkan adapter ({e})"));
            None
        }
    }
}

/// splitmix64 values in `[0, 1)`.
struct Rng(u64);

impl Rng {
    fn f(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let z = (self.0 ^ (self.0 >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        let z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// `n` people-sized `xyxy` boxes in an `extent`-wide square; with `odd`, every 11th box is one
/// of the degenerate kinds.
fn boxes(rng: &mut Rng, n: usize, extent: f32, odd: bool) -> Vec<[f32; 4]> {
    (0..n)
        .map(|k| {
            let (x, y) = (rng.f() * extent, rng.f() * extent);
            let (w, h) = (2.0 + rng.f() * 40.0, 4.0 + rng.f() * 90.0);
            let b = [x, y, x + w, y + h];
            if !odd || k % 11 != 5 {
                return b;
            }
            match (k / 11) % 9 {
                0 => [x, y, x, y + h],
                1 => [x + w, y, x, y + h],
                2 => [x, y + h, x + w, y],
                3 => [f32::NAN, y, x + w, y + h],
                4 => [x, y, f32::INFINITY, y + h],
                5 => [x + 1e5, y - 1e5, x + 1e5 + w, y - 1e5 + h],
                6 => [-10.0, -10.0, extent + 10.0, extent + 10.0],
                7 => [x, y, x + 0.5, y + 0.5],
                _ => [x, y, x - 0.4, y + h],
            }
        })
        .collect()
}

fn check(g: &mut GpuBackend, a: &[[f32; 4]], b: &[[f32; 4]], plus_one: bool, what: &str) {
    let want = iou_pairs(a, b, plus_one);
    let mut got = vec![(9, 9, 9.0)];
    g.take_transfer_counts();
    g.iou_pairs(a, b, plus_one, &mut got).expect("device pairs");
    let n = g.take_transfer_counts().expect("GPU transfer counts");
    assert_eq!(n.host_fallbacks, 0, "{what}: searched on the device");
    assert_eq!(got.len(), want.len(), "{what}: number of pairs");
    for (k, (x, y)) in got.iter().zip(&want).enumerate() {
        assert!(
            x.0 == y.0 && x.1 == y.1 && (x.2 - y.2).abs() <= 1e-6 * y.2,
            "{what}: pair {k}: device {x:?}, cpu {y:?}"
        );
    }
    if !a.is_empty() && b.iter().any(|r| r.iter().all(|v| v.is_finite())) {
        // The pair count and the overflow flag (8 bytes), then, when there are any, the row starts (4 bytes a row,
        // and one) and 8 bytes a pair: never a matrix, and no row index.
        let pairs_bytes = if want.is_empty() {
            0
        } else {
            (a.len() as u64 + 1) * 4 + want.len() as u64 * 8
        };
        assert_eq!(n.down_bytes, 8 + pairs_bytes, "{what}: bytes read back");
        assert_eq!(n.readbacks, 1 + u64::from(!want.is_empty()), "{what}");
    }
}

#[test]
fn device_pairs_equal_the_cpu_on_crowds_and_degenerate_boxes() {
    let Some(mut g) = gpu() else { return };
    let mut rng = Rng(7);
    for (n_a, n_b, extent, odd) in [
        (1, 1, 50.0, false),
        (40, 60, 300.0, true),
        (300, 250, 800.0, true),
        (500, 500, 400.0, true),
        (1000, 900, 2000.0, false),
        (64, 2000, 1500.0, true),
    ] {
        let a = boxes(&mut rng, n_a, extent, odd);
        let b = boxes(&mut rng, n_b, extent, odd);
        for plus_one in [false, true] {
            check(
                &mut g,
                &a,
                &b,
                plus_one,
                &format!("{n_a}x{n_b} extent {extent} plus_one {plus_one}"),
            );
        }
    }
}

#[test]
fn device_pairs_handle_empty_and_non_finite_sides() {
    let Some(mut g) = gpu() else { return };
    let mut rng = Rng(11);
    let a = boxes(&mut rng, 30, 200.0, true);
    check(&mut g, &a, &[], false, "no columns");
    check(&mut g, &[], &a, false, "no rows");
    let nan = vec![[f32::NAN; 4]; 5];
    check(&mut g, &a, &nan, false, "non-finite columns");
    check(&mut g, &nan, &a, true, "non-finite rows");
    let same = vec![[10.0, 10.0, 50.0, 90.0]; 20];
    check(&mut g, &same, &same, false, "identical boxes");
}

#[test]
fn device_pairs_equal_the_cpu_at_ten_thousand_boxes() {
    let Some(mut g) = gpu() else { return };
    let mut rng = Rng(3);
    // About 10,000 people at crowd density: several overlaps per box. (No degenerate kinds: a
    // box over the whole scene sends the frame to the host, see the test below.)
    let a = boxes(&mut rng, 10_000, 2500.0, false);
    let b: Vec<[f32; 4]> = a
        .iter()
        .map(|r| [r[0] + 1.5, r[1] - 2.0, r[2] + 1.0, r[3] + 0.5])
        .collect();
    check(&mut g, &a, &b, false, "10k x 10k");
    check(&mut g, &b, &a, true, "10k x 10k plus_one");
}

#[test]
fn many_streams_are_searched_together_each_on_its_own() {
    let Some(mut g) = gpu() else { return };
    let mut rng = Rng(19);
    // All streams share one coordinate range, so that a box of one stream overlaps boxes of
    // the others: a pair across streams would be found if the segments leaked. Empty sides,
    // a stream of non-finite detections and a one-box stream sit between the crowds. (The
    // largest has no degenerate rows: a row box over all of it would take more steps than a
    // device search may, and send the whole search to the host.)
    let sizes = [
        (200, 180),
        (0, 40),
        (35, 0),
        (1, 1),
        (60, 0),
        (300, 320),
        (25, 25),
        (0, 0),
        (450, 400),
    ];
    let sets: Vec<(Boxes, Boxes)> = sizes
        .iter()
        .enumerate()
        .map(|(k, &(na, nb))| {
            let a = boxes(&mut rng, na, 600.0, k % 2 == 0 && k != 8);
            let b = match k {
                6 => vec![[f32::NAN; 4]; nb],
                _ => boxes(&mut rng, nb, 600.0, k % 3 == 0),
            };
            (a, b)
        })
        .collect();
    let pairs: Vec<BoxPair<'_>> = sets
        .iter()
        .map(|(a, b)| (a.as_slice(), b.as_slice()))
        .collect();
    for plus_one in [false, true] {
        g.take_transfer_counts();
        let mut got = vec![vec![(9, 9, 9.0)]; 2];
        g.iou_pairs_many(&pairs, plus_one, &mut got)
            .expect("device pairs");
        let n = g.take_transfer_counts().expect("GPU transfer counts");
        assert_eq!(got.len(), sets.len());
        let mut total = 0u64;
        for (k, ((a, b), got)) in sets.iter().zip(&got).enumerate() {
            let want = iou_pairs(a, b, plus_one);
            assert_eq!(got.len(), want.len(), "stream {k}: number of pairs");
            for (x, y) in got.iter().zip(&want) {
                assert!(
                    x.0 == y.0 && x.1 == y.1 && (x.2 - y.2).abs() <= 1e-6 * y.2,
                    "stream {k} plus_one {plus_one}: device {x:?}, cpu {y:?}"
                );
            }
            total += want.len() as u64;
        }
        assert!(total > 1000, "the streams overlap: {total} pairs");
        // One pair search for all streams: the count, then the pairs.
        assert_eq!(n.readbacks, 2, "round trips for {} streams", sets.len());
        let rows: u64 = sets.iter().map(|s| s.0.len() as u64).sum();
        assert_eq!(
            n.down_bytes,
            8 + (rows + 1) * 4 + total * 8,
            "bytes read back"
        );
    }
}

#[test]
fn inputs_beyond_one_binding_are_searched_on_the_host_not_refused() {
    let opts = GpuOptions {
        max_storage_binding_bytes: Some(4096),
        ..Default::default()
    };
    let Ok(mut g) = GpuBackend::new(&opts) else {
        common::skip("no Vulkan adapter");
        return;
    };
    let mut rng = Rng(5);
    // 600 boxes are 9,600 bytes: more than one 4 KiB binding.
    let a = boxes(&mut rng, 600, 900.0, true);
    let b = boxes(&mut rng, 700, 900.0, true);
    let mut got = Vec::new();
    g.take_transfer_counts();
    g.iou_pairs(&a, &b, false, &mut got).expect("not refused");
    assert_eq!(got, iou_pairs(&a, &b, false), "the host's pairs, exactly");
    let fell_back = g.take_transfer_counts().map(|c| c.host_fallbacks);
    assert_eq!(fell_back, Some(1), "the fallback is counted");
}

#[test]
fn rows_are_sorted_on_the_device_and_long_rows_on_the_host() {
    let Some(mut g) = gpu() else { return };
    // Row 0 is a box over all columns. The columns stand in a line, the first at the right,
    // so that the grid's cells, visited from the left, give them in descending order: each
    // row must be sorted to match the CPU. 64 pairs are the longest row sorted on the device
    // (`SORT_MAX`); longer rows are sorted on the host. Rows 1 and 2 are short rows over
    // several cells.
    for n in [2usize, 40, 63, 64, 65, 66, 200] {
        let b: Vec<[f32; 4]> = (0..n)
            .map(|k| {
                let x = (n - k) as f32 * 12.0;
                [x, 0.0, x + 30.0, 60.0]
            })
            .collect();
        let span = n as f32 * 12.0 + 40.0;
        let a = [
            [0.0, 0.0, span, 60.0],
            [0.0, 10.0, 100.0, 50.0],
            [span - 120.0, 5.0, span, 55.0],
        ];
        check(&mut g, &a, &b, false, &format!("a row over {n} columns"));
        check(
            &mut g,
            &b,
            &a,
            true,
            &format!("{n} rows over a wide column"),
        );
    }
}

#[test]
fn a_row_over_more_candidates_than_a_device_loop_may_visit_is_searched_on_the_host() {
    let Some(mut g) = gpu() else { return };
    // A box over a crowd of 70,000: its search visits more grid items than llvmpipe lets one
    // invocation's loops run (65,535), which would drop pairs silently. The device flags the
    // row, and the backend searches the frame on the host: every pair, exactly the CPU's.
    let mut rng = Rng(11);
    let b = boxes(&mut rng, 70_000, 6000.0, false);
    let a = [[0.0, 0.0, 6100.0, 6100.0], [100.0, 100.0, 140.0, 180.0]];
    let mut got = Vec::new();
    g.take_transfer_counts();
    g.iou_pairs(&a, &b, false, &mut got).expect("not refused");
    let fell_back = g.take_transfer_counts().map(|c| c.host_fallbacks);
    assert_eq!(fell_back, Some(1), "the fallback is counted");
    let want = iou_pairs(&a, &b, false);
    assert!(want.len() > 65_535, "{} pairs", want.len());
    assert_eq!(got.len(), want.len(), "number of pairs");
    assert!(got == want, "the host's pairs, exactly");
    // A column over the whole scene covers more grid cells than a device loop may visit.
    let mut b = boxes(&mut rng, 20_000, 6000.0, false);
    b.push([0.0, 0.0, 6100.0, 6100.0]);
    let a = boxes(&mut rng, 500, 6000.0, false);
    g.iou_pairs(&a, &b, false, &mut got).expect("not refused");
    let fell_back = g.take_transfer_counts().map(|c| c.host_fallbacks);
    assert_eq!(fell_back, Some(1), "the wide column's fallback is counted");
    let want = iou_pairs(&a, &b, false);
    assert!(want.iter().filter(|p| p.1 == 20_000).count() > 400);
    assert!(got == want, "a wide column: the host's pairs, exactly");
}
