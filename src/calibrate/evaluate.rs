//! Evaluating candidates: a parameter assignment for a condition gives simulated values at the
//! condition's measured points, on the linearised model (|H(f)|·A at a dwell's frequency, or |H(f)| at a
//! transfer function's bins) or on the nonlinear solver (a generation's candidates as one batch per
//! condition, read as seed 000's first FFT peak), and from them the objective.
//!
//! Seed 000 measured the head at the forehead: the `head_forehead` sensor. Its yaw term takes the head's
//! yaw relative to the seat (degrees) for the head–neck (C0–C1) yaw angle the paper names.

use super::channels::{ConditionInput, HEAD_SENSOR, find_channel};
use super::measured::{MeasuredKind, Point};
use super::spec::{CalibrationPlan, Condition};
use crate::metrics::fit::{SEED001_FIT_BANDS_HZ, seed000_objective, seed001_criterion};
use crate::metrics::peaks::{FftPeakConfig, first_fft_peak};
use crate::metrics::spectral::transfer_estimate;
use crate::model::Model;
use crate::solver::backend::Runner;
use crate::solver::state::Quantity;
use crate::solver::{LinearModel, OutputLayout, State, linearise_equivalent, solve_equilibrium};
use rayon::prelude::*;

/// Simulated values at the points, and the head's peak yaw (degrees).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Simulated {
    pub values: Vec<f64>,
    pub head_yaw_deg: f64,
}

/// Builds condition `c`'s occupant with the assignment `values` (parameter name, value), at its
/// static equilibrium.
pub fn build(c: &Condition, values: &[(String, f64)]) -> Result<(Model, State<f64>), String> {
    let (model, _) = c.assembled(values)?;
    let eq = solve_equilibrium(&model).map_err(|e| e.to_string())?;
    Ok((model, eq.state))
}

fn channels_of(
    c: &Condition,
    model: &Model,
    kind: MeasuredKind,
    points: &[&Point],
    input_axis: usize,
) -> Result<Vec<(usize, bool)>, String> {
    let layout = OutputLayout::new(model);
    let spectra = crate::solver::channels::spectrum_channels(model, input_axis);
    points
        .iter()
        .map(|p| {
            find_channel(&layout, &spectra, kind, p).ok_or_else(|| {
                format!("condition {}: no model channel for sensor {} {} {}", c.id, p.sensor, p.quantity, p.axis)
            })
        })
        .collect()
}

/// The linearised model's values at `points` (gains, or |H|·A for dwell peaks).
pub fn simulate_linear(
    plan: &CalibrationPlan,
    c: &Condition,
    input: &ConditionInput,
    values: &[(String, f64)],
    points: &[&Point],
) -> Result<Simulated, String> {
    let built = linear_model_of(c, values, input)?;
    evaluate_linear(plan, c, input, &built, points)
}

/// Condition `c`'s occupant with `values`, linearised about its equilibrium with its
/// amplitude-dependent elements at the magnitude of `input` (`solver::linearise_equivalent`).
/// Conditions of the same occupant share it ([`same_occupant`]).
pub fn linear_model_of(
    c: &Condition,
    values: &[(String, f64)],
    input: &ConditionInput,
) -> Result<(Model, LinearModel), String> {
    let (model, state) = build(c, values)?;
    let (linear, _) = linearise_equivalent(&model, &state, &input.spectrum);
    Ok((model, linear))
}

/// Whether conditions `a` and `b` have the same linearised occupant: the same subject, posture,
/// features and fixed parameters, and, where an element depends on the magnitude
/// (`muscle_thixotropy`), the same excitation.
pub fn same_occupant(a: &Condition, b: &Condition) -> bool {
    a.subject == b.subject
        && a.posture == b.posture
        && a.features == b.features
        && a.fixed == b.fixed
        && (a.features.muscle_thixotropy.is_none() || a.excitation == b.excitation)
}

