//! One chunk of a GPU batch, in named steps: the signals the kernel accumulates
//! ([`streamed_signals`]), the device buffers and bind groups ([`BatchBuffers::new`]), the dispatches
//! of the time steps with the host reading one dispatch's samples while the device runs the next
//! ([`ChunkDevice::dispatch_all`], `collect`), and the final state, streamed statistics and
//! recordings out of the device layout ([`ChunkDevice::unpack`]).

use super::device::{GpuError, read_buffer};
use super::layout::{self, BASE_FLOATS, PackedBatch, ReducedSignal, STATUS_FLOATS, StateLayout, binding};
use crate::excitation::BaseMotion;
use crate::metrics::iso2631::RUNNING_RMS_TAU_S;
use crate::metrics::reduction::{MOMENT_FLOATS, MomentSums, Reduced, ReducedSpectra};
use crate::metrics::streaming::{ACC_FLOATS, StreamPlan, StreamSignal, StreamStats, StreamedStats, pack_coefficients};
use crate::metrics::weighting::WeightingFilter;
use crate::solver::dynamics::Dynamics;
use crate::solver::integrate::{PlausibleRange, Recording, VariantStatus};
use crate::solver::reduce;
use realfft::num_complex::Complex;
use wgpu::util::DeviceExt;

/// What a chunk runs on: the device, its queue and the stepping pipeline (borrowed from `GpuContext`).
pub(super) struct ChunkDevice<'a> {
    pub device: &'a wgpu::Device,
    pub queue: &'a wgpu::Queue,
    pub pipeline: &'a wgpu::ComputePipeline,
    /// Invocations (variants) per workgroup.
    pub workgroup_size: u32,
    /// Whether the frames are recorded and read back.
    pub record_frames: bool,
}

/// The sizes and rates every dispatch of a chunk shares.
pub(super) struct ChunkShape {
    pub n_variants: usize,
    pub n_channels: usize,
    /// Where a variant's state lives in the state buffer.
    pub state: StateLayout,
    pub decimation: usize,
    pub time_step_s: f64,
    pub sample_interval_s: f64,
    /// Time steps of the whole run, and per dispatch.
    pub steps_total: usize,
    pub steps_per_dispatch: usize,
    /// The recorded samples the streamed signals accumulate over.
    pub window: std::ops::Range<usize>,
    /// Where the reductions lie in the workspace.
    pub work: layout::WorkLayout,
}

impl ChunkShape {
    /// Samples one dispatch records at most.
    fn max_samples(&self) -> usize {
        self.steps_per_dispatch / self.decimation + 1
    }
}

/// The signals of `stream` that a structure with `sensors` has (a model without the sensor has none of
/// its signals), and their filters in the kernel's layout at `sample_interval_s`.
fn streamed_signals<'a>(
    stream: Option<&'a StreamPlan>,
    sensors: &[crate::model::Sensor],
    sample_interval_s: f64,
) -> Result<(Vec<&'a StreamSignal>, Vec<ReducedSignal>), GpuError> {
    let mut streamed = Vec::new();
    let mut reduced = Vec::new();
    for signal in stream.map_or(&[][..], |p| &p.signals) {
        let Some(sensor) = sensors.iter().position(|s| s.name == signal.sensor) else { continue };
        let filter = WeightingFilter::design(signal.weighting, 1.0 / sample_interval_s)
            .map_err(|message| GpuError::Run { message: format!("streamed {}: {message}", signal.sensor) })?;
        reduced.push(ReducedSignal { sensor, axis: signal.axis, coefficients: pack_coefficients(&filter) });
        streamed.push(signal);
    }
    Ok((streamed, reduced))
}

