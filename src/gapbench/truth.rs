//! A case's "measured" data, made by the time-domain solver (never the linearisation the diagnosis
//! fits with): every subject of a small ANSUR II sample, with the truth's features and parameters,
//! runs in `f64` under each condition's random wideband record; Welch H1 of each channel from the
//! finite record (so the coherence and record length set its noise); the mean over subjects is the
//! measured value and the between-subject standard deviation its `spread`, as studies report them.

use super::effects::OutOfLibrary;
use crate::calibrate::evaluate::{gain_at, welch_segment_len};
use crate::excitation::{AxisMotion, Excitation, SampledMotion};
use crate::metrics::spectral::transfer_estimate;
use crate::model::{EhmParameters, Features, Posture, Subject, assemble_ehm};
use crate::solver::batch::{Precision, run_batch};
use crate::solver::channels::spectrum_channels;
use crate::solver::{VariantStatus, solve_equilibrium};

/// The time step of the truth runs (s) and the recording decimation.
pub const TIME_STEP_S: f64 = 0.001;
const DECIMATION: usize = 2;

/// One measured condition of the benchmark.
#[derive(Clone, Copy, Debug)]
pub struct ConditionDef {
    pub id: &'static str,
    /// Input axis (0 x, 2 z).
    pub axis: usize,
    pub rms_mps2: f64,
    pub posture: &'static str,
    /// The hold-out this condition is withheld by (`axis`, `amplitude`, `posture`), if any.
    pub holdout: Option<&'static str>,
}

/// Fore-aft and vertical inputs, two vertical amplitudes, two back supports.
pub const CONDITIONS: [ConditionDef; 4] = [
    ConditionDef { id: "x_hi", axis: 0, rms_mps2: 1.0, posture: "erect_high", holdout: Some("axis") },
    ConditionDef { id: "z_hi", axis: 2, rms_mps2: 1.0, posture: "erect_high", holdout: None },
    ConditionDef { id: "z_lo", axis: 2, rms_mps2: 0.4, posture: "erect_high", holdout: Some("amplitude") },
    ConditionDef { id: "z_low_support", axis: 2, rms_mps2: 1.0, posture: "erect_low", holdout: Some("posture") },
];

/// The channels measured under input `axis`: (sensor, quantity, output axis).
pub fn measured_channels(axis: usize) -> Vec<(&'static str, &'static str, &'static str)> {
    let a = ["x", "y", "z"][axis];
    let cross = if axis == 2 { "x" } else { "z" };
    vec![
        ("head", "accel", a),
        ("head", "accel", cross),
        ("chest", "accel", a),
        ("pelvis", "accel", a),
        ("seat_pan", "apparent_mass", a),
    ]
}

/// The condition's excitation as a TOML table: flat 0.5–20 Hz random vibration, 3 s settling, 2 s
/// phase-in.
pub fn excitation_toml(c: &ConditionDef, record_s: f64, seed: u64) -> String {
    format!(
        "kind = \"random_wideband\"\naxis = \"{}\"\nband_hz = [0.5, 20.0]\nrms_mps2 = {}\nsettling_s = 3.0\nphase_in_s = 2.0\nduration_s = {record_s}\nseed = {seed}\n",
        ["x", "y", "z"][c.axis],
        c.rms_mps2
    )
}

/// The condition's excitation.
pub fn excitation(c: &ConditionDef, record_s: f64, seed: u64) -> Excitation {
    toml::from_str(&excitation_toml(c, record_s, seed)).expect("a valid random excitation")
}

/// Welch bins nearest a logarithmic grid of 20 frequencies over 0.75–16 Hz.
pub fn frequencies(segment_s: f64) -> Vec<f64> {
    let mut out: Vec<f64> = (0..20)
        .map(|i| 0.75 * (16.0f64 / 0.75).powf(i as f64 / 19.0))
        .map(|f| (f * segment_s).round() / segment_s)
        .collect();
    out.dedup();
    out
}

/// One measured row.
#[derive(Clone, Debug)]
pub struct Row {
    pub sensor: &'static str,
    pub quantity: &'static str,
    pub axis: &'static str,
    pub freq_hz: f64,
    pub mean: f64,
    pub sd: f64,
}

