//! Every `shaders/*.wgsl` is parsed and validated by naga (no device needed), composed as the
//! library builds it (the sources its `// requires:` lines name first). A shared source that
//! reads the bindings of the shaders including it (`gate_common.wgsl`, `norm_common.wgsl`) is
//! validated inside those compositions. The folder is listed at run time, so new shaders are
//! covered automatically.

use std::path::Path;

#[test]
fn every_shader_parses_and_validates() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut names = Vec::new();
    let mut composed = Vec::new();
    for entry in std::fs::read_dir(&dir).expect("shaders/ folder") {
        let path = entry.expect("dir entry").path();
        if path.extension().is_none_or(|e| e != "wgsl") {
            continue;
        }
        let own = std::fs::read_to_string(&path).expect("read shader");
        // `// requires: a.wgsl b.wgsl` lines name the sources the pipelines prepend, in order.
        let mut src = String::new();
        for line in own
            .lines()
            .filter_map(|l| l.trim().strip_prefix("// requires:"))
        {
            for dep in line.split_whitespace() {
                src += &std::fs::read_to_string(dir.join(dep)).expect("read required shader");
            }
        }
        src += &own;
        composed.push((
            path.file_name().unwrap().to_string_lossy().into_owned(),
            src.clone(),
        ));
        names.push(
            path.file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned(),
        );
        if own.contains("// included only") {
            continue;
        }
        let module = naga::front::wgsl::parse_str(&src)
            .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&src)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&src)));
    }
    names.sort();
    // The sources the library builds are these compositions, character for character.
    for (name, built) in [
        ("iou.wgsl", crowdsort::compute::gpu::IOU_WGSL),
        ("iou_pairs.wgsl", crowdsort::compute::gpu::IOU_PAIRS_WGSL),
        ("gating.wgsl", crowdsort::compute::gpu::GATING_WGSL),
        (
            "gate_factor.wgsl",
            crowdsort::compute::gpu::GATE_FACTOR_WGSL,
        ),
        ("l2norm.wgsl", crowdsort::compute::gpu::L2NORM_WGSL),
        ("ema.wgsl", crowdsort::compute::gpu::EMA_WGSL),
        ("rows.wgsl", crowdsort::compute::gpu::ROWS_WGSL),
    ] {
        let (_, src) = composed
            .iter()
            .find(|(n, _)| n == name)
            .expect("composed shader");
        assert_eq!(src, built, "{name}: the library builds another composition");
    }
    for want in [
        "cosine.wgsl",
        "ema.wgsl",
        "gate_common.wgsl",
        "gate_factor.wgsl",
        "gating.wgsl",
        "iou.wgsl",
        "iou_common.wgsl",
        "iou_pairs.wgsl",
        "kalman_predict.wgsl",
        "kalman_update.wgsl",
        "l2norm.wgsl",
        "norm_common.wgsl",
        "rows.wgsl",
        "state_copy.wgsl",
    ] {
        assert!(names.iter().any(|n| n == want), "missing {want}: {names:?}");
    }
}
