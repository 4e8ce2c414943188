//! The streaming ISO 2631-1 evaluation on a GPU: the flat coefficient and state layouts shared with
//! `kernels/weighting.wgsl` (its constants are generated from here), the signals the stepping kernel
//! weights and accumulates as it runs ([`StreamPlan`]), and a runner that weights and accumulates many
//! host signals at once, a chunk of samples per dispatch (`kernels/iso2631.wgsl`).
//!
//! The kernel implements the recurrences of [`super::weighting::FilterState::step`] and
//! [`super::iso2631::VibrationAccumulator::push`] in f32, with the exponential running r.m.s. of
//! ISO 2631-1 Eq. (5) for MTVV (the linear-window form of Eq. (4) would need τ·fs samples of history
//! per signal). A parity test holds the two together.

use super::iso2631::RUNNING_RMS_TAU_S;
use super::weighting::{CORRECTION_TAPS, Weighting, WeightingFilter};
use crate::solver::gpu::{AdapterChoice, GpuError, open_device, read_buffer};
use wgpu::util::DeviceExt;

/// Most second-order sections of a weighting (Wk has four).
pub const MAX_SECTIONS: usize = 4;
/// Floats of one signal's coefficients: section count, MAX_SECTIONS × (g, k, m_hp, m_bp, m_lp), FIR taps.
pub const COEFF_FLOATS: usize = 1 + 5 * MAX_SECTIONS + CORRECTION_TAPS;
/// Filter state of the sections (two integrators each) and history of the FIR correction.
pub const ACC_SECTION_FLOATS: usize = 2 * MAX_SECTIONS;
pub const FIR_HISTORY: usize = CORRECTION_TAPS - 1;
/// State slots of one signal (each slot is one f32 per signal); `_C` are Kahan compensations.
pub const ACC_SECTIONS: usize = 0;
pub const ACC_FIR: usize = ACC_SECTIONS + ACC_SECTION_FLOATS;
pub const ACC_SUM_SQ: usize = ACC_FIR + FIR_HISTORY;
pub const ACC_SUM_SQ_C: usize = ACC_SUM_SQ + 1;
pub const ACC_SUM_4TH: usize = ACC_SUM_SQ_C + 1;
pub const ACC_SUM_4TH_C: usize = ACC_SUM_4TH + 1;
pub const ACC_PEAK: usize = ACC_SUM_4TH_C + 1;
pub const ACC_EXP_SQ: usize = ACC_PEAK + 1;
pub const ACC_MTVV_EXP: usize = ACC_EXP_SQ + 1;
pub const ACC_FLOATS: usize = ACC_MTVV_EXP + 1;
/// Samples per dispatch.
pub const CHUNK_SAMPLES: usize = 4096;

/// The coefficients of `filter` in the kernel's layout.
pub fn pack_coefficients(filter: &WeightingFilter) -> [f32; COEFF_FLOATS] {
    assert!(filter.sections.len() <= MAX_SECTIONS, "more sections than the kernel holds");
    let mut c = [0.0f32; COEFF_FLOATS];
    c[0] = filter.sections.len() as f32;
    for (j, s) in filter.sections.iter().enumerate() {
        c[1 + 5 * j..1 + 5 * j + 5].copy_from_slice(&[s.g, s.k, s.m_hp, s.m_bp, s.m_lp].map(|v| v as f32));
    }
    for (k, t) in filter.correction.iter().enumerate() {
        c[1 + 5 * MAX_SECTIONS + k] = *t as f32;
    }
    c
}