/// The truth model of every subject, assembled and in equilibrium (those that fail are skipped).
fn occupants(
    subjects: &[Subject],
    features: &Features,
    assignments: &[(String, f64)],
    posture: &str,
) -> Vec<(crate::model::Model, crate::solver::State<f64>)> {
    subjects
        .iter()
        .filter_map(|s| {
            let mut params = EhmParameters { features: features.clone(), ..Default::default() };
            let mut posture = Posture::by_name(posture).expect("a built-in posture");
            for (n, v) in assignments {
                crate::model::parameters::apply(n, *v, &mut params, &mut posture).ok()?;
            }
            let model = assemble_ehm(s.clone(), posture, &params).ok()?;
            let eq = solve_equilibrium(&model).ok()?;
            Some((model, eq.state))
        })
        .collect()
}

/// The frame's seat-pan motion: a base-excited oscillator driven by `floor` (RK4 per step).
fn frame_motion(floor: &AxisMotion, dt: f64, frequency_hz: f64, damping_ratio: f64) -> AxisMotion {
    let w = std::f64::consts::TAU * frequency_hz;
    let n = floor.acceleration.len();
    let mut out = AxisMotion { displacement: vec![0.0; n], velocity: vec![0.0; n], acceleration: vec![0.0; n] };
    let accel = |x: f64, v: f64, xf: f64, vf: f64| -2.0 * damping_ratio * w * (v - vf) - w * w * (x - xf);
    let (mut x, mut v) = (floor.displacement[0], floor.velocity[0]);
    for i in 0..n {
        out.displacement[i] = x;
        out.velocity[i] = v;
        out.acceleration[i] = accel(x, v, floor.displacement[i], floor.velocity[i]);
        if i + 1 == n {
            break;
        }
        let f = |t: f64| {
            (
                floor.displacement[i] + t * (floor.displacement[i + 1] - floor.displacement[i]),
                floor.velocity[i] + t * (floor.velocity[i + 1] - floor.velocity[i]),
            )
        };
        let slope = |x: f64, v: f64, t: f64| {
            let (xf, vf) = f(t);
            (v, accel(x, v, xf, vf))
        };
        let k1 = slope(x, v, 0.0);
        let k2 = slope(x + 0.5 * dt * k1.0, v + 0.5 * dt * k1.1, 0.5);
        let k3 = slope(x + 0.5 * dt * k2.0, v + 0.5 * dt * k2.1, 0.5);
        let k4 = slope(x + dt * k3.0, v + dt * k3.1, 1.0);
        x += dt / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        v += dt / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
    }
    out
}

/// A two-pole Butterworth low-pass (bilinear transform with pre-warping) applied forward.
fn lowpass(x: &[f64], cutoff_hz: f64, fs: f64) -> Vec<f64> {
    let k = (std::f64::consts::PI * cutoff_hz / fs).tan();
    let norm = 1.0 / (1.0 + std::f64::consts::SQRT_2 * k + k * k);
    let (b0, b1, b2) = (k * k * norm, 2.0 * k * k * norm, k * k * norm);
    let (a1, a2) = (2.0 * (k * k - 1.0) * norm, (1.0 - std::f64::consts::SQRT_2 * k + k * k) * norm);
    let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
    x.iter()
        .map(|&v| {
            let y = b0 * v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
            (x2, x1, y2, y1) = (x1, v, y1, y);
            y
        })
        .collect()
}

/// How one condition is recorded and estimated.
#[derive(Clone, Copy, Debug)]
pub struct Record {
    /// Analysis length of the random record (s).
    pub record_s: f64,
    /// Welch segment (s).
    pub segment_s: f64,
    /// The excitation's seed (and the sensor noise's).
    pub seed: u64,
    /// Sensor noise r.m.s. over each recorded channel's r.m.s. over the analysis window (0: none).
    pub noise: f64,
}

/// `output` with white Gaussian sensor noise of r.m.s. `level` times its own r.m.s. added (unchanged
/// at level 0), drawn from `seed`.
fn with_sensor_noise(mut output: Vec<f64>, level: f64, seed: u64) -> Vec<f64> {
    use rand::SeedableRng;
    use rand_distr::Distribution;
    if level <= 0.0 || output.is_empty() {
        return output;
    }
    let mean = output.iter().sum::<f64>() / output.len() as f64;
    let rms = (output.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / output.len() as f64).sqrt();
    let Ok(normal) = rand_distr::Normal::new(0.0, level * rms) else { return output };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    for v in &mut output {
        *v += normal.sample(&mut rng);
    }
    output
}

