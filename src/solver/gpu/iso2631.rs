//! The host runner of `kernels/iso2631.wgsl`: weights and accumulates many host signals at once, a
//! chunk of samples per dispatch, in the layouts of `metrics::streaming`.

use super::{AdapterChoice, GpuError, open_device, read_buffer};
use crate::metrics::iso2631::RUNNING_RMS_TAU_S;
use crate::metrics::streaming::{ACC_FLOATS, CHUNK_SAMPLES, StreamStats, kernel_source, pack_coefficients};
use crate::metrics::weighting::WeightingFilter;
use wgpu::util::DeviceExt;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    n_signals: u32,
    n_samples: u32,
    decay: f32,
    /// A uniform's size is a multiple of 16 bytes.
    pad: u32,
}

/// Weights and accumulates `signals` (equal lengths, sampled at the filters' common rate), each with its
/// own filter, on the adapter `choice` asks for.
pub fn evaluate_on_gpu(
    choice: AdapterChoice,
    filters: &[WeightingFilter],
    signals: &[Vec<f64>],
) -> Result<Vec<StreamStats>, GpuError> {
    assert_eq!(filters.len(), signals.len(), "one filter per signal");
    let n = signals.len();
    let len = signals.first().map_or(0, Vec::len);
    assert!(signals.iter().all(|s| s.len() == len), "signals of equal length");
    let dt = 1.0 / filters[0].sample_rate_hz;
    let (_, _, device, queue) = open_device(choice)?;
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("iso2631.wgsl"),
        source: wgpu::ShaderSource::Wgsl(kernel_source().into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("iso2631"),
        layout: None,
        module: &module,
        entry_point: Some("accumulate_main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let coefficients: Vec<f32> = filters.iter().flat_map(pack_coefficients).collect();
    let storage = |label: &str, bytes: &[u8], usage: wgpu::BufferUsages| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents: bytes, usage })
    };
    let copy = wgpu::BufferUsages::COPY_DST;
    let params_buf = storage("params", &[0u8; 16], wgpu::BufferUsages::UNIFORM | copy);
    let coeff_buf = storage("coefficients", bytemuck::cast_slice(&coefficients), wgpu::BufferUsages::STORAGE);
    let chunk_buf = storage("signals", &vec![0u8; 4 * n * CHUNK_SAMPLES], wgpu::BufferUsages::STORAGE | copy);
    let state_buf =
        storage("state", &vec![0u8; 4 * n * ACC_FLOATS], wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC);
    let read_buf = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("state readback"),
        size: (4 * n * ACC_FLOATS) as u64,
        usage: wgpu::BufferUsages::MAP_READ | copy,
        mapped_at_creation: false,
    });
    let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("iso2631"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: params_buf.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 1, resource: coeff_buf.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 2, resource: chunk_buf.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 3, resource: state_buf.as_entire_binding() },
        ],
    });
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(GpuError::Device { name: "iso2631".into(), message: format!("the kernel failed to build: {e}") });
    }
    let decay = (-dt / RUNNING_RMS_TAU_S).exp() as f32;
    let mut first = 0;
    while first < len {
        let count = CHUNK_SAMPLES.min(len - first);
        let mut chunk = vec![0.0f32; n * count];
        for (s, signal) in signals.iter().enumerate() {
            for i in 0..count {
                chunk[i * n + s] = signal[first + i] as f32;
            }
        }
        let params = Params { n_signals: n as u32, n_samples: count as u32, decay, pad: 0 };
        queue.write_buffer(&params_buf, 0, bytemuck::bytes_of(&params));
        queue.write_buffer(&chunk_buf, 0, bytemuck::cast_slice(&chunk));
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass =
                encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: None, timestamp_writes: None });
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups((n as u32).div_ceil(64), 1, 1);
        }
        queue.submit([encoder.finish()]);
        first += count;
    }
    let mut encoder = device.create_command_encoder(&Default::default());
    encoder.copy_buffer_to_buffer(&state_buf, 0, &read_buf, 0, (4 * n * ACC_FLOATS) as u64);
    let index = queue.submit([encoder.finish()]);
    let state = read_buffer(&device, &read_buf, index)?;
    Ok((0..n).map(|s| StreamStats::from_slots(|k| state[k * n + s] as f64, len, dt)).collect())
}