/// The constants of `kernels/weighting.wgsl` and the shared weighting code, for every kernel that
/// weights signals.
pub fn weighting_source() -> String {
    let mut s = String::from("// Generated from src/metrics/streaming.rs — do not edit here.\n");
    for (name, value) in [
        ("MAX_SECTIONS", MAX_SECTIONS),
        ("COEFF_FLOATS", COEFF_FLOATS),
        ("ACC_SECTION_FLOATS", ACC_SECTION_FLOATS),
        ("FIR_HISTORY", FIR_HISTORY),
        ("ACC_SECTIONS", ACC_SECTIONS),
        ("ACC_FIR", ACC_FIR),
        ("ACC_SUM_SQ", ACC_SUM_SQ),
        ("ACC_SUM_SQ_C", ACC_SUM_SQ_C),
        ("ACC_SUM_4TH", ACC_SUM_4TH),
        ("ACC_SUM_4TH_C", ACC_SUM_4TH_C),
        ("ACC_PEAK", ACC_PEAK),
        ("ACC_EXP_SQ", ACC_EXP_SQ),
        ("ACC_MTVV_EXP", ACC_MTVV_EXP),
        ("ACC_FLOATS", ACC_FLOATS),
    ] {
        s.push_str(&format!("const {name}: u32 = {value}u;\n"));
    }
    s.push_str(include_str!("../../kernels/weighting.wgsl"));
    s
}

/// The host-signal kernel with its generated preamble.
pub fn kernel_source() -> String {
    weighting_source() + include_str!("../../kernels/iso2631.wgsl")
}

/// One signal the stepping kernel weights and accumulates: an acceleration axis of a named sensor.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamSignal {
    pub sensor: String,
    /// 0, 1, 2: x, y, z in the seat frame.
    pub axis: usize,
    pub weighting: Weighting,
}

/// What the stepping kernel accumulates per variant while it runs: each signal, weighted at the
/// recording rate, over the recorded samples `samples` (the filters start at its first sample, as an
/// evaluation of that slice of the recording does).
#[derive(Clone, Debug, PartialEq)]
pub struct StreamPlan {
    pub samples: std::ops::Range<usize>,
    pub signals: Vec<StreamSignal>,
}

impl StreamPlan {
    /// The x, y and z accelerations of `sensors` in the seat surface's weightings (Wd, Wd, Wk; ISO
    /// 2631-1 Table 1), over `samples`.
    pub fn seat_weighted(sensors: &[&str], samples: std::ops::Range<usize>) -> StreamPlan {
        use super::iso2631::{Point, comfort_weighting};
        let signals = sensors
            .iter()
            .flat_map(|sensor| {
                (0..3).map(move |axis| StreamSignal {
                    sensor: sensor.to_string(),
                    axis,
                    weighting: comfort_weighting(Point::Seat, axis).expect("seat translations are weighted").0,
                })
            })
            .collect();
        StreamPlan { samples, signals }
    }
}

/// A signal's statistics as the stepping kernel accumulated them.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamedStats {
    pub sensor: String,
    pub axis: usize,
    pub stats: StreamStats,
}

/// What the streaming evaluation reports per signal (units of the input).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StreamStats {
    pub rms: f64,
    pub vdv: f64,
    pub peak: f64,
    /// Largest exponential running r.m.s. (τ = 1 s), ISO 2631-1 Eq. (5).
    pub mtvv_exponential: f64,
}

impl StreamStats {
    /// The statistics from a signal's accumulator slots (`slot(k)` is slot k) after `samples` samples
    /// at interval `dt_s`.
    pub fn from_slots(slot: impl Fn(usize) -> f64, samples: usize, dt_s: f64) -> StreamStats {
        StreamStats {
            rms: (slot(ACC_SUM_SQ) / samples.max(1) as f64).sqrt(),
            vdv: (slot(ACC_SUM_4TH) * dt_s).powf(0.25),
            peak: slot(ACC_PEAK),
            mtvv_exponential: slot(ACC_MTVV_EXP).sqrt(),
        }
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kernel_parses_and_validates() {
        let module = naga::front::wgsl::parse_str(&kernel_source()).expect("WGSL parses");
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
            .validate(&module)
            .expect("WGSL validates");
    }

    #[test]
    fn every_weighting_fits_the_layout() {
        for w in super::super::weighting::Weighting::ALL {
            let f = WeightingFilter::design(w, 1000.0).unwrap();
            assert!(f.sections.len() <= MAX_SECTIONS);
            let c = pack_coefficients(&f);
            assert_eq!(c[0] as usize, f.sections.len());
        }
    }
}
