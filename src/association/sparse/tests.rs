use super::*;
use crate::association::assignment::linear_sum_assignment;
use crate::association::limited::assign_with_limit_sparse;

/// Deterministic splitmix64 values in `[0, 1)`.
fn rng(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let z = (*state ^ (*state >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    let z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// A random sparse problem: each pair is a candidate with probability `density`.
fn random(state: &mut u64, rows: usize, cols: usize, density: f64) -> SparseCosts {
    let mut s = SparseCosts::new(rows, cols);
    for r in 0..rows as u32 {
        for c in 0..cols as u32 {
            if rng(state) < density {
                s.entries.push(Entry {
                    row: r,
                    col: c,
                    cost: rng(state) - 1.0,
                });
            }
        }
    }
    s
}

#[test]
fn components_split_the_graph() {
    // Rows 0 and 2 share column 1; row 1 alone with column 0; row 3 and column 2 isolated.
    let mut s = SparseCosts::new(4, 3);
    for (row, col) in [(0, 1), (1, 0), (2, 1)] {
        s.entries.push(Entry {
            row,
            col,
            cost: 0.5,
        });
    }
    let c = Components::of(&s);
    assert_eq!(c.len(), 2);
    assert!(!c.is_empty());
    assert_eq!((c.get(0).rows, c.get(0).cols), (&[0, 2][..], &[1][..]));
    assert_eq!((c.get(1).rows, c.get(1).cols), (&[1][..], &[0][..]));
    let entries = |k: usize| {
        let comp = c.get(k);
        let rows = 0..comp.rows.len();
        rows.flat_map(|i| comp.row_entries(i))
            .copied()
            .collect::<Vec<_>>()
    };
    assert_eq!(entries(0), vec![s.entries[0], s.entries[2]]);
    assert_eq!(entries(1), vec![s.entries[1]]);
    assert_eq!(c.get(0).index_at(1, 0), Some(2));
    assert_eq!(c.get(0).index_at(0, 0), Some(0));
    assert_eq!(c.get(1).index_at(0, 0), Some(1));
    assert_eq!(
        c.get(0).cheapest_index(),
        Some(0),
        "the first among equal costs"
    );
    assert!(c.get(0).is_trivial() && !c.get(0).is_isolated() && c.get(1).is_isolated());
    assert_eq!(c.iter().count(), 2);
    assert!(Components::of(&SparseCosts::new(3, 3)).is_empty());
    assert_eq!(unmatched(&[(1, 0)], 4, 3), (vec![0, 2, 3], vec![1, 2]));
}

#[test]
fn components_equal_the_whole_matrix() {
    let (mut state, mut solver) = (11u64, Solver::new());
    for case in 0..400 {
        let rows = 1 + (rng(&mut state) * 12.0) as usize;
        let cols = 1 + (rng(&mut state) * 12.0) as usize;
        let density = [0.05, 0.15, 0.4][case % 3];
        let s = random(&mut state, rows, cols, density);
        // Dense reference: every non-candidate pair costs the fill value 0, the whole matrix
        // is solved at once, and only candidate pairs are kept.
        let mut dense = vec![0.0; rows * cols];
        for e in &s.entries {
            dense[e.row as usize * cols + e.col as usize] = e.cost;
        }
        let want: Vec<(u32, u32)> = linear_sum_assignment(&dense, rows, cols)
            .unwrap()
            .into_iter()
            .filter(|&(r, c)| {
                s.entries
                    .iter()
                    .any(|e| (e.row, e.col) == (r as u32, c as u32))
            })
            .map(|(r, c)| (r as u32, c as u32))
            .collect();
        let got: Vec<(u32, u32)> = s
            .solve_components(0.0, &mut solver)
            .unwrap()
            .iter()
            .map(|e| (e.row, e.col))
            .collect();
        assert_eq!(got, want, "case {case}");
        // The indices name the same entries, ascending.
        let at = s.solve_components_at(0.0, &mut solver).unwrap();
        assert!(at.windows(2).all(|w| w[0] < w[1]), "case {case}");
        let named: Vec<(u32, u32)> = at
            .iter()
            .map(|&k| (s.entries[k].row, s.entries[k].col))
            .collect();
        assert_eq!(named, want, "case {case}");
    }
}

#[test]
fn bad_entries_are_errors() {
    let mut solver = Solver::new();
    let e = |row, col, cost| Entry { row, col, cost };
    for entries in [
        vec![e(2, 0, 0.1)],
        vec![e(0, 0, f64::NAN)],
        vec![e(0, 0, f64::NEG_INFINITY)],
        vec![e(0, 1, 0.1), e(0, 0, 0.1)],
        vec![e(0, 0, 0.1), e(0, 0, 0.2)],
    ] {
        let s = SparseCosts {
            rows: 2,
            cols: 2,
            entries,
        };
        assert!(s.solve_components(0.0, &mut solver).is_err());
    }
}

#[test]
fn auto_chooses_the_path_by_stage_cost() {
    let auto = AssociationMode::Auto;
    // IoU stages: dense up to 64 x 64 pairs, sparse above.
    assert!(!auto.sparse(64, 64, StageCost::Iou));
    assert!(auto.sparse(65, 64, StageCost::Iou));
    assert!(!auto.sparse(1, 4096, StageCost::Iou));
    // A stage whose sparse form deviates: dense up to 250,000 pairs.
    assert!(!auto.sparse(500, 500, StageCost::Official));
    assert!(auto.sparse(501, 500, StageCost::Official));
    // Gated stages: sparse at any size (one gates call a frame instead of two kernels a
    // cascade level), empty ones included.
    for (rows, cols) in [(0, 0), (1, 1), (2, 2), (500, 500), (1000, 1000)] {
        assert!(auto.sparse(rows, cols, StageCost::Gated));
    }
    // Forced modes ignore the rest.
    for cost in [StageCost::Iou, StageCost::Gated, StageCost::Official] {
        assert!(!AssociationMode::Dense.sparse(1000, 1000, cost));
        assert!(AssociationMode::Sparse.sparse(1, 1, cost));
    }
}

#[test]
fn many_components_solve_over_the_cores_as_one_at_a_time() {
    // 3,000 dense blocks of 2-4 rows by 2-4 columns on the diagonal: every block is a
    // component with a choice to make, enough of them for the solves to run over the cores.
    // Each block solved alone (on the calling thread) must give the same pairs.
    let (mut state, mut solver) = (5u64, Solver::new());
    let mut whole = SparseCosts::new(0, 0);
    let (mut want, mut want_limited) = (Vec::new(), Vec::new());
    for _ in 0..3000 {
        let k = 2 + (rng(&mut state) * 3.0) as usize;
        let m = 2 + (rng(&mut state) * 3.0) as usize;
        let block = random(&mut state, k, m, 1.0);
        let (r0, c0) = (whole.rows as u32, whole.cols as u32);
        let shift = |e: &Entry| Entry {
            row: e.row + r0,
            col: e.col + c0,
            cost: e.cost,
        };
        want.extend(
            block
                .solve_components(0.0, &mut solver)
                .unwrap()
                .iter()
                .map(shift),
        );
        let (pairs, _, _) = assign_with_limit_sparse(&block, -0.3, &mut solver).unwrap();
        want_limited.extend(
            pairs
                .iter()
                .map(|&(r, c)| (r + r0 as usize, c + c0 as usize)),
        );
        whole.entries.extend(block.entries.iter().map(shift));
        whole.rows += k;
        whole.cols += m;
    }
    assert_eq!(Components::of(&whole).len(), 3000);
    assert!(Components::of(&whole).iter().all(|c| !c.is_trivial()));
    assert_eq!(whole.solve_components(0.0, &mut solver).unwrap(), want);
    let (pairs, rows, cols) = assign_with_limit_sparse(&whole, -0.3, &mut solver).unwrap();
    assert_eq!(pairs, want_limited);
    assert_eq!(rows.len() + pairs.len(), whole.rows);
    assert_eq!(cols.len() + pairs.len(), whole.cols);
}

#[test]
fn components_of_a_large_graph_equal_a_serial_union_find() {
    // 40,000 rows, each with 2-4 columns near its own position (chains of overlapping rows,
    // as in a crowd) and now and then one far away (chains between distant rows). Each
    // component's rows and columns, and the components' order by their smallest node, must
    // equal a plain union-find's.
    let (rows, cols) = (40_000usize, 80_000usize);
    let mut state = 11u64;
    let mut s = SparseCosts::new(rows, cols);
    for r in 0..rows {
        let near = r * cols / rows;
        let mut picked: Vec<u32> = (0..2 + (rng(&mut state) * 3.0) as usize)
            .map(|_| (near + (rng(&mut state) * 4.0) as usize).min(cols - 1) as u32)
            .collect();
        if rng(&mut state) < 0.01 {
            picked.push((rng(&mut state) * cols as f64) as u32);
        }
        picked.sort_unstable();
        picked.dedup();
        for col in picked {
            let cost = rng(&mut state) - 1.0;
            s.entries.push(Entry {
                row: r as u32,
                col,
                cost,
            });
        }
    }
    let mut parent: Vec<usize> = (0..rows + cols).collect();
    let root = |parent: &mut Vec<usize>, mut x: usize| {
        while parent[x] != x {
            x = parent[x];
        }
        x
    };
    for e in &s.entries {
        let (a, b) = (
            root(&mut parent, e.row as usize),
            root(&mut parent, rows + e.col as usize),
        );
        parent[a.max(b)] = a.min(b);
    }
    let mut want: Vec<(Vec<u32>, Vec<u32>)> = Vec::new();
    let mut index = vec![usize::MAX; rows + cols];
    let mut used = vec![false; rows + cols];
    for e in &s.entries {
        used[e.row as usize] = true;
        used[rows + e.col as usize] = true;
    }
    for v in (0..rows + cols).filter(|&v| used[v]) {
        let r = root(&mut parent, v);
        if index[r] == usize::MAX {
            index[r] = want.len();
            want.push((Vec::new(), Vec::new()));
        }
        match v < rows {
            true => want[index[r]].0.push(v as u32),
            false => want[index[r]].1.push((v - rows) as u32),
        }
    }
    let got: Vec<(Vec<u32>, Vec<u32>)> = Components::of(&s)
        .iter()
        .map(|c| (c.rows.to_vec(), c.cols.to_vec()))
        .collect();
    let largest = want.iter().map(|c| c.0.len()).max();
    let across = want
        .iter()
        .filter(|c| c.0[0] < 20_000 && c.0[c.0.len() - 1] >= 20_000)
        .count();
    assert!(want.len() > 1000 && largest > Some(10) && across > 10);
    assert_eq!(got, want);
}

/// The dense reference of one component: its sub-matrix filled with `fill`, solved whole,
/// the candidate pairs kept (as graph entries, ascending).
fn dense_solve(comp: &Component<'_>, fill: f64, solver: &mut Solver) -> Vec<usize> {
    let (k, m) = (comp.rows.len(), comp.cols.len());
    let mut sub = vec![fill; k * m];
    comp.scatter_costs(&mut sub, m);
    let mut pairs = Vec::new();
    solver.solve(&sub, k, m, &mut pairs).unwrap();
    pairs
        .iter()
        .filter_map(|&(i, j)| comp.index_at(i, j))
        .collect()
}

#[test]
fn the_matcher_equals_the_dense_sub_matrix() {
    // Random components of every shape (wide, tall, a single long chain), at fill values
    // above every cost and below most: wherever the matcher answers, its pairs equal the
    // dense solve's with distinct costs, and on coarse costs full of ties both totals are
    // optimal and equal. Below most costs it still answers for most components (the rows
    // left over complete at the fill) and leaves the others to the dense solve.
    let (mut state, mut solver, mut matcher) = (3u64, Solver::new(), Matcher::default());
    let (mut answered, mut declined) = ([0; 3], [0; 3]);
    for case in 0..900 {
        let rows = 2 + (rng(&mut state) * 30.0) as usize;
        let cols = 2 + (rng(&mut state) * 30.0) as usize;
        let mut s = random(&mut state, rows, cols, [0.06, 0.15, 0.5][case % 3]);
        let ties = case % 4 == 3;
        if ties {
            s.entries
                .iter_mut()
                .for_each(|e| e.cost = (e.cost * 4.0).floor() / 4.0);
        }
        let f = case % 3;
        let fill = [0.0, 0.25, -0.8][f];
        for comp in Components::of(&s).iter().filter(|c| !c.is_trivial()) {
            let want = dense_solve(&comp, fill, &mut solver);
            let Some(found) = matcher.solve(&comp, fill) else {
                declined[f] += 1;
                continue;
            };
            let got: Vec<usize> = found.collect();
            let total =
                |at: &[usize]| -> f64 { at.iter().map(|&k| s.entries[k].cost - fill).sum() };
            if ties {
                assert!((total(&got) - total(&want)).abs() < 1e-9, "case {case}");
            } else {
                assert_eq!(got, want, "case {case}");
            }
            answered[f] += 1;
        }
    }
    assert_eq!(
        declined[..2],
        [0, 0],
        "a fill above every cost always answers"
    );
    assert!(answered.iter().all(|&n| n > 150), "{answered:?}");
    assert!(declined[2] > 10, "{answered:?} {declined:?}");
    // One chain of 300 rows, each overlapping its own column and the next one.
    let mut chain = SparseCosts::new(300, 301);
    for r in 0..300u32 {
        for col in [r, r + 1] {
            let cost = rng(&mut state) - 1.0;
            chain.entries.push(Entry { row: r, col, cost });
        }
    }
    let comps = Components::of(&chain);
    assert_eq!(comps.len(), 1);
    let want = dense_solve(&comps.get(0), 0.0, &mut solver);
    let got: Option<Vec<usize>> = matcher.solve(&comps.get(0), 0.0).map(Iterator::collect);
    assert_eq!(got, Some(want));
    // A fill that is not finite is left to the dense solve.
    assert!(matcher.solve(&comps.get(0), f64::INFINITY).is_none());
}

#[test]
fn components_with_a_candidate_above_the_fill_are_solved_dense() {
    // Every pair costs more than the fill 0: the matcher would leave both rows unmatched,
    // the dense sub-matrix assigns both, the cheaper way round.
    let mut s = SparseCosts::new(2, 2);
    for (k, cost) in [0.5, 0.1, 0.2, 0.6].into_iter().enumerate() {
        let (row, col) = ((k / 2) as u32, (k % 2) as u32);
        s.entries.push(Entry { row, col, cost });
    }
    let got = s.solve_components_at(0.0, &mut Solver::new()).unwrap();
    assert_eq!(got, vec![1, 2]);
}
