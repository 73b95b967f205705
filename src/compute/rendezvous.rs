//! The meeting point of lockstep streams (the cameras of a [`crate::trackers::StreamGroup`]):
//! each stream runs its tracker's frame on its own thread, and its batchable backend calls
//! (the Kalman predict of all its tracks or of some, the IoU matrix and the sparse IoU pair
//! search, the Kalman update, the Mahalanobis gates, covariance fetches) wait here until every
//! stream still in the frame is waiting too; then the last to arrive runs them as one call of
//! the backend per kind ([`Backend::predict_many`], [`Backend::predict_slots_many`],
//! [`Backend::iou_many`], [`Backend::iou_pairs_many`], [`Backend::update_many`],
//! [`Backend::gates_many`], [`Backend::fetch_many`]), so that 64 cameras pay the submissions
//! and round trips of one. Other calls go straight to the backend, one at a time (the
//! appearance trackers' gated stages take the sparse path, whose gates are batched here, see
//! [`crate::association::sparse::StageCost::Gated`]).
//!
//! The appearance rows' frames and updates give back nothing but their result, so a stream
//! posts them without waiting ([`Rendezvous::post`]): they run before the next batch of
//! waiting calls (the updates of the last frame before the frames of the next) or when the
//! group's frame ends ([`Rendezvous::flush`], which hands each stream its error), so that
//! they add no meeting of their own.
//!
//! Inputs travel by value (a [`TrackBatch`] is moved in and back, boxes are copied), so no
//! borrow crosses a thread. A stream that finishes its frame ([`Rendezvous::finish`]) no
//! longer counts; if the others are all waiting then, it runs their calls. The batched calls
//! give each stream exactly what its own call would (the backends' `_many` contracts), so the
//! tracks do not depend on which streams met.

use std::sync::{Condvar, Mutex, MutexGuard, PoisonError};

use super::{Backend, BoxPair, RowKey, SharedBackend, UpdateInput};
use crate::motion::{Gate, TrackBatch};
use crate::{Error, Result};

mod rows;

pub(crate) use rows::{OwnedCosts, Posted};

/// A call waiting for the others.
pub(crate) enum Request {
    /// [`Backend::predict`] of this batch.
    Predict(TrackBatch),
    /// [`Backend::predict_slots`] of these slots of this batch.
    PredictSlots(TrackBatch, Vec<usize>),
    /// [`Backend::iou_pairs`] of `(a, b, plus_one)`.
    Pairs(Vec<[f32; 4]>, Vec<[f32; 4]>, bool),
    /// [`Backend::iou_matrix`] of `(a, b, plus_one)`.
    Matrix(Vec<[f32; 4]>, Vec<[f32; 4]>, bool),
    /// [`Backend::update`] of this batch with its matches, boxes and confidences.
    Update(TrackBatch, Owned),
    /// [`Backend::gates`] of these slots of this batch (`true`: position only).
    Gates(TrackBatch, Vec<usize>, bool),
    /// [`Backend::fetch`] of these slots of this batch.
    Fetch(TrackBatch, Vec<usize>),
    /// [`super::RowBackend::rows_costs`] (pairs) or [`super::RowBackend::rows_min_costs`]
    /// (spans) of a key.
    RowsCosts(RowKey, OwnedCosts),
}

/// A waiting gate call: its stream, batch and slots.
type GateRequest = (usize, TrackBatch, Vec<usize>);

/// A waiting box-set call: its stream, `a`, `b` and the IoU convention.
type BoxRequest = (usize, Vec<[f32; 4]>, Vec<[f32; 4]>, bool);

/// An update's matches, detection boxes and confidences, owned.
pub(crate) type Owned = (Vec<(usize, usize)>, Vec<[f32; 4]>, Vec<f32>);

/// A call's result.
pub(crate) enum Reply {
    /// The batch back from a predict, an update or a fetch, changed unless the call failed.
    Batch(TrackBatch, Result<()>),
    /// The pairs.
    Pairs(Result<Vec<(u32, u32, f32)>>),
    /// The matrix, row-major.
    Matrix(Result<Vec<f32>>),
    /// The batch back with its gates.
    Gates(TrackBatch, Result<Vec<Option<Gate>>>),
    /// The costs of a key's candidates.
    Costs(Result<Vec<f32>>),
    /// The batched call panicked; the request (and a batch in it) is lost.
    Failed,
}

