//! The generic stepper against closed forms: a rigid body on a contact spring-damper (transmissibility
//! and apparent mass) and a compound pendulum (small-oscillation frequency).

use nalgebra::Complex;
use ridesweep::excitation::RandomWideband;
use ridesweep::metrics::spectral::transfer_estimate;
use ridesweep::model::reference::{compound_pendulum, sdof_on_contact, two_body_stack};
use ridesweep::solver::{Dynamics, OutputLayout, Quantity, linearise, run_variant, solve_equilibrium};

const MASS_KG: f64 = 50.0;
const F0_HZ: f64 = 5.0;
const ZETA: f64 = 0.2;

fn sdof() -> (ridesweep::model::Model, f64, f64) {
    let w0 = std::f64::consts::TAU * F0_HZ;
    let k = MASS_KG * w0 * w0;
    let c = 2.0 * ZETA * (k * MASS_KG).sqrt();
    (sdof_on_contact(MASS_KG, k, c), k, c)
}

/// The linearised model's response to vertical seat motion at 0.25–15 Hz (0.25 Hz steps): per frequency,
/// `body`'s vertical acceleration and the seat pan's vertical force, each per seat acceleration.
fn linear_vertical_response(model: &ridesweep::model::Model, body: &str) -> Vec<(f64, Vec<Complex<f64>>)> {
    let eq = solve_equilibrium(model).unwrap();
    let lin = linearise(model, &eq.state);
    let layout = OutputLayout::new(model);
    let accel = layout.find(body, Quantity::Accel, 2).unwrap();
    let force = layout.find("seat_pan", Quantity::SurfaceForce, 2).unwrap();
    let freqs: Vec<f64> = (1..=60).map(|i| 0.25 * i as f64).collect();
    let h = lin.frequency_response(&freqs, 2, &[accel, force]);
    freqs.into_iter().zip(h).collect()
}

/// Closed-form base-excitation transmissibility of a mass on a spring-damper.
fn closed_form(f_hz: f64, k: f64, c: f64) -> Complex<f64> {
    let w = std::f64::consts::TAU * f_hz;
    Complex::new(k, w * c) / Complex::new(k - MASS_KG * w * w, w * c)
}

#[test]
fn sdof_linearisation_matches_closed_form_transmissibility_and_apparent_mass() {
    let (model, k, c) = sdof();
    for (f, row) in linear_vertical_response(&model, "body") {
        let t = closed_form(f, k, c);
        let rel_t = (row[0] - t).norm() / t.norm();
        let rel_m = (row[1] - t * MASS_KG).norm() / (t * MASS_KG).norm();
        assert!(rel_t < 0.005, "transmissibility at {f} Hz: {} vs {}", row[0], t);
        assert!(rel_m < 0.005, "apparent mass at {f} Hz: {} vs {}", row[1], t * MASS_KG);
    }
}

#[test]
fn sdof_time_domain_h1_matches_closed_form_within_half_a_percent() {
    let (model, k, c) = sdof();
    let eq = solve_equilibrium(&model).unwrap();
    // 0.5 m/s² keeps the contact in compression (static deflection 9.9 mm, dynamic ≪ that).
    let excitation = RandomWideband::vertical(0.5, 2.0, 400.0, 3);
    let h = 1e-3;
    let motion = excitation.sample(h);
    let base = motion.base_motion(model.gravity_mps2);
    let rec = run_variant(Dynamics::<f64>::new(&model), &eq.state, &model.nominal_q, &base, h, 5);
    let layout = OutputLayout::new(&model);
    let accel = layout.find("body", Quantity::Accel, 2).unwrap();
    let force = layout.find("seat_pan", Quantity::SurfaceForce, 2).unwrap();
    let start = motion.analysis_start / 5;
    let input: Vec<f64> = rec.input[start..].iter().map(|u| u[2]).collect();
    let y: Vec<f64> = rec.frames[start..].iter().map(|f| f[accel]).collect();
    let fz: Vec<f64> = rec.frames[start..].iter().map(|f| f[force]).collect();
    let est_t = transfer_estimate(&input, &y, 200.0, 8000);
    let est_m = transfer_estimate(&input, &fz, 200.0, 8000);
    let mut checked = 0;
    for i in 0..est_t.freqs_hz.len() {
        let f = est_t.freqs_hz[i];
        if !(1.0..=15.0).contains(&f) {
            continue;
        }
        let t = closed_form(f, k, c);
        assert!(est_t.coherence[i] > 0.99, "coherence {} at {f} Hz", est_t.coherence[i]);
        let rel_t = (est_t.h1[i].norm() - t.norm()).abs() / t.norm();
        let rel_m = (est_m.h1[i].norm() - MASS_KG * t.norm()).abs() / (MASS_KG * t.norm());
        assert!(rel_t < 0.005, "|T| at {f} Hz: {} vs {} ({:.3} %)", est_t.h1[i].norm(), t.norm(), 100.0 * rel_t);
        assert!(
            rel_m < 0.005,
            "|M| at {f} Hz: {} vs {} ({:.3} %)",
            est_m.h1[i].norm(),
            MASS_KG * t.norm(),
            100.0 * rel_m
        );
        checked += 1;
    }
    assert!(checked > 200, "checked {checked} frequencies");
}

