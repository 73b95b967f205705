//! Cost-limited assignment with the semantics of `lap.lapjv(cost, extend_cost=True,
//! cost_limit=limit)`, as ByteTrack (Zhang et al. 2022) calls it.
//!
//! lapjv pads the `rows x cols` matrix to `(rows + cols)` squared, with `limit / 2` in the
//! off-diagonal blocks and `0` in the bottom-right block, so that a pair is kept only when its
//! cost is below leaving both sides unmatched. The optimum of that padded problem is the
//! max-weight matching on the weights `limit - cost` of the pairs with `cost < limit`, and it
//! splits over the connected components of the graph of those pairs: no other pair can lower
//! the total. [`assign_with_limit`] therefore matches isolated pairs directly and solves each
//! component that has a choice to make on its pairs alone, leaving a row unmatched at the
//! cost of the limit ([`super::sparse::Matcher`]: the padded problem's optimum, without its
//! `(rows + cols)` squared matrix, cubic in its size). [`assign_with_limit_sparse`] takes the
//! candidate pairs alone (see [`super::sparse`]), so a dense crowd never builds a matrix.

use super::assignment::{Pairs, Solver, linear_sum_assignment};
use super::sparse::{Components, SparseCosts, unmatched};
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
    if limit == f64::INFINITY && rows > 0 && cols > 0 {
        let matches = linear_sum_assignment(cost, rows, cols)?;
        let (r, c) = unmatched(&matches, rows, cols);
        return Ok((matches, r, c));
    }
    let sparse = SparseCosts::from_dense(cost, rows, cols, |c| c < limit);
    assign_with_limit_sparse(&sparse, limit, &mut Solver::new())
}

/// [`assign_with_limit`] on the candidate pairs of `costs` only: the pairs costing `limit`
/// or more, and every pair not listed, can never be matched. Each connected component of
/// the pairs below `limit` is solved as its own padded problem would be (isolated pairs
/// directly, the others on their pairs).
/// A finite `limit` is required. Errors on bad entries (see [`SparseCosts::check`]).
pub fn assign_with_limit_sparse(
    costs: &SparseCosts,
    limit: f64,
    solver: &mut Solver,
) -> Result<LimitedAssignment> {
    if limit.is_nan() {
        return Err(Error::Invalid("assignment: cost limit is NaN".into()));
    }
    if !limit.is_finite() && costs.rows > 0 && costs.cols > 0 {
        return Err(Error::Invalid(format!(
            "assignment: sparse cost limit must be finite, got {limit}"
        )));
    }
    costs.check()?;
    let below = SparseCosts {
        entries: costs
            .entries
            .iter()
            .copied()
            .filter(|e| e.cost < limit)
            .collect(),
        ..SparseCosts::new(costs.rows, costs.cols)
    };
    let comps = Components::of(&below);
    let mut out: Vec<(usize, usize)> = Vec::with_capacity(costs.rows.min(costs.cols));
    let mut hard = Vec::new();
    for (k, comp) in comps.iter().enumerate() {
        if comp.is_isolated() {
            out.push((comp.rows[0] as usize, comp.cols[0] as usize));
        } else {
            hard.push(k as u32);
        }
    }
    // Every pair of the graph costs less than the finite limit, so the matcher decides.
    out.extend(comps.solve_each(&hard, solver, |comp, _, scratch, out| {
        let pair = |k: usize| (below.entries[k].row as usize, below.entries[k].col as usize);
        let found = scratch.matcher.solve(&comp, limit).ok_or_else(|| {
            Error::Invalid(format!(
                "assignment: no sparse matching at the limit {limit}"
            ))
        })?;
        out.extend(found.map(pair));
        Ok(())
    })?);
    out.sort_unstable();
    let (r, c) = unmatched(&out, costs.rows, costs.cols);
    Ok((out, r, c))
}

#[cfg(test)]
mod tests;
