//! Calls on chosen slots of resident batches: the Kalman update of the matched tracks, the
//! predict of a subset (ByteTrack's pool), the fetch of covariances and the gate factors.
//! Each gathers the slots into its batch's own work buffers (`shaders/state_copy.wgsl`), runs
//! a kernel on them and scatters them back, or only reads them. Work buffers and uniforms
//! belong to each batch, so the calls of several batches (the streams of a
//! `trackers::StreamGroup`) are recorded into one submission with one read-back.

use super::super::devbuf::{bind_group, dispatch, submit_read_with, write};
use super::super::exec::Params;
use super::super::{le_words, model_code};
use super::{GpuContext, GpuError, Kernels, States, predict_seg, u32s};
use crate::motion::TrackBatch;

/// An update's `(slot, detection)` matches with one measurement and confidence per match.
pub(crate) type MatchInput<'a> = (&'a [(usize, usize)], &'a [[f32; 4]], &'a [f32]);

/// A kernel run on gathered slots: its pipeline, its parameters per batch, and whether it is
/// the predict (bindings of `kalman_predict.wgsl`) or the update.
type SlotKernel<'a> = (&'a wgpu::ComputePipeline, &'a [Params], bool);

const IDX: usize = 0;
const MEANS: usize = 1;
const COVS: usize = 2;
const MEAS: usize = 3;
const CONF: usize = 4;

impl States {
    /// Records what makes `batch`'s device copy current into `enc` and writes the index list
    /// `slots` (non-empty) into its work buffer; returns the batch's state and the slot count.
    fn stage(
        &mut self,
        ctx: &GpuContext,
        batch: &mut TrackBatch,
        slots: &[usize],
        enc: &mut wgpu::CommandEncoder,
    ) -> Result<(usize, u64), GpuError> {
        let m = slots.len() as u64;
        let k = self.state(ctx, batch)?;
        self.sync(ctx, k, batch, enc)?;
        let idx: Vec<u32> = slots.iter().map(|&s| s as u32).collect();
        let w = &mut self.list[k].work[IDX];
        w.fit(ctx, m * 4, None)?;
        write(ctx, w.get()?, 0, bytemuck::cast_slice(&idx));
        Ok((k, m))
    }

    /// Gathers the tracks `slots[b]` (distinct) of each batch `b` into its work buffers,
    /// runs `kernel` on them (when given) and scatters them back, all in one submission, and
    /// reads their means back into the batch, straight from the mapped read-back: with their
    /// covariances when `with_covs` (no kernel: a fetch; the host's are then current), else
    /// marking the device's covariances newer. Batches without a slot are left alone.
    fn on_slots(
        &mut self,
        ctx: &GpuContext,
        batches: &mut [TrackBatch],
        slots: &[Vec<usize>],
        kernel: Option<SlotKernel<'_>>,
        with_covs: bool,
    ) -> Result<(), GpuError> {
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        let mut ks = Vec::new();
        for (b, (batch, slots)) in batches.iter_mut().zip(slots).enumerate() {
            if slots.is_empty() {
                continue;
            }
            let (k, m) = self.stage(ctx, batch, slots, &mut enc)?;
            let st = &mut self.list[k];
            let [_, bm, bc, _, _] = &mut st.work;
            bm.fit(ctx, m * 32, None)?;
            bc.fit(ctx, m * 256, None)?;
            let count = [u32s(slots.len())?, 0, 0, 0];
            write(ctx, &st.u_copy, 0, bytemuck::cast_slice(&count));
            let w = &st.work;
            let (idx_b, sm, scv) = (w[IDX].get()?, w[MEANS].get()?, w[COVS].get()?);
            let (dm, dc) = (st.means.get()?, st.covs.get()?);
            let copy = [(0, &st.u_copy), (1, idx_b)];
            let gather = bind_group(
                ctx,
                &self.gather,
                &[copy[0], copy[1], (2, dm), (3, dc), (4, sm), (5, scv)],
            );
            dispatch(ctx, &mut enc, &self.gather, &gather, m)?;
            if let Some((pipe, params, predict)) = kernel {
                write(ctx, &st.u_kernel, 0, bytemuck::bytes_of(&params[b]));
                let group = if predict {
                    let segs = st.segs.get()?;
                    bind_group(
                        ctx,
                        pipe,
                        &[(0, &st.u_kernel), (1, segs), (2, sm), (3, scv)],
                    )
                } else {
                    let (meas, conf) = (w[MEAS].get()?, w[CONF].get()?);
                    bind_group(
                        ctx,
                        pipe,
                        &[(0, &st.u_kernel), (1, meas), (2, conf), (3, sm), (4, scv)],
                    )
                };
                dispatch(ctx, &mut enc, pipe, &group, m)?;
                let scatter = bind_group(
                    ctx,
                    &self.scatter,
                    &[copy[0], copy[1], (2, sm), (3, scv), (4, dm), (5, dc)],
                );
                dispatch(ctx, &mut enc, &self.scatter, &scatter, m)?;
            }
            ks.push((b, k, m));
        }
        if ks.is_empty() {
            return Ok(());
        }
        let mut copies = Vec::new();
        for &(_, k, m) in &ks {
            let w = &self.list[k].work;
            copies.push((w[MEANS].get()?, 0, m * 32));
            if with_covs {
                copies.push((w[COVS].get()?, 0, m * 256));
            }
        }
        submit_read_with(ctx, enc, &mut self.staging, &copies, |views| {
            let mut views = views.iter();
            for &(b, _, _) in &ks {
                let (res, host_m, host_c) = batches[b].resident_parts();
                let means = views.next().copied().unwrap_or_default();
                for (&s, m) in slots[b].iter().zip(float_rows(means)) {
                    host_m[s] = m;
                    res.stale[s] = !with_covs;
                }
                if with_covs {
                    let covs = views.next().copied().unwrap_or_default();
                    for (&s, c) in slots[b].iter().zip(float_rows(covs)) {
                        host_c[s] = c;
                    }
                }
            }
        })
    }

