//! The appearance rows' calls at the rendezvous (see the parent module): the costs wait with
//! the other calls and run as one [`RowBackend::rows_costs_many`]; the frames and updates,
//! which give back nothing, are posted ([`Rendezvous::post`]) and run as one
//! [`RowBackend::rows_update_many`] and one [`RowBackend::rows_frame_many`] before the next
//! batch of waiting calls or at the frame's end ([`Rendezvous::flush`]).
//!
//! [`RowBackend::rows_costs_many`]: crate::compute::RowBackend::rows_costs_many
//! [`RowBackend::rows_update_many`]: crate::compute::RowBackend::rows_update_many
//! [`RowBackend::rows_frame_many`]: crate::compute::RowBackend::rows_frame_many

use super::{Meet, Rendezvous, Reply, share};
use crate::compute::{RowCosts, RowFrame, RowKey, RowPair, RowSpan, RowUpdate};
use crate::{Error, Result};

/// A call that gives back nothing but its result, posted without waiting
/// ([`Rendezvous::post`]).
pub(crate) enum Posted {
    /// [`super::RowBackend::rows_frame`] of `(key, feats, dim, order)`.
    RowsFrame(RowKey, Vec<f32>, usize, Vec<u32>),
    /// [`super::RowBackend::rows_update`] of `(key, blend, init, alpha)`.
    RowsUpdate(RowKey, Vec<RowPair>, Vec<RowPair>, f32),
}

/// A [`RowCosts`], owned.
pub(crate) enum OwnedCosts {
    /// `(row, detection)` pairs.
    Pairs(Vec<RowPair>),
    /// `(first row, rows, detection)` queries.
    Spans(Vec<RowSpan>),
}

impl OwnedCosts {
    fn view(&self) -> RowCosts<'_> {
        match self {
            Self::Pairs(p) => RowCosts::Pairs(p),
            Self::Spans(s) => RowCosts::Spans(s),
        }
    }
}

impl Rendezvous {
    /// Stream `stream` posts a call that gives back nothing: it runs before the next batch of
    /// waiting calls, or at the frame's end ([`Rendezvous::flush`]), without holding the
    /// stream up; its error is kept for the stream.
    pub fn post(&self, stream: usize, call: Posted) {
        self.lock().posted.push((stream, call));
    }

    /// The frame is over: runs the calls still posted and returns each stream's first error of
    /// a posted call this frame.
    pub fn flush(&self) -> Vec<Option<Error>> {
        let mut m = self.lock();
        let run = std::panic::AssertUnwindSafe(|| self.run_posted(&mut m));
        if std::panic::catch_unwind(run).is_err() {
            let lost = std::mem::take(&mut m.posted);
            for (s, _) in lost {
                m.errors[s].get_or_insert_with(crate::compute::shared::mismatch);
            }
        }
        m.errors.iter_mut().map(Option::take).collect()
    }

    /// Runs the posted calls, one batched call per kind: the updates (of the last frame)
    /// before the frames (of the next), as each stream posted them.
    pub(super) fn run_posted(&self, m: &mut Meet) {
        let (mut frames, mut updates) = (Vec::new(), Vec::new());
        for (s, p) in std::mem::take(&mut m.posted) {
            match p {
                Posted::RowsFrame(k, f, d, o) => frames.push((s, (k, f, d, o))),
                Posted::RowsUpdate(k, b, i, a) => updates.push((s, (k, b, i, a))),
            }
        }
        let mut failed = |streams: Vec<usize>, r: Result<()>| {
            for (s, r) in streams.iter().zip(share(r, streams.len())) {
                if let Err(e) = r {
                    m.errors[*s].get_or_insert(e);
                }
            }
        };
        if !updates.is_empty() {
            let all: Vec<RowUpdate<'_>> = updates
                .iter()
                .map(|(_, (k, b, i, a))| (k, &b[..], &i[..], *a))
                .collect();
            let r = self.backend.call(|b| b.rows_update_many(&all));
            failed(updates.iter().map(|u| u.0).collect(), r);
        }
        if !frames.is_empty() {
            let all: Vec<RowFrame<'_>> = frames
                .iter()
                .map(|(_, (k, f, d, o))| (k, &f[..], *d, &o[..]))
                .collect();
            let r = self.backend.call(|b| b.rows_frame_many(&all));
            failed(frames.iter().map(|f| f.0).collect(), r);
        }
    }

    /// Runs the waiting row cost calls as one, each stream's costs its reply.
    pub(super) fn costs(&self, m: &mut Meet, costs: &[(usize, RowKey, OwnedCosts)]) {
        if costs.is_empty() {
            return;
        }
        let all: Vec<_> = costs.iter().map(|(_, k, c)| (k, c.view())).collect();
        let mut out = Vec::new();
        let r = self.backend.call(|b| b.rows_costs_many(&all, &mut out));
        let mut out = out.into_iter();
        for ((s, ..), r) in costs.iter().zip(share(r, costs.len())) {
            let got = r.map(|()| out.next().unwrap_or_default());
            m.replies[*s] = Some(Reply::Costs(got));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compute::SharedBackend;

    #[test]
    fn posted_calls_wait_for_nobody_and_their_errors_reach_their_stream() {
        let (meet, handles) = SharedBackend::cpu().grouped(2);
        meet.begin(2);
        let key = RowKey::new();
        // Posted: back at once, whatever the backend makes of it.
        handles[1].rows_frame(&key, &[1.0; 4], 4, &[0]).unwrap();
        handles[1].rows_update(&key, (&[], &[(0, 0)]), 0.9).unwrap();
        let errors = meet.flush();
        assert!(errors[0].is_none());
        let e = errors[1]
            .as_ref()
            .map(ToString::to_string)
            .unwrap_or_default();
        assert!(e.contains("keeps no appearance rows"), "{e}");
        // Taken: a second flush has nothing left.
        assert!(meet.flush().iter().all(Option::is_none));
    }
}
