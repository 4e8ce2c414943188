//! CPU solver throughput: occupant-seconds simulated per wall-clock second at the default time step,
//! on 1 and 2 threads, and floating-point operations per step counted with `FlopCounter`.
//!
//! Run with `cargo bench --bench throughput`. Ratios measured in one run are what to compare (the
//! machines are shared and noisy).

use ridesweep::excitation::RandomWideband;
use ridesweep::math::FlopCounter;
use ridesweep::model::{EhmParameters, Posture, Subject, assemble_ehm};
use ridesweep::solver::batch::{Precision, run_batch};
use ridesweep::solver::{BaseMotion, DEFAULT_TIME_STEP_S, Dynamics, Stepper, solve_equilibrium};
use std::time::Instant;

fn main() {
    let model = assemble_ehm(Subject::ehm_m50(), Posture::erect_high(), &EhmParameters::default()).unwrap();
    let eq = solve_equilibrium(&model).unwrap().state;
    let h = DEFAULT_TIME_STEP_S;
    let seconds = 10.0;
    let excitation = RandomWideband {
        axis: 2,
        band_hz: [0.5, 20.0],
        rms: 1.0,
        settling_s: 0.0,
        phase_in_s: 1.0,
        duration_s: seconds - 1.0,
        seed: 1,
    };
    let base = excitation.sample(h).base_motion(model.gravity_mps2);

    // Counted flops of one RK4 step (four evaluations of the dynamics function).
    let mut stepper = Stepper::new(Dynamics::<FlopCounter>::new(&model));
    let mut state = eq.convert::<FlopCounter>();
    let rest = BaseMotion {
        accel_mps2: ridesweep::math::Vec3::from_f64([0.0, 0.0, 0.3]),
        ang_vel_radps: ridesweep::math::Vec3::zero(),
        ang_acc_radps2: ridesweep::math::Vec3::zero(),
        gravity_mps2: ridesweep::math::Vec3::from_f64([0.0, 0.0, -9.81]),
    };
    FlopCounter::reset();
    stepper.step(&mut state, &rest, &rest, &rest, FlopCounter(h));
    let flops_per_step = FlopCounter::count();
    println!(
        "model: {} DOF, {} contacts, {} controllers",
        model.dof_count(),
        model.contacts.len(),
        model.controllers.len()
    );
    println!("flops per RK4 step (counted): {flops_per_step} ({} per dynamics evaluation)", flops_per_step / 4);

    // 32 variants: 4 groups of 8 f32 lanes, 8 groups of 4 f64 lanes.
    let variants = 32;
    let batch: Vec<_> = (0..variants).map(|_| (model.clone(), eq.clone())).collect();
    let mut rates = Vec::new();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        for precision in [Precision::F64, Precision::F32] {
            let t = Instant::now();
            let decimation = std::env::var("DECIMATION").ok().and_then(|v| v.parse().ok()).unwrap_or(5);
            let recs = pool.install(|| run_batch(&batch, &base, h, decimation, precision));
            let wall = t.elapsed().as_secs_f64();
            assert!(recs.iter().all(|r| r.status == ridesweep::solver::VariantStatus::Ok));
            let rate = variants as f64 * seconds / wall;
            let steps_per_s = rate / h;
            println!(
                "{threads} thread(s), {precision:?}: {rate:.1} occupant-s/s ({:.0} occupant-steps/s, {:.2} GFLOP/s)",
                steps_per_s,
                steps_per_s * flops_per_step as f64 / 1e9
            );
            rates.push(((threads, precision), rate));
        }
    }
    // One variant alone, scalar f64 (what a single-occupant run gets).
    let t = Instant::now();
    let solo = ridesweep::solver::run_variant(Dynamics::<f64>::new(&model), &eq, &model.nominal_q, &base, h, 5);
    assert_eq!(solo.status, ridesweep::solver::VariantStatus::Ok);
    let solo_rate = seconds / t.elapsed().as_secs_f64();
    println!("one variant, scalar f64, 1 thread: {solo_rate:.1} occupant-s/s ({:.0}× real time)", solo_rate);
    let r = |t, p| rates.iter().find(|((a, b), _)| *a == t && *b == p).unwrap().1;
    println!(
        "2-thread / 1-thread speed-up: f64 {:.2}×, f32 {:.2}×",
        r(2, Precision::F64) / r(1, Precision::F64),
        r(2, Precision::F32) / r(1, Precision::F32)
    );
    println!("f32 / f64 on 2 threads: {:.2}×", r(2, Precision::F32) / r(2, Precision::F64));
    println!(
        "target 1000 occupant-s/s on 2 threads: f32 at {:.0} % of it, f64 at {:.0} %",
        100.0 * r(2, Precision::F32) / 1000.0,
        100.0 * r(2, Precision::F64) / 1000.0
    );
}
