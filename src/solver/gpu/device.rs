//! What every GPU runner shares: its errors, and reading a buffer back once a submission is done.

use super::layout::LayoutError;
use std::sync::mpsc;

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no Vulkan adapter found{detail}; install a GPU driver (or `apt-get install mesa-vulkan-drivers` for --backend software-gpu), or run with --backend cpu"
    )]
    NoAdapter { detail: String },
    #[error(
        "--backend gpu refuses adapter \"{name}\" ({device_type}): it is a CPU (software) adapter, usually because the NVIDIA Vulkan driver is missing from the container; use --backend software-gpu to run the kernels on it, or --backend cpu"
    )]
    CpuAdapterRefused { name: String, device_type: String },
    #[error("{message}")]
    Selection { message: String },
    #[error("cannot open adapter \"{name}\": {message}; try --backend cpu")]
    Device { name: String, message: String },
    #[error("{0}")]
    Layout(#[from] LayoutError),
    #[error("the GPU reported an error while running the batch: {message}; try a smaller batch, or --backend cpu")]
    Run { message: String },
    #[error(
        "the kernel left {count} sample(s) unwritten for variant {variant} at step {step}: the GPU result is not trustworthy; run with --backend cpu and report this"
    )]
    Unwritten { variant: usize, step: usize, count: usize },
    #[error(
        "the GPU kernels integrate with rk4, not {integrator}; set solver.integrator = \"rk4\" (with a step within its stability limit) or run with --backend cpu"
    )]
    Integrator { integrator: &'static str },
}

thread_local! {
    /// Bytes this thread has read back from devices (every readback goes through [`read_buffer`], on
    /// the thread that runs the batch); a run records the difference over its batches as its
    /// manifest's `device_readback_bytes`. Per thread, so that runs side by side in one process (the
    /// test harness, a Python program) count their own.
    static READBACK_BYTES: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// The bytes read back from devices by this thread so far.
pub fn readback_bytes() -> u64 {
    READBACK_BYTES.with(|b| b.get())
}

/// Maps a readback buffer once `submission` has completed (later submissions may still run) and copies
/// it out as f32.
pub fn read_buffer(
    device: &wgpu::Device,
    buffer: &wgpu::Buffer,
    submission: wgpu::SubmissionIndex,
) -> Result<Vec<f32>, GpuError> {
    let (tx, rx) = mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::Wait { submission_index: Some(submission), timeout: None })
        .map_err(|e| GpuError::Run { message: format!("waiting for the device: {e}") })?;
    rx.recv()
        .map_err(|e| GpuError::Run { message: e.to_string() })?
        .map_err(|e| GpuError::Run { message: format!("reading back: {e}") })?;
    let data = {
        let view = buffer.get_mapped_range(..).map_err(|e| GpuError::Run { message: format!("reading back: {e}") })?;
        READBACK_BYTES.with(|b| b.set(b.get() + view.len() as u64));
        bytemuck::cast_slice::<u8, f32>(&view).to_vec()
    };
    buffer.unmap();
    Ok(data)
}
