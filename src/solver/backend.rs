//! Backend choice: the CPU solver, a real GPU, or the kernels on the software Vulkan adapter.

use super::batch::{Precision, run_batch};
use super::dynamics::BaseMotion;
use super::gpu::{AdapterChoice, GpuContext, GpuError};
use super::integrate::Recording;
use super::state::State;
use crate::metrics::streaming::StreamPlan;
use crate::model::Model;

/// `--backend`: `auto` takes a real GPU adapter when there is one, else the CPU solver; `gpu` insists
/// on a real GPU (refusing a CPU-type adapter); `cpu` is the CPU solver; `software-gpu` runs the WGSL
/// kernels on Mesa lavapipe.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Backend {
    Auto,
    Gpu,
    Cpu,
    SoftwareGpu,
}

/// A resolved backend, ready to run batches.
pub enum Runner {
    Cpu,
    Gpu(Box<GpuContext>),
}

impl Runner {
    /// Resolves `backend`; `note` receives the one line that says what was chosen and why.
    pub fn new(backend: Backend, note: &mut dyn FnMut(&str)) -> Result<Runner, GpuError> {
        let open = |choice| GpuContext::new(choice).map(|c| Runner::Gpu(Box::new(c)));
        let runner = match backend {
            Backend::Cpu => Runner::Cpu,
            Backend::Gpu => open(AdapterChoice::Gpu)?,
            Backend::SoftwareGpu => open(AdapterChoice::Software)?,
            Backend::Auto => match open(AdapterChoice::Gpu) {
                Ok(r) => r,
                Err(e) => {
                    let why = match e {
                        GpuError::CpuAdapterRefused { name, .. } => format!("only the software adapter \"{name}\""),
                        GpuError::NoAdapter { .. } => "no Vulkan adapter".to_string(),
                        other => other.to_string(),
                    };
                    note(&format!("backend auto: no GPU ({why}); running the CPU solver"));
                    return Ok(Runner::Cpu);
                }
            },
        };
        if let Runner::Gpu(ctx) = &runner {
            note(&format!(
                "backend {}: adapter \"{}\" ({:?}, {:?}), f32",
                match backend {
                    Backend::SoftwareGpu => "software-gpu",
                    Backend::Gpu => "gpu",
                    _ => "auto",
                },
                ctx.info.name,
                ctx.info.device_type,
                ctx.info.backend
            ));
        }
        Ok(runner)
    }

    /// The adapter's name, or "cpu".
    pub fn name(&self) -> String {
        match self {
            Runner::Cpu => "cpu".into(),
            Runner::Gpu(ctx) => ctx.info.name.clone(),
        }
    }

    /// Runs a batch; the GPU always runs in f32 (DESIGN §5), the CPU in `precision`. A GPU weights and
    /// accumulates the signals of `stream` in its kernel (`Recording::streamed`); the CPU leaves them to
    /// be evaluated from the recording.
    pub fn run(
        &self,
        variants: &[(Model, State<f64>)],
        base: &[BaseMotion<f64>],
        time_step_s: f64,
        decimation: usize,
        precision: Precision,
        stream: Option<&StreamPlan>,
    ) -> Result<Vec<Recording>, GpuError> {
        match self {
            Runner::Cpu => Ok(run_batch(variants, base, time_step_s, decimation, precision)),
            Runner::Gpu(ctx) => ctx.run(variants, base, time_step_s, decimation, stream),
        }
    }
}
