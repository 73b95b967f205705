//! The `--backend cpu|gpu|auto` and `--adapter NAME` options shared by every subcommand
//! that computes (`track`, `bench trackers`, `bench kernels`, `demo`).

use anyhow::Result;
use clap::Args;
use crowdsort::compute::{BackendChoice, SharedBackend, open_backend};

/// Where the trackers' numeric kernels run.
#[derive(Args, Debug, Clone)]
pub struct BackendArgs {
    /// Compute backend: cpu (the reference), gpu (Vulkan via wgpu; an error without an
    /// adapter) or auto (the GPU when a Vulkan adapter opens, else the CPU; a GPU failure
    /// mid-run switches to the CPU without losing tracks). The choice is printed on stderr.
    #[arg(long, default_value = "cpu", value_parser = parse_choice)]
    pub backend: BackendChoice,
    /// Case-insensitive substring of the Vulkan adapter's name (e.g. llvmpipe); default: the
    /// best device type, or `$CROWDSORT_ADAPTER`.
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
}

fn parse_choice(s: &str) -> Result<BackendChoice, String> {
    s.parse().map_err(|e: crowdsort::Error| e.to_string())
}

impl BackendArgs {
    /// Open the chosen backend (saying which on stderr).
    pub fn open(&self) -> Result<SharedBackend> {
        Ok(open_backend(self.backend, self.adapter.as_deref())?)
    }
}
