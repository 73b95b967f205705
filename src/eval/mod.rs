//! Evaluation metrics equal to TrackEval's (Luiten & Hoffhues, JonathonLuiten/TrackEval) for the
//! MOTChallenge 2D box benchmarks: HOTA (Luiten et al. 2021), CLEAR MOT (Bernardin &
//! Stiefelhagen 2008), Identity / IDF1 (Ristani et al. 2016) and Count, per sequence and
//! combined over sequences.
//!
//! Flow: [`prepare_sequence`] (or [`load_sequence`]) turns gt and tracker records into a
//! preprocessed [`SeqData`]; [`evaluate`] / [`evaluate_all`] compute [`Metrics`];
//! [`Metrics::combine`] merges sequences; [`Metrics::summary`] and [`Metrics::detailed`] list the
//! fields under TrackEval's names.

mod clear;
mod data;
mod hota;
mod identity;
mod matching;
mod pairs;
mod preprocess;
mod results;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_fast_paths;
#[cfg(test)]
mod tests_reference;
#[cfg(test)]
mod tests_reference_hota;
#[cfg(test)]
mod tests_reference_prep;

use std::path::{Path, PathBuf};
use std::str::FromStr;

pub use clear::{Clear, ClearCounts};
pub use data::{Frame, SeqData, Sparse};
pub use hota::{Alphas, Hota, NUM_ALPHAS, alphas};
pub use identity::Identity;
pub use preprocess::prepare_sequence;
pub use results::{Count, Metrics, SUMMARY_FIELDS, Value};

use crate::{Error, Result};

/// The MOTChallenge benchmark whose evaluation rules apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Benchmark {
    /// 2D MOT 2015: no classes, no distractor preprocessing.
    Mot15,
    /// MOT16.
    Mot16,
    /// MOT17.
    Mot17,
    /// MOT20 (also treats non-MOT vehicles as distractors).
    Mot20,
}

impl FromStr for Benchmark {
    type Err = Error;

    /// Parses `MOT15`, `MOT16`, `MOT17` or `MOT20`, case-insensitively.
    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_uppercase().as_str() {
            "MOT15" => Ok(Benchmark::Mot15),
            "MOT16" => Ok(Benchmark::Mot16),
            "MOT17" => Ok(Benchmark::Mot17),
            "MOT20" => Ok(Benchmark::Mot20),
            _ => Err(Error::Invalid(format!(
                "unknown benchmark {s:?} (expected MOT15, MOT16, MOT17 or MOT20)"
            ))),
        }
    }
}

/// Which frames of each sequence are evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Split {
    /// All frames.
    #[default]
    Full,
    /// ByteTrack's MOT17 validation half: with `N = seqLength`, 1-based frames
    /// `N/2 + 2 ..= N` of both gt and tracker, renumbered so that the first is frame 1.
    ValHalf,
}

/// Reads `seqinfo.ini`, the ground truth and the tracker file of one sequence (through
/// [`crate::io`]) and prepares them with [`prepare_sequence`].
pub fn load_sequence(
    seqinfo: &Path,
    gt: &Path,
    tracker: &Path,
    benchmark: Benchmark,
    split: Split,
) -> Result<SeqData> {
    let info = crate::io::read_seqinfo(seqinfo)?;
    // The two files are read and parsed side by side.
    let (tracker, gt) = crate::parallel::join(
        || crate::io::read_results(tracker, info.seq_length),
        || crate::io::read_gt(gt, info.seq_length),
    );
    let gt = gt.map_err(|_| Error::Invalid("ground-truth reader panicked".into()))??;
    prepare_sequence(&info, &gt, &tracker?, benchmark, split)
}

