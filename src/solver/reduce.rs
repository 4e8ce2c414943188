//! Which recorded channels a [`StreamPlan`]'s spectra and moments reduce for a model, and the
//! reduction of a recording's frames by the definitions of `metrics::reduction` (the CPU's path; the
//! GPU kernel reduces the same channels as it runs, `solver::gpu`).

use super::OutputLayout;
use super::channels::{SpectrumChannel, spectrum_channels};
use super::integrate::Recording;
use super::state::Quantity;
use crate::metrics::iso2631::WeightedChannel;
use crate::metrics::reduction::{MomentOp, MomentSums, Reduced, SegmentGrid, SegmentSpectra};
use crate::metrics::streaming::{SpectraStream, StreamPlan, StreamSignal, StreamStats, StreamedStats};
use crate::model::Model;

/// The channel of the seat pan's vertical force, whose mean, dynamic r.m.s. and minimum the metrics
/// report.
pub const SEAT_PAN_FORCE: &str = "seat_pan.force_z_n";

/// One actuated DOF's torque and rate channels.
#[derive(Clone, Debug, PartialEq)]
pub struct EffortChannel {
    pub torque: usize,
    pub rate: usize,
    pub dof: String,
    /// A rotational DOF (rate in rad/s): its ∫τ² counts in the total (N²·m²·s).
    pub rotational: bool,
}

/// Every actuated DOF with a recorded torque and rate, in channel order.
pub fn effort_channels(layout: &OutputLayout) -> Vec<EffortChannel> {
    layout
        .channels
        .iter()
        .enumerate()
        .filter(|(_, c)| c.quantity == Quantity::Torque)
        .filter_map(|(torque, c)| {
            let rate = layout.find(&c.source, Quantity::JointRate, 0)?;
            Some(EffortChannel {
                torque,
                rate,
                dof: c.source.clone(),
                rotational: layout.channels[rate].name.ends_with("_radps"),
            })
        })
        .collect()
}

/// One running moment: `op` of channels `a` and `b`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MomentSignal {
    pub a: usize,
    pub b: usize,
    pub op: MomentOp,
}

/// The moments of a model: the seat pan's force (when the model has the channel), then per actuated
/// DOF τ² and |τ·q̇| (`effort_channels` order).
pub fn moment_signals(layout: &OutputLayout) -> Vec<MomentSignal> {
    let mut out: Vec<MomentSignal> =
        layout.index(SEAT_PAN_FORCE).map(|a| MomentSignal { a, b: a, op: MomentOp::Value }).into_iter().collect();
    for e in effort_channels(layout) {
        out.push(MomentSignal { a: e.torque, b: e.torque, op: MomentOp::Square });
        out.push(MomentSignal { a: e.torque, b: e.rate, op: MomentOp::AbsProduct });
    }
    out
}

/// The spectral channels `spectra` reduces for `model` (`spectrum_channels` of its kept sensors).
pub fn stream_spectrum_channels(model: &Model, spectra: &SpectraStream) -> Vec<SpectrumChannel> {
    spectrum_channels(model, spectra.input_axis)
        .into_iter()
        .filter(|c| spectra.sensors.as_ref().is_none_or(|s| s.contains(&c.sensor)))
        .collect()
}

/// The segments of `spectra` over a record of `recorded` samples, if it holds one.
pub fn segment_grid(spectra: &SpectraStream, recorded: usize) -> Option<SegmentGrid> {
    SegmentGrid::welch(spectra.segment_len, recorded.checked_sub(spectra.start_sample)?)
}

/// `plan`'s spectra and moments of `recording` (of `model`) from its frames, as the kernel reduces
/// them while it runs.
pub fn reduce_frames(model: &Model, plan: &StreamPlan, recording: &Recording) -> Reduced {
    let mut reducer = FrameReducer::new(model, plan, recording.frames.len(), recording.sample_interval_s, false);
    for (sample, (frame, input)) in recording.frames.iter().zip(&recording.input).enumerate() {
        reducer.push(sample, frame, input);
    }
    reducer.finish().0
}

/// The spectra of a [`FrameReducer`]: the running segment sums of the seat input on `axis` and the
/// `channels`, over the `span` samples from `start`.
struct SpectraReducer {
    start: usize,
    span: usize,
    axis: usize,
    channels: Vec<usize>,
    outputs: Vec<f64>,
    running: SegmentSpectra,
}