/// The device buffers of one chunk: inputs, the workspace, two sets of output and readback buffers
/// (the host reads one dispatch's samples while the device runs the next), and their bind groups.
pub(super) struct BatchBuffers {
    header: wgpu::Buffer,
    base: wgpu::Buffer,
    state: wgpu::Buffer,
    work: wgpu::Buffer,
    frames: [wgpu::Buffer; 2],
    status: wgpu::Buffer,
    frames_reads: [wgpu::Buffer; 2],
    status_reads: [wgpu::Buffer; 2],
    state_read: wgpu::Buffer,
    reduced_read: wgpu::Buffer,
    binds: [wgpu::BindGroup; 2],
    frame_floats: usize,
    status_bytes: usize,
    state_floats: usize,
    /// Where the streamed signals' accumulators start in the workspace, and their size (bytes).
    reduced_offset: u64,
    reduced_bytes: u64,
}

impl BatchBuffers {
    /// Allocates and binds the buffers of `packed` for a chunk of `shape` with `n_reduced` streamed
    /// signals; an allocation the device refuses is an error, not a panic.
    pub fn new(ctx: &ChunkDevice, packed: &PackedBatch, shape: &ChunkShape) -> Result<BatchBuffers, GpuError> {
        let d = ctx.device;
        let nv = shape.n_variants;
        let scope = d.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = d.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let storage = |label: &str, bytes: &[u8], extra| storage_buffer(d, label, bytes, extra);
        let none = wgpu::BufferUsages::empty();
        let header = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("header"),
            size: std::mem::size_of::<layout::Header>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let topology = storage("topology", bytemuck::cast_slice(&packed.topology), none);
        let params = storage("params", bytemuck::cast_slice(&packed.params), none);
        let base = storage("base", &vec![0u8; 4 * BASE_FLOATS * (shape.steps_per_dispatch + 1)], none);
        let state = storage("state", bytemuck::cast_slice(&packed.state), wgpu::BufferUsages::COPY_SRC);
        // The kernel writes every workspace slot before it reads it; wgpu zero-fills the buffer.
        let work = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("work"),
            size: (4 * shape.work.total * nv).max(16) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        // The accumulators: the last slots of the workspace.
        let read_back = shape.work.read_back();
        let reduced_offset = 4 * (read_back.start * nv) as u64;
        let reduced_bytes = (4 * read_back.len() * nv) as u64;
        // Without kept frames the kernel writes each sample's frame to slot 0, for its reductions.
        let samples = if ctx.record_frames { shape.max_samples() } else { 1 };
        let frame_floats = samples * shape.n_channels * nv;
        let frames = [0, 1].map(|_| storage("frames", &vec![0u8; 4 * frame_floats], wgpu::BufferUsages::COPY_SRC));
        let status_bytes = 4 * STATUS_FLOATS * nv;
        let status = storage("status", &vec![0u8; status_bytes], wgpu::BufferUsages::COPY_SRC);
        let read_buf = |label: &str, size: u64| readback_buffer(d, label, size);
        let frames_reads = [0, 1].map(|_| read_buf("frames readback", 4 * frame_floats as u64));
        let status_reads = [0, 1].map(|_| read_buf("status readback", status_bytes as u64));
        let state_read = read_buf("state readback", 4 * packed.state.len() as u64);
        let reduced_read = read_buf("streamed readback", reduced_bytes.max(16));
        let binds = [0, 1].map(|k| {
            bind_group(
                ctx,
                [
                    ("header", &header),
                    ("topology", &topology),
                    ("params", &params),
                    ("base", &base),
                    ("state", &state),
                    ("frames", &frames[k]),
                    ("status", &status),
                    ("work", &work),
                ],
            )
        });
        if let Some(e) = pollster::block_on(oom.pop()) {
            return Err(GpuError::Run { message: format!("out of memory allocating the batch of {nv} variants: {e}") });
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Run { message: e.to_string() });
        }
        Ok(BatchBuffers {
            header,
            base,
            state,
            work,
            frames,
            status,
            frames_reads,
            status_reads,
            state_read,
            reduced_read,
            binds,
            frame_floats,
            status_bytes,
            state_floats: packed.state.len(),
            reduced_offset,
            reduced_bytes,
        })
    }
}

