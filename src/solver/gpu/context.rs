//! wgpu context: adapters, the compute pipeline, and running a batch through the kernel in chunks of
//! time steps (and of variants, where a batch exceeds the device's buffer or dispatch limits).

use super::chunk::{BatchBuffers, ChunkDevice, chunk_reductions, chunk_shape};
use super::device::GpuError;
use super::layout;
use super::select;
use crate::excitation::BaseMotion;
use crate::metrics::streaming::StreamPlan;
use crate::model::Model;
use crate::solver::dynamics::{Dynamics, group_by_structure};
use crate::solver::integrate::Recording;
use crate::solver::request::BatchRequest;
use crate::solver::state::State;

/// Which adapter a GPU run asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdapterChoice {
    /// A real GPU: CPU-type adapters (Mesa lavapipe, which a container without the NVIDIA Vulkan
    /// driver hands out) are refused.
    Gpu,
    /// The software Vulkan adapter (Mesa lavapipe): the kernels on the CPU, for tests.
    Software,
}

/// One adapter as `ridesweep info` lists it.
#[derive(Clone, Debug)]
pub struct AdapterSummary {
    pub name: String,
    pub device_type: wgpu::DeviceType,
    pub backend: wgpu::Backend,
    pub driver: String,
    /// What adapter selection reads of it (name, CPU type, PCI bus id).
    pub facts: select::AdapterFacts,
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
                facts: select::AdapterFacts::from(&info),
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

/// An opened adapter: its description, limits, device and queue, and the line that says why it was
/// picked where a selection rule chose it (`--adapter`, `CUDA_VISIBLE_DEVICES`).
pub type OpenedDevice = (wgpu::AdapterInfo, wgpu::Limits, wgpu::Device, wgpu::Queue, Option<String>);

/// Opens the adapter that fits `choice` (the first, or the one `--adapter` or the scheduler's
/// `CUDA_VISIBLE_DEVICES` names: `select`).
pub fn open_device(choice: AdapterChoice) -> Result<OpenedDevice, GpuError> {
    let adapters = pollster::block_on(instance().enumerate_adapters(wgpu::Backends::VULKAN));
    let facts: Vec<select::AdapterFacts> = adapters.iter().map(|a| select::AdapterFacts::from(&a.get_info())).collect();
    let software = choice == AdapterChoice::Software;
    let (index, why) = match select::choose(&facts, software) {
        Ok(Some(found)) => found,
        Err(message) => return Err(GpuError::Selection { message }),
        Ok(None) => {
            return Err(match facts.iter().find(|a| a.cpu) {
                Some(a) if !software => GpuError::CpuAdapterRefused { name: a.name.clone(), device_type: "Cpu".into() },
                _ if software => GpuError::NoAdapter { detail: " of CPU type (Mesa lavapipe)".into() },
                _ => GpuError::NoAdapter { detail: String::new() },
            });
        }
    };
    let picked = &facts[index];
    if picked.cpu != software {
        return Err(match software {
            false => GpuError::CpuAdapterRefused { name: picked.name.clone(), device_type: "Cpu".into() },
            true => GpuError::Selection {
                message: format!(
                    "--backend software-gpu runs on a CPU adapter, and \"{}\" is a GPU; give --backend gpu",
                    picked.name
                ),
            },
        });
    }
    let picked_because = why.map(|why| {
        let bus = if picked.pci_bus_id.is_empty() { String::new() } else { format!(" at {}", picked.pci_bus_id) };
        format!("adapter {index}: {}{bus}, from {why}", picked.name)
    });
    let adapter = adapters.into_iter().nth(index).expect("selected among them");
    let info = adapter.get_info();
    let limits = adapter.limits();
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("ridesweep"),
        required_limits: limits.clone(),
        ..Default::default()
    }))
    .map_err(|e| GpuError::Device { name: info.name.clone(), message: e.to_string() })?;
    Ok((info, limits, device, queue, picked_because))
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
    /// Why this adapter was picked, where a selection rule chose it (the runner's note says it).
    pub picked_because: Option<String>,
}

impl GpuContext {
    /// Opens the first adapter that fits `choice`.
    pub fn new(choice: AdapterChoice) -> Result<Self, GpuError> {
        Self::with_workgroup_size(choice, layout::WORKGROUP_SIZE)
    }

    /// Opens the first adapter that fits `choice`, with a kernel of `workgroup_size` invocations per
    /// workgroup (at most the device's limit).
    pub fn with_workgroup_size(choice: AdapterChoice, workgroup_size: u32) -> Result<Self, GpuError> {
        let (info, limits, device, queue, picked_because) = open_device(choice)?;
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
            picked_because,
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
        let step = crate::solver::StepSettings { time_step_s, decimation, integrator: crate::solver::Integrator::Rk4 };
        self.run_request(&BatchRequest { variants, base, step, stream, frames: true })
    }

