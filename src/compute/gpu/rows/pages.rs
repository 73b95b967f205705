//! The page layout of a key's device rows: rows beyond one storage binding live in several
//! buffers ("pages") of a whole number of spans each, so that a crowd's DeepSORT banks (100
//! embeddings a track) fit however large they grow. A call's work items are regrouped by page,
//! with page-local row ids, and run as one dispatch per page within one submission.

use crate::GpuError;

use super::super::context::GpuContext;

/// Rows per page for `dim`-long rows in spans of `span`: the most whole spans one storage
/// binding (and one buffer) holds.
pub(super) fn page_rows(ctx: &GpuContext, dim: usize, span: usize) -> Result<usize, GpuError> {
    let bytes = ctx
        .limits
        .max_storage_buffer_binding_size
        .min(ctx.limits.max_buffer_size);
    let rows = usize::try_from(bytes / (dim.max(1) as u64 * 4)).unwrap_or(usize::MAX);
    let per = rows / span * span;
    if per == 0 {
        return Err(GpuError::Limits(format!(
            "appearance rows: a span of {span} rows of {dim} floats exceeds one storage binding \
             ({bytes} bytes)"
        )));
    }
    Ok(per)
}

/// Work items regrouped by page: their words with page-local row ids, in page order; the runs
/// `(page, first item, items)`; and, when the order changed, the original index of each item.
pub(super) struct ByPage {
    pub words: Vec<u32>,
    pub runs: Vec<(usize, usize, usize)>,
    pub order: Option<Vec<usize>>,
}

/// Regroups `items` (`W` words each, the first a row id) by their page of `per` rows, keeping
/// the items' order within a page.
pub(super) fn by_page<const W: usize>(items: &[[u32; W]], per: usize) -> ByPage {
    let page = |it: &[u32; W]| it[0] as usize / per;
    let local = |it: &[u32; W]| {
        let mut w = *it;
        w[0] = (it[0] as usize % per) as u32;
        w
    };
    let lo = items.iter().map(page).min().unwrap_or(0);
    let pages = items.iter().map(page).max().map_or(0, |p| p + 1);
    if pages <= lo + 1 {
        // Every item on one page (or none): the order stays.
        let runs = match items.len() {
            0 => Vec::new(),
            n => vec![(lo, 0, n)],
        };
        return ByPage {
            words: items.iter().flat_map(local).collect(),
            runs,
            order: None,
        };
    }
    // A counting sort by page (stable).
    let mut start = vec![0usize; pages + 1];
    for it in items {
        start[page(it) + 1] += 1;
    }
    for p in 0..pages {
        start[p + 1] += start[p];
    }
    let runs = (0..pages)
        .filter(|&p| start[p + 1] > start[p])
        .map(|p| (p, start[p], start[p + 1] - start[p]))
        .collect();
    let mut at = start;
    let mut order = vec![0usize; items.len()];
    for (i, it) in items.iter().enumerate() {
        let p = page(it);
        order[at[p]] = i;
        at[p] += 1;
    }
    ByPage {
        words: order.iter().flat_map(|&i| local(&items[i])).collect(),
        runs,
        order: Some(order),
    }
}

/// The runs of `runs` that meet items `lo..hi`, clipped to them, with starts relative to `lo`.
pub(super) fn clip(
    runs: &[(usize, usize, usize)],
    lo: usize,
    hi: usize,
) -> Vec<(usize, usize, usize)> {
    runs.iter()
        .filter_map(|&(p, s, n)| {
            let (a, b) = (s.max(lo), (s + n).min(hi));
            (a < b).then(|| (p, a - lo, b - a))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn items_are_grouped_by_page_stably_with_local_rows() {
        let items = [[7u32, 0], [2, 1], [9, 2], [3, 3], [12, 4]];
        let g = by_page(&items, 5);
        assert_eq!(g.order, Some(vec![1, 3, 0, 2, 4]));
        assert_eq!(g.words, vec![2, 1, 3, 3, 2, 0, 4, 2, 2, 4]);
        assert_eq!(g.runs, vec![(0, 0, 2), (1, 2, 2), (2, 4, 1)]);
        assert_eq!(clip(&g.runs, 1, 4), vec![(0, 0, 1), (1, 1, 2)]);
        let one = by_page(&[[6u32, 1, 2], [8, 0, 0]], 5);
        assert_eq!((one.order, one.runs), (None, vec![(1, 0, 2)]));
        assert_eq!(one.words, vec![1, 1, 2, 3, 0, 0]);
        assert!(by_page::<2>(&[], 5).runs.is_empty());
    }
}