/// A storage buffer holding `bytes`, rounded up to whole 16-byte blocks plus one: a precaution taken
/// while chasing lavapipe's unwritten frames, whose cause turned out to be the steps per dispatch
/// (`GpuContext::with_workgroup_size`).
fn storage_buffer(d: &wgpu::Device, label: &str, bytes: &[u8], extra: wgpu::BufferUsages) -> wgpu::Buffer {
    let mut contents = bytes.to_vec();
    contents.resize(bytes.len().div_ceil(16) * 16 + 16, 0);
    d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: &contents,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | extra,
    })
}

/// A buffer the host maps to read `size` bytes back.
fn readback_buffer(d: &wgpu::Device, label: &str, size: u64) -> wgpu::Buffer {
    d.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The stepping kernel's bind group over `buffers`, each bound where `BINDINGS` names it.
fn bind_group(ctx: &ChunkDevice, buffers: [(&str, &wgpu::Buffer); 8]) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = buffers
        .iter()
        .map(|(name, buffer)| wgpu::BindGroupEntry { binding: binding(name), resource: buffer.as_entire_binding() })
        .collect();
    ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("step"),
        layout: &ctx.pipeline.get_bind_group_layout(0),
        entries: &entries,
    })
}

/// A dispatch whose samples are still to be read.
struct PendingDispatch {
    set: usize,
    first_step: usize,
    steps: usize,
    samples: usize,
    index: wgpu::SubmissionIndex,
}

/// What the dispatches brought back: per variant its frames and, if it went unstable, when (s); the
/// seat input at every recorded sample.
pub(super) struct Collected {
    pub frames: Vec<Vec<Vec<f64>>>,
    pub failed: Vec<Option<f64>>,
    pub input: Vec<[f64; 6]>,
}

