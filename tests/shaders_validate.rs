//! Every `shaders/*.wgsl` is parsed and validated by naga (no device needed). The folder
//! is listed at run time, so new shaders are covered automatically.

use std::path::Path;

#[test]
fn every_shader_parses_and_validates() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut names = Vec::new();
    for entry in std::fs::read_dir(&dir).expect("shaders/ folder") {
        let path = entry.expect("dir entry").path();
        if path.extension().is_none_or(|e| e != "wgsl") {
            continue;
        }
        let src = std::fs::read_to_string(&path).expect("read shader");
        let module = naga::front::wgsl::parse_str(&src)
            .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&src)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&src)));
        names.push(
            path.file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned(),
        );
    }
    names.sort();
    for want in [
        "cosine.wgsl",
        "ema.wgsl",
        "gating.wgsl",
        "iou.wgsl",
        "iou_pairs.wgsl",
        "kalman_predict.wgsl",
        "kalman_update.wgsl",
        "l2norm.wgsl",
        "state_copy.wgsl",
    ] {
        assert!(names.iter().any(|n| n == want), "missing {want}: {names:?}");
    }
}
