//! Building [`SeqData`] from MOTChallenge records with the semantics of TrackEval's
//! `MotChallenge2DBox` dataset (`trackeval/datasets/mot_challenge_2d_box.py`, `_base_dataset.py`):
//! boxes grouped by frame in file order, IoU exactly as `_calculate_box_ious` (f64, same epsilon
//! guards), distractor removal by Hungarian matching for MOT16/17/20, zero-marked and
//! non-pedestrian ground truth dropped, ids relabelled to `0..n` in sorted order.
//!
//! The IoU matrix is computed sparse: a sweep over the tracker boxes sorted by left edge finds,
//! for each gt box, every box that can overlap it in x, and only those pairs are computed (with
//! TrackEval's formula, so every stored value is its value bit for bit; all others are 0).

use super::data::{Offsets, SeqData, Sparse};
use super::matching::Matcher;
use super::{Benchmark, Split};
use crate::io::{MotRecord, SeqInfo};
use crate::{Error, Result};

const EPS: f64 = f64::EPSILON;
/// MOTChallenge class ids 1..=13 (pedestrian, person_on_vehicle, car, ..., crowd).
const NUM_CLASSES: i64 = 13;
/// person_on_vehicle, static_person, distractor, reflection.
const DISTRACTORS: [i64; 4] = [2, 7, 8, 12];
/// non_mot_vehicle, a distractor in MOT20 only.
const MOT20_DISTRACTOR: i64 = 6;

/// Builds the evaluation data of one sequence from its ground truth and tracker records, as
/// TrackEval's MotChallenge2DBox does for `benchmark`, after restricting both to `split`.
///
/// Records of frames outside `1..=info.seq_length` are ignored, as in TrackEval. Errors on an
/// id repeated within a frame, a tracker class above 1, or (MOT16/17/20) a ground-truth class
/// outside 1..=13 in a frame that has tracker boxes.
pub fn prepare_sequence(
    info: &SeqInfo,
    gt: &[MotRecord],
    tracker: &[MotRecord],
    benchmark: Benchmark,
    split: Split,
) -> Result<SeqData> {
    let n = info.seq_length;
    let (first, num_timesteps) = match split {
        Split::Full => (1, n),
        // ByteTrack's val half: 1-based frames n/2+2 ..= n, renumbered from 1.
        Split::ValHalf => (n / 2 + 2, n.saturating_sub(n / 2 + 1)),
    };
    let mut pre = Preprocessor::new(&info.name, benchmark);
    let (gt_order, gt_starts) = group_by_frame(gt, first, num_timesteps);
    let (tr_order, tr_starts) = group_by_frame(tracker, first, num_timesteps);
    // Each frame's rows are gathered into reused buffers, in file order.
    let (mut gt_t, mut tr_t) = (Vec::new(), Vec::new());
    for t in 0..num_timesteps as usize {
        gt_t.clear();
        gt_t.extend(
            gt_order[gt_starts[t]..gt_starts[t + 1]]
                .iter()
                .map(|&i| gt[i]),
        );
        tr_t.clear();
        tr_t.extend(
            tr_order[tr_starts[t]..tr_starts[t + 1]]
                .iter()
                .map(|&i| tracker[i]),
        );
        pre.frame(t, &gt_t, &tr_t)?;
    }
    Ok(pre.finish())
}

/// Stable order of the records of frames `first..first + count` by frame (file order kept
/// within a frame): the record indices, with the start offset of each frame (renumbered
/// from 0) into them.
fn group_by_frame(records: &[MotRecord], first: u32, count: u32) -> (Vec<usize>, Vec<usize>) {
    let slot = |r: &MotRecord| {
        let t = i64::from(r.frame) - i64::from(first);
        (0..i64::from(count)).contains(&t).then_some(t as usize)
    };
    let mut starts = vec![0usize; count as usize + 1];
    for t in records.iter().filter_map(slot) {
        starts[t + 1] += 1;
    }
    for t in 0..count as usize {
        starts[t + 1] += starts[t];
    }
    // Counting sort: stable, linear.
    let mut fill = starts.clone();
    let mut order = vec![0usize; starts[count as usize]];
    for (i, t) in records
        .iter()
        .enumerate()
        .filter_map(|(i, r)| Some((i, slot(r)?)))
    {
        order[fill[t]] = i;
        fill[t] += 1;
    }
    (order, starts)
}