impl ChunkDevice<'_> {
    /// Runs every dispatch of the chunk through the seat motion `base`, reading each one's samples
    /// while the next runs.
    pub(super) fn dispatch_all(
        &self,
        packed: &PackedBatch,
        bufs: &BatchBuffers,
        shape: &ChunkShape,
        base: &[BaseMotion<f64>],
    ) -> Result<Collected, GpuError> {
        let nv = shape.n_variants;
        let decimation = shape.decimation;
        let range = PlausibleRange::default();
        let mut out = Collected { frames: vec![Vec::new(); nv], failed: vec![None; nv], input: Vec::new() };
        let nan = vec![f32::NAN; bufs.frame_floats];
        let mut pending: Option<PendingDispatch> = None;
        let (mut first_step, mut dispatch) = (0, 0);
        while first_step < shape.steps_total {
            let set = dispatch % 2;
            let steps = shape.steps_per_dispatch.min(shape.steps_total - first_step);
            let samples = (first_step..first_step + steps).filter(|s| s % decimation == 0).count();
            let header = layout::Header {
                steps: steps as u32,
                first_step: first_step as u32,
                first_sample: first_step.div_ceil(decimation) as u32,
                decimation: decimation as u32,
                time_step_s: shape.time_step_s as f32,
                max_translation_m: range.max_translation_m as f32,
                max_rotation_rad: range.max_rotation_rad as f32,
                reduce_first_sample: shape.window.start as u32,
                reduce_end_sample: shape.window.end as u32,
                reduce_decay: (-shape.sample_interval_s / RUNNING_RMS_TAU_S).exp() as f32,
                write_frames: u32::from(self.record_frames),
                ..packed.header
            };
            for s in (first_step..first_step + steps).filter(|s| s % decimation == 0) {
                out.input.push(base[s].input_row());
            }
            let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
            // Queue writes take effect in submission order: the dispatch still running keeps its inputs.
            self.queue.write_buffer(&bufs.header, 0, bytemuck::bytes_of(&header));
            self.queue.write_buffer(
                &bufs.base,
                0,
                bytemuck::cast_slice(&layout::pack_base(&base[first_step..=first_step + steps])),
            );
            // Outputs start as NaN, so that a kernel that wrote nothing cannot pass.
            if self.record_frames {
                self.queue.write_buffer(&bufs.frames[set], 0, bytemuck::cast_slice(&nan));
            }
            let index = self.submit_dispatch(bufs, set, nv);
            if let Some(e) = pollster::block_on(scope.pop()) {
                return Err(GpuError::Run { message: e.to_string() });
            }
            // Without frames only the last dispatch's status is read (the kernel's step word moves on
            // only from the previous dispatch's), so the readback does not grow with the record; the
            // host still waits now and then, so that queued dispatches stay bounded.
            let last = first_step + steps == shape.steps_total;
            if self.record_frames || last {
                if let Some(previous) = pending.replace(PendingDispatch { set, first_step, steps, samples, index }) {
                    self.collect(bufs, shape, previous, &mut out)?;
                }
            } else if dispatch % 64 == 63 {
                self.device
                    .poll(wgpu::PollType::Wait { submission_index: Some(index), timeout: None })
                    .map_err(|e| GpuError::Run { message: format!("waiting for the device: {e}") })?;
            }
            first_step += steps;
            dispatch += 1;
        }
        if let Some(last) = pending.take() {
            self.collect(bufs, shape, last, &mut out)?;
        }
        Ok(out)
    }

    /// Encodes and submits one dispatch on buffer set `set`, with the copies of its outputs into the
    /// readback buffers.
    fn submit_dispatch(&self, bufs: &BatchBuffers, set: usize, nv: usize) -> wgpu::SubmissionIndex {
        let mut encoder = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("step") });
        {
            let mut pass = encoder
                .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("step"), timestamp_writes: None });
            pass.set_pipeline(self.pipeline);
            pass.set_bind_group(0, &bufs.binds[set], &[]);
            pass.dispatch_workgroups((nv as u32).div_ceil(self.workgroup_size), 1, 1);
        }
        if self.record_frames {
            encoder.copy_buffer_to_buffer(
                &bufs.frames[set],
                0,
                &bufs.frames_reads[set],
                0,
                4 * bufs.frame_floats as u64,
            );
        }
        encoder.copy_buffer_to_buffer(&bufs.status, 0, &bufs.status_reads[set], 0, bufs.status_bytes as u64);
        self.queue.submit([encoder.finish()])
    }

    /// Reads a finished dispatch's status and samples into `out`: every variant's samples out of the
    /// device layout, in parallel (at 16,384 variants a dispatch brings back tens of millions of
    /// values). A variant that neither finished the dispatch nor was flagged unstable is an
    /// `Unwritten` error (`run` retries with fewer steps per dispatch).
    fn collect(
        &self,
        bufs: &BatchBuffers,
        shape: &ChunkShape,
        p: PendingDispatch,
        out: &mut Collected,
    ) -> Result<(), GpuError> {
        use rayon::prelude::*;
        let (nv, nch) = (shape.n_variants, shape.n_channels);
        let status = self.read(&bufs.status_reads[p.set], p.index.clone())?;
        let frames_out = if self.record_frames { self.read(&bufs.frames_reads[p.set], p.index)? } else { Vec::new() };
        let recorded = if self.record_frames { p.samples } else { 0 };
        let offset = |name: &str| layout::field_offset(layout::STATUS_RECORD, name);
        let (flag, failed_at, reached_at) =
            (offset("STATUS_FLAG"), offset("STATUS_FAILED_AT"), offset("STATUS_REACHED"));
        out.frames.par_iter_mut().zip(out.failed.par_iter_mut()).enumerate().try_for_each(|(v, (frames, failed))| {
            if failed.is_some() {
                return Ok(());
            }
            let word = |field: usize| status[STATUS_FLOATS * v + field];
            let flagged = word(flag) != 0.0;
            let reached = word(reached_at).to_bits() as usize;
            if !flagged && reached != p.first_step + p.steps {
                return Err(GpuError::Unwritten { variant: v, step: p.first_step, count: p.samples });
            }
            for j in 0..recorded {
                let frame: Vec<f64> = (0..nch).map(|ch| frames_out[(j * nch + ch) * nv + v] as f64).collect();
                if frame[0].is_nan() {
                    if flagged {
                        break;
                    }
                    return Err(GpuError::Unwritten {
                        variant: v,
                        step: p.first_step + j * shape.decimation,
                        count: p.samples - j,
                    });
                }
                frames.push(frame);
            }
            if flagged {
                *failed = Some(word(failed_at) as f64);
            }
            Ok(())
        })
    }

    fn read(&self, buffer: &wgpu::Buffer, submission: wgpu::SubmissionIndex) -> Result<Vec<f32>, GpuError> {
        read_buffer(self.device, buffer, submission)
    }

    /// Reads the final states and the accumulators back, and assembles each variant's recording.
    pub(super) fn unpack(
        &self,
        bufs: &BatchBuffers,
        shape: &ChunkShape,
        reductions: &ChunkReductions,
        mut collected: Collected,
    ) -> Result<Vec<Recording>, GpuError> {
        let nv = shape.n_variants;
        let mut encoder = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("state") });
        encoder.copy_buffer_to_buffer(&bufs.state, 0, &bufs.state_read, 0, 4 * bufs.state_floats as u64);
        if bufs.reduced_bytes > 0 {
            encoder.copy_buffer_to_buffer(&bufs.work, bufs.reduced_offset, &bufs.reduced_read, 0, bufs.reduced_bytes);
        }
        let index = self.queue.submit([encoder.finish()]);
        let state = self.read(&bufs.state_read, index.clone())?;
        let accumulators = if bufs.reduced_bytes > 0 { self.read(&bufs.reduced_read, index)? } else { Vec::new() };
        // Slot `slot` of the workspace (one of the read-back ones) of variant `v`.
        let first = shape.work.read_back().start;
        let get = |slot: usize, v: usize| accumulators[(slot - first) * nv + v] as f64;
        // Samples the window holds of what was recorded.
        let recorded = shape.steps_total.div_ceil(shape.decimation);
        let window_samples = shape.window.end.min(recorded).saturating_sub(shape.window.start);
        Ok((0..nv)
            .map(|v| {
                let frames = std::mem::take(&mut collected.frames[v]);
                let ok = collected.failed[v].is_none();
                let streamed = if !ok || window_samples == 0 {
                    Vec::new()
                } else {
                    reductions
                        .streamed
                        .iter()
                        .enumerate()
                        .map(|(s, signal)| StreamedStats {
                            sensor: signal.sensor.clone(),
                            axis: signal.axis,
                            stats: StreamStats::from_slots(
                                |k| get(shape.work.streamed + s * ACC_FLOATS + k, v),
                                window_samples,
                                shape.sample_interval_s,
                            ),
                        })
                        .collect()
                };
                Recording {
                    sample_interval_s: shape.sample_interval_s,
                    input: collected.input[..frames.len()].to_vec(),
                    frames,
                    status: match collected.failed[v] {
                        None => VariantStatus::Ok,
                        Some(time_s) => VariantStatus::Unstable {
                            time_s,
                            reason: "the state became non-finite or left the plausible range (GPU)".into(),
                        },
                    },
                    final_state: shape.state.unpack(&state, nv, v),
                    streamed,
                    reduced: (ok && reductions.asked)
                        .then(|| unpack_reduced(&reductions.kernel, &shape.work, window_samples, &|slot| get(slot, v))),
                }
            })
            .collect())
    }
}

