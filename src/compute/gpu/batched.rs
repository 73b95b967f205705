//! The batched calls of [`GpuBackend`] (several track batches, e.g. the streams of a
//! `trackers::StreamGroup`, in one submission on the device-resident state): the Kalman
//! update, the predict of chosen slots and the gates, and the host-state paths the first two
//! take without a resident state. A single call is the batched one with one batch; each gives
//! every batch what its own call would.

use super::exec::{Params, bind, run};
use super::state::MatchInput;
use super::{GpuBackend, model_code};
use crate::Result;
use crate::compute::{UpdateInput, check_distinct, check_inputs, check_matches, host_gates};
use crate::motion::{Gate, MotionModel, TrackBatch};

/// The measurements and confidences of an update's matches, in match order.
fn measurements(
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
    /// [`crate::compute::Backend::update_many`]: one submission on the resident state, else
    /// batch by batch on the host-state path.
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
        let Some((ctx, k, states)) = self.resident(largest) else {
            for (b, &input) in batches.iter_mut().zip(inputs) {
                self.update_on_host(b, input)?;
            }
            return Ok(());
        };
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
        Ok(states.update(ctx, &k, batches, &work)?)
    }

    /// The update of one batch whose state the host keeps (matches already checked): the
    /// matched tracks go up, through `kalman_update.wgsl`, and back.
    fn update_on_host(
        &mut self,
        tracks: &mut TrackBatch,
        (matches, dets_tlwh, det_conf): UpdateInput<'_>,
    ) -> Result<()> {
        if matches.is_empty() {
            return Ok(());
        }
        let (meas, conf) = measurements(tracks.model(), (matches, dets_tlwh, det_conf));
        self.fetch_all(tracks)?;
        let mut means: Vec<[f32; 8]> = matches.iter().map(|m| *tracks.mean(m.0)).collect();
        let mut covs: Vec<[f32; 64]> = matches.iter().map(|m| *tracks.cov(m.0)).collect();
        let (flag, wp, _, nsa) = model_code(tracks.model());
        self.up(0, &meas)?;
        self.up(1, &conf)?;
        self.up(2, &means)?;
        self.up(3, &covs)?;
        let params = Params {
            flag,
            cols: u32::from(nsa),
            f0: wp,
            ..Default::default()
        };
        let binds = [
            bind(1, 0, 16),
            bind(2, 1, 4),
            bind(3, 2, 32),
            bind(4, 3, 256),
        ];
        run(
            &self.ctx,
            &self.pipes.update,
            &self.bufs,
            params,
            &binds,
            matches.len() as u64,
        )?;
        self.down(2, &mut means)?;
        self.down(3, &mut covs)?;
        for ((&(t, _), m), c) in matches.iter().zip(&means).zip(&covs) {
            tracks.set_state(t, *m, *c);
        }
        Ok(())
    }

    /// The predict of some slots of one batch whose state the host keeps (slots already
    /// checked): they are predicted as a batch of their own.
    fn predict_slots_on_host(&mut self, tracks: &mut TrackBatch, slots: &[usize]) -> Result<()> {
        self.fetch_all(tracks)?;
        let mut sub = TrackBatch::new(*tracks.model());
        for &s in slots {
            let k = sub.push([0.0, 0.0, 1.0, 1.0]);
            sub.set_state(k, *tracks.mean(s), *tracks.cov(s));
        }
        self.predict_batches(std::slice::from_mut(&mut sub))?;
        for (k, &s) in slots.iter().enumerate() {
            tracks.set_state(s, *sub.mean(k), *sub.cov(k));
        }
        Ok(())
    }

    /// [`crate::compute::Backend::predict_slots_many`]: one submission on the resident state,
    /// else batch by batch on the host-state path.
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
            self.predict_slots_on_host(b, s)?;
        }
        Ok(())
    }

    /// [`crate::compute::Backend::gates_many`]: the gate factors of all batches from the
    /// device in one submission (40 bytes a track), else each batch's gates from its fetched
    /// state.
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
