//! Which recorded channels a [`StreamPlan`]'s spectra and moments reduce for a model, and the
//! reduction of a recording's frames by the definitions of `metrics::reduction` (the CPU's path; the
//! GPU kernel reduces the same channels as it runs, `solver::gpu`).

use super::OutputLayout;
use super::channels::{SpectrumChannel, spectrum_channels};
use super::integrate::Recording;
use super::state::Quantity;
use crate::metrics::reduction::{MomentOp, MomentSums, Reduced, SegmentGrid, SegmentSpectra};
use crate::metrics::streaming::{SpectraStream, StreamPlan};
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
/// them while it runs. A variant that failed keeps no reduction.
pub fn reduce_frames(model: &Model, plan: &StreamPlan, recording: &Recording) -> Reduced {
    let frames = &recording.frames;
    let spectra = plan.spectra.as_ref().and_then(|s| {
        let grid = segment_grid(s, frames.len())?;
        let channels: Vec<usize> = stream_spectrum_channels(model, s).iter().map(|c| c.channel).collect();
        let mut running = SegmentSpectra::new(grid, s.bins.clone(), channels.len());
        let mut outputs = vec![0.0; channels.len()];
        for rel in 0..grid.span() {
            let frame = &frames[s.start_sample + rel];
            outputs.iter_mut().zip(&channels).for_each(|(y, &c)| *y = frame[c]);
            running.push(rel, recording.input[s.start_sample + rel][s.input_axis], &outputs);
        }
        Some(running.finish())
    });
    let moments = if plan.moments {
        let window = &frames[plan.samples.start.min(frames.len())..plan.samples.end.min(frames.len())];
        moment_signals(&OutputLayout::new(model))
            .iter()
            .map(|m| {
                let mut sums = MomentSums::default();
                window.iter().for_each(|f| sums.push(m.op.apply(f[m.a], f[m.b])));
                sums
            })
            .collect()
    } else {
        Vec::new()
    };
    Reduced { spectra, moments }
}

/// The first recorded frame of `model` from `initial` on `base` (its first step), in f64: the static
/// forces of a run that brought no frames back.
pub fn initial_frame(
    model: &Model,
    initial: &super::State<f64>,
    base: &[super::BaseMotion<f64>],
    time_step_s: f64,
) -> Option<Vec<f64>> {
    let dynamics = super::Dynamics::<f64>::new(model);
    let first = &base[..base.len().min(2)];
    super::run_variant(dynamics, initial, &model.nominal_q, first, time_step_s, 1).frames.into_iter().next()
}
