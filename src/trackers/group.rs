//! Many streams (cameras) tracked together: one tracker per stream, all advanced a frame at a
//! time by [`StreamGroup::update`], each on its own thread. On a device backend the streams'
//! trackers hold handles that meet at one rendezvous (`compute::rendezvous`): the streams'
//! Kalman predicts, IoU matrices and pair searches, Kalman updates and Mahalanobis gates run
//! as one batched backend call per kind, so that a frame of 64 cameras pays about the
//! submissions and round trips of one camera.
//! On the CPU there is nothing to batch and the streams simply run side by side over the
//! cores. Either way each stream's tracks are exactly those of its tracker run alone (tested).

use std::sync::Arc;

use super::{FrameInput, TrackOutput, Tracker, phases};
use crate::compute::{Rendezvous, SharedBackend};
use crate::{Error, Result};

/// One tracker per stream, advanced in lockstep (see the module docs).
pub struct StreamGroup {
    trackers: Vec<Box<dyn Tracker>>,
    meet: Option<Arc<Rendezvous>>,
}

impl std::fmt::Debug for StreamGroup {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StreamGroup")
            .field("streams", &self.trackers.len())
            .field("batched", &self.meet.is_some())
            .finish()
    }
}

impl StreamGroup {
    /// `streams` trackers, built by `build` from the handle to `backend` that each must use
    /// (on a device backend, handles whose predicts and pair searches meet).
    pub fn new(
        backend: &SharedBackend,
        streams: usize,
        mut build: impl FnMut(&SharedBackend) -> Result<Box<dyn Tracker>>,
    ) -> Result<Self> {
        // One stream, or the CPU: nothing to batch.
        let (meet, handles) = match backend.is_cpu() || streams < 2 {
            true => (None, vec![backend.clone(); streams]),
            false => {
                let (m, h) = backend.grouped(streams);
                (Some(m), h)
            }
        };
        let trackers = handles.iter().map(&mut build).collect::<Result<_>>()?;
        Ok(Self { trackers, meet })
    }

    /// Number of streams.
    pub fn len(&self) -> usize {
        self.trackers.len()
    }

    /// `true` without a stream.
    pub fn is_empty(&self) -> bool {
        self.trackers.is_empty()
    }

    /// The streams' trackers, in stream order.
    pub fn trackers(&self) -> &[Box<dyn Tracker>] {
        &self.trackers
    }

    /// Forgets every stream's tracks.
    pub fn reset(&mut self) {
        self.trackers.iter_mut().for_each(|t| t.reset());
    }

    /// Advances every stream by one frame: `inputs[s]` is stream `s`'s frame; returns each
    /// stream's output (the first error of a stream, in stream order, if any failed). With
    /// phase recording on, the streams' phase times are added to the calling thread's.
    pub fn update(&mut self, inputs: &[FrameInput<'_>]) -> Result<Vec<Vec<TrackOutput>>> {
        if inputs.len() != self.trackers.len() {
            return Err(Error::Invalid(format!(
                "{} frame inputs for {} streams",
                inputs.len(),
                self.trackers.len()
            )));
        }
        if let [tracker] = &mut self.trackers[..] {
            return Ok(vec![tracker.update(&inputs[0])?]);
        }
        let record = phases::enabled();
        let results = match &self.meet {
            Some(meet) => {
                meet.begin(self.trackers.len());
                let mut results = run_each(&mut self.trackers, inputs, record, |t, i| {
                    // Done with the frame even if the tracker panics, so that no stream
                    // waits for it.
                    let _done = Finish(meet);
                    t.update(i)
                });
                // The calls the streams posted without waiting (their galleries' updates)
                // run now; an error of one fails its stream's frame.
                for (r, e) in results.iter_mut().zip(meet.flush()) {
                    if let Some(e) = e {
                        *r = Err(e);
                    }
                }
                results
            }
            None => run_chunks(&mut self.trackers, inputs, record),
        };
        results.into_iter().collect()
    }
}

/// Leaves the rendezvous when dropped.
struct Finish<'a>(&'a Rendezvous);

impl Drop for Finish<'_> {
    fn drop(&mut self) {
        self.0.finish();
    }
}

type Run = (Result<Vec<TrackOutput>>, phases::PhaseTimes);

/// Runs `step` for every stream on a thread of its own (they wait for one another at the
/// rendezvous, so each needs one).
fn run_each(
    trackers: &mut [Box<dyn Tracker>],
    inputs: &[FrameInput<'_>],
    record: bool,
    step: impl Fn(&mut Box<dyn Tracker>, &FrameInput<'_>) -> Result<Vec<TrackOutput>> + Sync,
) -> Vec<Result<Vec<TrackOutput>>> {
    let step = &step;
    let runs: Vec<Run> = std::thread::scope(|s| {
        let handles: Vec<_> = trackers
            .iter_mut()
            .zip(inputs)
            .map(|(t, i)| s.spawn(move || recorded(record, || step(t, i))))
            .collect();
        handles.into_iter().map(joined).collect()
    });
    absorb(runs)
}

/// Runs the streams over the cores in contiguous chunks (no rendezvous: the CPU backend).
fn run_chunks(
    trackers: &mut [Box<dyn Tracker>],
    inputs: &[FrameInput<'_>],
    record: bool,
) -> Vec<Result<Vec<TrackOutput>>> {
    let per = trackers.len().div_ceil(crate::parallel::threads()).max(1);
    let runs: Vec<Run> = std::thread::scope(|s| {
        let handles: Vec<_> = trackers
            .chunks_mut(per)
            .zip(inputs.chunks(per))
            .map(|(ts, is)| {
                s.spawn(move || {
                    crate::parallel::as_worker(|| {
                        ts.iter_mut()
                            .zip(is)
                            .map(|(t, i)| recorded(record, || t.update(i)))
                            .collect::<Vec<Run>>()
                    })
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| match h.join() {
                Ok(runs) => runs,
                Err(_) => vec![(Err(panicked()), phases::PhaseTimes::default())],
            })
            .collect()
    });
    absorb(runs)
}

/// `f` with this thread's phase recording set to `record`, and the times it recorded.
fn recorded(record: bool, f: impl FnOnce() -> Result<Vec<TrackOutput>>) -> Run {
    phases::enable(record);
    let r = f();
    (r, phases::take())
}

fn joined(h: std::thread::ScopedJoinHandle<'_, Run>) -> Run {
    h.join()
        .unwrap_or_else(|_| (Err(panicked()), phases::PhaseTimes::default()))
}

fn panicked() -> Error {
    Error::Invalid("a stream's tracker panicked".into())
}

/// The results, with their phase times added to this thread's.
fn absorb(runs: Vec<Run>) -> Vec<Result<Vec<TrackOutput>>> {
    runs.into_iter()
        .map(|(r, t)| {
            phases::absorb(t);
            r
        })
        .collect()
}

#[cfg(test)]
mod tests;