const STACK_LOWER: (f64, f64, f64) = (30.0, 60_000.0, 400.0);
const STACK_UPPER: (f64, f64, f64) = (20.0, 40_000.0, 350.0);

/// The two-degree-of-freedom closed form of the stack: (upper body's transmissibility, apparent mass).
/// With Z = k + jωc: X₂ = Z₂X₁/(Z₂ − m₂ω²) and (Z₁ + Z₂ − m₁ω² − Z₂²/(Z₂ − m₂ω²))·X₁ = Z₁X₀; the seat
/// force is m₁ẍ₁ + m₂ẍ₂ (the internal force is in no seat total).
fn stack_closed_form(f_hz: f64) -> (Complex<f64>, Complex<f64>) {
    let (lower, upper) = (STACK_LOWER, STACK_UPPER);
    let w = std::f64::consts::TAU * f_hz;
    let z1 = Complex::new(lower.1, w * lower.2);
    let z2 = Complex::new(upper.1, w * upper.2);
    let (m1w2, m2w2) = (lower.0 * w * w, upper.0 * w * w);
    let x1 = z1 / (z1 + z2 - m1w2 - z2 * z2 / (z2 - m2w2));
    let x2 = z2 * x1 / (z2 - m2w2);
    (x2, x1 * lower.0 + x2 * upper.0)
}

/// Largest relative error of the upper body's |T| (H1 of `duration_s` of random vertical input at
/// `rms` m/s²) against the closed form over 1–15 Hz, and where.
fn stack_time_domain_error(bonded: bool, rms: f64, duration_s: f64) -> (f64, f64) {
    let model = two_body_stack(STACK_LOWER, STACK_UPPER, bonded);
    let eq = solve_equilibrium(&model).unwrap();
    let accel = OutputLayout::new(&model).find("upper", Quantity::Accel, 2).unwrap();
    let h = 1e-3;
    let motion = RandomWideband::vertical(rms, 2.0, duration_s, 4).sample(h);
    let base = motion.base_motion(model.gravity_mps2);
    let rec = run_variant(Dynamics::<f64>::new(&model), &eq.state, &model.nominal_q, &base, h, 5);
    let start = motion.analysis_start / 5;
    let input: Vec<f64> = rec.input[start..].iter().map(|u| u[2]).collect();
    let y: Vec<f64> = rec.frames[start..].iter().map(|f| f[accel]).collect();
    let est = transfer_estimate(&input, &y, 200.0, 8000);
    let (mut worst, mut at): (f64, f64) = (0.0, 0.0);
    for (i, f) in est.freqs_hz.iter().enumerate().filter(|(_, f)| (1.0..=15.0).contains(*f)) {
        let t = stack_closed_form(*f).0.norm();
        let e = (est.h1[i].norm() - t).abs() / t;
        if e > worst {
            (worst, at) = (e, *f);
        }
    }
    (worst, at)
}

/// A body–body element (the surface moves with the lower body, and the lower body takes the reaction),
/// as a contact and bonded: the linearised transmissibility to the upper body and the apparent mass at
/// the seat against the two-degree-of-freedom closed form, and the nonlinear model in the time domain
/// (H1 of 400 s of random input). At 0.2 m/s² the contacts stay in compression; at 4 m/s² they lift
/// off (the dynamic displacements exceed the 4.9 and 8.2 mm static deflections) and leave the linear
/// closed form, while bonded elements carry the tension and stay on it.
#[test]
fn two_body_stack_matches_the_two_degree_of_freedom_closed_form() {
    for bonded in [false, true] {
        let model = two_body_stack(STACK_LOWER, STACK_UPPER, bonded);
        for (f, row) in linear_vertical_response(&model, "upper") {
            let (t, m) = stack_closed_form(f);
            assert!((row[0] - t).norm() < 0.005 * t.norm(), "transmissibility at {f} Hz: {} vs {t}", row[0]);
            assert!((row[1] - m).norm() < 0.005 * m.norm(), "apparent mass at {f} Hz: {} vs {m}", row[1]);
        }
    }
    let (small, at) = stack_time_domain_error(false, 0.2, 400.0);
    println!("contact at 0.2 m/s²: largest |T| error 1–15 Hz {:.3} % at {at:.2} Hz", 100.0 * small);
    assert!(small < 0.01, "{small}");
    let (lifted, at) = stack_time_domain_error(false, 4.0, 400.0);
    let (bonded, at_b) = stack_time_domain_error(true, 4.0, 400.0);
    println!(
        "at 4 m/s²: contact {:.2} % at {at:.2} Hz (lifts off), bonded {:.3} % at {at_b:.2} Hz",
        100.0 * lifted,
        100.0 * bonded
    );
    assert!(lifted > 0.05, "{lifted}");
    assert!(bonded < 0.01, "{bonded}");
}

