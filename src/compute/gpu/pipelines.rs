//! Compute pipelines of every WGSL kernel, created once per device and cached (wgpu
//! `hello_compute` structure). Shaders are embedded at compile time from `shaders/`;
//! layouts are derived from the shaders (`layout: None`), so each pipeline's bind group
//! layout is `pipeline.get_bind_group_layout(0)`. Creation runs inside a validation error
//! scope so that a broken shader becomes [`GpuError::Shader`].

use crate::GpuError;

/// `shaders/iou.wgsl` as built: `iou_common.wgsl` (the IoU both IoU kernels share) first.
pub const IOU_WGSL: &str = concat!(
    include_str!("../../../shaders/iou_common.wgsl"),
    include_str!("../../../shaders/iou.wgsl")
);

/// `shaders/iou_pairs.wgsl` as built, after `iou_common.wgsl`.
pub const IOU_PAIRS_WGSL: &str = concat!(
    include_str!("../../../shaders/iou_common.wgsl"),
    include_str!("../../../shaders/iou_pairs.wgsl")
);

/// `shaders/gating.wgsl` as built, after `gate_common.wgsl` (the innovation factor it shares
/// with `gate_factor.wgsl`).
pub const GATING_WGSL: &str = concat!(
    include_str!("../../../shaders/gate_common.wgsl"),
    include_str!("../../../shaders/gating.wgsl")
);

/// `shaders/gate_factor.wgsl` as built, after `gate_common.wgsl`.
pub const GATE_FACTOR_WGSL: &str = concat!(
    include_str!("../../../shaders/gate_common.wgsl"),
    include_str!("../../../shaders/gate_factor.wgsl")
);

/// `shaders/l2norm.wgsl` as built, after `norm_common.wgsl` (the row normalisation it shares
/// with `ema.wgsl`).
pub const L2NORM_WGSL: &str = concat!(
    include_str!("../../../shaders/norm_common.wgsl"),
    include_str!("../../../shaders/l2norm.wgsl")
);

/// `shaders/ema.wgsl` as built, after `norm_common.wgsl`.
pub const EMA_WGSL: &str = concat!(
    include_str!("../../../shaders/norm_common.wgsl"),
    include_str!("../../../shaders/ema.wgsl")
);

/// `shaders/rows.wgsl` as built, after `norm_common.wgsl`.
pub const ROWS_WGSL: &str = concat!(
    include_str!("../../../shaders/norm_common.wgsl"),
    include_str!("../../../shaders/rows.wgsl")
);

/// One cached pipeline per kernel entry point.
pub(crate) struct Pipelines {
    /// `kalman_predict.wgsl`: xyah / xysr predict over all (concatenated) tracks.
    pub predict: wgpu::ComputePipeline,
    /// `kalman_update.wgsl`: matched-pair update (gathered states).
    pub update: wgpu::ComputePipeline,
    /// `gating.wgsl`: squared Mahalanobis matrix.
    pub gating: wgpu::ComputePipeline,
    /// `gate_factor.wgsl`: the gates' Cholesky factors of device-resident tracks.
    pub gate_factor: wgpu::ComputePipeline,
    /// `iou.wgsl`: segmented IoU matrices.
    pub iou: wgpu::ComputePipeline,
    /// `cosine.wgsl` `matrix`: `1 - a . b`.
    pub cosine: wgpu::ComputePipeline,
    /// `cosine.wgsl` `min_bank`: min over each track's bank rows.
    pub min_bank: wgpu::ComputePipeline,
    /// `l2norm.wgsl`: row normalisation.
    pub l2norm: wgpu::ComputePipeline,
    /// `ema.wgsl`: StrongSORT gallery EMA.
    pub ema: wgpu::ComputePipeline,
}

/// Compile `source` and build a pipeline for `entry` (also used by the crate's other GPU code).
pub(crate) fn pipeline(
    device: &wgpu::Device,
    label: &str,
    source: &str,
    entry: &str,
) -> wgpu::ComputePipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(label),
        layout: None,
        module: &module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    })
}

/// Runs `build` (pipeline creation) inside a validation error scope: a broken shader becomes
/// [`GpuError::Shader`] here instead of a deferred error on a later call.
pub(crate) fn scoped<T>(device: &wgpu::Device, build: impl FnOnce() -> T) -> Result<T, GpuError> {
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let built = build();
    match pollster::block_on(scope.pop()) {
        Some(e) => Err(GpuError::Shader(e.to_string())),
        None => Ok(built),
    }
}

impl Pipelines {
    /// Build every pipeline on `device`.
    pub fn new(device: &wgpu::Device) -> Result<Self, GpuError> {
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let cosine = include_str!("../../../shaders/cosine.wgsl");
        let p = Self {
            predict: pipeline(
                device,
                "kalman_predict",
                include_str!("../../../shaders/kalman_predict.wgsl"),
                "main",
            ),
            update: pipeline(
                device,
                "kalman_update",
                include_str!("../../../shaders/kalman_update.wgsl"),
                "main",
            ),
            gating: pipeline(device, "gating", GATING_WGSL, "main"),
            gate_factor: pipeline(device, "gate_factor", GATE_FACTOR_WGSL, "main"),
            iou: pipeline(device, "iou", IOU_WGSL, "main"),
            cosine: pipeline(device, "cosine", cosine, "matrix"),
            min_bank: pipeline(device, "min_bank", cosine, "min_bank"),
            l2norm: pipeline(device, "l2norm", L2NORM_WGSL, "main"),
            ema: pipeline(device, "ema", EMA_WGSL, "main"),
        };
        match pollster::block_on(scope.pop()) {
            Some(e) => Err(GpuError::Shader(e.to_string())),
            None => Ok(p),
        }
    }
}
