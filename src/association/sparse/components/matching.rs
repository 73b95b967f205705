//! Min-cost matching of one component on its candidate pairs alone, without its dense
//! sub-matrix: the shortest augmenting paths and dual updates of the shared solver
//! ([`crate::association::assignment::Solver`], Crouse 2016, as SciPy implements it), with the
//! search over the candidate pairs of the rows it reaches and a heap of the columns it has
//! seen, instead of a scan of every column from every row it reaches.
//!
//! Every row also owns a private column costing the fill, which it keeps when it stays
//! without a candidate, so a matching `M` of candidates totals `sum(cost - fill) + fill *
//! rows` over `M`. The dense solve assigns `min(rows, cols)` pairs and totals `sum(cost -
//! fill) + fill * min(rows, cols)` over its candidates. A candidate costing more than the fill
//! is never worth taking here (the row's own column costs less); the dense solve takes one
//! only when the rows (or, on a tall component, the columns) left over cannot all be paired
//! with left-over columns (rows) at the fill cost. So when every candidate costs less than the
//! fill, or when the best matching of the others completes that way (checked greedily after
//! the solve; a miss only hands the component to the dense solve), both minimise the same sum
//! and their pairs are equal whenever the optimum is unique (ties between equal-cost optima
//! may be broken differently). OC-SORT's direction term makes some low-IoU candidates cost
//! more than the fill `0`. Each search touches
//! only the pairs of the rows it reaches, so a component whose overlap graph spans a whole
//! crowd costs about its pairs, never its rows times its columns.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::Component;

const NONE: u32 = u32::MAX;

/// Per-column state; columns `m..m + k` are the rows' own (row `i`'s is `m + i`).
#[derive(Debug, Clone, Copy)]
struct Col {
    /// Dual variable.
    v: f64,
    /// Shortest path cost found so far in the current search.
    shortest: f64,
    /// Predecessor row on that path.
    path: u32,
    /// The graph entry of the pair `(path, column)` (`NONE` for a row's own column).
    via: u32,
    /// Row matched to the column, or `NONE`.
    row4col: u32,
    /// Whether the current search has fixed the column's shortest path.
    done: bool,
}

const FREE: Col = Col {
    v: 0.0,
    shortest: f64::INFINITY,
    path: NONE,
    via: NONE,
    row4col: NONE,
    done: false,
};

/// A column waiting in the search's heap: `(distance, taken, column)`, the distance as
/// [`order_key`]. `Reverse` makes the heap pop the nearest first and, among equally near ones,
/// a free column first (as the dense search prefers one), then the lowest.
type Near = Reverse<(i64, bool, u32)>;

/// The integer whose order is [`f64::total_cmp`]'s (the same transform of the bits).
fn order_key(x: f64) -> i64 {
    let bits = x.to_bits() as i64;
    bits ^ ((((bits >> 63) as u64) >> 1) as i64)
}

/// Reusable buffers of [`Matcher::solve`]; they grow to the largest component solved.
#[derive(Debug, Default)]
pub struct Matcher {
    u: Vec<f64>,
    /// Per row, the graph entry of its pair, or `NONE` while it keeps its own column.
    entry4row: Vec<u32>,
    col4row: Vec<u32>,
    cols: Vec<Col>,
    /// The component's candidate pairs, row by row: `(column position, cost, graph entry)`.
    edges: Vec<(u32, f64, u32)>,
    edge_start: Vec<u32>,
    /// The candidates above the fill, as `(position, position)` on the smaller side first.
    above: Vec<(u32, u32)>,
    heap: BinaryHeap<Near>,
    seen: Vec<u32>,
    reached_rows: Vec<u32>,
    reached_cols: Vec<u32>,
}