/// What a chunk's kernel reduces: the streamed signals (as asked for) and the structure's spectra and
/// moments; `asked` says whether the plan asked for spectra or moments (the recordings then carry a
/// `Reduced`).
pub(super) struct ChunkReductions<'a> {
    pub streamed: Vec<&'a StreamSignal>,
    pub kernel: layout::KernelReductions,
    pub asked: bool,
}

/// What `stream` asks a chunk of `model`'s structure to reduce over a record of `recorded` samples
/// at `sample_interval_s`: the streamed signals its sensors have, the spectral channels and moments
/// resolved to its channels (`solver::reduce`).
pub(super) fn chunk_reductions<'a>(
    stream: Option<&'a StreamPlan>,
    model: &crate::model::Model,
    sample_interval_s: f64,
    recorded: usize,
) -> Result<ChunkReductions<'a>, GpuError> {
    let (streamed, signals) = streamed_signals(stream, &model.sensors, sample_interval_s)?;
    let spectra = stream.and_then(|p| p.spectra.as_ref()).and_then(|s| {
        Some(layout::KernelSpectra {
            input_axis: s.input_axis,
            start_sample: s.start_sample,
            grid: reduce::segment_grid(s, recorded)?,
            bins: s.bins.clone(),
            channels: reduce::stream_spectrum_channels(model, s).iter().map(|c| c.channel).collect(),
        })
    });
    let moments = match stream {
        Some(p) if p.moments => reduce::moment_signals(&crate::solver::OutputLayout::new(model)),
        _ => Vec::new(),
    };
    let asked = stream.is_some_and(|p| p.moments || p.spectra.is_some());
    Ok(ChunkReductions { streamed, kernel: layout::KernelReductions { signals, spectra, moments }, asked })
}

