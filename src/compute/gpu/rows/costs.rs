//! The cost calls of the device rows: each key's candidates (pairs, or span queries over a
//! bank) regrouped by page and costed in rounds, each round one submission holding one block
//! (one binding) of every key's candidates and one read-back of all their costs, so that a
//! group's streams pay one round trip between them.

use super::{ByPage, Dispatch, RowStores, by_page, clip, page_rows, record, u32s};
use crate::Result;
use crate::compute::gpu::context::GpuContext;
use crate::compute::gpu::devbuf::{submit_read, write};
use crate::compute::rows::{RowCosts, RowKey, check_pairs, check_spans, check_started};

/// One key's checked candidates: its store, words per candidate (2 for a pair, 3 for a span
/// query), how many, and their words by page.
struct Job {
    k: usize,
    w: usize,
    n: usize,
    by: ByPage,
}

impl Job {
    /// The job of store `k`'s candidates `items` (`W` words each) on pages of `per` rows.
    fn new<const W: usize>(k: usize, items: Vec<[u32; W]>, per: usize) -> Self {
        Self {
            k,
            w: W,
            n: items.len(),
            by: by_page(&items, per),
        }
    }
}

impl RowStores {
    /// The costs of each call's candidates, `out[k]` those of `calls[k]` in their order.
    pub fn costs_many(
        &mut self,
        ctx: &GpuContext,
        calls: &[(&RowKey, RowCosts<'_>)],
        out: &mut Vec<Vec<f32>>,
    ) -> Result<()> {
        out.resize_with(calls.len(), Vec::new);
        out.truncate(calls.len());
        let (ks, distinct) = self.stores(calls.iter().map(|c| c.0));
        if !distinct && calls.len() > 1 {
            for (&c, o) in calls.iter().zip(out.iter_mut()) {
                self.costs_one(ctx, c, o)?;
            }
            return Ok(());
        }
        let mut jobs = Vec::with_capacity(calls.len());
        for (&k, &(_, c)) in ks.iter().zip(calls) {
            let st = &self.list[k];
            let per = page_rows(ctx, st.dim, st.span)?;
            jobs.push(match c {
                RowCosts::Pairs(p) => {
                    check_started(check_pairs(p, st.n_feats)?, st.started)?;
                    Job::new(k, p.iter().map(|&(r, d)| [r, d]).collect(), per)
                }
                RowCosts::Spans(s) => {
                    check_spans(s, st.n_feats, st.span, st.started)?;
                    Job::new(k, s.iter().map(|&(r, n, d)| [r, n, d]).collect(), per)
                }
            });
        }
        let got = self.run(ctx, &jobs)?;
        for ((job, got), o) in jobs.iter().zip(got).zip(out.iter_mut()) {
            match &job.by.order {
                None => *o = got,
                Some(order) => {
                    o.clear();
                    o.resize(job.n, 0.0);
                    for (v, &i) in got.into_iter().zip(order) {
                        o[i] = v;
                    }
                }
            }
        }
        Ok(())
    }

    /// One call's costs ([`RowStores::costs_many`] of it alone) into `out`.
    pub fn costs_one(
        &mut self,
        ctx: &GpuContext,
        call: (&RowKey, RowCosts<'_>),
        out: &mut Vec<f32>,
    ) -> Result<()> {
        let mut one = vec![std::mem::take(out)];
        self.costs_many(ctx, &[call], &mut one)?;
        *out = one.pop().unwrap_or_default();
        Ok(())
    }

    /// The costs of the jobs in their by-page order, in rounds of one block of each.
    fn run(&mut self, ctx: &GpuContext, jobs: &[Job]) -> Result<Vec<Vec<f32>>> {
        let bind = ctx.limits.max_storage_buffer_binding_size;
        let block = |w: usize| (bind / (w as u64 * 4)).max(1) as usize;
        let rounds = jobs.iter().map(|j| j.n.div_ceil(block(j.w))).max();
        let mut got: Vec<Vec<f32>> = jobs.iter().map(|j| Vec::with_capacity(j.n)).collect();
        for r in 0..rounds.unwrap_or(0) {
            let mut enc = ctx.device.create_command_encoder(&Default::default());
            let mut reads = Vec::new();
            for (i, job) in jobs.iter().enumerate() {
                let b = block(job.w);
                let (lo, hi) = (r * b, ((r + 1) * b).min(job.n));
                if lo >= hi {
                    continue;
                }
                let pipe = if job.w == 2 {
                    &self.costs
                } else {
                    &self.min_costs
                };
                let st = &mut self.list[job.k];
                let n = (hi - lo) as u64;
                st.pairs.fit(ctx, n * job.w as u64 * 4, None)?;
                st.out.fit(ctx, n * 4, None)?;
                let part = &job.by.words[lo * job.w..hi * job.w];
                write(ctx, st.pairs.get()?, 0, bytemuck::cast_slice(part));
                let mut work = Vec::new();
                for (page, base, len) in clip(&job.by.runs, lo, hi) {
                    work.push(Dispatch {
                        pipe,
                        params: super::Params {
                            n: u32s(len)?,
                            dim: u32s(st.dim)?,
                            alpha: 0.0,
                            base: u32s(base)?,
                        },
                        rows: st.pages[page].get()?,
                    });
                }
                let binds = [
                    (2, st.feats.get()?),
                    (3, st.pairs.get()?),
                    (4, st.out.get()?),
                ];
                record(ctx, &mut st.u, &mut enc, &work, &binds)?;
                reads.push((i, hi - lo));
            }
            let mut copies = Vec::with_capacity(reads.len());
            for &(i, n) in &reads {
                copies.push((self.list[jobs[i].k].out.get()?, 0, n as u64 * 4));
            }
            let bytes = submit_read(ctx, enc, &mut self.staging, &copies)?;
            for (&(i, n), b) in reads.iter().zip(&bytes) {
                got[i].extend(
                    b.chunks_exact(4)
                        .take(n)
                        .map(|w| f32::from_le_bytes([w[0], w[1], w[2], w[3]])),
                );
            }
        }
        Ok(got)
    }
}
