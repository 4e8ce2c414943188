//! The batched CPU solver (SIMD lanes, rayon groups) against the one-variant stepper, bit for bit.
//! (Batch size, order and an unstable neighbour are the conformance suite's, `tests/conformance.rs`.)

mod common;
use common::*;
use ridesweep::model::{EhmParameters, Model, Posture, Subject, assemble_ehm};
use ridesweep::solver::batch::{Precision, run_batch};
use ridesweep::solver::{DEFAULT_TIME_STEP_S, Dynamics, Recording, State, VariantStatus, run_variant};

fn variants() -> Vec<(Model, State<f64>)> {
    let mut out = Vec::new();
    for (k, posture) in Posture::BUILT_IN.iter().enumerate() {
        for scale in [0.8, 1.0, 1.25] {
            let mut params = EhmParameters::default();
            params.buttock.stiffness_n_per_m *= scale;
            params.thigh.damping_n_s_per_m *= scale + 0.1 * k as f64;
            let model = assemble_ehm(Subject::ehm_m50(), Posture::by_name(posture).unwrap(), &params).unwrap();
            let eq = equilibrium(&model);
            out.push((model, eq));
        }
    }
    out
}

fn base() -> Vec<ridesweep::solver::BaseMotion<f64>> {
    vertical_random(1.0, 6.0, 9).sample(DEFAULT_TIME_STEP_S).base_motion(9.81)
}

fn max_difference(a: &Recording, b: &Recording) -> f64 {
    assert_eq!(a.frames.len(), b.frames.len());
    let mut worst: f64 = 0.0;
    for (fa, fb) in a.frames.iter().zip(&b.frames) {
        for (x, y) in fa.iter().zip(fb) {
            worst = worst.max((x - y).abs() / (1.0 + y.abs()));
        }
    }
    worst
}

#[test]
fn batched_f64_lanes_match_the_one_variant_stepper() {
    let vs = variants();
    let base = base();
    let batch = run_batch(&vs, &base, DEFAULT_TIME_STEP_S, 5, Precision::F64);
    for (i, (m, s)) in vs.iter().enumerate() {
        let solo = run_variant(Dynamics::<f64>::new(m), s, &m.nominal_q, &base, DEFAULT_TIME_STEP_S, 5);
        assert_eq!(batch[i].status, VariantStatus::Ok);
        // Scalars use the SIMD types' polynomials for sin and cos: the results are bit-identical.
        assert_eq!(
            batch[i].frames,
            solo.frames,
            "variant {i} ({}) differs by {:e}",
            m.posture.name,
            max_difference(&batch[i], &solo)
        );
    }
}