/// Frame-by-frame MotChallenge2DBox preprocessing with reused buffers.
struct Preprocessor<'a> {
    name: &'a str,
    benchmark: Benchmark,
    data: SeqData,
    raw_gt_ids: Vec<i64>,
    raw_tracker_ids: Vec<i64>,
    matcher: Matcher,
    /// The frame's IoU entries, sparse by gt row.
    sim: FrameIous,
    scores: Vec<f64>,
    matches: Vec<(usize, usize)>,
    ids: Vec<i64>,
    corners: Corners,
    removed: Vec<bool>,
    /// Positive distractor-matching scores per tracker column.
    column_hits: Vec<u32>,
    keep_gt: Vec<usize>,
    /// New index of each tracker column, `u32::MAX` when removed.
    new_col: Vec<u32>,
}

impl<'a> Preprocessor<'a> {
    fn new(name: &'a str, benchmark: Benchmark) -> Self {
        let data = SeqData {
            name: name.to_string(),
            offsets: vec![Offsets::default()],
            ..Default::default()
        };
        Preprocessor {
            name,
            benchmark,
            data,
            raw_gt_ids: Vec::new(),
            raw_tracker_ids: Vec::new(),
            matcher: Matcher::default(),
            sim: FrameIous::default(),
            scores: Vec::new(),
            matches: Vec::new(),
            ids: Vec::new(),
            corners: Corners::default(),
            removed: Vec::new(),
            column_hits: Vec::new(),
            keep_gt: Vec::new(),
            new_col: Vec::new(),
        }
    }

    fn unique_ids(&mut self, t: usize, rows: &[MotRecord], what: &str) -> Result<()> {
        self.ids.clear();
        self.ids.extend(rows.iter().map(|r| r.id));
        self.ids.sort_unstable();
        match self.ids.windows(2).find(|w| w[0] == w[1]) {
            Some(w) => Err(Error::Invalid(format!(
                "{}: frame {}: {what} id {} appears more than once",
                self.name,
                t + 1,
                w[0]
            ))),
            None => Ok(()),
        }
    }

    fn frame(&mut self, t: usize, gt: &[MotRecord], tr: &[MotRecord]) -> Result<()> {
        self.unique_ids(t, gt, "ground-truth")?;
        self.unique_ids(t, tr, "tracker")?;
        if let Some(bad) = tr.iter().find(|r| r.class > 1) {
            return Err(Error::Invalid(format!(
                "{}: frame {}: tracker class {} found; only pedestrians (class 1) can be evaluated",
                self.name,
                t + 1,
                bad.class
            )));
        }
        let (ng, nt) = (gt.len(), tr.len());
        box_ious(gt, tr, &mut self.corners, &mut self.sim);
        self.removed.clear();
        self.removed.resize(nt, false);

        // Remove tracker boxes matched to distractor ground truth (not for MOT15). TrackEval
        // also asks for gt boxes here; without any, the checks and the matching find nothing.
        let mot15 = self.benchmark == Benchmark::Mot15;
        if !mot15 && nt > 0 {
            if let Some(bad) = gt.iter().find(|r| !(1..=NUM_CLASSES).contains(&r.class)) {
                return Err(Error::Invalid(format!(
                    "{}: frame {}: invalid ground-truth class {}",
                    self.name,
                    t + 1,
                    bad.class
                )));
            }
            self.scores.clear();
            self.scores.extend(
                self.sim
                    .vals
                    .iter()
                    .map(|&s| if s < 0.5 - EPS { 0.0 } else { s }),
            );
            self.remove_distractor_matches(gt, nt)?;
        }

        // Keep ground truth that is not zero-marked (TrackEval truncates the column to int)
        // and, except for MOT15, of the pedestrian class.
        self.keep_gt.clear();
        self.keep_gt
            .extend((0..ng).filter(|&i| gt[i].conf.trunc() != 0.0 && (mot15 || gt[i].class == 1)));
        self.new_col.clear();
        let mut kept = 0;
        for (r, &removed) in tr.iter().zip(&self.removed) {
            if removed {
                self.new_col.push(u32::MAX);
            } else {
                self.new_col.push(kept);
                self.raw_tracker_ids.push(r.id);
                kept += 1;
            }
        }
        self.raw_gt_ids
            .extend(self.keep_gt.iter().map(|&i| gt[i].id));
        let d = &mut self.data;
        let base = d.sim_vals.len();
        let ious = self.sim.sparse(nt, &self.sim.vals);
        for &i in &self.keep_gt {
            let (cols, vals) = ious.row(i);
            for (&j, &v) in cols.iter().zip(vals) {
                let c = self.new_col[j as usize];
                if c != u32::MAX {
                    d.sim_cols.push(c);
                    d.sim_vals.push(v);
                }
            }
            d.row_ends.push((d.sim_vals.len() - base) as u32);
        }
        d.end_frame(self.raw_gt_ids.len(), self.raw_tracker_ids.len());
        Ok(())
    }

