//! The host runner of `kernels/iso2631.wgsl`: weights and accumulates many host signals at once, a
//! chunk of samples per dispatch, in the layouts of `metrics::streaming`.

use super::context::{AdapterChoice, open_device};
use super::device::{GpuError, read_buffer};
use super::layout::{binding_in, bindings_wgsl};
use crate::metrics::iso2631::RUNNING_RMS_TAU_S;
use crate::metrics::streaming::{ACC_FLOATS, CHUNK_SAMPLES, StreamStats, pack_coefficients, weighting_source};
use crate::metrics::weighting::WeightingFilter;
use wgpu::util::DeviceExt;

super::layout::uniform_struct! {
    /// The uniform of `kernels/iso2631.wgsl`: this chunk's signals and samples, and the running r.m.s.
    /// decay exp(−dt/τ) (ISO 2631-1 Eq. (5)); a uniform's size is a multiple of 16 bytes.
    Params {
        n_signals: u32,
        n_samples: u32,
        decay: f32,
        pad: u32,
    }
}

/// The kernel's bindings (group 0), in order: name, address space and access, WGSL type.
pub const BINDINGS: [(&str, &str, &str); 4] = [
    ("params", "uniform", "Params"),
    ("coefficients", "storage, read", "array<f32>"), // COEFF_FLOATS per signal (`pack_coefficients`)
    ("signals", "storage, read", "array<f32>"),      // [sample * n_signals + signal], this chunk's samples
    ("state", "storage, read_write", "array<f32>"),  // [slot * n_signals + signal], ACC_FLOATS per signal
];

/// The host-signal kernel with its generated preamble: the weighting constants and code, the `Params`
/// struct and the bindings.
pub fn kernel_source() -> String {
    weighting_source() + &Params::wgsl() + &bindings_wgsl(&BINDINGS) + include_str!("../../../kernels/iso2631.wgsl")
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
    let (_, _, device, queue, _) = open_device(choice)?;
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let pipeline = build_pipeline(&device);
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
            wgpu::BindGroupEntry { binding: binding_in(&BINDINGS, "params"), resource: params_buf.as_entire_binding() },
            wgpu::BindGroupEntry {
                binding: binding_in(&BINDINGS, "coefficients"),
                resource: coeff_buf.as_entire_binding(),
            },
            wgpu::BindGroupEntry { binding: binding_in(&BINDINGS, "signals"), resource: chunk_buf.as_entire_binding() },
            wgpu::BindGroupEntry { binding: binding_in(&BINDINGS, "state"), resource: state_buf.as_entire_binding() },
        ],
    });
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(GpuError::Device { name: "iso2631".into(), message: format!("the kernel failed to build: {e}") });
    }
    let decay = (-dt / RUNNING_RMS_TAU_S).exp() as f32;
    let mut first = 0;
    while first < len {
        let count = CHUNK_SAMPLES.min(len - first);
        let chunk = interleave(signals, first..first + count);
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

/// The host-signal kernel's pipeline.
fn build_pipeline(device: &wgpu::Device) -> wgpu::ComputePipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("iso2631.wgsl"),
        source: wgpu::ShaderSource::Wgsl(kernel_source().into()),
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("iso2631"),
        layout: None,
        module: &module,
        entry_point: Some("accumulate_main"),
        compilation_options: Default::default(),
        cache: None,
    })
}

/// The samples `window` of every signal, interleaved sample by sample (the kernel's `signals` layout:
/// sample i of signal s at `i · n + s`), in `f32`.
fn interleave(signals: &[Vec<f64>], window: std::ops::Range<usize>) -> Vec<f32> {
    let n = signals.len();
    let mut chunk = vec![0.0f32; n * window.len()];
    for (s, signal) in signals.iter().enumerate() {
        for (i, x) in signal[window.clone()].iter().enumerate() {
            chunk[i * n + s] = *x as f32;
        }
    }
    chunk
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The kernel parses and validates, its `Params` has the Rust struct's layout, and every binding is
    /// where the table puts it.
    #[test]
    fn the_kernel_matches_its_generated_layout() {
        let source = kernel_source();
        let module = naga::front::wgsl::parse_str(&source).unwrap_or_else(|e| panic!("{}", e.emit_to_string(&source)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
            .validate(&module)
            .expect("WGSL validates");
        super::super::layout::tests::assert_struct_layout::<Params>(&module, "Params", Params::FIELDS);
        super::super::layout::tests::assert_bindings(&module, &BINDINGS);
    }
}
