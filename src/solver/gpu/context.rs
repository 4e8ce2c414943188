//! wgpu context: adapters, the compute pipeline, and running a batch through the kernel in chunks of
//! time steps (and of variants, where a batch exceeds the device's buffer or dispatch limits).

use super::layout::{self, BASE_FLOATS, LayoutError, ReducedSignal, STATUS_FLOATS};
use crate::metrics::iso2631::RUNNING_RMS_TAU_S;
use crate::metrics::streaming::{ACC_FLOATS, StreamPlan, StreamStats, StreamedStats, pack_coefficients};
use crate::metrics::weighting::WeightingFilter;
use crate::model::Model;
use crate::solver::dynamics::{BaseMotion, Dynamics, structure_of};
use crate::solver::integrate::{PlausibleRange, Recording, VariantStatus};
use crate::solver::state::State;
use std::sync::mpsc;

/// Which adapter a GPU run asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdapterChoice {
    /// A real GPU: CPU-type adapters (Mesa lavapipe, which a container without the NVIDIA Vulkan
    /// driver hands out) are refused.
    Gpu,
    /// The software Vulkan adapter (Mesa lavapipe): the kernels on the CPU, for tests.
    Software,
}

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
}

/// One adapter as `ridesweep info` lists it.
#[derive(Clone, Debug)]
pub struct AdapterSummary {
    pub name: String,
    pub device_type: wgpu::DeviceType,
    pub backend: wgpu::Backend,
    pub driver: String,
    pub max_storage_buffer_binding_size: u64,
    pub max_compute_workgroups_per_dimension: u32,
}

fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::VULKAN,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    })
}

/// Every Vulkan adapter of this machine.
pub fn list_adapters() -> Vec<AdapterSummary> {
    let adapters = pollster::block_on(instance().enumerate_adapters(wgpu::Backends::VULKAN));
    adapters
        .iter()
        .map(|a| {
            let info = a.get_info();
            let limits = a.limits();
            AdapterSummary {
                name: info.name,
                device_type: info.device_type,
                backend: info.backend,
                driver: format!("{} {}", info.driver, info.driver_info),
                max_storage_buffer_binding_size: limits.max_storage_buffer_binding_size,
                max_compute_workgroups_per_dimension: limits.max_compute_workgroups_per_dimension,
            }
        })
        .collect()
}

/// Opens the first adapter that fits `choice`: its description, limits, device and queue.
pub fn open_device(
    choice: AdapterChoice,
) -> Result<(wgpu::AdapterInfo, wgpu::Limits, wgpu::Device, wgpu::Queue), GpuError> {
    let adapters = pollster::block_on(instance().enumerate_adapters(wgpu::Backends::VULKAN));
    let is_cpu = |a: &wgpu::Adapter| a.get_info().device_type == wgpu::DeviceType::Cpu;
    let adapter = match choice {
        AdapterChoice::Software => adapters
            .into_iter()
            .find(is_cpu)
            .ok_or_else(|| GpuError::NoAdapter { detail: " of CPU type (Mesa lavapipe)".into() })?,
        AdapterChoice::Gpu => {
            let (cpu, real): (Vec<_>, Vec<_>) = adapters.into_iter().partition(is_cpu);
            match real.into_iter().next() {
                Some(a) => a,
                None => {
                    return Err(match cpu.first() {
                        Some(a) => GpuError::CpuAdapterRefused {
                            name: a.get_info().name,
                            device_type: format!("{:?}", a.get_info().device_type),
                        },
                        None => GpuError::NoAdapter { detail: String::new() },
                    });
                }
            }
        }
    };
    let info = adapter.get_info();
    let limits = adapter.limits();
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("ridesweep"),
        required_limits: limits.clone(),
        ..Default::default()
    }))
    .map_err(|e| GpuError::Device { name: info.name.clone(), message: e.to_string() })?;
    Ok((info, limits, device, queue))
}

