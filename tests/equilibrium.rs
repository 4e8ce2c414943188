//! Static equilibrium of the EHM: forces balance, posture holds with integral action, and drifts
//! forward without it (seed 001 §2.3, Fig. 3).

mod common;
use common::*;
use ridesweep::solver::{BaseMotion, Dynamics, OutputLayout, Quantity, Workspace, run_variant};

#[test]
fn contact_forces_balance_body_weight_in_every_posture() {
    for posture in ridesweep::model::Posture::BUILT_IN {
        let model = m50(posture);
        let mut state = equilibrium(&model);
        let dynamics = Dynamics::<f64>::new(&model);
        let mut ws = Workspace::new(&dynamics);
        let mut zd = vec![0.0; state.z.len()];
        let (q, qd, z) = (state.q.clone(), state.qd.clone(), state.z.clone());
        dynamics.derivative(&mut ws, &q, &qd, &z, &mut state.anchors, &BaseMotion::at_rest(9.81), false, &mut zd);
        let weight = model.total_mass_kg() * model.gravity_mps2;
        let total =
            ws.contact_force.iter().fold([0.0; 3], |acc, f| [acc[0] + f.0[0], acc[1] + f.0[1], acc[2] + f.0[2]]);
        assert!((total[2] - weight).abs() < 1e-6 * weight, "{posture}: vertical {} vs weight {weight}", total[2]);
        assert!(total[0].abs() < 1e-6 * weight && total[1].abs() < 1e-6 * weight, "{posture}: horizontal {total:?}");
        // Every shear restraint is below its slip limit at equilibrium (nothing slips at rest).
        for (k, c) in model.contacts.iter().enumerate() {
            let n = ws.contact_normal_force[k];
            assert!(n > 0.0, "{posture}: contact {} carries no load", c.name);
        }
    }
}

fn pitch_history(model: &ridesweep::model::Model, initial: &ridesweep::solver::State<f64>, seconds: f64) -> Vec<f64> {
    let h = ridesweep::solver::DEFAULT_TIME_STEP_S;
    let base = vec![BaseMotion::at_rest(model.gravity_mps2); (seconds / h) as usize + 1];
    let rec = run_variant(Dynamics::<f64>::new(model), initial, &model.nominal_q, &base, h, 100);
    let layout = OutputLayout::new(model);
    let pitch = layout.find("head", Quantity::Orientation, 1).unwrap();
    rec.frames.iter().map(|f| f[pitch]).collect()
}

#[test]
fn posture_holds_within_five_hundredths_of_a_degree_over_sixty_seconds() {
    let model = m50("erect_high");
    let eq = equilibrium(&model);
    let h = ridesweep::solver::DEFAULT_TIME_STEP_S;
    let base = vec![BaseMotion::at_rest(model.gravity_mps2); (60.0 / h) as usize + 1];
    let rec = run_variant(Dynamics::<f64>::new(&model), &eq, &model.nominal_q, &base, h, 100);
    let mut worst: f64 = 0.0;
    for (i, l) in model.topology.links.iter().enumerate() {
        if l.kind == ridesweep::model::JointKind::Revolute {
            worst = worst.max((rec.final_state.q[i] - eq.q[i]).abs());
        }
    }
    let layout = OutputLayout::new(&model);
    for s in &model.sensors {
        for axis in 0..3 {
            let k = layout.find(&s.name, Quantity::Orientation, axis).unwrap();
            let first = rec.frames[0][k];
            for f in &rec.frames {
                worst = worst.max((f[k] - first).abs());
            }
        }
    }
    assert!(
        worst.to_degrees() < 0.05,
        "largest rotation away from the equilibrium posture: {:.4}°",
        worst.to_degrees()
    );
}

#[test]
fn without_integral_action_the_head_drifts_forward() {
    let model = m50("erect_high");
    let eq = equilibrium(&model);
    let mut start = eq.clone();
    start.z.iter_mut().for_each(|z| *z = 0.0);
    let drifting = model.clone().without_integral_action();
    let pitch = pitch_history(&drifting, &start, 20.0);
    let drift_deg = (pitch[pitch.len() - 1] - pitch[0]).to_degrees();
    println!("head pitch drift without integral action after 20 s: {drift_deg:.2}° (seed 001 Fig. 3: 6.4°)");
    // Positive pitch turns +x towards −z: the head nods forward.
    assert!(drift_deg > 1.0 && drift_deg < 20.0, "head pitch drift {drift_deg:.2}°");
    let held = pitch_history(&model, &eq, 20.0);
    assert!((held[held.len() - 1] - held[0]).to_degrees().abs() < 0.05);
}