    /// Marks in `removed` the tracker boxes that the Hungarian matching on `scores` pairs with
    /// a distractor row. A positive pair alone in its row and its column belongs to every
    /// optimal assignment (swapping it in would raise the total otherwise), so when every
    /// positive entry of the distractor rows is such a pair the solver is not needed and the
    /// result is exactly TrackEval's; any other frame runs the matcher.
    fn remove_distractor_matches(&mut self, gt: &[MotRecord], nt: usize) -> Result<()> {
        let positive = |s: f64| s > 0.0;
        self.column_hits.clear();
        self.column_hits.resize(nt, 0);
        for (k, &c) in self.sim.cols.iter().enumerate() {
            self.column_hits[c as usize] += u32::from(positive(self.scores[k]));
        }
        let mut any = false;
        let mut isolated = true;
        for (i, g) in gt.iter().enumerate() {
            if !self.is_distractor(g.class) {
                continue;
            }
            let range = self.sim.sparse(nt, &self.scores).row_range(i);
            let mut hits = range.filter(|&k| positive(self.scores[k]));
            let Some(k) = hits.next() else {
                continue;
            };
            any = true;
            let c = self.sim.cols[k] as usize;
            if hits.next().is_some() || self.column_hits[c] != 1 {
                isolated = false;
                break;
            }
            self.removed[c] = true;
        }
        if !any || isolated {
            return Ok(());
        }
        self.removed.iter_mut().for_each(|r| *r = false);
        let score = self.sim.sparse(nt, &self.scores);
        self.matcher.solve_max(score, &mut self.matches)?;
        // The matcher returns only pairs of positive score (at least `0.5 - eps`): TrackEval's
        // `> eps` filter on them keeps every one.
        for &(r, k) in &self.matches {
            if self.is_distractor(gt[r].class) {
                self.removed[self.sim.cols[k] as usize] = true;
            }
        }
        Ok(())
    }

    fn is_distractor(&self, class: i64) -> bool {
        DISTRACTORS.contains(&class)
            || (self.benchmark == Benchmark::Mot20 && class == MOT20_DISTRACTOR)
    }

    /// Relabels ids to `0..n` in sorted order of the original ids.
    fn finish(mut self) -> SeqData {
        let (gt_ids, num_gt) = relabel(&self.raw_gt_ids);
        let (tracker_ids, num_tracker) = relabel(&self.raw_tracker_ids);
        self.data.gt_ids = gt_ids;
        self.data.tracker_ids = tracker_ids;
        self.data.num_gt_ids = num_gt;
        self.data.num_tracker_ids = num_tracker;
        self.data
    }
}