/// One condition's measurement over the subjects.
#[derive(Clone, Debug)]
pub struct Measured {
    pub rows: Vec<Row>,
    /// How many subjects contributed (ran stably, with finite estimates).
    pub used: usize,
    /// The first subject's instability, where one ran unstably: its time and the solver's reason.
    pub first_instability: Option<String>,
}

/// The measured rows of one condition and how many subjects contributed.
pub fn measure(
    c: &ConditionDef,
    subjects: &[Subject],
    features: &Features,
    assignments: &[(String, f64)],
    outside: Option<&OutOfLibrary>,
    record: &Record,
) -> Measured {
    let variants = occupants(subjects, features, assignments, c.posture);
    let places: Vec<usize> = (0..variants.len()).collect();
    let mut estimates = subject_estimates(c, &variants, &places, outside, record, TIME_STEP_S);
    // The subjects that failed where the step was the cause, by the finer step each needs: one batch
    // per step.
    let mut reruns: std::collections::BTreeMap<u64, Vec<usize>> = Default::default();
    for (subject, estimate) in estimates.iter().enumerate() {
        if estimate.is_err()
            && let Some(h) = finer_step_s(&variants[subject])
        {
            reruns.entry(h.to_bits()).or_default().push(subject);
        }
    }
    for (h, again) in reruns {
        let group: Vec<_> = again.iter().map(|&i| variants[i].clone()).collect();
        let rerun = subject_estimates(c, &group, &again, outside, record, f64::from_bits(h));
        for (i, e) in again.into_iter().zip(rerun) {
            estimates[i] = e;
        }
    }
    let freqs = frequencies(record.segment_s);
    let wanted = measured_channels(c.axis);
    let stable: Vec<&Vec<f64>> = estimates.iter().filter_map(|e| e.as_ref().ok()).collect();
    let mut rows = Vec::new();
    for (k, (sensor, quantity, axis)) in wanted.iter().enumerate() {
        for (j, f) in freqs.iter().enumerate() {
            let v: Vec<f64> = stable.iter().map(|row| row[k * freqs.len() + j]).collect();
            let n = v.len().max(1) as f64;
            let mean = v.iter().sum::<f64>() / n;
            let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
            rows.push(Row { sensor, quantity, axis, freq_hz: *f, mean, sd });
        }
    }
    let first_instability = estimates.iter().find_map(|e| e.as_ref().err().cloned());
    Measured { rows, used: stable.len(), first_instability }
}

/// The finer step a subject whose run went unstable at [`TIME_STEP_S`] runs again at, where the
/// step was the cause: its RK4 stability limit (`LinearModel::stability_limit_s`, the same bound a
/// sweep refuses a step by) lies below [`TIME_STEP_S`] and at or above an eighth of it; the step is
/// then the largest halving of [`TIME_STEP_S`] within the limit. `None` where the limit allows the
/// step (the truth itself is unstable) or is below an eighth of it.
fn finer_step_s((model, state): &(crate::model::Model, crate::solver::State<f64>)) -> Option<f64> {
    let (limit_s, _) = crate::solver::linear::linearise(model, state).stability_limit_s();
    (limit_s < TIME_STEP_S).then(|| (1..=3).map(|k| TIME_STEP_S / f64::from(1 << k)).find(|h| *h <= limit_s)).flatten()
}