    /// Runs `request`: as [`GpuContext::run`], with the frames read back only where the request asks
    /// for them (and `record_frames` allows), and the spectra and moments of its `stream` reduced in
    /// the kernel (`Recording::reduced`).
    pub fn run_request(&self, request: &BatchRequest) -> Result<Vec<Recording>, GpuError> {
        if request.step.integrator != crate::solver::integrate::Integrator::Rk4 {
            return Err(GpuError::Integrator { integrator: request.step.integrator.name() });
        }
        let variants = request.variants;
        // Variants of one structure share a batch (the kernel reads one topology); results come back
        // in input order.
        let mut out: Vec<Option<Recording>> = (0..variants.len()).map(|_| None).collect();
        for group in group_by_structure(variants.iter().map(|(m, _)| m)) {
            let members: Vec<(Model, State<f64>)> = group.iter().map(|&i| variants[i].clone()).collect();
            let chunk = self.variants_per_chunk(&members, request)?;
            let mut results = Vec::with_capacity(members.len());
            // Steps per dispatch that the structure's invocations finish; a chunk that needed fewer
            // passes the number on to the next.
            let mut steps = self.steps_per_dispatch;
            for part in members.chunks(chunk.max(1)) {
                loop {
                    match self.run_chunk(part, request, steps) {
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
    fn variants_per_chunk(&self, variants: &[(Model, State<f64>)], request: &BatchRequest) -> Result<usize, GpuError> {
        let Some((m, _)) = variants.first() else { return Ok(1) };
        let decimation = request.step.decimation.max(1);
        let channels = crate::solver::OutputLayout::channel_count(m.sensors.len(), m.channel_controllers());
        let samples = if self.record_frames && request.frames { self.steps_per_dispatch / decimation + 1 } else { 1 };
        let params = m.dof_count() * (layout::LINK_FLOATS + 1)
            + m.contacts.len() * layout::CONTACT_FLOATS
            + m.controllers.len() * layout::CONTROLLER_FLOATS
            + m.head_in_space.len()
            + 3 * m.sensors.len();
        let recorded = request.base.len().saturating_sub(1).div_ceil(decimation);
        let interval = request.step.time_step_s * decimation as f64;
        let reductions = chunk_reductions(request.stream, m, interval, recorded)?;
        let sizes = reductions.kernel.sizes();
        let work = layout::WorkLayout::new(m.dof_count(), m.contacts.len(), m.controllers.len(), sizes).total;
        // The largest per-variant share of any one binding: frames, the parameter vector or the workspace.
        let per_variant = 4 * (channels * samples).max(params).max(work) as u64;
        let by_buffer = (self.limits.max_storage_buffer_binding_size / per_variant).max(1) as usize;
        let by_dispatch = self.limits.max_compute_workgroups_per_dimension as usize * self.workgroup_size as usize;
        Ok(variants.len().min(by_buffer).min(by_dispatch).min(self.max_variants_per_chunk))
    }

    /// Runs one chunk (variants of one structure, within the device's limits) through `base`, with
    /// `steps_per_dispatch` time steps per dispatch.
    fn run_chunk(
        &self,
        variants: &[(Model, State<f64>)],
        request: &BatchRequest,
        steps_per_dispatch: usize,
    ) -> Result<Vec<Recording>, GpuError> {
        let BatchRequest { base, step, stream, .. } = *request;
        let (h, decimation) = (step.time_step_s, step.decimation);
        let dynamics: Vec<Dynamics<f32>> = variants.iter().map(|(m, _)| Dynamics::new(m)).collect();
        let initials: Vec<&State<f64>> = variants.iter().map(|(_, s)| s).collect();
        let nominals: Vec<&[f64]> = variants.iter().map(|(m, _)| m.nominal_q.as_slice()).collect();
        let steps_total = base.len().saturating_sub(1);
        let recorded = steps_total.div_ceil(decimation);
        let reductions = chunk_reductions(stream, &variants[0].0, h * decimation as f64, recorded)?;
        let packed = layout::pack(&dynamics, &initials, &nominals, &reductions.kernel)?;
        let steps = (steps_total, steps_per_dispatch.min(steps_total.max(1)));
        let window = stream.map_or(0..0, |p| p.samples.clone());
        let shape =
            chunk_shape(&dynamics[0], variants.len(), &packed, steps, h, decimation, (window, &reductions.kernel));
        let device = ChunkDevice {
            device: &self.device,
            queue: &self.queue,
            pipeline: &self.pipeline,
            workgroup_size: self.workgroup_size,
            record_frames: self.record_frames && request.frames,
        };
        let bufs = BatchBuffers::new(&device, &packed, &shape)?;
        let collected = device.dispatch_all(&packed, &bufs, &shape, base)?;
        device.unpack(&bufs, &shape, &reductions, collected)
    }
}
