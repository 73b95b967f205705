//! Time per simulated frame of `crowdsort::synth` (crowd step, projection, grid occlusion,
//! detector; nothing written) at several crowd sizes, default scene sizes (constant density).
//!
//! `cargo run --release --example synth_speed -- [OBJECTS,...] [FRAMES] [EMBEDDING_DIM]`
//! (default `1000,10000,100000 20 0`).

use std::time::Instant;

use crowdsort::synth::{Simulator, SynthConfig};

fn main() -> crowdsort::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let sizes: Vec<usize> = args
        .first()
        .map_or("1000,10000,100000", String::as_str)
        .split(',')
        .map(|s| s.trim().parse().expect("OBJECTS: comma-separated integers"))
        .collect();
    let frames: u32 = args.get(1).map_or(20, |s| s.parse().expect("FRAMES"));
    let dim: usize = args.get(2).map_or(0, |s| s.parse().expect("EMBEDDING_DIM"));
    println!(
        "objects  scene          setup_ms  ms/frame  frame1_ms  later_ms/frame  gt/frame  dets/frame"
    );
    for objects in sizes {
        let cfg = SynthConfig {
            objects,
            frames,
            seed: 1,
            embedding_dim: dim,
            ..Default::default()
        };
        let t0 = Instant::now();
        let mut sim = Simulator::new(&cfg)?;
        let setup = t0.elapsed().as_secs_f64() * 1e3;
        let (mut gt, mut dets) = (0usize, 0usize);
        let t1 = Instant::now();
        let mut first = 0.0;
        while let Some(f) = sim.next_frame() {
            gt += f.gt.len();
            dets += f.det_tlwh.len();
            if f.frame == 1 {
                first = t1.elapsed().as_secs_f64() * 1e3;
            }
        }
        let total = t1.elapsed().as_secs_f64() * 1e3;
        let per_frame = total / f64::from(frames);
        let later = (total - first) / f64::from(frames - 1).max(1.0);
        println!(
            "{objects:>7}  {:>13}  {setup:>8.1}  {per_frame:>8.2}  {first:>9.2}  {later:>14.2}  {:>8}  {:>10}",
            format!("{}x{}", sim.width(), sim.height()),
            gt / frames as usize,
            dets / frames as usize
        );
    }
    Ok(())
}
