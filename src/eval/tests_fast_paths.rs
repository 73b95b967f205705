//! Tests of the evaluation's fast paths against the plain computation: parallel scoring gives
//! the same metrics whatever the thread count, and the distractor-removal shortcut (no solver
//! when every distractor pair is isolated) equals the full Hungarian matching.

use super::matching::tests::scipy_positive;
use super::tests::{info, rec};
use super::*;
use crate::association::assignment::linear_sum_assignment;
use crate::io::MotRecord;

/// Marsaglia's xorshift64 from a non-zero seed: the seeded inputs of these tests.
fn xorshift(mut state: u64) -> impl FnMut() -> u64 {
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    }
}

#[test]
fn parallel_evaluation_does_not_depend_on_the_thread_count() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo");
    // Both demo sequences, listed twice so that three workers share four jobs.
    let files: Vec<SeqFiles> = ["DEMO-01", "DEMO-02", "DEMO-02", "DEMO-01"]
        .iter()
        .map(|s| SeqFiles {
            seqinfo: root.join("gt").join(s).join("seqinfo.ini"),
            gt: root.join("gt").join(s).join("gt/gt.txt"),
            tracker: root.join("tracker").join(format!("{s}.txt")),
        })
        .collect();
    let serial = evaluate_files(&files, Benchmark::Mot17, Split::Full, 1).unwrap();
    let staged = evaluate_all(&load_sequences(&files, Benchmark::Mot17, Split::Full).unwrap());
    assert_eq!(serial, staged.unwrap());
    assert_eq!(serial[0], serial[3]);
    assert_ne!(serial[0], serial[1]);
    for threads in [2, 3, 8] {
        let par = evaluate_files(&files, Benchmark::Mot17, Split::Full, threads).unwrap();
        assert_eq!(par, serial, "{threads} threads");
        assert_eq!(Metrics::combine(&par), Metrics::combine(&serial));
    }
    assert!(serial[0].hota.hota[0] > 0.0);
}

#[test]
fn distractor_shortcut_equals_the_full_matching() {
    // Seeded frames of pedestrians (1), distractors (2, 7, 8, 12) and cars (3) with tracker
    // boxes near them, some doubled, so that both isolated and contested distractor pairs occur.
    let mut rng = xorshift(0x2545_f491_4f6c_dd1du64);
    let mut next = move |n: u64| rng() % n;
    let frames = 300u32;
    let (mut gt, mut tr) = (Vec::new(), Vec::new());
    for f in 1..=frames {
        for g in 0..1 + next(6) as i64 {
            let class = [1, 1, 2, 7, 8, 12, 3][next(7) as usize];
            let x = (g * 14 + next(6) as i64) as f64;
            gt.push(rec(f, g + 1, x, 10.0, 1.0, class));
            for k in 0..next(3) as i64 {
                let jitter = next(5) as f64 - 2.0;
                tr.push(rec(f, g * 3 + k + 1, x + jitter, 10.0, 1.0, 1));
            }
        }
    }
    let d = prepare_sequence(&info(frames), &gt, &tr, Benchmark::Mot17, Split::Full).unwrap();
    let iou = |a: &MotRecord, b: &MotRecord| {
        let inter = ((a.x + a.w).min(b.x + b.w) - a.x.max(b.x)).max(0.0) * 10.0;
        inter / (a.w * 10.0 + b.w * 10.0 - inter)
    };
    let (mut contested, mut isolated) = (0, 0);
    for f in 1..=frames {
        let g: Vec<&MotRecord> = gt.iter().filter(|r| r.frame == f).collect();
        let t: Vec<&MotRecord> = tr.iter().filter(|r| r.frame == f).collect();
        let mut cost = Vec::new();
        for a in &g {
            cost.extend(t.iter().map(|b| {
                let s = iou(a, b);
                if s < 0.5 - f64::EPSILON { 0.0 } else { -s }
            }));
        }
        let distractor = |c: i64| [2, 7, 8, 12].contains(&c);
        let removed = if t.is_empty() {
            0
        } else {
            linear_sum_assignment(&cost, g.len(), t.len())
                .unwrap()
                .iter()
                .filter(|&&(r, c)| cost[r * t.len() + c] < -f64::EPSILON && distractor(g[r].class))
                .count()
        };
        let hits = |r: usize| {
            (0..t.len())
                .filter(|&c| cost[r * t.len() + c] < 0.0)
                .count()
        };
        if (0..g.len()).any(|r| distractor(g[r].class) && hits(r) > 1) {
            contested += 1;
        } else if removed > 0 {
            isolated += 1;
        }
        let kept = d.frame(f as usize - 1).unwrap().tracker_ids.len();
        assert_eq!(kept, t.len() - removed, "frame {f}");
    }
    assert!(contested > 10 && isolated > 10, "{contested} {isolated}");
}

