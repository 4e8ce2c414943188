//! With damping, control and friction removed and the contacts made conservative springs, the stepper
//! must conserve mechanical energy: the drift over 20 s at the default step stays below 1e-4 of the
//! total energy (gravitational datum at the seat frame origin). A stricter measure that does not depend
//! on the datum, the drift relative to the energy put in by the initial perturbation, is RK4's
//! truncation error: below 1e-2 at the default step and below 1e-4 at half of it (it falls about
//! 30-fold per halving, as a fifth-order local error should).

mod common;
use common::*;
use ridesweep::solver::{BaseMotion, DEFAULT_TIME_STEP_S, Dynamics, Stepper};

#[test]
fn conservative_occupant_conserves_energy_over_twenty_seconds() {
    let (total, put_in, drift) = energy_drift(m50("erect_high"), DEFAULT_TIME_STEP_S);
    assert!(put_in > 1e-3);
    assert!(
        drift < 1e-4 * total.abs(),
        "energy drift {drift:.3e} J is {:.2e} of the total {total:.3} J",
        drift / total.abs()
    );
    assert!(drift < 1e-2 * put_in, "energy drift {drift:.3e} J is {:.2e} of the {put_in:.4} J put in", drift / put_in);
    let (_, _, drift_half) = energy_drift(m50("erect_high"), DEFAULT_TIME_STEP_S / 2.0);
    assert!(
        drift_half < 1e-4 * put_in,
        "at half the step the drift is {:.2e} of the energy put in",
        drift_half / put_in
    );
    assert!(drift_half < drift / 16.0, "halving the step cut the drift only from {drift:.3e} to {drift_half:.3e} J");
}

/// Elements between two bodies of the occupant — the hands' contacts with the thighs (`separate_arms`)
/// and the bonded spring between the visceral masses (`wobbling_viscera`) — apply equal and opposite
/// forces at one material point, so they conserve energy like the seat's contacts.
#[test]
fn body_to_body_elements_conserve_energy() {
    let features = ridesweep::model::Features::from_names(&["separate_arms", "wobbling_viscera"]).unwrap();
    let model = m50_with(&ridesweep::model::EhmParameters { features, ..Default::default() });
    assert!(model.contacts.iter().filter(|c| c.surface_link.is_some()).count() == 3);
    let (total, put_in, drift) = energy_drift(model, DEFAULT_TIME_STEP_S / 2.0);
    assert!(drift < 1e-4 * total.abs() && drift < 1e-2 * put_in, "drift {drift:.3e} J of {put_in:.4} J put in");
}

/// Total energy, energy put in, and the largest drift (J) over 20 s at step `h`.
fn energy_drift(model: ridesweep::model::Model, h: f64) -> (f64, f64, f64) {
    let eq = equilibrium(&model);
    // Controllers become passive preloaded springs that hold the equilibrium posture.
    let model = conservative(model, Some(&eq));
    let dynamics = Dynamics::<f64>::new(&model);
    let mut stepper = Stepper::new(dynamics.clone());
    let mut state = eq.clone();
    let rest = BaseMotion::at_rest(model.gravity_mps2);
    let energy = |s: &ridesweep::solver::State<f64>, ws: &mut ridesweep::solver::Workspace<f64>| {
        dynamics.kinematics(ws, &s.q, &s.qd, rest.ang_vel_radps);
        dynamics.energy(ws, &s.q, &s.anchors, rest.gravity_mps2)
    };
    let mut ws = ridesweep::solver::Workspace::new(&dynamics);
    let e_rest = energy(&state, &mut ws);
    for (name, v) in [
        ("pelvis.z", 0.01),
        ("pelvis.x", 0.005),
        ("upper_neck.pitch", 0.05),
        ("l4_l5.roll", 0.02),
        ("hip_left.yaw", 0.02),
    ] {
        state.qd[model.dof_index(name).unwrap()] = v;
    }
    let e0 = energy(&state, &mut ws);
    let put_in = e0 - e_rest;
    let mut worst: f64 = 0.0;
    for _ in 0..(20.0 / h) as usize {
        stepper.step(&mut state, &rest, &rest, &rest, h);
        worst = worst.max((energy(&state, &mut ws) - e0).abs());
    }
    println!(
        "step {h} s: total energy {e0:.3} J, energy put in {put_in:.4} J, worst drift {worst:.3e} J ({:.2e} of the total, {:.2e} of the energy put in)",
        worst / e0.abs(),
        worst / put_in
    );
    (e0, put_in, worst)
}