#[test]
fn compound_pendulum_frequency_matches_closed_form() {
    let (m, l, ic) = (3.0, 0.4, 0.05);
    let model = compound_pendulum(m, l, ic);
    let eq = solve_equilibrium(&model).unwrap();
    let lin = linearise(&model, &eq.state);
    let expected = (m * 9.81 * l / (ic + m * l * l)).sqrt();
    let omega = lin.eigenvalues().iter().map(|e| e.im.abs()).fold(0.0, f64::max);
    assert!((omega - expected).abs() < 1e-6 * expected, "ω = {omega}, closed form {expected}");
    // Time domain: released from 0.01 rad, the first return through zero velocity is a full period.
    let mut state = eq.state.clone();
    state.q[0] = 0.01;
    let h = 1e-4;
    let base = vec![ridesweep::solver::BaseMotion::at_rest(9.81); 40_001];
    let rec = run_variant(Dynamics::<f64>::new(&model), &state, &model.nominal_q, &base, h, 1);
    let layout = OutputLayout::new(&model);
    let pitch = layout.find("bob", Quantity::Orientation, 1).unwrap();
    let q: Vec<f64> = rec.frames.iter().map(|f| f[pitch]).collect();
    let mut crossings = vec![];
    for i in 1..q.len() {
        if q[i - 1] > 0.0 && q[i] <= 0.0 {
            crossings.push((i - 1) as f64 * h + h * q[i - 1] / (q[i - 1] - q[i]));
        }
    }
    let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let expected_period = std::f64::consts::TAU / expected;
    assert!((period - expected_period).abs() < 2e-4 * expected_period, "period {period} vs {expected_period}");
}

/// Coulomb sliding: under a constant fore-aft seat acceleration of 3 m/s² a block with μ = 0.2 slides
/// relative to the seat at −(3 − 0.2·9.81) m/s², both with the stick-slip friction law (past its ramp
/// velocity) and with a shear restraint at its force limit.
#[test]
fn sliding_block_follows_coulomb_friction_with_both_shear_laws() {
    use ridesweep::model::ShearLaw;
    use ridesweep::model::reference::block_on_seat;
    use ridesweep::solver::BaseMotion;
    let mu = 0.2;
    let a_seat = 3.0;
    let expected = -(a_seat - mu * 9.81);
    for (name, law) in [
        ("friction", ShearLaw::Friction { coefficient: mu, ramp_velocity_mps: 1e-3 }),
        ("restraint", ShearLaw::Restraint { stiffness_n_per_m: 2e4, damping_n_s_per_m: 50.0, slip_coefficient: mu }),
    ] {
        let model = block_on_seat(10.0, 1e5, law);
        let eq = solve_equilibrium(&model).unwrap();
        let h = 1e-4;
        let mut b = BaseMotion::at_rest(9.81);
        b.accel_mps2.0[0] = a_seat;
        let base = vec![b; 8_001];
        let rec = run_variant(Dynamics::<f64>::new(&model), &eq.state, &model.nominal_q, &base, h, 1);
        assert_eq!(rec.status, ridesweep::solver::VariantStatus::Ok, "{name}");
        // After a short stick phase the block slides; average its acceleration over 0.4–0.8 s.
        let layout = OutputLayout::new(&model);
        let ax = layout.find("block", Quantity::Accel, 0).unwrap();
        let late: Vec<f64> = rec.frames[4_000..].iter().map(|f| f[ax] - a_seat).collect();
        let mean = late.iter().sum::<f64>() / late.len() as f64;
        assert!(
            (mean - expected).abs() < 0.005 * expected.abs(),
            "{name}: sliding acceleration {mean} vs Coulomb {expected}"
        );
    }
    // Below the friction limit the block sticks (relative acceleration → 0).
    let model = block_on_seat(
        10.0,
        1e5,
        ShearLaw::Restraint { stiffness_n_per_m: 2e4, damping_n_s_per_m: 200.0, slip_coefficient: mu },
    );
    let eq = solve_equilibrium(&model).unwrap();
    let mut b = BaseMotion::at_rest(9.81);
    b.accel_mps2.0[0] = 1.0;
    let rec = run_variant(Dynamics::<f64>::new(&model), &eq.state, &model.nominal_q, &vec![b; 20_001], 1e-4, 1);
    let layout = OutputLayout::new(&model);
    let ax = layout.find("block", Quantity::Accel, 0).unwrap();
    let last = rec.frames.last().unwrap()[ax] - 1.0;
    assert!(last.abs() < 1e-3, "sticking block still accelerates at {last} relative to the seat");
}
