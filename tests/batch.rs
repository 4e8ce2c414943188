//! The batched CPU solver (SIMD lanes, rayon groups) against the one-variant stepper: the same results
//! whatever the batch size, order or lane; an unstable variant is flagged while the others go on.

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

#[test]
fn results_do_not_depend_on_batch_size_order_or_lane() {
    let vs = variants();
    let base = base();
    for precision in [Precision::F32, Precision::F64] {
        let all = run_batch(&vs, &base, DEFAULT_TIME_STEP_S, 5, precision);
        let reversed: Vec<_> = vs.iter().rev().cloned().collect();
        let back = run_batch(&reversed, &base, DEFAULT_TIME_STEP_S, 5, precision);
        let one = run_batch(&vs[5..6], &base, DEFAULT_TIME_STEP_S, 5, precision);
        for i in 0..vs.len() {
            assert_eq!(
                all[i].frames,
                back[vs.len() - 1 - i].frames,
                "{precision:?}: variant {i} changed with the order"
            );
        }
        assert_eq!(all[5].frames, one[0].frames, "{precision:?}: variant 5 changed with the batch size");
    }
}

#[test]
fn an_unstable_variant_is_flagged_and_the_others_go_on() {
    let mut vs: Vec<_> = variants().into_iter().filter(|(m, _)| m.posture.name == "erect_high").collect();
    let good = vs.clone();
    // A buttock contact 10⁴ times stiffer puts its mode far outside RK4's stability region at 1 ms.
    for c in vs[1].0.contacts.iter_mut().filter(|c| c.name.starts_with("buttock")) {
        c.stiffness_n_per_m *= 1e4;
    }
    let base = base();
    let recs = run_batch(&vs, &base, DEFAULT_TIME_STEP_S, 5, Precision::F64);
    let VariantStatus::Unstable { time_s, reason } = &recs[1].status else { panic!("variant 1 was not flagged") };
    assert!(*time_s > 0.0 && *time_s < 6.0, "{time_s}");
    assert!(!reason.is_empty());
    assert!(recs[1].final_state.q.iter().all(|v| v.is_finite()), "the frozen state is the last plausible one");
    let reference = run_batch(&good, &base, DEFAULT_TIME_STEP_S, 5, Precision::F64);
    for i in [0, 2] {
        assert_eq!(recs[i].status, VariantStatus::Ok);
        assert_eq!(recs[i].frames, reference[i].frames, "variant {i} was affected by its unstable neighbour");
    }
}
