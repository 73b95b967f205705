//! The batched calls of [`GpuBackend`] (several track batches, e.g. the streams of a
//! `trackers::StreamGroup`, in one submission on the device-resident state): the Kalman update
//! the predict of chosen slots and the gates. Each gives every batch what its own call would.

use super::GpuBackend;
use super::state::MatchInput;
use crate::Result;
use crate::compute::{
    Backend, UpdateInput, check_distinct, check_inputs, check_matches, host_gates,
};
use crate::motion::{Gate, MotionModel, TrackBatch};

/// The measurements and confidences of an update's matches, in match order.
pub(super) fn measurements(
    model: &MotionModel,
    (matches, dets_tlwh, det_conf): UpdateInput<'_>,
) -> (Vec<[f32; 4]>, Vec<f32>) {
    let meas = matches
        .iter()
        .map(|m| model.measurement(dets_tlwh[m.1]))
        .collect();
    let conf = matches
        .iter()
        .map(|m| det_conf.get(m.1).copied().unwrap_or(0.0))
        .collect();
    (meas, conf)
}

impl GpuBackend {
    /// [`Backend::update_many`]: one submission on the resident state, else batch by batch.
    pub(super) fn update_batches(
        &mut self,
        batches: &mut [TrackBatch],
        inputs: &[UpdateInput<'_>],
    ) -> Result<()> {
        check_inputs(batches.len(), inputs.len())?;
        for (b, &(matches, dets, _)) in batches.iter().zip(inputs) {
            check_matches(b.len(), dets.len(), matches)?;
        }
        let largest = batches.iter().map(TrackBatch::len).max().unwrap_or(0);
        if self.resident(largest).is_none() {
            for (b, &(m, d, c)) in batches.iter_mut().zip(inputs) {
                self.update(b, m, d, c)?;
            }
            return Ok(());
        }
        let owned: Vec<_> = batches
            .iter()
            .zip(inputs)
            .map(|(b, &i)| measurements(b.model(), i))
            .collect();
        let work: Vec<MatchInput<'_>> = inputs
            .iter()
            .zip(&owned)
            .map(|(i, (meas, conf))| (i.0, &meas[..], &conf[..]))
            .collect();
        match self.resident(largest) {
            Some((ctx, k, states)) => Ok(states.update(ctx, &k, batches, &work)?),
            None => Ok(()),
        }
    }

    /// [`Backend::predict_slots_many`]: one submission on the resident state, else batch by
    /// batch.
    pub(super) fn predict_slot_batches(
        &mut self,
        batches: &mut [TrackBatch],
        slots: &[Vec<usize>],
    ) -> Result<()> {
        check_inputs(batches.len(), slots.len())?;
        for (b, s) in batches.iter().zip(slots) {
            check_distinct(s.iter().copied(), b.len(), "track")?;
        }
        let largest = batches.iter().map(TrackBatch::len).max().unwrap_or(0);
        if let Some((ctx, k, states)) = self.resident(largest) {
            return Ok(states.predict_slots(ctx, &k, batches, slots)?);
        }
        for (b, s) in batches.iter_mut().zip(slots) {
            self.predict_slots(b, s)?;
        }
        Ok(())
    }

    /// [`Backend::gates_many`]: the gate factors of all batches from the device in one
    /// submission (40 bytes a track), else each batch's gates from its fetched state.
    pub(super) fn gate_batches(
        &mut self,
        batches: &mut [TrackBatch],
        slots: &[Vec<usize>],
        only_position: bool,
        out: &mut Vec<Vec<Option<Gate>>>,
    ) -> Result<()> {
        check_inputs(batches.len(), slots.len())?;
        out.clear();
        let largest = batches.iter().map(TrackBatch::len).max().unwrap_or(0);
        let Some((ctx, k, states)) = self.resident(largest) else {
            for (b, s) in batches.iter_mut().zip(slots) {
                self.fetch_all(b)?;
                let mut gates = Vec::new();
                host_gates(b, s, only_position, &mut gates);
                out.push(gates);
            }
            return Ok(());
        };
        let valid: Vec<Vec<usize>> = batches
            .iter()
            .zip(slots)
            .map(|(b, s)| s.iter().copied().filter(|&x| x < b.len()).collect())
            .collect();
        let factors = states.gate_factors(ctx, &k, batches, (&valid, only_position))?;
        let n = if only_position { 2 } else { 4 };
        for ((b, s), f) in batches.iter().zip(slots).zip(factors) {
            let mut f = f.iter();
            let gates = s.iter().map(|&x| {
                (x < b.len())
                    .then(|| f.next())
                    .flatten()
                    .map(|f| Gate::from_factor(*b.mean(x), f, n))
            });
            out.push(gates.collect());
        }
        Ok(())
    }
}
