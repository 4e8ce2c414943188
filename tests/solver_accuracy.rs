//! The time-domain solver against the linearised model, against itself at half the step, and in f32
//! against f64 — all on the EHM occupant under vertical random vibration.

mod common;
use common::*;
use ridesweep::solver::{DEFAULT_TIME_STEP_S, OutputLayout, Quantity, linearise};

/// Welch segment: 10.24 s at 200 Hz (0.098 Hz resolution).
const SEGMENT: usize = 2048;

#[test]
fn small_amplitude_h1_agrees_with_the_linearised_response_within_three_percent() {
    let model = m50("erect_high");
    let eq = equilibrium(&model);
    let (rec, start) = run::<f64>(&model, &eq, &vertical_random(0.05, 120.0, 11), DEFAULT_TIME_STEP_S);
    let lin = linearise(&model, &eq);
    let layout = OutputLayout::new(&model);
    let mut checked = 0;
    let mut worst: (f64, String) = (0.0, String::new());
    for (sensor, quantity, axis) in [
        ("head", Quantity::Accel, 2),
        ("chest", Quantity::Accel, 2),
        ("pelvis", Quantity::Accel, 2),
        ("head", Quantity::Accel, 0),
        ("head", Quantity::AngVel, 1),
        ("seat_pan", Quantity::SurfaceForce, 2),
    ] {
        let est = h1(&model, &rec, start, (sensor, quantity, axis), 2, SEGMENT);
        let ch = layout.find(sensor, quantity, axis).unwrap();
        let picks: Vec<usize> = (0..est.freqs_hz.len())
            .filter(|&i| (1.0..=10.0).contains(&est.freqs_hz[i]) && est.coherence[i] > 0.95)
            .collect();
        let freqs: Vec<f64> = picks.iter().map(|&i| est.freqs_hz[i]).collect();
        let h_lin = lin.frequency_response(&freqs, 2, &[ch]);
        for (j, &i) in picks.iter().enumerate() {
            let rel = (est.h1[i].norm() - h_lin[j][0].norm()).abs() / h_lin[j][0].norm();
            if rel > worst.0 {
                worst = (rel, format!("{sensor} {quantity:?} axis {axis} at {:.2} Hz", est.freqs_hz[i]));
            }
            checked += 1;
        }
    }
    println!(
        "largest time-domain vs linearised gain difference: {:.2} % ({}) over {checked} bins",
        100.0 * worst.0,
        worst.1
    );
    assert!(checked > 300, "only {checked} bins with coherence above 0.95");
    assert!(worst.0 < 0.03, "{:.2} % at {}", 100.0 * worst.0, worst.1);
}

fn head_vertical_gain(h: f64, precision_f32: bool) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let model = m50("erect_high");
    let eq = equilibrium(&model);
    let excitation = vertical_random(1.0, 60.0, 5);
    let (rec, start) =
        if precision_f32 { run::<f32>(&model, &eq, &excitation, h) } else { run::<f64>(&model, &eq, &excitation, h) };
    let est = h1(&model, &rec, start, ("head", Quantity::Accel, 2), 2, SEGMENT);
    (est.freqs_hz, est.h1.iter().map(|c| c.norm()).collect(), est.coherence)
}

fn largest_relative_difference(
    a: &(Vec<f64>, Vec<f64>, Vec<f64>),
    b: &(Vec<f64>, Vec<f64>, Vec<f64>),
    band: (f64, f64),
) -> (f64, f64) {
    let mut worst = (0.0, 0.0);
    for i in 0..a.0.len() {
        if a.0[i] < band.0 || a.0[i] > band.1 || a.2[i] < 0.9 {
            continue;
        }
        let rel = (a.1[i] - b.1[i]).abs() / b.1[i];
        if rel > worst.0 {
            worst = (rel, a.0[i]);
        }
    }
    worst
}

#[test]
fn halving_the_time_step_changes_head_transmissibility_by_under_one_percent() {
    let coarse = head_vertical_gain(DEFAULT_TIME_STEP_S, false);
    let fine = head_vertical_gain(DEFAULT_TIME_STEP_S / 2.0, false);
    let (rel, at) = largest_relative_difference(&coarse, &fine, (0.5, 20.0));
    println!(
        "halving the step from {DEFAULT_TIME_STEP_S} s changes |T_head,z| by at most {:.4} % (at {at:.2} Hz)",
        100.0 * rel
    );
    assert!(rel < 0.01, "{:.3} % at {at} Hz", 100.0 * rel);
}

/// f32 (the precision of the WGSL kernels) against f64: within 0.5 % over 0.5–20 Hz.
#[test]
fn f32_agrees_with_f64_within_half_a_percent() {
    let single = head_vertical_gain(DEFAULT_TIME_STEP_S, true);
    let double = head_vertical_gain(DEFAULT_TIME_STEP_S, false);
    let (rel, at) = largest_relative_difference(&single, &double, (0.5, 20.0));
    println!("f32 vs f64: |T_head,z| differs by at most {:.4} % (at {at:.2} Hz)", 100.0 * rel);
    assert!(rel < 0.005, "{:.3} % at {at} Hz", 100.0 * rel);
}

/// The base-motion formulation for every kind of seat axis: fore-aft translation and pitch rotation
/// (which also tilts gravity and makes the frame rotate) agree between the time-domain solver and the
/// linearisation at small amplitude.
#[test]
fn fore_aft_and_pitch_inputs_agree_with_the_linearised_response() {
    let model = m50("erect_high");
    let eq = equilibrium(&model);
    let lin = linearise(&model, &eq);
    let layout = OutputLayout::new(&model);
    for (axis, rms) in [(0usize, 0.05), (4usize, 0.05)] {
        let mut excitation = vertical_random(rms, 120.0, 21);
        excitation.axis = axis;
        excitation.band_hz = [0.5, 12.0];
        let (rec, start) = run::<f64>(&model, &eq, &excitation, DEFAULT_TIME_STEP_S);
        let mut checked = 0;
        for (sensor, quantity, out_axis) in
            [("head", Quantity::Accel, 0), ("chest", Quantity::Accel, 0), ("head", Quantity::AngVel, 1)]
        {
            let est = h1(&model, &rec, start, (sensor, quantity, out_axis), axis, SEGMENT);
            let ch = layout.find(sensor, quantity, out_axis).unwrap();
            let picks: Vec<usize> = (0..est.freqs_hz.len())
                .filter(|&i| (1.0..=10.0).contains(&est.freqs_hz[i]) && est.coherence[i] > 0.95)
                .collect();
            let freqs: Vec<f64> = picks.iter().map(|&i| est.freqs_hz[i]).collect();
            let h_lin = lin.frequency_response(&freqs, axis, &[ch]);
            for (j, &i) in picks.iter().enumerate() {
                let rel = (est.h1[i].norm() - h_lin[j][0].norm()).abs() / h_lin[j][0].norm();
                assert!(
                    rel < 0.03,
                    "input {axis}: {sensor} {quantity:?} {out_axis} at {:.2} Hz differs by {:.2} %",
                    est.freqs_hz[i],
                    100.0 * rel
                );
                checked += 1;
            }
        }
        assert!(checked > 100, "input axis {axis}: only {checked} coherent bins");
    }
}
