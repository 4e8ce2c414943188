//! Feet on a stationary floor (`[seat] feet = "stationary"`, `model::Feet`): the floor stays still while
//! the seat moves, so the feet's contacts move relative to the seat by the seat's translation reversed.
//! Checked against closed forms (a floor lowered below the feet carries nothing, and the seat then
//! carries the whole weight), against the linearised model (whose state carries the floor's offset as
//! two more integrators) and against the footrest that moves with the seat.

mod common;
use common::*;
use ridesweep::excitation::analytic::SineDwell;
use ridesweep::model::{EhmParameters, Feet, Model, Posture, Subject, assemble_ehm};
use ridesweep::solver::batch::{Precision, run_batch};
use ridesweep::solver::{BaseMotion, OutputLayout, Quantity, Recording, State, VariantStatus, linearise};

/// Seed 001's M50 erect without a backrest, with its feet as `feet`.
fn occupant(feet: Feet) -> Model {
    let posture = Posture { feet, ..Posture::erect_no_backrest() };
    assemble_ehm(Subject::ehm_m50(), posture, &EhmParameters::default()).unwrap()
}

fn run_one(model: &Model, eq: &State<f64>, base: &[BaseMotion<f64>], h: f64, decimation: usize) -> Recording {
    let rec = run_batch(&[(model.clone(), eq.clone())], base, h, decimation, Precision::F64).swap_remove(0);
    assert_eq!(rec.status, VariantStatus::Ok);
    rec
}

/// The seat held still and the floor lowered 0.15 m (a constant offset, no acceleration): after the
/// legs settle, the floor carries no force and the seat pan carries the whole weight, m·g vertically
/// (no backrest); with the feet on the floor at rest, the floor carries part of it.
#[test]
fn a_floor_lowered_below_the_feet_carries_nothing() {
    let model = occupant(Feet::Stationary);
    let eq = equilibrium(&model);
    let layout = OutputLayout::new(&model);
    let (seat, floor) = (
        layout.find("seat_pan", Quantity::SurfaceForce, 2).unwrap(),
        layout.find("floor", Quantity::SurfaceForce, 2).unwrap(),
    );
    let weight_n = model.total_mass_kg() * model.gravity_mps2;
    let at_rest = BaseMotion::<f64>::at_rest(model.gravity_mps2);
    let h = 1.0e-3;
    let still = run_one(&model, &eq, &vec![at_rest; 2001], h, 100);
    let resting = still.frames.last().unwrap();
    assert!(resting[floor] > 0.05 * weight_n, "the feet carry {:.1} N of {weight_n:.1} N at rest", resting[floor]);
    assert!((resting[seat] + resting[floor] - weight_n).abs() < 1e-3 * weight_n, "{resting:?}");
    let lowered = BaseMotion { floor_offset_m: ridesweep::math::Vec3([0.0, 0.0, -0.15]), ..at_rest };
    let rec = run_one(&model, &eq, &vec![lowered; 8001], h, 100);
    let last = rec.frames.last().unwrap();
    println!("floor lowered 0.15 m: seat {:.2} N, floor {:.3} N, weight {weight_n:.2} N", last[seat], last[floor]);
    assert_eq!(last[floor], 0.0, "the feet hang free");
    assert!((last[seat] - weight_n).abs() < 2e-3 * weight_n, "seat {:.2} N against m·g {weight_n:.2} N", last[seat]);
    // A footrest that moves with the seat is not the floor: the offset does not reach it.
    let moving = occupant(Feet::Moving);
    let rec = run_one(&moving, &equilibrium(&moving), &vec![lowered; 2001], h, 100);
    let last = rec.frames.last().unwrap();
    assert!((last[floor] - resting[floor]).abs() < 1e-3 * weight_n, "{} against {}", last[floor], resting[floor]);
}

/// Amplitude and phase of `x` at `frequency_hz` (a single-bin DFT over whole cycles).
fn phasor(x: &[f64], sample_interval_s: f64, frequency_hz: f64) -> nalgebra::Complex<f64> {
    let w = std::f64::consts::TAU * frequency_hz * sample_interval_s;
    let sum: nalgebra::Complex<f64> =
        x.iter().enumerate().map(|(k, v)| nalgebra::Complex::from_polar(*v, -w * k as f64)).sum();
    sum * (2.0 / x.len() as f64)
}

/// A 3 Hz vertical dwell (0.3 m/s², 0.84 mm of seat displacement): on a stationary floor the head's
/// and the floor force's response in the time domain match the linearised model's |H| and phase, whose
/// state integrates the floor's offset on its own; and the floor force differs from the footrest's.
#[test]
fn stationary_feet_follow_the_linearised_model_and_differ_from_a_footrest() {
    let (f_hz, a_mps2, h) = (3.0, 0.3, 1.0e-3);
    let dwell = SineDwell {
        axis: 2,
        frequency_hz: f_hz,
        amplitude_mps2: Some(a_mps2),
        amplitude_g: None,
        amplitude_radps2: None,
        duration_s: 12.0,
        ramp_s: 1.0,
        drop_s: 2.0,
    };
    let response = |feet: Feet| {
        let model = occupant(feet);
        let eq = equilibrium(&model);
        let layout = OutputLayout::new(&model);
        let channels = [
            layout.find("head", Quantity::Accel, 2).unwrap(),
            layout.find("floor", Quantity::SurfaceForce, 2).unwrap(),
        ];
        let motion = dwell.sample(h);
        let rec = run_one(&model, &eq, &motion.base_motion(model.gravity_mps2), h, 1);
        // 4–10 s: 18 whole cycles at full amplitude.
        let (start, n) = (4000, 6000);
        let input: Vec<f64> = rec.input[start..start + n].iter().map(|u| u[2]).collect();
        let u = phasor(&input, h, f_hz);
        let linear = linearise(&model, &eq).frequency_response(&[f_hz], 2, &channels).swap_remove(0);
        let time: Vec<nalgebra::Complex<f64>> = channels
            .iter()
            .map(|&ch| {
                let y: Vec<f64> = rec.frames[start..start + n].iter().map(|f| f[ch]).collect();
                phasor(&y, h, f_hz) / u
            })
            .collect();
        (time, linear)
    };
    let (time, linear) = response(Feet::Stationary);
    for (k, name) in ["head z", "floor force z"].iter().enumerate() {
        let rel = (time[k] - linear[k]).norm() / linear[k].norm();
        println!(
            "stationary feet, {name}: time domain {:.4}, linearised {:.4} ({:.2} %)",
            time[k],
            linear[k],
            100.0 * rel
        );
        assert!(rel < 0.01, "{name}: {} against {}", time[k], linear[k]);
    }
    let (footrest, _) = response(Feet::Moving);
    let ratio = time[1].norm() / footrest[1].norm();
    println!("floor force per unit seat acceleration: stationary / footrest = {ratio:.2}");
    assert!(!(0.8..1.25).contains(&ratio), "the stationary floor changes nothing: ratio {ratio}");
}