/// Compiles the stepping kernel (one for every model: its workspace is a buffer sized per batch).
fn compile(
    device: &wgpu::Device,
    info: &wgpu::AdapterInfo,
    workgroup_size: u32,
) -> Result<wgpu::ComputePipeline, GpuError> {
    let source = layout::kernel_source_for(workgroup_size);
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("step.wgsl"),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("step"),
        layout: None,
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(GpuError::Device {
            name: info.name.clone(),
            message: format!("the kernel failed to compile: {e}"),
        });
    }
    Ok(pipeline)
}

/// An open device with the stepping pipeline.
pub struct GpuContext {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::ComputePipeline,
    /// Invocations (variants) per workgroup.
    pub workgroup_size: u32,
    pub info: wgpu::AdapterInfo,
    limits: wgpu::Limits,
    /// Time steps per dispatch (the kernel loops over them; one readback each), halved on a retry.
    pub steps_per_dispatch: usize,
    /// An upper bound on variants per chunk, below what the device's limits allow (tests use it to
    /// check that chunking does not change results).
    pub max_variants_per_chunk: usize,
    /// Whether the frames are recorded and read back (true by default). Without them a run returns
    /// the streamed signals, the status and the final state only: what a metrics-only evaluation of
    /// a large population needs, and what `cargo bench` measures the kernel alone with.
    pub record_frames: bool,
}

impl GpuContext {
    /// Opens the first adapter that fits `choice`.
    pub fn new(choice: AdapterChoice) -> Result<Self, GpuError> {
        Self::with_workgroup_size(choice, layout::WORKGROUP_SIZE)
    }

    /// Opens the first adapter that fits `choice`, with a kernel of `workgroup_size` invocations per
    /// workgroup (at most the device's limit).
    pub fn with_workgroup_size(choice: AdapterChoice, workgroup_size: u32) -> Result<Self, GpuError> {
        let (info, limits, device, queue) = open_device(choice)?;
        let largest = limits.max_compute_invocations_per_workgroup.min(limits.max_compute_workgroup_size_x);
        if workgroup_size == 0 || workgroup_size > largest {
            return Err(GpuError::Device {
                name: info.name.clone(),
                message: format!("a workgroup of {workgroup_size} invocations is outside this device's 1–{}", largest),
            });
        }
        let pipeline = compile(&device, &info, workgroup_size)?;
        // Mesa lavapipe (gallivm) ends every loop of an invocation once its loops together have iterated
        // 65,535 times (LP_MAX_TGSI_LOOP_ITERATIONS): about 55 RK4 steps of the reference occupant in
        // one dispatch. 25 keeps a margin for larger models. Real GPUs get more steps per dispatch; a
        // dispatch that an invocation did not finish (the kernel's canary loop, see step.wgsl, leaves
        // its status word stale) is retried with half as many (`run`).
        let steps_per_dispatch = if info.device_type == wgpu::DeviceType::Cpu { 25 } else { 500 };
        Ok(GpuContext {
            device,
            queue,
            pipeline,
            workgroup_size,
            info,
            limits,
            steps_per_dispatch,
            max_variants_per_chunk: usize::MAX,
            record_frames: true,
        })
    }