impl Matcher {
    /// The graph entries (indices in [`super::SparseCosts::entries`]) of the min-cost
    /// matching of `comp`'s candidate pairs costing less than `fill`, a row left without a
    /// pair costing `fill`, in row order, when that is also the optimum of the dense
    /// sub-matrix filled with `fill` (see the module docs); `None` when a dense solve must
    /// decide (a candidate costs more than `fill`, and the rows or columns left over cannot
    /// be completed without one, or `fill` is not finite).
    pub fn solve(
        &mut self,
        comp: &Component<'_>,
        fill: f64,
    ) -> Option<impl Iterator<Item = usize> + '_> {
        if !fill.is_finite() {
            return None;
        }
        let (k, m) = (comp.rows.len(), comp.cols.len());
        self.u.clear();
        self.u.resize(k, 0.0);
        self.col4row.clear();
        self.col4row.resize(k, NONE);
        self.entry4row.clear();
        self.entry4row.resize(k, NONE);
        self.cols.clear();
        self.cols.resize(m + k, FREE);
        self.edges.clear();
        self.edge_start.clear();
        self.above.clear();
        for i in 0..k {
            self.edge_start.push(self.edges.len() as u32);
            let first = comp.row_ptr[comp.rows[i] as usize] as usize;
            for (n, e) in comp.row_entries(i).iter().enumerate() {
                let j = comp.col_pos[e.col as usize];
                if e.cost < fill {
                    self.edges.push((j, e.cost, (first + n) as u32));
                } else if e.cost > fill {
                    // Never worth taking: the row's own column costs less.
                    self.above
                        .push(if k <= m { (i as u32, j) } else { (j, i as u32) });
                }
            }
            self.edges.push(((m + i) as u32, fill, NONE));
        }
        self.edge_start.push(self.edges.len() as u32);
        for cur in 0..k {
            let (sink, min_val) = self.augmenting_path(cur)?;
            self.u[cur] += min_val;
            for &i in self.reached_rows.iter().filter(|&&i| i as usize != cur) {
                let i = i as usize;
                self.u[i] += min_val - self.cols[self.col4row[i] as usize].shortest;
            }
            for &j in &self.reached_cols {
                let col = &mut self.cols[j as usize];
                col.v -= min_val - col.shortest;
            }
            for &j in &self.seen {
                let col = &mut self.cols[j as usize];
                col.shortest = f64::INFINITY;
                col.done = false;
            }
            let mut j = sink;
            loop {
                let col = &mut self.cols[j as usize];
                let i = col.path;
                col.row4col = i;
                self.entry4row[i as usize] = col.via;
                std::mem::swap(&mut self.col4row[i as usize], &mut j);
                if i as usize == cur {
                    break;
                }
            }
        }
        if !self.completes(k, m) {
            return None;
        }
        let pairs = self.entry4row.iter().filter(|&&e| e != NONE);
        Some(pairs.map(|&e| e as usize))
    }

    /// Whether the dense solve's `min(k, m)` pairs can be completed from the matching without
    /// a candidate above the fill: each row (or, on a tall component, each column) left
    /// unmatched takes a distinct one of the other side's unmatched ones at the fill cost
    /// (a greedy pass; a completion it misses only costs a dense solve). The left-over rows
    /// and columns share no candidate below the fill, or the matching would take it.
    fn completes(&mut self, k: usize, m: usize) -> bool {
        if self.above.is_empty() {
            return true;
        }
        self.above.sort_unstable();
        let free_rows = (0..k as u32).filter(|&i| self.entry4row[i as usize] == NONE);
        let free_cols = (0..m as u32).filter(|&j| self.cols[j as usize].row4col == NONE);
        let (need, have): (Vec<u32>, Vec<u32>) = if k <= m {
            (free_rows.collect(), free_cols.collect())
        } else {
            (free_cols.collect(), free_rows.collect())
        };
        let mut taken = vec![false; have.len()];
        let mut head = 0;
        for a in need {
            let lo = self.above.partition_point(|p| p.0 < a);
            let hi = self.above.partition_point(|p| p.0 <= a);
            let bad = &self.above[lo..hi];
            let pick = (head..have.len())
                .find(|&p| !taken[p] && bad.binary_search_by(|q| q.1.cmp(&have[p])).is_err());
            let Some(p) = pick else {
                return false;
            };
            taken[p] = true;
            while head < have.len() && taken[head] {
                head += 1;
            }
        }
        true
    }

    /// Dijkstra from row `start` over the candidate pairs of the rows reached and their own
    /// columns, until a free column: returns it and the path's cost. At a finite fill the
    /// search always finds one (the first row's own column is free), so `None` never comes.
    fn augmenting_path(&mut self, start: usize) -> Option<(u32, f64)> {
        self.heap.clear();
        self.seen.clear();
        self.reached_rows.clear();
        self.reached_cols.clear();
        let mut min_val = 0.0;
        let mut i = start;
        loop {
            self.reached_rows.push(i as u32);
            let ui = self.u[i];
            let row = self.edge_start[i] as usize..self.edge_start[i + 1] as usize;
            for &(j, cost, via) in &self.edges[row] {
                let col = &mut self.cols[j as usize];
                if col.done {
                    continue;
                }
                let r = min_val + cost - ui - col.v;
                if r < col.shortest {
                    if col.shortest == f64::INFINITY {
                        self.seen.push(j);
                    }
                    col.shortest = r;
                    col.path = i as u32;
                    col.via = via;
                    let taken = col.row4col != NONE;
                    self.heap.push(Reverse((order_key(r), taken, j)));
                }
            }
            let j = loop {
                let Reverse((dist, _, j)) = self.heap.pop()?;
                let col = &self.cols[j as usize];
                if !col.done && dist == order_key(col.shortest) {
                    break j;
                }
            };
            let col = &mut self.cols[j as usize];
            col.done = true;
            min_val = col.shortest;
            self.reached_cols.push(j);
            if col.row4col == NONE {
                return Some((j, min_val));
            }
            i = col.row4col as usize;
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn order_keys_sort_as_total_cmp() {
        let inf = f64::INFINITY;
        let xs = [-inf, -3.5, -1e-300, -0.0, 0.0, 1e-300, 0.25, inf];
        for a in xs {
            for b in xs {
                let (ka, kb) = (super::order_key(a), super::order_key(b));
                assert_eq!(ka.cmp(&kb), a.total_cmp(&b), "{a} vs {b}");
            }
        }
    }
}
