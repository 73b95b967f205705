//! Cost-limited assignment with the semantics of `lap.lapjv(cost, extend_cost=True,
//! cost_limit=limit)`, as ByteTrack (Zhang et al. 2022) calls it.
//!
//! lapjv pads the `rows x cols` matrix to `(rows + cols)` squared, with `limit / 2` in the
//! off-diagonal blocks and `0` in the bottom-right block, so that a pair is kept only when its
//! cost is below leaving both sides unmatched. The optimum of that padded problem is the
//! max-weight matching on the weights `limit - cost` of the pairs with `cost < limit`, and it
//! splits over the connected components of the graph of those pairs: no other pair can lower
//! the total. [`assign_with_limit`] therefore matches isolated pairs directly and solves the
//! padded problem only per component that has a choice to make, instead of once on the whole
//! `(rows + cols)` squared matrix (cubic in its size).

use super::assignment::{Pairs, Solver, linear_sum_assignment};
use crate::{Error, Result};

/// Matched pairs, unmatched rows and unmatched columns of a cost-limited assignment.
pub type LimitedAssignment = (Pairs, Vec<usize>, Vec<usize>);

/// Cost-limited assignment of the row-major `rows x cols` matrix `cost`: the pairs of the
/// padded problem described in the module docs (sorted by row), the unmatched rows and the
/// unmatched columns (ascending).
///
/// With an infinite `limit` this is a plain rectangular assignment. Equal to lapjv's result
/// whenever the optimum is unique; ties may be broken differently. Errors on a length mismatch,
/// NaN or `-inf` costs, a NaN limit, and a `-inf` limit on a non-empty matrix.
pub fn assign_with_limit(
    cost: &[f64],
    rows: usize,
    cols: usize,
    limit: f64,
) -> Result<LimitedAssignment> {
    let bad = |c: &f64| c.is_nan() || *c == f64::NEG_INFINITY;
    if rows.checked_mul(cols) != Some(cost.len()) || cost.iter().any(bad) {
        return Err(Error::Invalid("assignment: bad cost matrix".into()));
    }
    if limit.is_nan() {
        return Err(Error::Invalid("assignment: cost limit is NaN".into()));
    }
    let matches = if rows == 0 || cols == 0 {
        Vec::new()
    } else if limit == f64::INFINITY {
        linear_sum_assignment(cost, rows, cols)?
    } else if limit == f64::NEG_INFINITY {
        return Err(Error::Invalid("assignment: cost limit is -inf".into()));
    } else {
        by_components(cost, rows, cols, limit)?
    };
    Ok(with_unmatched(matches, rows, cols))
}

/// The matches with the rows and columns they leave unmatched.
fn with_unmatched(matches: Pairs, rows: usize, cols: usize) -> LimitedAssignment {
    let (mut row_used, mut col_used) = (vec![false; rows], vec![false; cols]);
    for &(r, c) in &matches {
        row_used[r] = true;
        col_used[c] = true;
    }
    let unmatched_rows = (0..rows).filter(|&r| !row_used[r]).collect();
    let unmatched_cols = (0..cols).filter(|&c| !col_used[c]).collect();
    (matches, unmatched_rows, unmatched_cols)
}

/// Root of `x` in the union-find forest `parent`, halving paths on the way.
fn find(parent: &mut [usize], mut x: usize) -> usize {
    while parent[x] != x {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    x
}

/// The padded problem solved per connected component of the pairs below `limit` (nodes `0..rows`
/// are the rows, `rows..rows + cols` the columns); pairs sorted by row.
fn by_components(cost: &[f64], rows: usize, cols: usize, limit: f64) -> Result<Pairs> {
    let mut parent: Vec<usize> = (0..rows + cols).collect();
    let mut degree = vec![0u32; rows + cols];
    for (k, _) in cost.iter().enumerate().filter(|(_, c)| **c < limit) {
        let (r, c) = (k / cols, rows + k % cols);
        degree[r] += 1;
        degree[c] += 1;
        let (a, b) = (find(&mut parent, r), find(&mut parent, c));
        parent[a.max(b)] = a.min(b);
    }
    // The nodes with a pair below the limit, grouped by component, ascending inside each
    // (a stable sort keeps the rows, nodes `0..rows`, before the columns).
    let mut nodes: Vec<(usize, usize)> = (0..rows + cols)
        .filter(|&n| degree[n] > 0)
        .map(|n| (find(&mut parent, n), n))
        .collect();
    nodes.sort_by_key(|&(root, _)| root);
    let mut out = Vec::new();
    let (mut solver, mut sub, mut pairs) = (Solver::new(), Vec::new(), Vec::new());
    let (mut comp_rows, mut comp_cols) = (Vec::new(), Vec::new());
    for group in nodes.chunk_by(|a, b| a.0 == b.0) {
        let split = group.partition_point(|&(_, n)| n < rows);
        if split == 1 && group.len() == 2 {
            out.push((group[0].1, group[1].1 - rows));
            continue;
        }
        comp_rows.clear();
        comp_rows.extend(group[..split].iter().map(|&(_, n)| n));
        comp_cols.clear();
        comp_cols.extend(group[split..].iter().map(|&(_, n)| n - rows));
        extended(cost, cols, (&comp_rows, &comp_cols), limit, &mut sub);
        let n = comp_rows.len() + comp_cols.len();
        solver.solve(&sub, n, n, &mut pairs)?;
        out.extend(
            pairs
                .iter()
                .filter(|&&(i, j)| i < comp_rows.len() && j < comp_cols.len())
                .map(|&(i, j)| (comp_rows[i], comp_cols[j])),
        );
    }
    out.sort_unstable();
    Ok(out)
}

/// Writes into `out` lapjv's padded square matrix for the sub-matrix of `cost` (row-major with
/// `cols` columns) on the rows and columns `sel`.
fn extended(cost: &[f64], cols: usize, sel: (&[usize], &[usize]), limit: f64, out: &mut Vec<f64>) {
    let (rs, cs) = sel;
    let n = rs.len() + cs.len();
    out.clear();
    out.resize(n * n, limit / 2.0);
    for (line, &r) in out.chunks_exact_mut(n).zip(rs) {
        for (v, &c) in line.iter_mut().zip(cs) {
            *v = cost[r * cols + c];
        }
    }
    for line in out.chunks_exact_mut(n).skip(rs.len()) {
        line[cs.len()..].fill(0.0);
    }
}

#[cfg(test)]
mod tests;
