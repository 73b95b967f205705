//! Building [`SeqData`] from MOTChallenge records with the semantics of TrackEval's
//! `MotChallenge2DBox` dataset (`trackeval/datasets/mot_challenge_2d_box.py`, `_base_dataset.py`):
//! boxes grouped by frame in file order, IoU exactly as `_calculate_box_ious` (f64, same epsilon
//! guards), distractor removal by Hungarian matching for MOT16/17/20, zero-marked and
//! non-pedestrian ground truth dropped, ids relabelled to `0..n` in sorted order.

use super::data::{Offsets, SeqData};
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
    // An upper bound of the similarity entries (every gt row against every tracker box), so
    // that the flat array is never moved while it grows.
    let bound: usize = (0..num_timesteps as usize)
        .map(|t| (gt_starts[t + 1] - gt_starts[t]) * (tr_starts[t + 1] - tr_starts[t]))
        .sum();
    pre.data.similarity.reserve(bound);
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
    sim: Vec<f64>,
    scores: Vec<f64>,
    matches: Vec<(usize, usize)>,
    ids: Vec<i64>,
    corners: Corners,
    removed: Vec<bool>,
    keep_gt: Vec<usize>,
    keep_tr: Vec<usize>,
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
            sim: Vec::new(),
            scores: Vec::new(),
            matches: Vec::new(),
            ids: Vec::new(),
            corners: Corners::default(),
            removed: Vec::new(),
            keep_gt: Vec::new(),
            keep_tr: Vec::new(),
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

        // Remove tracker boxes matched to distractor ground truth (not for MOT15).
        self.removed.clear();
        self.removed.resize(nt, false);
        let mot15 = self.benchmark == Benchmark::Mot15;
        if !mot15 && ng > 0 && nt > 0 {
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
        self.keep_tr.clear();
        self.keep_tr.extend((0..nt).filter(|&j| !self.removed[j]));
        self.raw_gt_ids
            .extend(self.keep_gt.iter().map(|&i| gt[i].id));
        self.raw_tracker_ids
            .extend(self.keep_tr.iter().map(|&j| tr[j].id));
        let d = &mut self.data;
        for &i in &self.keep_gt {
            let row = &self.sim[i * nt..(i + 1) * nt];
            d.similarity.extend(self.keep_tr.iter().map(|&j| row[j]));
        }
        d.num_timesteps += 1;
        d.offsets.push(Offsets {
            gt: self.raw_gt_ids.len(),
            tracker: self.raw_tracker_ids.len(),
            sim: d.similarity.len(),
        });
        Ok(())
    }

    /// Marks in `removed` the tracker boxes that the Hungarian matching on `scores` pairs with
    /// a distractor row. A positive pair alone in its row and its column belongs to every
    /// optimal assignment (swapping it in would raise the total otherwise), so when every
    /// positive entry of the distractor rows is such a pair the solver is not needed and the
    /// result is exactly TrackEval's; any other frame runs the SciPy-exact solver.
    fn remove_distractor_matches(&mut self, gt: &[MotRecord], nt: usize) -> Result<()> {
        let ng = gt.len();
        let positive = |s: f64| s > 0.0;
        let mut any = false;
        let mut isolated = true;
        for (i, g) in gt.iter().enumerate() {
            if !self.is_distractor(g.class) {
                continue;
            }
            let row = &self.scores[i * nt..(i + 1) * nt];
            let mut hits = row.iter().enumerate().filter(|(_, s)| positive(**s));
            let Some((c, _)) = hits.next() else {
                continue;
            };
            any = true;
            let alone_in_column = (0..ng).all(|r| r == i || !positive(self.scores[r * nt + c]));
            if hits.next().is_some() || !alone_in_column {
                isolated = false;
                break;
            }
            self.removed[c] = true;
        }
        if !any || isolated {
            return Ok(());
        }
        self.removed.iter_mut().for_each(|r| *r = false);
        self.matcher
            .solve_max(&self.scores, ng, nt, &mut self.matches)?;
        for &(r, c) in &self.matches {
            if self.scores[r * nt + c] > EPS && self.is_distractor(gt[r].class) {
                self.removed[c] = true;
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

/// Tracker boxes of one frame as corner and area columns, for [`box_ious`].
#[derive(Default)]
struct Corners {
    x0: Vec<f64>,
    y0: Vec<f64>,
    x1: Vec<f64>,
    y1: Vec<f64>,
    area: Vec<f64>,
}

/// IoU matrix (rows: gt, cols: tracker) of xywh boxes, exactly as TrackEval's
/// `_calculate_box_ious`: corners as `x + w`, areas from the corners, zero IoU where an area or
/// the union is not above machine epsilon. The tracker boxes are laid out as columns so that
/// the inner loop has no branch (the same operations, selected afterwards) and vectorises.
fn box_ious(gt: &[MotRecord], tr: &[MotRecord], c: &mut Corners, out: &mut Vec<f64>) {
    let corner = |r: &MotRecord| {
        let (x1, y1) = (r.x + r.w, r.y + r.h);
        ([r.x, r.y, x1, y1], (x1 - r.x) * (y1 - r.y))
    };
    c.x0.clear();
    c.y0.clear();
    c.x1.clear();
    c.y1.clear();
    c.area.clear();
    for r in tr {
        let (b, area) = corner(r);
        c.x0.push(b[0]);
        c.y0.push(b[1]);
        c.x1.push(b[2]);
        c.y1.push(b[3]);
        c.area.push(area);
    }
    out.clear();
    out.resize(gt.len() * tr.len(), 0.0);
    if tr.is_empty() {
        return;
    }
    for (g, row) in gt.iter().zip(out.chunks_exact_mut(tr.len())) {
        let (a, area_a) = corner(g);
        let cols = c.x0.iter().zip(&c.y0).zip(&c.x1).zip(&c.y1).zip(&c.area);
        // Plain comparisons (the inputs are finite: no NaN rule needed) compile to vector
        // min/max; a tie between +0 and -0 can only give a zero of the other sign, which no
        // later step tells apart.
        let min = |a: f64, b: f64| if a < b { a } else { b };
        let max = |a: f64, b: f64| if a > b { a } else { b };
        for (o, ((((&bx0, &by0), &bx1), &by1), &area_b)) in row.iter_mut().zip(cols) {
            let iw = max(min(a[2], bx1) - max(a[0], bx0), 0.0);
            let ih = max(min(a[3], by1) - max(a[1], by0), 0.0);
            let inter = iw * ih;
            let union = area_a + area_b - inter;
            let iou = inter / union;
            let degenerate = area_a <= EPS || area_b <= EPS || union <= EPS;
            *o = if degenerate { 0.0 } else { iou };
        }
    }
}
