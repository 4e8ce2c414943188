//! The solver interface and the backend choice. A [`BatchRequest`] is one batch's work; a
//! [`BatchSolver`] runs it: the CPU stepper ([`CpuSolver`], in f32 or f64) or the WGSL kernel
//! (`GpuContext`, f32). One conformance suite (`tests/conformance.rs`) holds every solver to the same
//! reference problems. [`Runner`] resolves `--backend` into one of them.

use super::batch::{Precision, run_batch_reduced};
use super::gpu::{AdapterChoice, GpuContext, GpuError};
use super::integrate::Recording;
pub use super::request::BatchRequest;

/// Why a solver could not run a batch. (An occupant that goes unstable is not an error: its recording
/// says so in its status, and the rest of the batch runs on.) The CPU stepper cannot fail.
#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    /// The GPU solver failed: its device, its buffer layout, its kernel's result, or a request its
    /// kernels cannot run (an integrator other than RK4).
    #[error(transparent)]
    Gpu(#[from] GpuError),
}

/// A solver of batches. Recordings come back in the variants' order, one each; an unstable variant
/// is flagged in its own recording and the others go on.
pub trait BatchSolver {
    /// A name for logs and manifests: `cpu F64`, or the adapter's name.
    fn name(&self) -> String;

    /// Runs `request`. A solver that reduces in its kernel fills `Recording::streamed` for the
    /// request's `stream`; one that does not ([`BatchSolver::streams`] false) leaves the signals to
    /// be evaluated from the recording.
    fn run_batch(&self, request: &BatchRequest) -> Result<Vec<Recording>, SolverError>;

    /// Whether the solver weights and accumulates `BatchRequest::stream` itself.
    fn streams(&self) -> bool;
}

/// The CPU stepper (`solver::batch`) in `precision`, on rayon's threads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CpuSolver {
    pub precision: Precision,
}

impl BatchSolver for CpuSolver {
    fn name(&self) -> String {
        format!("cpu {:?}", self.precision)
    }

    fn run_batch(&self, r: &BatchRequest) -> Result<Vec<Recording>, SolverError> {
        // Without frames asked for, the frames are reduced as they are recorded and not kept.
        let reduce = if r.frames { None } else { r.stream };
        Ok(run_batch_reduced(r.variants, r.base, r.step, self.precision, reduce))
    }

    fn streams(&self) -> bool {
        false
    }
}

impl BatchSolver for GpuContext {
    fn name(&self) -> String {
        self.info.name.clone()
    }

    fn run_batch(&self, r: &BatchRequest) -> Result<Vec<Recording>, SolverError> {
        Ok(self.run_request(r)?)
    }

    fn streams(&self) -> bool {
        true
    }
}

/// A borrowed solver is a solver.
impl<S: BatchSolver + ?Sized> BatchSolver for &S {
    fn name(&self) -> String {
        (**self).name()
    }

    fn run_batch(&self, request: &BatchRequest) -> Result<Vec<Recording>, SolverError> {
        (**self).run_batch(request)
    }

    fn streams(&self) -> bool {
        (**self).streams()
    }
}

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
                // An adapter asked for and not there is the user's mistake, not a reason to fall back.
                Err(e @ GpuError::Selection { .. }) => return Err(e),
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
            if let Some(why) = &ctx.picked_because {
                note(why);
            }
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

    /// The solver to run batches on: the GPU always runs in f32 (docs/design.md §5), the CPU in `precision`.
    pub fn solver(&self, precision: Precision) -> Box<dyn BatchSolver + '_> {
        match self {
            Runner::Cpu => Box::new(CpuSolver { precision }),
            Runner::Gpu(ctx) => Box::new(ctx.as_ref()),
        }
    }
}
