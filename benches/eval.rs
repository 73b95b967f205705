//! Benchmark of the TrackEval-equivalent evaluation on the 7 MOT17 FRCNN sequences with the
//! golden `det_uniqueid_FRCNN` tracker: metrics on preloaded data, and the whole run from the
//! text files (reading, preprocessing, metrics, combination).

use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group, criterion_main};
use crowdsort::eval::{Benchmark, Metrics, SeqData, SeqFiles, Split, evaluate_all, load_sequences};

const SEQS: [&str; 7] = ["02", "04", "05", "09", "10", "11", "13"];

/// The shared data folder (`$CROWDSORT_SHARED`, default `../shared`), if the data is there.
fn shared() -> Option<PathBuf> {
    let base = std::env::var_os("CROWDSORT_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    base.join("data/golden/trackers/det_uniqueid_FRCNN")
        .exists()
        .then_some(base)
}

fn load_all(base: &Path) -> Vec<SeqData> {
    let tracker = base.join("data/golden/trackers/det_uniqueid_FRCNN/data");
    let files: Vec<SeqFiles> = SEQS
        .iter()
        .map(|n| {
            let name = format!("MOT17-{n}-FRCNN");
            let seq = base.join("data/MOT17").join(&name);
            let (seqinfo, gt) = (seq.join("seqinfo.ini"), seq.join("gt/gt.txt"));
            SeqFiles {
                seqinfo,
                gt,
                tracker: tracker.join(format!("{name}.txt")),
            }
        })
        .collect();
    load_sequences(&files, Benchmark::Mot17, Split::Full).expect("load sequences")
}

fn bench(c: &mut Criterion) {
    let Some(base) = shared() else {
        eprintln!("\n*** SKIPPED eval bench: shared data not found (set CROWDSORT_SHARED) ***\n");
        return;
    };
    let data = load_all(&base);
    let mut group = c.benchmark_group("mot17_frcnn_7seq");
    group.sample_size(20);
    group.bench_function("metrics", |b| {
        b.iter(|| Metrics::combine(&evaluate_all(&data).expect("evaluate")))
    });
    group.bench_function("load_and_metrics", |b| {
        b.iter(|| Metrics::combine(&evaluate_all(&load_all(&base)).expect("evaluate")))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
