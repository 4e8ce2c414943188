//! One batch's work, as every solver takes it (`backend::BatchSolver`, `gpu::GpuContext`).

use super::integrate::Integrator;
use super::linear::LinearModel;
use super::state::State;
use crate::excitation::{BaseMotion, SampledMotion};
use crate::metrics::streaming::StreamPlan;
use crate::model::Model;

/// How a batch is stepped: one setting carried from the sweep (or calibration) file to the stepper.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepSettings {
    /// The integration step (s); for RK4 at most each occupant's stability limit ([`StepSettings::check`]).
    pub time_step_s: f64,
    /// Steps per recorded sample (≥ 1).
    pub decimation: usize,
    /// How the solver steps (the GPU kernels integrate with RK4 only).
    pub integrator: Integrator,
}

impl StepSettings {
    /// Whether these settings can step the occupant linearised as `linear`: RK4's step is bounded by
    /// its stability limit (`LinearModel::check_time_step`); the L-stable ROS34PW2's only by accuracy.
    pub fn check(&self, linear: &LinearModel) -> Result<(), crate::model::ModelError> {
        match self.integrator {
            Integrator::Rk4 => linear.check_time_step(self.time_step_s),
            Integrator::Ros34pw2 => Ok(()),
        }
    }
}

/// One batch's work: every variant (model and initial state) through the same seat motion `base`
/// (at the solver rate, one sample per step boundary) stepped as `step` says, and weighting and
/// accumulating the signals of `stream` as it records.
#[derive(Clone, Copy)]
pub struct BatchRequest<'a> {
    pub variants: &'a [(Model, State<f64>)],
    pub base: &'a [BaseMotion<f64>],
    pub step: StepSettings,
    /// The signals to weight and accumulate as the solver runs (`metrics::streaming`).
    pub stream: Option<&'a StreamPlan>,
    /// Whether the recordings must hold their frames. Without, a solver reduces `stream` as it records
    /// (`Recording::reduced`, and the weighted signals in `streamed`) and keeps no frames: a GPU reads
    /// back only the reductions, the status words and the final state, and the CPU's memory does not
    /// grow with the record.
    pub frames: bool,
}

/// The batch `variants` through `base`, stepped as `step` says, with every frame kept and nothing
/// streamed (set `stream` and `frames` on it to reduce as it runs).
pub fn request_for<'a>(
    variants: &'a [(Model, State<f64>)],
    base: &'a [BaseMotion<f64>],
    step: StepSettings,
) -> BatchRequest<'a> {
    BatchRequest { variants, base, step, stream: None, frames: true }
}

/// The sampled seat motion `motion` as the steppers read it for the batch `variants`: a batch shares
/// one gravity, its first occupant's (9.81 m/s² for an empty batch).
pub fn base_for(motion: &SampledMotion, variants: &[(Model, State<f64>)]) -> Vec<BaseMotion<f64>> {
    motion.base_motion(variants.first().map_or(9.81, |(m, _)| m.gravity_mps2))
}