/// `plan`'s reductions of one variant, fed one recorded frame at a time: what the CPU solver keeps
/// instead of the frames when a run asks for none, and what `reduce_frames` runs over kept ones. With
/// `weigh`, the ISO 2631-1 signals of `plan` too (`Recording::streamed`, as a GPU kernel streams them).
pub struct FrameReducer {
    spectra: Option<SpectraReducer>,
    window: std::ops::Range<usize>,
    moments: Vec<(MomentSignal, MomentSums)>,
    weighted: Vec<(StreamSignal, usize, WeightedChannel)>,
}

impl FrameReducer {
    /// The reducer of `model`'s frames for a record of `recorded` samples at `sample_interval_s`.
    pub fn new(model: &Model, plan: &StreamPlan, recorded: usize, sample_interval_s: f64, weigh: bool) -> Self {
        let layout = OutputLayout::new(model);
        let spectra = plan.spectra.as_ref().and_then(|s| {
            let grid = segment_grid(s, recorded)?;
            let channels: Vec<usize> = stream_spectrum_channels(model, s).iter().map(|c| c.channel).collect();
            Some(SpectraReducer {
                start: s.start_sample,
                span: grid.span(),
                axis: s.input_axis,
                outputs: vec![0.0; channels.len()],
                running: SegmentSpectra::new(grid, s.bins.clone(), channels.len()),
                channels,
            })
        });
        let moments = if plan.moments { moment_signals(&layout) } else { Vec::new() };
        let weighted = if weigh { &plan.signals[..] } else { &[] };
        let weighted = weighted
            .iter()
            .filter_map(|signal| {
                let channel = layout.find(&signal.sensor, Quantity::Accel, signal.axis)?;
                let weigh = WeightedChannel::new(signal.weighting, 1.0 / sample_interval_s).ok()?;
                Some((signal.clone(), channel, weigh))
            })
            .collect();
        FrameReducer {
            spectra,
            window: plan.samples.clone(),
            moments: moments.into_iter().map(|m| (m, MomentSums::default())).collect(),
            weighted,
        }
    }

    /// Recorded sample `sample`: its frame and the seat input.
    pub fn push(&mut self, sample: usize, frame: &[f64], input: &[f64; 6]) {
        if let Some(s) = &mut self.spectra
            && (s.start..s.start + s.span).contains(&sample)
        {
            s.outputs.iter_mut().zip(&s.channels).for_each(|(y, &c)| *y = frame[c]);
            s.running.push(sample - s.start, input[s.axis], &s.outputs);
        }
        if self.window.contains(&sample) {
            for (m, sums) in &mut self.moments {
                sums.push(m.op.apply(frame[m.a], frame[m.b]));
            }
            for (_, channel, weigh) in &mut self.weighted {
                weigh.push(frame[*channel]);
            }
        }
    }

    /// The reductions, and the weighted signals' statistics (empty without `weigh`).
    pub fn finish(self) -> (Reduced, Vec<StreamedStats>) {
        let streamed = self
            .weighted
            .into_iter()
            .map(|(signal, _, weigh)| {
                let v = weigh.stats.finish();
                StreamedStats {
                    sensor: signal.sensor,
                    axis: signal.axis,
                    stats: StreamStats { rms: v.rms, vdv: v.vdv, peak: v.peak, mtvv_exponential: v.mtvv_exponential },
                }
            })
            .collect();
        let reduced = Reduced {
            spectra: self.spectra.map(|s| s.running.finish()),
            moments: self.moments.into_iter().map(|(_, sums)| sums).collect(),
        };
        (reduced, streamed)
    }
}

/// The first recorded frame of `model` from `initial` on `base` (its first step), in f64: the static
/// forces of a run that brought no frames back.
pub fn initial_frame(
    model: &Model,
    initial: &super::State<f64>,
    base: &[crate::excitation::BaseMotion<f64>],
    time_step_s: f64,
) -> Option<Vec<f64>> {
    let dynamics = super::Dynamics::<f64>::new(model);
    let first = &base[..base.len().min(2)];
    super::run_variant(dynamics, initial, &model.nominal_q, first, time_step_s, 1).frames.into_iter().next()
}

impl super::integrate::FrameSink for FrameReducer {
    fn push(&mut self, sample: usize, frame: &[f64], input: &[f64; 6]) {
        FrameReducer::push(self, sample, frame, input);
    }

    fn finish(self: Box<Self>) -> (Reduced, Vec<StreamedStats>) {
        FrameReducer::finish(*self)
    }
}