    /// Runs every `(model, initial state)` through the seat motion `base` (solver rate) with
    /// `time_step_s`, recording every `decimation`-th step, as `solver::batch::run_batch` does on the
    /// CPU, and weighting and accumulating the signals of `stream` as it records them
    /// (`Recording::streamed`). Variants are grouped by structure (one topology per dispatch), and
    /// groups larger than the device's limits are split into chunks of variants.
    pub fn run(
        &self,
        variants: &[(Model, State<f64>)],
        base: &[BaseMotion<f64>],
        time_step_s: f64,
        decimation: usize,
        stream: Option<&StreamPlan>,
    ) -> Result<Vec<Recording>, GpuError> {
        // Variants of one structure share a batch (the kernel reads one topology); results come back
        // in input order.
        let keys: Vec<_> = variants.iter().map(|(m, _)| structure_of(m)).collect();
        let mut order: Vec<usize> = (0..variants.len()).collect();
        order.sort_by(|&a, &b| keys[a].cmp(&keys[b]));
        let mut out: Vec<Option<Recording>> = (0..variants.len()).map(|_| None).collect();
        for group in order.chunk_by(|&a, &b| keys[a] == keys[b]) {
            let members: Vec<(Model, State<f64>)> = group.iter().map(|&i| variants[i].clone()).collect();
            let chunk = self.variants_per_chunk(&members, decimation);
            let mut results = Vec::with_capacity(members.len());
            // Steps per dispatch that the structure's invocations finish; a chunk that needed fewer
            // passes the number on to the next.
            let mut steps = self.steps_per_dispatch;
            for part in members.chunks(chunk.max(1)) {
                loop {
                    match self.run_chunk(part, base, time_step_s, decimation, steps, stream) {
                        Err(GpuError::Unwritten { .. }) if steps > 1 => steps /= 2,
                        result => {
                            results.extend(result?);
                            break;
                        }
                    }
                }
            }
            for (&i, r) in group.iter().zip(results) {
                out[i] = Some(r);
            }
        }
        Ok(out.into_iter().map(|r| r.expect("every variant ran")).collect())
    }

    /// The most variants that fit the device's largest storage binding and dispatch size.
    fn variants_per_chunk(&self, variants: &[(Model, State<f64>)], decimation: usize) -> usize {
        let Some((m, _)) = variants.first() else { return 1 };
        let channels = crate::solver::OutputLayout::channel_count(m.sensors.len(), m.channel_controllers());
        let samples = self.steps_per_dispatch / decimation.max(1) + 1;
        let params = m.dof_count() * (layout::LINK_FLOATS + 1)
            + m.contacts.len() * layout::CONTACT_FLOATS
            + m.controllers.len() * layout::CONTROLLER_FLOATS
            + m.head_in_space.len()
            + 3 * m.sensors.len();
        let work = layout::work_slots(m.dof_count(), m.contacts.len(), m.controllers.len(), 3 * m.sensors.len());
        // The largest per-variant share of any one binding: frames, the parameter vector or the workspace.
        let per_variant = 4 * (channels * samples).max(params).max(work) as u64;
        let by_buffer = (self.limits.max_storage_buffer_binding_size / per_variant).max(1) as usize;
        let by_dispatch = self.limits.max_compute_workgroups_per_dimension as usize * self.workgroup_size as usize;
        variants.len().min(by_buffer).min(by_dispatch).min(self.max_variants_per_chunk)
    }

