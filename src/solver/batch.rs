//! Many variants at once on the CPU: one rayon task per variant, results in input order (so a batch's
//! results do not depend on the thread count or scheduling).

use super::dynamics::{BaseMotion, Dynamics};
use super::integrate::{Recording, run_variant};
use super::state::State;
use crate::math::Real;
use crate::model::Model;
use rayon::prelude::*;

/// Floating-point precision of the CPU stepper.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Precision {
    F32,
    F64,
}

/// Runs every `(model, initial state)` through the same seat motion `base` (solver rate) with
/// `time_step_s`, recording every `decimation`-th step.
pub fn run_batch(
    variants: &[(Model, State<f64>)],
    base: &[BaseMotion<f64>],
    time_step_s: f64,
    decimation: usize,
    precision: Precision,
) -> Vec<Recording> {
    variants
        .par_iter()
        .map(|(model, initial)| match precision {
            Precision::F32 => run::<f32>(model, initial, base, time_step_s, decimation),
            Precision::F64 => run::<f64>(model, initial, base, time_step_s, decimation),
        })
        .collect()
}

fn run<T: Real>(model: &Model, initial: &State<f64>, base: &[BaseMotion<f64>], h: f64, decimation: usize) -> Recording {
    run_variant(Dynamics::<T>::new(model), initial, &model.nominal_q, base, h, decimation)
}
