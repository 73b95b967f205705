//! Several independent tracking streams (cameras, sequences) advanced together: the track
//! batches are concatenated with offsets so that the GPU runs one predict dispatch, one dense
//! IoU dispatch, or one sparse pair search (each stream on its own grid) for all streams, and
//! one submission for all streams' updates or gates (the same batching idea as the per-track
//! SoA layout). [`crate::trackers::StreamGroup`] is the same at the level of whole trackers.

use super::{Backend, BoxPair, UpdateInput};
use crate::Result;
use crate::geometry::tlwh_to_xyxy;
use crate::motion::{Gate, TrackBatch};

/// `S` independent track batches advanced with one kernel launch per step.
///
/// Each stream keeps its own [`TrackBatch`] (and may use its own motion model); the
/// backend concatenates them per call. Results are identical to running every stream
/// on its own.
#[derive(Clone, Debug, Default)]
pub struct MultiStream {
    /// The streams' track batches, in stream order.
    pub streams: Vec<TrackBatch>,
}

impl MultiStream {
    /// Wrap existing batches.
    pub fn new(streams: Vec<TrackBatch>) -> Self {
        Self { streams }
    }

    /// Number of streams.
    pub fn len(&self) -> usize {
        self.streams.len()
    }

    /// `true` when there are no streams.
    pub fn is_empty(&self) -> bool {
        self.streams.is_empty()
    }

    /// Kalman predict of every track of every stream (one dispatch on the GPU).
    pub fn predict(&mut self, backend: &mut dyn Backend) -> Result<()> {
        backend.predict_many(&mut self.streams)
    }

    /// Kalman update of every stream's matches (`inputs[s]` for stream `s`: matches,
    /// detection boxes, confidences; see [`Backend::update_many`]): one submission on the GPU.
    pub fn update(&mut self, backend: &mut dyn Backend, inputs: &[UpdateInput<'_>]) -> Result<()> {
        backend.update_many(&mut self.streams, inputs)
    }

    /// The Mahalanobis gates of the tracks `slots[s]` of every stream `s` (see
    /// [`Backend::gates_many`]): `out[s]` is stream `s`'s; one submission on the GPU.
    pub fn gates(
        &mut self,
        backend: &mut dyn Backend,
        slots: &[Vec<usize>],
        only_position: bool,
        out: &mut Vec<Vec<Option<Gate>>>,
    ) -> Result<()> {
        backend.gates_many(&mut self.streams, slots, only_position, out)
    }

    /// Per-stream IoU of the tracks' current boxes against that stream's detections:
    /// `out[s]` is `streams[s].len() x dets_xyxy[s].len()` (one dispatch on the GPU).
    /// Streams without a detection list get an empty matrix.
    pub fn iou(
        &self,
        backend: &mut dyn Backend,
        dets_xyxy: &[Vec<[f32; 4]>],
        plus_one: bool,
        out: &mut Vec<Vec<f32>>,
    ) -> Result<()> {
        let boxes = self.boxes();
        backend.iou_many(&pair_up(&boxes, dets_xyxy), plus_one, out)
    }

    /// Per-stream sparse IoU (see [`Backend::iou_pairs`]): `out[s]` holds stream `s`'s
    /// `(track, detection, iou)` triples with a positive IoU, in its own indices (one pair
    /// search on the GPU: the pair count and the pairs of all streams come back together).
    pub fn iou_pairs(
        &self,
        backend: &mut dyn Backend,
        dets_xyxy: &[Vec<[f32; 4]>],
        plus_one: bool,
        out: &mut Vec<Vec<(u32, u32, f32)>>,
    ) -> Result<()> {
        let boxes = self.boxes();
        backend.iou_pairs_many(&pair_up(&boxes, dets_xyxy), plus_one, out)
    }

    /// Every stream's current track boxes, `xyxy`.
    fn boxes(&self) -> Vec<Vec<[f32; 4]>> {
        self.streams
            .iter()
            .map(|b| (0..b.len()).map(|i| tlwh_to_xyxy(b.tlwh(i))).collect())
            .collect()
    }
}

/// Each stream's track boxes with its detections (none where `dets` has no list).
fn pair_up<'a>(boxes: &'a [Vec<[f32; 4]>], dets: &'a [Vec<[f32; 4]>]) -> Vec<BoxPair<'a>> {
    boxes
        .iter()
        .enumerate()
        .map(|(s, t)| (t.as_slice(), dets.get(s).map_or(&[][..], |d| d.as_slice())))
        .collect()
}