/// The values at `points` of an occupant linearised by [`linear_model_of`].
pub fn evaluate_linear(
    plan: &CalibrationPlan,
    c: &Condition,
    input: &ConditionInput,
    (model, linear): &(Model, LinearModel),
    points: &[&Point],
) -> Result<Simulated, String> {
    let layout = OutputLayout::new(model);
    let yaw = layout.find(HEAD_SENSOR, Quantity::Orientation, 2);
    let channels = channels_of(c, model, plan.measured.kind, points, input.axis)?;
    // One solve per distinct frequency, one output row per distinct channel.
    let mut freqs: Vec<f64> = points.iter().map(|p| p.freq_hz).collect();
    freqs.sort_by(f64::total_cmp);
    freqs.dedup();
    let mut outputs: Vec<usize> = Vec::new();
    for &(ch, _) in &channels {
        if !outputs.contains(&ch) {
            outputs.push(ch);
        }
    }
    let yaw_row = outputs.len();
    outputs.extend(yaw);
    let h = linear.frequency_response(&freqs, input.axis, &outputs);
    let dwell = plan.measured.kind == MeasuredKind::DwellPeaks;
    let scale = if dwell { input.amplitude } else { 1.0 };
    let values = points
        .iter()
        .zip(&channels)
        .map(|(p, &(ch, differentiate))| {
            let f = freqs.partition_point(|x| *x < p.freq_hz);
            let o = outputs.iter().position(|&x| x == ch).expect("listed");
            let omega = if differentiate { std::f64::consts::TAU * p.freq_hz } else { 1.0 };
            h[f][o].norm() * scale * omega
        })
        .collect();
    let head_yaw_deg = if yaw.is_some() && dwell {
        h.iter().map(|row| row[yaw_row].norm() * scale).fold(0.0, f64::max).to_degrees()
    } else {
        0.0
    };
    Ok(Simulated { values, head_yaw_deg })
}

/// The nonlinear solver's first FFT peaks (seed 000) at the points, for many assignments of one
/// condition at once (one batch).
pub fn simulate_nonlinear(
    plan: &CalibrationPlan,
    runner: &Runner,
    c: &Condition,
    assignments: &[Vec<(String, f64)>],
    points: &[&Point],
) -> Vec<Result<Simulated, String>> {
    let built: Vec<Result<(Model, State<f64>), String>> = assignments.par_iter().map(|a| build(c, a)).collect();
    let (ok, failed) = partition_built(built);
    // Frames at 500 Hz or the step's rate, whichever is slower.
    let decimation = ((0.002 / plan.time_step_s).round() as usize).max(1);
    let motion = c.excitation.sample(plan.time_step_s);
    let base = crate::solver::base_for(&motion, &ok);
    let step = crate::solver::StepSettings { time_step_s: plan.time_step_s, decimation, integrator: plan.integrator };
    let request = crate::solver::request_for(&ok, &base, step);
    let recordings = match runner.solver(crate::solver::batch::Precision::F64).run_batch(&request) {
        Ok(r) => r,
        Err(e) => return assignments.iter().map(|_| Err(e.to_string())).collect(),
    };
    let fs = 1.0 / (plan.time_step_s * decimation as f64);
    let (start, end) = (motion.analysis_start / decimation, motion.analysis_end / decimation);
    let input_axis = motion.dominant_axis();
    let mut next = recordings.into_iter().zip(ok.iter());
    failed
        .into_iter()
        .map(|failure| {
            if let Some(e) = failure {
                return Err(e);
            }
            let (r, (model, _)) = next.next().expect("one recording per built model");
            if r.status != crate::solver::VariantStatus::Ok {
                return Err(format!("condition {}: unstable ({})", c.id, r.status.label()));
            }
            let end = end.min(r.frames.len());
            let channels = channels_of(c, model, plan.measured.kind, points, input_axis)?;
            let series = |ch: usize| -> Vec<f64> { r.frames[start..end].iter().map(|f| f[ch]).collect() };
            let values = if plan.measured.kind == MeasuredKind::DwellPeaks {
                channels
                    .iter()
                    .map(|&(ch, _)| first_fft_peak(&series(ch), fs, &FftPeakConfig::default()).map_or(0.0, |(_, a)| a))
                    .collect()
            } else {
                let input: Vec<f64> = r.input[start..end].iter().map(|u| u[input_axis]).collect();
                let segment = welch_segment_len(plan.welch_segment_s, fs, input.len());
                let mut values = Vec::with_capacity(points.len());
                for (p, &(ch, differentiate)) in points.iter().zip(&channels) {
                    let est = transfer_estimate(&input, &series(ch), fs, segment);
                    let gain = gain_at(&est.freqs_hz, &est.h1, p.freq_hz);
                    values.push(if differentiate { gain * std::f64::consts::TAU * p.freq_hz } else { gain });
                }
                values
            };
            Ok(Simulated { values, head_yaw_deg: head_yaw_deg(&OutputLayout::new(model), &series) })
        })
        .collect()
}

/// An occupant built for a batch: its model and initial state.
type Built = (Model, State<f64>);

/// The occupants that were built, and per assignment the reason it was not (`None`: built).
fn partition_built(built: Vec<Result<Built, String>>) -> (Vec<Built>, Vec<Option<String>>) {
    let mut failed: Vec<Option<String>> = Vec::with_capacity(built.len());
    let mut ok: Vec<(Model, State<f64>)> = Vec::with_capacity(built.len());
    for b in built {
        match b {
            Ok(m) => {
                ok.push(m);
                failed.push(None);
            }
            Err(e) => failed.push(Some(e)),
        }
    }
    (ok, failed)
}

