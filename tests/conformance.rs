//! The one conformance suite (`tests/common/conformance.rs`) on every backend: the CPU stepper in f64
//! and in f32, and the WGSL kernel on the software Vulkan adapter (skipped, saying so, on a machine
//! without one; a failure under `RIDESWEEP_REQUIRE_GPU=1`, as in CI).

mod common;
#[path = "common/conformance.rs"]
mod conformance;
use common::{gpu_choice, or_skip};
use conformance::conformance;
use ridesweep::solver::backend::CpuSolver;
use ridesweep::solver::batch::Precision;
use ridesweep::solver::gpu::GpuContext;

#[test]
fn the_cpu_solver_in_f64_conforms() {
    conformance(&CpuSolver { precision: Precision::F64 });
}

#[test]
fn the_cpu_solver_in_f32_conforms() {
    conformance(&CpuSolver { precision: Precision::F32 });
}

#[test]
fn the_gpu_kernel_conforms() {
    let Some(gpu) = or_skip(GpuContext::new(gpu_choice())) else { return };
    conformance(&gpu);
}