fn relabel(raw: &[i64]) -> (Vec<u32>, usize) {
    let mut unique = raw.to_vec();
    unique.sort_unstable();
    unique.dedup();
    let ids = raw
        .iter()
        .map(|id| unique.binary_search(id).map_or(u32::MAX, |i| i as u32))
        .collect();
    (ids, unique.len())
}

/// One frame's IoU matrix, sparse by gt row (columns ascending, only positive values).
#[derive(Default)]
struct FrameIous {
    /// End of each gt row's entries.
    row_ends: Vec<u32>,
    cols: Vec<u32>,
    vals: Vec<f64>,
    /// Scratch: one row's `(col, iou)` before sorting by column.
    row: Vec<(u32, f64)>,
}

impl FrameIous {
    /// The matrix of `cols` tracker columns, with `values` (its IoUs, or scores per entry).
    fn sparse<'a>(&'a self, cols: usize, values: &'a [f64]) -> Sparse<'a> {
        Sparse {
            cols,
            row_ends: &self.row_ends,
            col_idx: &self.cols,
            values,
        }
    }
}

/// Tracker boxes of one frame as corners and areas, sorted by left edge, for [`box_ious`].
#[derive(Default)]
struct Corners {
    /// `(x0, y0, x1, y1, area, column)` of each tracker box, by ascending `x0`.
    boxes: Vec<([f64; 4], f64, u32)>,
}

/// IoU matrix (rows: gt, cols: tracker) of xywh boxes, exactly as TrackEval's
/// `_calculate_box_ious`: corners as `x + w`, areas from the corners, zero IoU where an area or
/// the union is not above machine epsilon. Only tracker boxes whose left edge lies within the
/// widest box's width (with a wide margin) before the gt box's right edge are computed: every
/// other box has no overlap in x, so its IoU is exactly 0 in the dense formula too.
fn box_ious(gt: &[MotRecord], tr: &[MotRecord], c: &mut Corners, out: &mut FrameIous) {
    let corner = |r: &MotRecord| {
        let (x1, y1) = (r.x + r.w, r.y + r.h);
        ([r.x, r.y, x1, y1], (x1 - r.x) * (y1 - r.y))
    };
    c.boxes.clear();
    c.boxes.extend(tr.iter().enumerate().map(|(j, r)| {
        let (b, area) = corner(r);
        (b, area, j as u32)
    }));
    c.boxes.sort_by(|a, b| a.0[0].total_cmp(&b.0[0]));
    let widest = c.boxes.iter().fold(0.0f64, |w, b| w.max(b.0[2] - b.0[0]));
    out.row_ends.clear();
    out.cols.clear();
    out.vals.clear();
    // Plain comparisons (the inputs are finite: no NaN rule needed); a tie between +0 and -0
    // can only give a zero of the other sign, which no later step tells apart.
    let min = |a: f64, b: f64| if a < b { a } else { b };
    let max = |a: f64, b: f64| if a > b { a } else { b };
    for g in gt {
        let (a, area_a) = corner(g);
        // Overlap in x needs b.x0 < a.x1 and b.x0 + width > a.x0; the margin covers rounding.
        let lo = a[0] - 2.0 * widest - 1.0 - a[0].abs() * 1e-9;
        let first = c.boxes.partition_point(|b| b.0[0] < lo);
        out.row.clear();
        for &(b, area_b, j) in c.boxes[first..].iter().take_while(|b| b.0[0] <= a[2]) {
            let iw = max(min(a[2], b[2]) - max(a[0], b[0]), 0.0);
            let ih = max(min(a[3], b[3]) - max(a[1], b[1]), 0.0);
            let inter = iw * ih;
            let union = area_a + area_b - inter;
            let iou = inter / union;
            let degenerate = area_a <= EPS || area_b <= EPS || union <= EPS;
            if !degenerate && iou > 0.0 {
                out.row.push((j, iou));
            }
        }
        out.row.sort_unstable_by_key(|e| e.0);
        out.cols.extend(out.row.iter().map(|e| e.0));
        out.vals.extend(out.row.iter().map(|e| e.1));
        out.row_ends.push(out.cols.len() as u32);
    }
}