#[derive(Default)]
struct Meet {
    /// Streams still in the frame.
    running: usize,
    /// The waiting calls, with their stream.
    waiting: Vec<(usize, Request)>,
    /// Replies not yet taken, by stream.
    replies: Vec<Option<Reply>>,
    /// A batched call panicked this frame: every stream without a reply gets an error.
    failed: bool,
    /// Calls posted and not run yet, with their stream.
    posted: Vec<(usize, Posted)>,
    /// Each stream's first error of a posted call this frame.
    errors: Vec<Option<Error>>,
}

/// Where the streams of one group meet; holds the (ungrouped) backend handle that runs the
/// batched calls.
pub(crate) struct Rendezvous {
    backend: SharedBackend,
    meet: Mutex<Meet>,
    woken: Condvar,
}

impl Rendezvous {
    /// A meeting point for `streams` streams over `backend`.
    pub fn new(backend: SharedBackend, streams: usize) -> Self {
        let meet = Meet {
            replies: (0..streams).map(|_| None).collect(),
            errors: (0..streams).map(|_| None).collect(),
            ..Meet::default()
        };
        Self {
            backend,
            meet: Mutex::new(meet),
            woken: Condvar::new(),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Meet> {
        // A panic elsewhere leaves the counts consistent: every change is one statement.
        self.meet.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// A frame starts: `running` streams take part.
    pub fn begin(&self, running: usize) {
        let mut m = self.lock();
        m.running = running;
        m.failed = false;
        m.waiting.clear();
        m.replies.iter_mut().for_each(|r| *r = None);
        m.errors.iter_mut().for_each(|e| *e = None);
    }

    /// Stream `stream` waits with `request` until the batch it joins has run.
    pub fn call(&self, stream: usize, request: Request) -> Reply {
        let mut m = self.lock();
        if m.failed {
            return Reply::Failed;
        }
        m.waiting.push((stream, request));
        if m.waiting.len() >= m.running {
            self.run(&mut m);
        }
        loop {
            if let Some(r) = m.replies.get_mut(stream).and_then(Option::take) {
                return r;
            }
            if m.failed {
                return Reply::Failed;
            }
            m = self.woken.wait(m).unwrap_or_else(PoisonError::into_inner);
        }
    }

    /// Stream done with its frame; runs the others' calls if they are all waiting.
    pub fn finish(&self) {
        let mut m = self.lock();
        m.running = m.running.saturating_sub(1);
        if m.running > 0 && m.waiting.len() >= m.running {
            self.run(&mut m);
        }
    }

    /// Runs every waiting call, batched by kind, and wakes the streams. A panic in a batched
    /// call (a backend bug) fails the frame of every waiting stream instead of leaving them
    /// waiting for replies that never come.
    fn run(&self, m: &mut Meet) {
        let waiting = std::mem::take(&mut m.waiting);
        let run = std::panic::AssertUnwindSafe(|| {
            self.run_posted(m);
            self.run_all(m, waiting);
        });
        if std::panic::catch_unwind(run).is_err() {
            m.failed = true;
        }
        self.woken.notify_all();
    }

    fn run_all(&self, m: &mut Meet, mut waiting: Vec<(usize, Request)>) {
        waiting.sort_by_key(|w| w.0);
        let (mut predict, mut some, mut update, mut fetch) = (vec![], vec![], vec![], vec![]);
        let (mut pairs, mut matrices, mut costs) = (vec![], vec![], vec![]);
        // By `only_position`: full gates first, then position-only ones.
        let mut gates: [Vec<GateRequest>; 2] = [vec![], vec![]];
        for (s, r) in waiting {
            match r {
                Request::Predict(b) => predict.push((s, b)),
                Request::PredictSlots(b, slots) => some.push((s, b, slots)),
                Request::Pairs(a, b, p) => pairs.push((s, a, b, p)),
                Request::Matrix(a, b, p) => matrices.push((s, a, b, p)),
                Request::Update(b, owned) => update.push((s, b, owned)),
                Request::Gates(b, slots, p) => gates[usize::from(p)].push((s, b, slots)),
                Request::Fetch(b, slots) => fetch.push((s, b, slots)),
                Request::RowsCosts(k, c) => costs.push((s, k, c)),
            }
        }
        self.costs(m, &costs);
        let [full, position] = gates;
        self.gates(m, full, false);
        self.gates(m, position, true);
        if !predict.is_empty() {
            let (streams, batches): (Vec<usize>, Vec<TrackBatch>) = predict.into_iter().unzip();
            let back = self.batches(batches, |b, all| b.predict_many(all));
            reply(m, streams, back);
        }
        if !some.is_empty() {
            let (streams, batches, slots) = unzip3(some);
            let back = self.batches(batches, |b, all| b.predict_slots_many(all, &slots));
            reply(m, streams, back);
        }
        if !fetch.is_empty() {
            let (streams, batches, slots) = unzip3(fetch);
            let back = self.batches(batches, |b, all| b.fetch_many(all, &slots));
            reply(m, streams, back);
        }
        if !update.is_empty() {
            let (streams, batches, owned) = unzip3(update);
            let inputs: Vec<UpdateInput<'_>> = owned
                .iter()
                .map(|o| (&o.0[..], &o.1[..], &o.2[..]))
                .collect();
            let back = self.batches(batches, |b, all| b.update_many(all, &inputs));
            reply(m, streams, back);
        }
        self.boxes(
            m,
            &pairs,
            |b, sets, p, out| b.iou_pairs_many(sets, p, out),
            Reply::Pairs,
        );
        self.boxes(
            m,
            &matrices,
            |b, sets, p, out| b.iou_many(sets, p, out),
            Reply::Matrix,
        );
    }

    /// Runs `f` on the box-set requests `waiting`, once per IoU convention, and stores each
    /// stream's output as its reply (`wrap`).
    fn boxes<T: Default>(
        &self,
        m: &mut Meet,
        waiting: &[BoxRequest],
        f: impl Fn(&mut dyn Backend, &[BoxPair<'_>], bool, &mut Vec<T>) -> Result<()>,
        wrap: impl Fn(Result<T>) -> Reply,
    ) {
        for plus_one in [false, true] {
            let group: Vec<_> = waiting.iter().filter(|p| p.3 == plus_one).collect();
            if group.is_empty() {
                continue;
            }
            let sets: Vec<BoxPair<'_>> = group.iter().map(|p| (&p.1[..], &p.2[..])).collect();
            let mut out = Vec::new();
            let r = self.backend.call(|b| f(b, &sets, plus_one, &mut out));
            let mut out = out.into_iter();
            for (p, r) in group.iter().zip(share(r, sets.len())) {
                m.replies[p.0] = Some(wrap(r.map(|()| out.next().unwrap_or_default())));
            }
        }
    }

    /// Runs the gate requests `waiting` (all with `only_position`) as one call.
    fn gates(&self, m: &mut Meet, waiting: Vec<GateRequest>, only_position: bool) {
        if waiting.is_empty() {
            return;
        }
        let (streams, batches, slots) = unzip3(waiting);
        let mut out = Vec::new();
        let back = self.batches(batches, |b, all| {
            b.gates_many(all, &slots, only_position, &mut out)
        });
        let mut out = out.into_iter();
        for (s, (batch, r)) in streams.into_iter().zip(back) {
            let got = r.map(|()| out.next().unwrap_or_default());
            m.replies[s] = Some(Reply::Gates(batch, got));
        }
    }

    /// Runs `f` on all `batches` at once; each batch back with its share of the result.
    fn batches(
        &self,
        mut batches: Vec<TrackBatch>,
        mut f: impl FnMut(&mut dyn Backend, &mut [TrackBatch]) -> Result<()>,
    ) -> Vec<(TrackBatch, Result<()>)> {
        let r = self.backend.call(|b| f(b, &mut batches));
        let n = batches.len();
        batches.into_iter().zip(share(r, n)).collect()
    }
}

/// Stores each stream's batch and result as its reply.
fn reply(m: &mut Meet, streams: Vec<usize>, back: Vec<(TrackBatch, Result<()>)>) {
    for (s, (batch, r)) in streams.into_iter().zip(back) {
        m.replies[s] = Some(Reply::Batch(batch, r));
    }
}

fn unzip3<A, B, C>(v: Vec<(A, B, C)>) -> (Vec<A>, Vec<B>, Vec<C>) {
    let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
    for (x, y, z) in v {
        a.push(x);
        b.push(y);
        c.push(z);
    }
    (a, b, c)
}

/// `n` results of one batched call, one per stream: the error as it is for the first, a copy
/// for the others (a GPU error stays a GPU error, so that `auto` falls back; others keep their
/// message).
fn share(r: Result<()>, n: usize) -> Vec<Result<()>> {
    let again = |r: &Result<()>| match r {
        Ok(()) => Ok(()),
        Err(Error::Gpu(g)) => Err(Error::Gpu(g.clone())),
        Err(e) => Err(Error::Invalid(e.to_string())),
    };
    let mut all: Vec<Result<()>> = (1..n).map(|_| again(&r)).collect();
    all.insert(0, r);
    all
}