/// Computes all metrics of one sequence (HOTA, CLEAR and Identity on three threads, they
/// only read `data`; in turn inside a worker of [`evaluate_files`], whose workers already
/// take one core each).
pub fn evaluate(data: &SeqData) -> Result<Metrics> {
    let ((identity, hota), clear) = crate::parallel::join(
        || {
            crate::parallel::join(
                || identity::eval_identity(data),
                || hota::eval_hota(data, &mut matching::Matcher::default()),
            )
        },
        || clear::eval_clear(data, &mut matching::Matcher::default()),
    );
    let panicked = |_| Error::Invalid("metric thread panicked".into());
    Ok(Metrics {
        hota: hota.map_err(panicked)??,
        clear: clear.map_err(panicked)??,
        identity,
        count: Count {
            dets: data.num_tracker_dets() as u64,
            gt_dets: data.num_gt_dets() as u64,
            ids: data.num_tracker_ids as u64,
            gt_ids: data.num_gt_ids as u64,
        },
    })
}

/// The input files of one sequence.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SeqFiles {
    /// `seqinfo.ini`.
    pub seqinfo: PathBuf,
    /// Ground truth (`gt/gt.txt`).
    pub gt: PathBuf,
    /// Tracker results.
    pub tracker: PathBuf,
}

/// [`load_sequence`] for several sequences, in parallel; results are in input order.
pub fn load_sequences(
    files: &[SeqFiles],
    benchmark: Benchmark,
    split: Split,
) -> Result<Vec<SeqData>> {
    let order: Vec<usize> = (0..files.len()).collect();
    par_map(files, &order, 0, |f| {
        load_sequence(&f.seqinfo, &f.gt, &f.tracker, benchmark, split)
    })
}

/// Computes the metrics of several sequences in parallel; results are in input order.
pub fn evaluate_all(seqs: &[SeqData]) -> Result<Vec<Metrics>> {
    let order: Vec<usize> = (0..seqs.len()).collect();
    par_map(seqs, &order, 0, evaluate)
}

/// Loads and scores every sequence of `files` on `threads` worker threads (0: one per core),
/// each worker taking the next sequence, largest files first, from reading to metrics; results
/// are in input order. Every sequence is computed on its own, so the results do not depend on
/// the number of threads or on which thread took which sequence.
pub fn evaluate_files(
    files: &[SeqFiles],
    benchmark: Benchmark,
    split: Split,
    threads: usize,
) -> Result<Vec<Metrics>> {
    let size = |f: &SeqFiles| {
        [&f.gt, &f.tracker]
            .iter()
            .map(|p| std::fs::metadata(p).map_or(0, |m| m.len()))
            .sum::<u64>()
    };
    let sizes: Vec<u64> = files.iter().map(size).collect();
    let mut order: Vec<usize> = (0..files.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(sizes[i]));
    par_map(files, &order, threads, |f| {
        evaluate(&load_sequence(
            &f.seqinfo, &f.gt, &f.tracker, benchmark, split,
        )?)
    })
}

/// Maps `f` over `items` on scoped threads (`threads`, 0: one per available core), handing
/// out the items in `order`; results are in input order.
fn par_map<T: Sync, R: Send>(
    items: &[T],
    order: &[usize],
    threads: usize,
    f: impl Fn(&T) -> Result<R> + Sync,
) -> Result<Vec<R>> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let workers = if threads == 0 { cores } else { threads }.min(items.len());
    if workers <= 1 {
        return items.iter().map(f).collect();
    }
    let next = AtomicUsize::new(0);
    let done: Vec<Vec<(usize, Result<R>)>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                s.spawn(|| {
                    crate::parallel::as_worker(|| {
                        let mut out = Vec::new();
                        loop {
                            let k = next.fetch_add(1, Ordering::Relaxed);
                            let Some(&i) = order.get(k) else { break out };
                            out.push((i, f(&items[i])));
                        }
                    })
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_default())
            .collect()
    });
    let mut slots: Vec<Option<Result<R>>> = (0..items.len()).map(|_| None).collect();
    for (i, r) in done.into_iter().flatten() {
        slots[i] = Some(r);
    }
    slots
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err(Error::Invalid("evaluation worker panicked".into()))))
        .collect()
}