    fn run_chunk(
        &self,
        variants: &[(Model, State<f64>)],
        base: &[BaseMotion<f64>],
        h: f64,
        decimation: usize,
        steps_per_dispatch: usize,
        stream: Option<&StreamPlan>,
    ) -> Result<Vec<Recording>, GpuError> {
        use wgpu::util::DeviceExt;
        let dynamics: Vec<Dynamics<f32>> = variants.iter().map(|(m, _)| Dynamics::new(m)).collect();
        let initials: Vec<&State<f64>> = variants.iter().map(|(_, s)| s).collect();
        let nominals: Vec<&[f64]> = variants.iter().map(|(m, _)| m.nominal_q.as_slice()).collect();
        let sample_interval_s = h * decimation as f64;
        // The streamed signals this structure has (a model without the sensor has none of its signals).
        let sensors = &variants[0].0.sensors;
        let mut streamed = Vec::new();
        let mut reduced = Vec::new();
        for signal in stream.map_or(&[][..], |p| &p.signals) {
            let Some(sensor) = sensors.iter().position(|s| s.name == signal.sensor) else { continue };
            let filter = WeightingFilter::design(signal.weighting, 1.0 / sample_interval_s)
                .map_err(|message| GpuError::Run { message: format!("streamed {}: {message}", signal.sensor) })?;
            reduced.push(ReducedSignal { sensor, axis: signal.axis, coefficients: pack_coefficients(&filter) });
            streamed.push(signal);
        }
        let packed = layout::pack(&dynamics, &initials, &nominals, &reduced)?;
        let d0 = &dynamics[0];
        let pipeline = &self.pipeline;
        let nv = variants.len();
        let nch = packed.header.n_channels as usize;
        let range = PlausibleRange::default();
        let steps_total = base.len().saturating_sub(1);
        let spd = steps_per_dispatch.min(steps_total.max(1));
        let max_samples = spd / decimation + 1;
        let d = &self.device;
        let scope = d.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = d.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        // Buffer sizes are rounded up to whole 16-byte blocks plus one: a precaution taken while chasing
        // lavapipe's unwritten frames, whose cause turned out to be the steps per dispatch (see `new`).
        let storage = |label: &str, bytes: &[u8], extra: wgpu::BufferUsages| {
            let mut contents = bytes.to_vec();
            contents.resize(bytes.len().div_ceil(16) * 16 + 16, 0);
            d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: &contents,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | extra,
            })
        };
        let header_buf = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("header"),
            size: std::mem::size_of::<layout::Header>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let topo_buf = storage("topology", bytemuck::cast_slice(&packed.topology), wgpu::BufferUsages::empty());
        let param_buf = storage("params", bytemuck::cast_slice(&packed.params), wgpu::BufferUsages::empty());
        let base_buf = storage("base", &vec![0u8; 4 * BASE_FLOATS * (spd + 1)], wgpu::BufferUsages::empty());
        let state_buf = storage("state", bytemuck::cast_slice(&packed.state), wgpu::BufferUsages::COPY_SRC);
        // The kernel writes every workspace slot before it reads it; wgpu zero-fills the buffer.
        let (n, nk, nc) = (d0.links.len(), d0.contacts.len(), d0.controllers.len());
        let work_slots = layout::work_slots(n, nk, nc, reduced.len());
        let work_buf = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("work"),
            size: (4 * work_slots * nv).max(16) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        // The accumulators of the streamed signals: the last slots of the workspace.
        let reduced_offset = 4 * (layout::reduction_slot(n, nk, nc) * nv) as u64;
        let reduced_bytes = (4 * reduced.len() * ACC_FLOATS * nv) as u64;
        let frame_floats = if self.record_frames { max_samples * nch * nv } else { 4 };
        // Two sets of output and readback buffers: the host reads one dispatch's samples while the
        // device runs the next.
        let frames_bufs = [0, 1].map(|_| storage("frames", &vec![0u8; 4 * frame_floats], wgpu::BufferUsages::COPY_SRC));
        let status_bytes = 4 * STATUS_FLOATS * nv;
        let status_buf = storage("status", &vec![0u8; status_bytes], wgpu::BufferUsages::COPY_SRC);
        let read_buf = |label: &str, size: u64| {
            d.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let frames_reads = [0, 1].map(|_| read_buf("frames readback", 4 * frame_floats as u64));
        let status_reads = [0, 1].map(|_| read_buf("status readback", status_bytes as u64));
        let state_read = read_buf("state readback", 4 * packed.state.len() as u64);
        let reduced_read = read_buf("streamed readback", reduced_bytes.max(16));
        let window = stream.map_or(0..0, |p| p.samples.clone());
        let binds = [0, 1].map(|k| {
            d.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("step"),
                layout: &pipeline.get_bind_group_layout(0),
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: header_buf.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: topo_buf.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 2, resource: param_buf.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 3, resource: base_buf.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 4, resource: state_buf.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 5, resource: frames_bufs[k].as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 6, resource: status_buf.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 7, resource: work_buf.as_entire_binding() },
                ],
            })
        });
        if let Some(e) = pollster::block_on(oom.pop()) {
            return Err(GpuError::Run { message: format!("out of memory allocating the batch of {nv} variants: {e}") });
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Run { message: e.to_string() });
        }
        let mut frames: Vec<Vec<Vec<f64>>> = vec![Vec::new(); nv];
        let mut failed: Vec<Option<f64>> = vec![None; nv];
        let mut input = Vec::new();
        let nan = vec![f32::NAN; frame_floats];
        // A dispatch whose samples are still to be read: (buffer set, first step, steps, samples, submission).
        let mut pending: Option<(usize, usize, usize, usize, wgpu::SubmissionIndex)> = None;
        let collect =
            |(set, first_step, steps, samples, index): (usize, usize, usize, usize, wgpu::SubmissionIndex),
             frames: &mut Vec<Vec<Vec<f64>>>,
             failed: &mut Vec<Option<f64>>|
             -> Result<(), GpuError> {
                use rayon::prelude::*;
                let status = self.read(&status_reads[set], index.clone())?;
                let out = if self.record_frames { self.read(&frames_reads[set], index)? } else { Vec::new() };
                let recorded = if self.record_frames { samples } else { 0 };
                // Every variant's samples out of the device layout, in parallel (at 16,384 variants a
                // dispatch brings back tens of millions of values).
                frames.par_iter_mut().zip(failed.par_iter_mut()).enumerate().try_for_each(|(v, (frames, failed))| {
                    if failed.is_some() {
                        return Ok(());
                    }
                    let flagged = status[STATUS_FLOATS * v] != 0.0;
                    let reached = status[STATUS_FLOATS * v + 2].to_bits() as usize;
                    if !flagged && reached != first_step + steps {
                        return Err(GpuError::Unwritten { variant: v, step: first_step, count: samples });
                    }
                    for j in 0..recorded {
                        let frame: Vec<f64> = (0..nch).map(|ch| out[(j * nch + ch) * nv + v] as f64).collect();
                        if frame[0].is_nan() {
                            if flagged {
                                break;
                            }
                            return Err(GpuError::Unwritten {
                                variant: v,
                                step: first_step + j * decimation,
                                count: samples - j,
                            });
                        }
                        frames.push(frame);
                    }
                    if flagged {
                        *failed = Some(status[STATUS_FLOATS * v + 1] as f64);
                    }
                    Ok(())
                })
            };
        let mut first_step = 0;
        let mut dispatch = 0;
        while first_step < steps_total {
            let set = dispatch % 2;
            let steps = spd.min(steps_total - first_step);
            let first_sample = first_step.div_ceil(decimation);
            let samples = (first_step..first_step + steps).filter(|s| s % decimation == 0).count();
            let header = layout::Header {
                steps: steps as u32,
                first_step: first_step as u32,
                first_sample: first_sample as u32,
                decimation: decimation as u32,
                time_step_s: h as f32,
                max_translation_m: range.max_translation_m as f32,
                max_rotation_rad: range.max_rotation_rad as f32,
                reduce_first_sample: window.start as u32,
                reduce_end_sample: window.end as u32,
                reduce_decay: (-sample_interval_s / RUNNING_RMS_TAU_S).exp() as f32,
                write_frames: u32::from(self.record_frames),
                ..packed.header
            };
            let samples_f32: Vec<f32> = base[first_step..=first_step + steps]
                .iter()
                .flat_map(|b| {
                    b.accel_mps2
                        .0
                        .into_iter()
                        .chain(b.ang_vel_radps.0)
                        .chain(b.ang_acc_radps2.0)
                        .chain(b.gravity_mps2.0)
                })
                .map(|v| v as f32)
                .collect();
            for s in (first_step..first_step + steps).filter(|s| s % decimation == 0) {
                input.push(base[s].input_row());
            }
            let scope = d.push_error_scope(wgpu::ErrorFilter::Validation);
            // Queue writes take effect in submission order: the dispatch still running keeps its inputs.
            self.queue.write_buffer(&header_buf, 0, bytemuck::bytes_of(&header));
            self.queue.write_buffer(&base_buf, 0, bytemuck::cast_slice(&samples_f32));
            // Outputs start as NaN, so that a kernel that wrote nothing cannot pass.
            if self.record_frames {
                self.queue.write_buffer(&frames_bufs[set], 0, bytemuck::cast_slice(&nan));
            }
            let mut encoder = d.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("step") });
            {
                let mut pass = encoder
                    .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("step"), timestamp_writes: None });
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, &binds[set], &[]);
                pass.dispatch_workgroups((nv as u32).div_ceil(self.workgroup_size), 1, 1);
            }
            if self.record_frames {
                encoder.copy_buffer_to_buffer(&frames_bufs[set], 0, &frames_reads[set], 0, 4 * frame_floats as u64);
            }
            encoder.copy_buffer_to_buffer(&status_buf, 0, &status_reads[set], 0, status_bytes as u64);
            let index = self.queue.submit([encoder.finish()]);
            if let Some(e) = pollster::block_on(scope.pop()) {
                return Err(GpuError::Run { message: e.to_string() });
            }
            if let Some(previous) = pending.replace((set, first_step, steps, samples, index)) {
                collect(previous, &mut frames, &mut failed)?;
            }
            first_step += steps;
            dispatch += 1;
        }
        if let Some(last) = pending.take() {
            collect(last, &mut frames, &mut failed)?;
        }
        let mut encoder = d.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("state") });
        encoder.copy_buffer_to_buffer(&state_buf, 0, &state_read, 0, 4 * packed.state.len() as u64);
        if reduced_bytes > 0 {
            encoder.copy_buffer_to_buffer(&work_buf, reduced_offset, &reduced_read, 0, reduced_bytes);
        }
        let index = self.queue.submit([encoder.finish()]);
        let state = self.read(&state_read, index.clone())?;
        let accumulators = if reduced_bytes > 0 { self.read(&reduced_read, index)? } else { Vec::new() };
        // Samples the window holds of what was recorded.
        let recorded = steps_total.div_ceil(decimation);
        let window_samples = window.end.min(recorded).saturating_sub(window.start);
        Ok((0..nv)
            .map(|v| {
                let get = |slot: usize| state[slot * nv + v] as f64;
                let final_state = State {
                    q: (0..n).map(get).collect(),
                    qd: (0..n).map(|i| get(n + i)).collect(),
                    z: (0..nc).map(|k| get(2 * n + k)).collect(),
                    anchors: (0..nk)
                        .map(|k| {
                            let o = 2 * n + nc + 3 * k;
                            crate::math::Vec3([get(o), get(o + 1), get(o + 2)])
                        })
                        .collect(),
                };
                let recorded = std::mem::take(&mut frames[v]);
                let streamed = if failed[v].is_some() || window_samples == 0 {
                    Vec::new()
                } else {
                    streamed
                        .iter()
                        .enumerate()
                        .map(|(s, signal)| StreamedStats {
                            sensor: signal.sensor.clone(),
                            axis: signal.axis,
                            stats: StreamStats::from_slots(
                                |k| accumulators[(s * ACC_FLOATS + k) * nv + v] as f64,
                                window_samples,
                                sample_interval_s,
                            ),
                        })
                        .collect()
                };
                Recording {
                    sample_interval_s,
                    input: input[..recorded.len()].to_vec(),
                    frames: recorded,
                    status: match failed[v] {
                        None => VariantStatus::Ok,
                        Some(time_s) => VariantStatus::Unstable {
                            time_s,
                            reason: "the state became non-finite or left the plausible range (GPU)".into(),
                        },
                    },
                    final_state,
                    streamed,
                }
            })
            .collect())
    }

    fn read(&self, buffer: &wgpu::Buffer, submission: wgpu::SubmissionIndex) -> Result<Vec<f32>, GpuError> {
        read_buffer(&self.device, buffer, submission)
    }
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
        bytemuck::cast_slice::<u8, f32>(&view).to_vec()
    };
    buffer.unmap();
    Ok(data)
}