    /// Kalman update of each batch's matched `(slot, detection)` pairs on the device, all
    /// batches in one submission.
    pub fn update(
        &mut self,
        ctx: &GpuContext,
        kernels: &Kernels<'_>,
        batches: &mut [TrackBatch],
        inputs: &[MatchInput<'_>],
    ) -> Result<(), GpuError> {
        let (mut slots, mut params) = (Vec::new(), Vec::new());
        for (batch, &(matches, meas, conf)) in batches.iter_mut().zip(inputs) {
            let (flag, wp, _, nsa) = model_code(batch.model());
            params.push(Params {
                n: u32s(matches.len())?,
                flag,
                cols: u32::from(nsa),
                f0: wp,
                ..Default::default()
            });
            slots.push(matches.iter().map(|p| p.0).collect::<Vec<usize>>());
            if matches.is_empty() {
                continue;
            }
            let m = matches.len() as u64;
            let k = self.state(ctx, batch)?;
            let w = &mut self.list[k].work;
            w[MEAS].fit(ctx, m * 16, None)?;
            w[CONF].fit(ctx, m * 4, None)?;
            write(ctx, w[MEAS].get()?, 0, bytemuck::cast_slice(meas));
            write(ctx, w[CONF].get()?, 0, bytemuck::cast_slice(conf));
        }
        self.kernel_on_slots(ctx, batches, &slots, (kernels.update, &params, false))
    }

    /// Kalman predict of the tracks `slots[b]` (distinct, in range) of each batch `b` on the
    /// device, all batches in one submission.
    pub fn predict_slots(
        &mut self,
        ctx: &GpuContext,
        kernels: &Kernels<'_>,
        batches: &mut [TrackBatch],
        slots: &[Vec<usize>],
    ) -> Result<(), GpuError> {
        let mut params = Vec::new();
        for (batch, slots) in batches.iter_mut().zip(slots) {
            let seg = predict_seg(batch.model(), slots.len())?;
            params.push(Params {
                n: seg.end,
                nseg: 1,
                ..Default::default()
            });
            if slots.is_empty() {
                continue;
            }
            let k = self.state(ctx, batch)?;
            let st = &mut self.list[k];
            st.segs.fit(ctx, 32, None)?;
            write(ctx, st.segs.get()?, 0, bytemuck::bytes_of(&seg));
        }
        self.kernel_on_slots(ctx, batches, slots, (kernels.predict, &params, true))
    }

    /// Runs `kernel` on the tracks `slots` (see [`States::on_slots`]) and takes their new
    /// means; their covariances are now newer on the device.
    fn kernel_on_slots(
        &mut self,
        ctx: &GpuContext,
        batches: &mut [TrackBatch],
        slots: &[Vec<usize>],
        kernel: SlotKernel<'_>,
    ) -> Result<(), GpuError> {
        self.on_slots(ctx, batches, slots, Some(kernel), false)
    }

    /// Brings the covariances of the tracks `slots[b]` of each batch `b` back to the host
    /// where the device's are newer, all batches in one submission.
    pub fn fetch(
        &mut self,
        ctx: &GpuContext,
        batches: &mut [TrackBatch],
        slots: &[Vec<usize>],
    ) -> Result<(), GpuError> {
        let want: Vec<Vec<usize>> = batches
            .iter()
            .zip(slots)
            .map(|(b, s)| {
                let mut w: Vec<usize> = s.iter().copied().filter(|&x| !b.cov_on_host(x)).collect();
                w.sort_unstable();
                w.dedup();
                w
            })
            .collect();
        if want.iter().all(Vec::is_empty) {
            return Ok(());
        }
        self.on_slots(ctx, batches, &want, None, true)
    }

    /// The gates' Cholesky factors (10 lower entries each, `gate_factor.wgsl`) of the tracks
    /// `slots[b]` (in range) of each batch `b`, computed from the device's state in one
    /// submission that reads back only the factors; the host keeps its means and (stale)
    /// covariances as they are.
    pub fn gate_factors(
        &mut self,
        ctx: &GpuContext,
        kernels: &Kernels<'_>,
        batches: &mut [TrackBatch],
        (slots, only_position): (&[Vec<usize>], bool),
    ) -> Result<Vec<Vec<[f32; 10]>>, GpuError> {
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        let mut ks = Vec::new();
        for (b, (batch, slots)) in batches.iter_mut().zip(slots).enumerate() {
            if slots.is_empty() {
                continue;
            }
            let (k, m) = self.stage(ctx, batch, slots, &mut enc)?;
            let (flag, wp, _, _) = model_code(batch.model());
            let params: [u32; 4] = [
                u32s(slots.len())?,
                flag | (u32::from(only_position) << 1),
                wp.to_bits(),
                0,
            ];
            let st = &mut self.list[k];
            st.work[MEAS].fit(ctx, m * 40, None)?;
            write(ctx, &st.u_copy, 0, bytemuck::cast_slice(&params));
            let group = bind_group(
                ctx,
                kernels.gate,
                &[
                    (0, &st.u_copy),
                    (1, st.work[IDX].get()?),
                    (2, st.means.get()?),
                    (3, st.covs.get()?),
                    (4, st.work[MEAS].get()?),
                ],
            );
            dispatch(ctx, &mut enc, kernels.gate, &group, m)?;
            ks.push((b, k, m));
        }
        let mut out = vec![Vec::new(); batches.len()];
        if ks.is_empty() {
            return Ok(out);
        }
        let copies = ks
            .iter()
            .map(|&(_, k, m)| Ok((self.list[k].work[MEAS].get()?, 0, m * 40)))
            .collect::<Result<Vec<_>, GpuError>>()?;
        submit_read_with(ctx, enc, &mut self.staging, &copies, |views| {
            for (&(b, _, _), bytes) in ks.iter().zip(views) {
                out[b] = float_rows(bytes).collect();
            }
        })?;
        Ok(out)
    }
}

/// Read-back bytes (little-endian) as rows of `N` floats (a means row, a covariance, a gate
/// factor), decoded in place.
fn float_rows<const N: usize>(bytes: &[u8]) -> impl Iterator<Item = [f32; N]> + '_ {
    bytes.chunks_exact(4 * N).map(|row| {
        // `from_fn` fills the row in index order, one word each.
        let mut words = le_words(row);
        std::array::from_fn(|_| f32::from_bits(words.next().unwrap_or(0)))
    })
}
