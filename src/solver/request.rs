//! One batch's work, as every solver takes it (`backend::BatchSolver`, `gpu::GpuContext`).

use super::dynamics::BaseMotion;
use super::state::State;
use crate::metrics::streaming::StreamPlan;
use crate::model::Model;

/// One batch's work: every variant (model and initial state) through the same seat motion `base`
/// (at the solver rate, one sample per step boundary) with `time_step_s`, recording every
/// `decimation`-th step, and weighting and accumulating the signals of `stream` as it records.
#[derive(Clone, Copy)]
pub struct BatchRequest<'a> {
    pub variants: &'a [(Model, State<f64>)],
    pub base: &'a [BaseMotion<f64>],
    /// The integration step (s), at most the model's limit (`LinearModel::check_time_step`).
    pub time_step_s: f64,
    /// Steps per recorded sample (≥ 1).
    pub decimation: usize,
    /// How the solver steps (the GPU kernels integrate with RK4 only).
    pub integrator: super::integrate::Integrator,
    /// The signals to weight and accumulate as the solver runs (`metrics::streaming`).
    pub stream: Option<&'a StreamPlan>,
    /// Whether the recordings must hold their frames. Without, a solver reduces `stream` as it records
    /// (`Recording::reduced`, and the weighted signals in `streamed`) and keeps no frames: a GPU reads
    /// back only the reductions, the status words and the final state, and the CPU's memory does not
    /// grow with the record.
    pub frames: bool,
}