/// The head's largest yaw excursion from its mean (degrees) over the recorded `series`, 0 without a
/// head orientation channel.
fn head_yaw_deg(layout: &OutputLayout, series: &dyn Fn(usize) -> Vec<f64>) -> f64 {
    layout.find(HEAD_SENSOR, Quantity::Orientation, 2).map_or(0.0, |ch| {
        let s = series(ch);
        let mean = s.iter().sum::<f64>() / s.len().max(1) as f64;
        s.iter().fold(0.0, |a: f64, v| a.max((v - mean).abs())).to_degrees()
    })
}

/// Welch's segment length in samples for `segment_s` at `fs`, at most the record's length.
pub fn welch_segment_len(segment_s: f64, fs: f64, record_len: usize) -> usize {
    ((segment_s * fs).round() as usize).clamp(8, record_len.max(8))
}

/// |H| at `freq_hz`, interpolated linearly between the estimate's two nearest bins.
pub fn gain_at(freqs_hz: &[f64], h: &[realfft::num_complex::Complex<f64>], freq_hz: f64) -> f64 {
    let i = freqs_hz.partition_point(|f| *f < freq_hz).clamp(1, freqs_hz.len() - 1);
    let (f0, f1) = (freqs_hz[i - 1], freqs_hz[i]);
    let t = ((freq_hz - f0) / (f1 - f0)).clamp(0.0, 1.0);
    h[i - 1].norm() * (1.0 - t) + h[i].norm() * t
}

/// The objective of one condition (without priors); large where the simulation failed.
pub fn objective(
    plan: &CalibrationPlan,
    input: &ConditionInput,
    points: &[&Point],
    sim: &Result<Simulated, String>,
) -> f64 {
    const FAILED: f64 = 1e6;
    let Ok(sim) = sim else { return FAILED };
    match plan.objective.as_str() {
        "seed000" => {
            let pick = |axis: &str| points.iter().position(|p| p.axis == axis);
            match (pick("x"), pick("y"), pick("z")) {
                (Some(x), Some(y), Some(z)) => seed000_objective(
                    &[sim.values[x], sim.values[y], sim.values[z]],
                    &[points[x].value, points[y].value, points[z].value],
                    sim.head_yaw_deg,
                ),
                _ => FAILED,
            }
        }
        "seed001" => {
            let input = input.axis.min(2);
            let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
            for (i, p) in points.iter().enumerate() {
                let key = format!("{} {} {}", p.sensor, p.quantity, p.axis);
                match groups.iter_mut().find(|g| g.0 == key) {
                    Some(g) => g.1.push(i),
                    None => groups.push((key, vec![i])),
                }
            }
            groups
                .iter()
                .map(|(_, rows)| {
                    let f: Vec<f64> = rows.iter().map(|&i| points[i].freq_hz).collect();
                    let m: Vec<f64> = rows.iter().map(|&i| points[i].value).collect();
                    let s: Vec<f64> = rows.iter().map(|&i| sim.values[i]).collect();
                    seed001_criterion(&f, &m, &s, SEED001_FIT_BANDS_HZ[input]).unwrap_or(FAILED)
                })
                .sum()
        }
        _ => {
            // Weighted log-gain error: mean of ((ln s − ln m) / (spread/m))².
            let n = points.len().max(1) as f64;
            points.iter().zip(&sim.values).map(|(p, s)| log_residual(p, *s).powi(2)).sum::<f64>() / n
        }
    }
}

/// χ² of log gains: Σ ((ln simulated − ln measured) / (spread / measured))², the spread read as the
/// standard deviation of the measured value (a relative one for the logarithm, to first order).
pub fn log_chi_squared(points: &[&Point], sim: &Result<Simulated, String>) -> f64 {
    match sim {
        Ok(s) => points.iter().zip(&s.values).map(|(p, v)| log_residual(p, *v).powi(2)).sum(),
        Err(_) => 1e12,
    }
}

/// The standardised residual of one point's log gain.
pub fn log_residual(p: &Point, simulated: f64) -> f64 {
    (simulated.max(1e-12).ln() - p.value.max(1e-12).ln()) / (p.spread / p.value.abs().max(1e-12))
}

/// χ² = Σ ((simulated − measured)/spread)²: the likelihood the parameter uncertainty is taken from.
pub fn chi_squared(points: &[&Point], sim: &Result<Simulated, String>) -> f64 {
    match sim {
        Ok(s) => points.iter().zip(&s.values).map(|(p, v)| ((v - p.value) / p.spread).powi(2)).sum(),
        Err(_) => 1e12,
    }
}
