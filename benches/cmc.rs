//! Criterion benchmarks of camera-motion estimation per 1920x1080 frame at StrongSORT's
//! scale 0.1: ECC (euclidean, the grey conversion and resize included), phase correlation
//! alone, and phase correlation refined by ECC. Frames are ADL-Rundle-6 frames 1 and 2 from the
//! shared data (`CROWDSORT_SHARED`, default `../shared`), or a synthetic texture shifted by a
//! few pixels when it is absent. Each iteration pushes the two frames alternately, so every
//! call estimates one real frame pair. Run with `cargo bench --bench cmc`.

use std::path::PathBuf;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use crowdsort::io::images::load_image;
use crowdsort::motion::cmc::{CameraMotion, CmcConfig, CmcMethod};

/// Two consecutive 1920x1080 RGB frames.
fn frames() -> [Vec<u8>; 2] {
    let base = std::env::var_os("CROWDSORT_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let dir = base.join("data/frames/ADL-Rundle-6/img1");
    let load = |n: u32| load_image(&dir.join(format!("{n:06}.jpg"))).map(|i| i.into_raw());
    if let (Ok(a), Ok(b)) = (load(1), load(2)) {
        return [a, b];
    }
    println!("shared frames missing: timing a synthetic texture");
    let tex = |dx: f32| -> Vec<u8> {
        (0..1920 * 1080 * 3)
            .map(|i| {
                let (x, y) = ((i / 3 % 1920) as f32 + dx, (i / 5760) as f32);
                (128.0 + 60.0 * (x * 0.013).sin() * (y * 0.021).cos() + 40.0 * (x * y * 1e-4).sin())
                    as u8
            })
            .collect()
    };
    [tex(0.0), tex(30.0)]
}

fn cmc(c: &mut Criterion) {
    let pair = frames();
    let mut group = c.benchmark_group("cmc_1920x1080_scale0.1");
    group.measurement_time(Duration::from_secs(5));
    let cases = [
        ("ecc", CmcMethod::Ecc, true),
        ("phase", CmcMethod::Phase, false),
        ("phase+ecc", CmcMethod::Phase, true),
    ];
    for (name, method, refine) in cases {
        let cfg = CmcConfig {
            phase_refine: refine,
            ..Default::default()
        };
        let mut cmc = CameraMotion::new(method, &cfg).expect("config");
        let mut i = 0;
        cmc.push(&pair[1], 1920, 1080).expect("frame");
        group.bench_function(name, |b| {
            b.iter(|| {
                i += 1;
                cmc.push(&pair[i % 2], 1920, 1080).expect("frame")
            })
        });
    }
    group.finish();
}

criterion_group!(benches, cmc);
criterion_main!(benches);
