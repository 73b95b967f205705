//! Time per simulated frame of `crowdsort::synth` (crowd step, projection, grid occlusion,
//! detector, embeddings; nothing written) at several crowd sizes in default scene sizes
//! (constant density). Frame 1 (which also makes every identity vector) is timed apart; the
//! fastest of `REPEAT` runs is reported.
//!
//! `cargo run --release --example synth_speed -- [OBJECTS,...] [FRAMES] [EMBEDDING_DIM] [REPEAT]`
//! (default `1000,10000,100000 20 0 3`).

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
    let repeat: usize = args.get(3).map_or(3, |s| s.parse().expect("REPEAT")).max(1);
    println!("objects  scene          setup_ms  frame1_ms  later_ms/frame  gt/frame  dets/frame");
    for objects in sizes {
        let cfg = SynthConfig {
            objects,
            frames: frames.max(2),
            seed: 1,
            embedding_dim: dim,
            ..Default::default()
        };
        let mut best = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let (mut gt, mut dets, mut size) = (0usize, 0usize, (0, 0));
        for _ in 0..repeat {
            let t0 = Instant::now();
            let mut sim = Simulator::new(&cfg)?;
            let setup = t0.elapsed().as_secs_f64() * 1e3;
            size = (sim.width(), sim.height());
            (gt, dets) = (0, 0);
            let t1 = Instant::now();
            let mut first = 0.0;
            while let Some(f) = sim.next_frame() {
                gt += f.gt.len();
                dets += f.det_tlwh.len();
                if f.frame == 1 {
                    first = t1.elapsed().as_secs_f64() * 1e3;
                }
            }
            let later = (t1.elapsed().as_secs_f64() * 1e3 - first) / f64::from(cfg.frames - 1);
            best = (best.0.min(setup), best.1.min(first), best.2.min(later));
        }
        let n = cfg.frames as usize;
        println!(
            "{objects:>7}  {:>13}  {:>8.1}  {:>9.2}  {:>14.2}  {:>8}  {:>10}",
            format!("{}x{}", size.0, size.1),
            best.0,
            best.1,
            best.2,
            gt / n,
            dets / n
        );
    }
    Ok(())
}
