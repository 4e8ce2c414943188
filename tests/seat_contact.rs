//! The two tangential contact laws on the occupant: the stick-slip friction alternative (seed 001 §4.1)
//! runs, its result depends on the numerical ramp velocity, and it transmits fore-aft vibration
//! differently from the shear restraints.

mod common;
use common::*;
use ridesweep::model::{EhmParameters, ShearMode};
use ridesweep::solver::{DEFAULT_TIME_STEP_S, Quantity, VariantStatus};

fn chest_fore_aft_gain(params: &EhmParameters) -> (Vec<f64>, Vec<f64>) {
    let model = m50_with(params);
    let eq = equilibrium(&model);
    let mut excitation = vertical_random(1.0, 40.0, 3);
    excitation.axis = 0;
    let (rec, start) = run::<f64>(&model, &eq, &excitation, DEFAULT_TIME_STEP_S);
    assert_eq!(rec.status, VariantStatus::Ok, "{:?}", params.shear_mode);
    let est = h1(&model, &rec, start, ("chest", Quantity::Accel, 0), 0, 2048);
    let band: Vec<usize> = (0..est.freqs_hz.len()).filter(|&i| (0.5..=8.0).contains(&est.freqs_hz[i])).collect();
    (band.iter().map(|&i| est.freqs_hz[i]).collect(), band.iter().map(|&i| est.h1[i].norm()).collect())
}

fn largest_relative_change(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs() / y).fold(0.0, f64::max)
}

#[test]
fn stick_slip_friction_runs_depends_on_its_ramp_velocity_and_differs_from_shear_restraints() {
    let restraint = chest_fore_aft_gain(&EhmParameters::default());
    let mut params = EhmParameters { shear_mode: ShearMode::Friction { ramp_velocity_mps: 0.1 }, ..Default::default() };
    let madymo_default = chest_fore_aft_gain(&params);
    params.shear_mode = ShearMode::Friction { ramp_velocity_mps: 0.01 };
    let sharper = chest_fore_aft_gain(&params);
    let vs_restraint = largest_relative_change(&madymo_default.1, &restraint.1);
    let vs_ramp = largest_relative_change(&sharper.1, &madymo_default.1);
    println!(
        "fore-aft chest gain: friction (RACO2 0.1 m/s) vs restraints differ by up to {:.0} %; RACO2 0.01 vs 0.1 by up to {:.0} %",
        100.0 * vs_restraint,
        100.0 * vs_ramp
    );
    assert!(vs_restraint > 0.05, "friction and restraints transmit alike ({vs_restraint})");
    assert!(vs_ramp > 0.02, "the ramp velocity has no effect ({vs_ramp})");
}