/// A variant's spectra and moments out of its workspace slots (`slot(k)` is slot k).
fn unpack_reduced(
    r: &layout::KernelReductions,
    work: &layout::WorkLayout,
    window_samples: usize,
    slot: &dyn Fn(usize) -> f64,
) -> Reduced {
    let spectra = r.spectra.as_ref().map(|s| {
        let (b, c) = (s.bins.len(), s.channels.len());
        ReducedSpectra {
            bins: s.bins.clone(),
            segment_len: s.grid.segment_len,
            segments: s.grid.segments,
            pxx: (0..b).map(|j| slot(work.spec_pxx + j)).collect(),
            pyy: (0..c).map(|k| (0..b).map(|j| slot(work.spec_pyy + k * b + j)).collect()).collect(),
            pxy: (0..c)
                .map(|k| {
                    (0..b)
                        .map(|j| {
                            let at = work.spec_pxy + 2 * (k * b + j);
                            Complex::new(slot(at), slot(at + 1))
                        })
                        .collect()
                })
                .collect(),
        }
    });
    let moments = (0..r.moments.len())
        .map(|i| MomentSums::from_slots(|k| slot(work.moments + i * MOMENT_FLOATS + k), window_samples))
        .collect();
    Reduced { spectra, moments }
}

/// The shape of a chunk of `n_variants` of the structure of `d0`, packed as `packed`; `steps` are the
/// run's time steps and those of one dispatch.
pub(super) fn chunk_shape(
    d0: &Dynamics<f32>,
    n_variants: usize,
    packed: &PackedBatch,
    steps: (usize, usize),
    time_step_s: f64,
    decimation: usize,
    (window, reductions): (std::ops::Range<usize>, &layout::KernelReductions),
) -> ChunkShape {
    let (steps_total, steps_per_dispatch) = steps;
    ChunkShape {
        n_variants,
        n_channels: packed.header.n_channels as usize,
        state: StateLayout { links: d0.links.len(), controllers: d0.controllers.len(), contacts: d0.contacts.len() },
        decimation,
        time_step_s,
        sample_interval_s: time_step_s * decimation as f64,
        steps_total,
        steps_per_dispatch,
        window,
        work: layout::WorkLayout::new(d0.links.len(), d0.contacts.len(), d0.controllers.len(), reductions.sizes()),
    }
}