/// Each subject's gains (channel-major, at [`frequencies`]) under condition `c`, run at step `h_s`
/// and recorded at the same rate as at [`TIME_STEP_S`], or the reason it could not be estimated;
/// `places` are the subjects' places among the case's (they seed their sensor noise).
fn subject_estimates(
    c: &ConditionDef,
    variants: &[(crate::model::Model, crate::solver::State<f64>)],
    places: &[usize],
    outside: Option<&OutOfLibrary>,
    record: &Record,
    h_s: f64,
) -> Vec<Result<Vec<f64>, String>> {
    let Record { record_s, segment_s, seed, noise } = *record;
    let decimation = DECIMATION * (TIME_STEP_S / h_s).round() as usize;
    let excitation = excitation(c, record_s, seed);
    let floor = excitation.sample(h_s);
    let mut motion = floor.clone();
    if let Some(OutOfLibrary::FrameResonance { frequency_hz, damping_ratio }) = outside {
        let axis = floor.axes.iter().position(|(a, _)| *a == c.axis).expect("the excited axis");
        motion = SampledMotion {
            axes: vec![(c.axis, frame_motion(&floor.axes[axis].1, h_s, *frequency_hz, *damping_ratio))],
            ..floor.clone()
        };
    }
    let recordings = run_batch(variants, &crate::solver::base_for(&motion, variants), h_s, decimation, Precision::F64);
    let fs = 1.0 / (h_s * decimation as f64);
    let (start, end) = (floor.analysis_start / decimation, floor.analysis_end / decimation);
    let measured_input: Vec<f64> = floor.acceleration(c.axis).iter().step_by(decimation).copied().collect();
    let freqs = frequencies(segment_s);
    let wanted = measured_channels(c.axis);
    let mut out = Vec::new();
    for (&subject, ((model, _), r)) in places.iter().zip(variants.iter().zip(&recordings)) {
        if let VariantStatus::Unstable { time_s, reason } = &r.status {
            out.push(Err(format!(
                "subject {} at {time_s:.3} s with a {:.3} ms step: {reason}",
                subject + 1,
                h_s * 1e3
            )));
            continue;
        }
        let end = end.min(r.frames.len());
        let input: Vec<f64> = measured_input[start..end].to_vec();
        let channels = spectrum_channels(model, c.axis);
        let segment = welch_segment_len(segment_s, fs, input.len());
        let mut row = Vec::new();
        for (k, (sensor, quantity, axis)) in wanted.iter().enumerate() {
            let Some(ch) =
                channels.iter().find(|x| x.sensor == *sensor && x.quantity == *quantity && x.output_axis == *axis)
            else {
                break;
            };
            let mut output: Vec<f64> = r.frames[start..end].iter().map(|f| f[ch.channel]).collect();
            if let Some(OutOfLibrary::SensorLowpass { cutoff_hz }) = outside
                && *quantity == "accel"
            {
                output = lowpass(&r.frames[..end].iter().map(|f| f[ch.channel]).collect::<Vec<_>>(), *cutoff_hz, fs)
                    [start..]
                    .to_vec();
            }
            let noise_seed = seed ^ ((subject as u64) << 32) ^ ((k as u64) << 48) ^ 0x5e45;
            let output = with_sensor_noise(output, noise, noise_seed);
            let est = transfer_estimate(&input, &output, fs, segment);
            row.extend(freqs.iter().map(|f| gain_at(&est.freqs_hz, &est.h1, *f)));
        }
        out.push(if row.len() == wanted.len() * freqs.len() && row.iter().all(|v| v.is_finite()) {
            Ok(row)
        } else {
            Err(format!("subject {}: a channel missing or a non-finite estimate", subject + 1))
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Case 021 of the seed-2027 benchmark in miniature: muscle tension (×1.69 stiffness, ×1.26
    /// damping) with a mobile pelvis (243 N·m/rad) puts the RK4 stability limit below the 1 ms
    /// step, and the subject runs unstably at it; it runs again at half the step and is measured.
    /// The reference occupant, whose limit allows 1 ms, is not run again.
    #[test]
    fn a_subject_whose_stability_limit_is_below_the_step_runs_again_at_a_finer_step() {
        let subjects = vec![Subject::ehm_m50()];
        let features = Features::from_names(&["muscle_tension", "pelvis_mobility"]).unwrap();
        let assignments: Vec<(String, f64)> = [
            ("feature.muscle_tension.stiffness_factor", 1.6925647020909005),
            ("feature.muscle_tension.damping_factor", 1.2571527041561008),
            ("feature.pelvis_mobility.stiffness_nm_per_rad", 243.19988294907438),
            ("feature.pelvis_mobility.damping_nms_per_rad", 30.86929991912513),
        ]
        .iter()
        .map(|(n, v)| (n.to_string(), *v))
        .collect();
        let x_hi = &CONDITIONS[0];
        let stiff = occupants(&subjects, &features, &assignments, x_hi.posture);
        let (limit_s, _) = crate::solver::linear::linearise(&stiff[0].0, &stiff[0].1).stability_limit_s();
        assert!((0.5 * TIME_STEP_S..TIME_STEP_S).contains(&limit_s), "limit {limit_s} s");
        assert_eq!(finer_step_s(&stiff[0]), Some(0.5 * TIME_STEP_S));
        let record = Record { record_s: 6.0, segment_s: 2.0, seed: 1, noise: 0.0 };
        let at_the_step = subject_estimates(x_hi, &stiff, &[0], None, &record, TIME_STEP_S);
        assert!(at_the_step[0].is_err(), "the subject ran stably at {TIME_STEP_S} s");
        let measured = measure(x_hi, &subjects, &features, &assignments, None, &record);
        assert_eq!((measured.used, measured.first_instability), (1, None));
        assert!(measured.rows.iter().all(|r| r.mean.is_finite() && r.mean > 0.0));
        let reference = occupants(&subjects, &Features::default(), &[], x_hi.posture);
        assert_eq!(finer_step_s(&reference[0]), None);
    }

    #[test]
    fn the_frame_resonance_has_the_closed_form_transmissibility_and_the_lowpass_its_gain() {
        // A base-excited oscillator at f/fn = 1 transmits √(1 + (2ζ)²)/(2ζ).
        let dt = 0.001;
        let (fn_hz, zeta) = (8.0, 0.2);
        let floor = AxisMotion::from_formula(dt, 20.0, |t| t.scale(std::f64::consts::TAU * fn_hz).sin().scale(1e-3));
        let seat = frame_motion(&floor, dt, fn_hz, zeta);
        let amp = |v: &[f64]| v[10_000..].iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let ratio = amp(&seat.acceleration) / amp(&floor.acceleration);
        let expected = (1.0 + (2.0 * zeta).powi(2)).sqrt() / (2.0 * zeta);
        assert!((ratio / expected - 1.0).abs() < 0.01, "{ratio} against {expected}");
        // The Butterworth low-pass passes 1/√2 at its cutoff.
        let fs = 500.0;
        let x: Vec<f64> = (0..20_000).map(|i| (std::f64::consts::TAU * 10.0 * i as f64 / fs).sin()).collect();
        let y = lowpass(&x, 10.0, fs);
        let gain = y[10_000..].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!((gain - std::f64::consts::FRAC_1_SQRT_2).abs() < 0.005, "{gain}");
    }

    /// Sensor noise at level 0 leaves a record as it was; at level 1 its r.m.s. is the signal's; and
    /// H1 through it stays unbiased with the random error of Bendat & Piersol (2010, eq. 9.73):
    /// sd(|H|)/|H| = √((1 − γ²) / (2 n_d γ²)), γ² = 1/(1 + level²) for a unit-gain channel.
    #[test]
    fn sensor_noise_has_its_level_and_h1_through_it_the_closed_form_random_error() {
        use rand::SeedableRng;
        use rand_distr::Distribution;
        let fs = 500.0;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let x: Vec<f64> = (0..200_000).map(|_| rand_distr::StandardNormal.sample(&mut rng)).collect();
        assert_eq!(with_sensor_noise(x.clone(), 0.0, 1), x);
        let y = with_sensor_noise(x.clone(), 1.0, 1);
        let noise_rms = (x.iter().zip(&y).map(|(a, b)| (b - a).powi(2)).sum::<f64>() / x.len() as f64).sqrt();
        assert!((noise_rms - 1.0).abs() < 0.01, "noise r.m.s. {noise_rms}");
        let segment = 1000;
        let est = transfer_estimate(&x, &y, fs, segment);
        let gains: Vec<f64> = est.h1.iter().skip(5).take(400).map(|h| h.norm()).collect();
        let mean = gains.iter().sum::<f64>() / gains.len() as f64;
        let sd = (gains.iter().map(|g| (g - mean).powi(2)).sum::<f64>() / gains.len() as f64).sqrt();
        // Hann segments with half overlap: 2·len/segment − 1 averages.
        let averages = (2 * x.len() / segment - 1) as f64;
        let coherence = 0.5;
        let expected = ((1.0 - coherence) / (2.0 * averages * coherence)).sqrt();
        assert!((mean - 1.0).abs() < 3.0 * expected / (gains.len() as f64).sqrt() + 0.005, "mean gain {mean}");
        assert!((sd / expected - 1.0).abs() < 0.3, "random error {sd} against {expected}");
    }
}