#[test]
fn component_matching_equals_the_solver_also_with_ties() {
    // Seeded sparse matrices with chains and blocks of overlaps; scores drawn from a small
    // set in half the cases, so that exact ties (which must go to the solver) are common.
    let mut rng = xorshift(0x1234_5678_9abc_def1u64);
    let mut next = move || (rng() >> 11) as f64 / (1u64 << 53) as f64;
    let mut matcher = matching::Matcher::default();
    for case in 0..6000 {
        let (rows, cols) = (1 + (next() * 12.0) as usize, 1 + (next() * 12.0) as usize);
        let density = [0.05, 0.12, 0.3, 0.6][case % 4];
        let discrete = case % 2 == 0;
        let score: Vec<f64> = (0..rows * cols)
            .map(|_| match (next() < density, discrete) {
                (false, _) => 0.0,
                (true, true) => [0.5, 1.0, 1.5][(next() * 3.0) as usize],
                (true, false) => 0.5 + next(),
            })
            .collect();
        let out = matcher.solve_dense(&score, rows, cols);
        let want = scipy_positive(&score, rows, cols);
        assert_eq!(out, want, "case {case}: {score:?}");
    }
}

#[test]
fn sparse_pairwise_sum_is_numpy_bit_for_bit() {
    // Rows of every length up to 700 (all branches of numpy's blocking), with 0 to all
    // entries non-zero, values of mixed magnitudes so that the grouping shows in the rounding.
    let mut rng = xorshift(0x9e37_79b9_7f4a_7c15u64);
    let mut next = move || (rng() >> 11) as f64 / (1u64 << 53) as f64;
    let mut differs_from_sequential = 0;
    for n in 0..700usize {
        let density = [0.0, 0.01, 0.1, 0.5, 1.0][n % 5];
        let dense: Vec<f64> = (0..n)
            .map(|_| {
                if next() < density {
                    next() * 10f64.powi((next() * 8.0) as i32 - 4)
                } else {
                    0.0
                }
            })
            .collect();
        let cols: Vec<u32> = (0..n as u32)
            .filter(|&j| dense[j as usize] != 0.0)
            .collect();
        let vals: Vec<f64> = cols.iter().map(|&j| dense[j as usize]).collect();
        let want = hota::pairwise_sum(&dense);
        let got = hota::pairwise_sum_sparse(0, n, &cols, &vals);
        assert_eq!(got.to_bits(), want.to_bits(), "n {n}");
        differs_from_sequential += usize::from(vals.iter().sum::<f64>() != want);
    }
    assert!(differs_from_sequential > 50, "{differs_from_sequential}");
}

#[test]
fn large_components_are_solved_alone_exactly() {
    // Bands of overlaps (each row meets a few neighbouring columns), so that components span
    // 20 to 200 rows: beyond the exhaustive search, within and beyond the component budget.
    // Discrete scores make ties common (the whole matrix must then be solved).
    let mut rng = xorshift(0x0bad_cafe_f00d_1234u64);
    let mut next = move || (rng() >> 11) as f64 / (1u64 << 53) as f64;
    let mut matcher = matching::Matcher::default();
    for case in 0..120 {
        let rows = 20 + (next() * 180.0) as usize;
        let cols = rows + (next() * 20.0) as usize - 10;
        let discrete = case % 3 == 0;
        let mut score = vec![0.0; rows * cols];
        for r in 0..rows {
            let centre = r * cols / rows;
            for c in centre.saturating_sub(2)..(centre + 3).min(cols) {
                if next() < 0.6 {
                    score[r * cols + c] = if discrete {
                        [0.5, 1.0][(next() * 2.0) as usize]
                    } else {
                        0.1 + next()
                    };
                }
            }
        }
        let got = matcher.solve_dense(&score, rows, cols);
        assert_eq!(got, scipy_positive(&score, rows, cols), "case {case}");
    }
}

#[test]
fn sparse_identity_matching_equals_the_dense_assignment() {
    // Random co-occurrence graphs, from a few isolated pairs to one component of 80 x 120
    // nodes, with weights 1..=12 so that many optima tie (only the total must agree); the
    // first cases are one-row and one-column graphs with every pair an edge.
    let mut rng = xorshift(0x5eed_1d5e_ed1d_5eedu64);
    let mut next = move |n: u64| rng() % n;
    let thin = [(1, 1), (1, 2), (2, 1), (1, 7), (7, 1)];
    for case in 0..300 {
        let (g, t, density) = match thin.get(case) {
            Some(&(g, t)) => (g, t, 1000),
            None => (
                1 + next(80) as usize,
                1 + next(120) as usize,
                [2, 5, 20, 60][case % 4],
            ),
        };
        let mut dense = vec![0.0; g * t];
        let (mut edges, mut weights) = (Vec::new(), Vec::new());
        for i in 0..g {
            for j in 0..t {
                if next(1000) < density {
                    let w = 1 + next(12) as u32;
                    edges.push((i as u32, j as u32));
                    weights.push(w);
                    dense[i * t + j] = f64::from(w);
                }
            }
        }
        let want: f64 = crate::association::assignment::linear_sum_assignment_max(&dense, g, t)
            .unwrap()
            .iter()
            .map(|&(r, c)| dense[r * t + c])
            .sum();
        let got = identity::max_weight_matching(g, t, &edges, &weights);
        assert_eq!(
            got as f64,
            want,
            "case {case}: {g} x {t}, {} edges",
            edges.len()
        );
    }
}
