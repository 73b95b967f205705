//! wgpu instance, adapter and device setup, kept apart from the work (as in the wgpu
//! `hello_compute` example). Vulkan only: `Backends::all()` would silently fall back to
//! GL. Adapters are picked by a case-insensitive name substring, else by device type
//! (discrete, integrated, virtual, CPU such as Mesa lavapipe). The device gets the
//! adapter's own limits, optionally lowered (to exercise chunking). Validation errors and
//! device loss are captured into typed [`GpuError`]s instead of panicking.

use std::sync::{Arc, Mutex};

use crate::GpuError;

/// How [`super::GpuBackend`] chooses its adapter.
#[derive(Clone, Debug, Default)]
pub struct GpuOptions {
    /// Case-insensitive substring of the adapter name (e.g. `"llvmpipe"`). `None`: the
    /// environment variable `CROWDSORT_ADAPTER` if set, else the best device type.
    pub adapter_name: Option<String>,
    /// Lower `max_storage_buffer_binding_size` to this many bytes (tests of chunking).
    pub max_storage_binding_bytes: Option<u64>,
    /// Lower `max_compute_workgroups_per_dimension` (tests of the 2-D dispatch grid).
    pub max_workgroups_per_dimension: Option<u32>,
    /// Keep the track state on the host and move it per call (what `--backend auto` uses,
    /// so that a failing device can hand over to the CPU without losing a track). `false`
    /// (the default): the state stays on the device between frames.
    pub host_state: bool,
    /// Find sparse IoU pairs on the host (the grid of [`crate::geometry::BoxGrid`]) instead of
    /// on the device; with [`GpuOptions::host_state`] this is the backend's earlier data flow,
    /// kept for comparison (`bench scale --backend gpu-host`).
    pub host_pairs: bool,
    /// Fault injection for tests: the `n`-th wait for the device (every read-back waits)
    /// and all later ones fail with [`GpuError::DeviceLost`], as a device lost mid-call would.
    pub fail_at_wait: Option<u64>,
}

/// Shared slot for the first error reported asynchronously by wgpu.
type ErrorSlot = Arc<Mutex<Option<GpuError>>>;

/// A Vulkan device and queue with its adapter description and limits.
pub(crate) struct GpuContext {
    /// The logical device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter's description (name, backend, type).
    pub info: wgpu::AdapterInfo,
    /// The limits the device was created with (the adapter's own).
    pub limits: wgpu::Limits,
    /// Bytes moved and round trips made on this device.
    pub traffic: super::devbuf::Traffic,
    errors: ErrorSlot,
    /// [`GpuOptions::fail_at_wait`] and the waits so far.
    fail_at_wait: Option<u64>,
    waits: std::sync::atomic::AtomicU64,
}

/// Preference order of device types when no name is given (lower is better).
fn type_rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// Record `e` in `slot` unless an earlier error is already there.
fn record(slot: &ErrorSlot, e: GpuError) {
    if let Ok(mut s) = slot.lock()
        && s.is_none()
    {
        *s = Some(e);
    }
}

/// Convert a wgpu error into the crate's typed error.
pub(crate) fn to_gpu_error(e: wgpu::Error) -> GpuError {
    match e {
        wgpu::Error::OutOfMemory { source } => GpuError::OutOfMemory(source.to_string()),
        wgpu::Error::Validation { description, .. } => GpuError::Validation(description),
        wgpu::Error::Internal { description, .. } => GpuError::Validation(description),
    }
}

impl GpuContext {
    /// Open a Vulkan adapter chosen by `opts` and create its device.
    pub fn new(opts: &GpuOptions) -> Result<Self, GpuError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends: wgpu::Backends::VULKAN,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let wanted = opts
            .adapter_name
            .clone()
            .or_else(|| std::env::var("CROWDSORT_ADAPTER").ok())
            .map(|s| s.to_lowercase());
        let mut adapters: Vec<wgpu::Adapter> =
            pollster::block_on(instance.enumerate_adapters(wgpu::Backends::VULKAN))
                .into_iter()
                .filter(|a| {
                    let info = a.get_info();
                    info.backend == wgpu::Backend::Vulkan
                        && wanted
                            .as_ref()
                            .is_none_or(|w| info.name.to_lowercase().contains(w))
                })
                .collect();
        adapters.sort_by_key(|a| type_rank(a.get_info().device_type));
        let adapter = adapters.into_iter().next().ok_or_else(|| {
            GpuError::NoAdapter(match &wanted {
                Some(w) => format!("no Vulkan adapter named like {w:?}"),
                None => "no Vulkan adapter".to_string(),
            })
        })?;
        let info = adapter.get_info();
        let mut limits = adapter.limits();
        if let Some(b) = opts.max_storage_binding_bytes {
            limits.max_storage_buffer_binding_size = limits.max_storage_buffer_binding_size.min(b);
        }
        if let Some(w) = opts.max_workgroups_per_dimension {
            limits.max_compute_workgroups_per_dimension =
                limits.max_compute_workgroups_per_dimension.min(w);
        }
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("crowdsort"),
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::DeviceLost(format!("{}: {e}", info.name)))?;
        let errors: ErrorSlot = Arc::default();
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e| record(&sink, to_gpu_error(e))));
        let sink = errors.clone();
        device.set_device_lost_callback(move |reason, msg| {
            record(&sink, GpuError::DeviceLost(format!("{reason:?}: {msg}")));
        });
        Ok(Self {
            device,
            queue,
            info,
            limits,
            traffic: Default::default(),
            errors,
            fail_at_wait: opts.fail_at_wait,
            waits: Default::default(),
        })
    }

    /// Take the first error wgpu reported since the last call, if any.
    pub fn check(&self) -> Result<(), GpuError> {
        match self.errors.lock() {
            Ok(mut s) => s.take().map_or(Ok(()), Err),
            Err(_) => Err(GpuError::Validation("error slot poisoned".to_string())),
        }
    }

    /// Submits `enc`'s commands, timing the submission ([`TransferCounts::submit_ns`]).
    ///
    /// [`TransferCounts::submit_ns`]: super::TransferCounts::submit_ns
    pub fn submit(&self, enc: wgpu::CommandEncoder) {
        let start = std::time::Instant::now();
        self.queue.submit([enc.finish()]);
        self.traffic.submitted(start.elapsed());
    }

    /// Block until all submitted work is done, then report any captured error.
    pub fn wait(&self) -> Result<(), GpuError> {
        let n = self
            .waits
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed)
            + 1;
        if self.fail_at_wait.is_some_and(|k| n >= k) {
            return Err(GpuError::DeviceLost(format!("injected at wait {n}")));
        }
        let start = std::time::Instant::now();
        let polled = self.device.poll(wgpu::PollType::wait_indefinitely());
        self.traffic.waited(start.elapsed());
        polled.map_err(|e| GpuError::DeviceLost(e.to_string()))?;
        self.check()
    }
}

/// A short name for benchmark labels: `lavapipe` for Mesa's software Vulkan device (adapter
/// name `llvmpipe ...`), else the adapter's own name.
pub fn device_label(info: &wgpu::AdapterInfo) -> String {
    if info.name.contains("llvmpipe") {
        "lavapipe".to_string()
    } else {
        info.name.clone()
    }
}
