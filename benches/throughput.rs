//! CPU solver throughput: occupant-seconds simulated per wall-clock second at the default time step,
//! on 1 and 2 threads, and floating-point operations per step counted with `FlopCounter`.
//!
//! Run with `cargo bench --bench throughput` (`BENCH_ONLY=readback` for the GPU readback section alone). Ratios measured in one run are what to compare (the
//! machines are shared and noisy).

use ridesweep::excitation::RandomWideband;
use ridesweep::math::FlopCounter;
use ridesweep::model::{EhmParameters, Posture, Subject, assemble_ehm};
use ridesweep::solver::batch::{Precision, run_batch};
use ridesweep::solver::{BaseMotion, DEFAULT_TIME_STEP_S, Dynamics, Stepper, solve_equilibrium};
use std::time::Instant;

/// The machine's f32 peak (GFLOP/s): cores × clock × 32 (two 8-lane FMA units per core, AVX2).
fn cpu_peak_f32_gflops() -> f64 {
    let mhz = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines().find(|l| l.starts_with("cpu MHz")).and_then(|l| l.split(':').nth(1)?.trim().parse::<f64>().ok())
        })
        .unwrap_or(2500.0);
    rayon::current_num_threads() as f64 * mhz * 1e-3 * 32.0
}

/// A GPU's f32 peak (GFLOP/s, without tensor cores) from its adapter name, where the vendor's data sheet
/// gives it: NVIDIA H100 SXM 66.9 and PCIe 51.2 TFLOP/s, H200 66.9, A100 19.5, L40S 91.6, L4 30.3,
/// RTX 4090 82.6.
fn gpu_peak_f32_gflops(name: &str) -> Option<f64> {
    let table = [
        ("H100 PCIe", 51_200.0),
        ("H100", 66_900.0),
        ("H200", 66_900.0),
        ("A100", 19_500.0),
        ("L40S", 91_600.0),
        ("L4", 30_300.0),
        ("RTX 4090", 82_600.0),
    ];
    table.iter().find(|(key, _)| name.contains(key)).map(|(_, peak)| *peak)
}

/// Occupant-seconds per second at batch sizes 1, 64, 1,024 and 16,384 (and 131,072 on a real GPU) on the CPU (f32 lanes) and on every
/// GPU adapter present (the software adapter included), each batch through the same seat motion; on a
/// real GPU at workgroup sizes 32 to 256; each GPU run with frames, with frames and the metrics'
/// weighted signals accumulated in the kernel (what a sweep runs), and with those signals alone.
fn batch_sizes(model: &ridesweep::model::Model, eq: &ridesweep::solver::State<f64>, flops_per_step: u64) {
    use ridesweep::metrics::streaming::StreamPlan;
    use ridesweep::solver::gpu::{AdapterChoice, GpuContext};
    let h = DEFAULT_TIME_STEP_S;
    let cpu_peak = cpu_peak_f32_gflops();
    // (name, context, peak GFLOP/s, occupant-seconds simulated per measurement)
    let mut backends: Vec<(String, Option<GpuContext>, Option<f64>, f64)> =
        vec![("cpu f32".into(), None, Some(cpu_peak), 800.0)];
    if let Ok(first) = GpuContext::new(AdapterChoice::Gpu) {
        let name = first.info.name.clone();
        for size in [32, 64, 128, 256] {
            if let Ok(ctx) = GpuContext::with_workgroup_size(AdapterChoice::Gpu, size) {
                backends.push((format!("gpu \"{name}\" wg {size}"), Some(ctx), gpu_peak_f32_gflops(&name), 80_000.0));
            }
        }
    }
    if let Ok(ctx) = GpuContext::new(AdapterChoice::Software) {
        backends.push((
            format!("gpu \"{}\" wg {}", ctx.info.name, ctx.workgroup_size),
            Some(ctx),
            Some(cpu_peak),
            800.0,
        ));
    }
    println!("batch sizes (occupant-seconds per measurement fixed, so simulated time shrinks as the batch grows):");
    for (name, ctx, peak, occupant_seconds) in &mut backends {
        // A real GPU goes on to 131,072 (issue 18's largest batch); lavapipe stops at 16,384.
        let largest = if *occupant_seconds > 1000.0 { 131_072 } else { 16_384 };
        for batch in [1usize, 64, 1024, 16384, 131_072].into_iter().filter(|b| *b <= largest) {
            let seconds = (*occupant_seconds / batch as f64).clamp(0.05, 10.0);
            let excitation = RandomWideband::vertical(1.0, 0.0, seconds, 1);
            let base = excitation.sample(h).base_motion(model.gravity_mps2);
            let variants: Vec<_> = (0..batch).map(|_| (model.clone(), eq.clone())).collect();
            let plan = StreamPlan::seat_weighted(&["head", "pelvis"], 0..usize::MAX);
            // A GPU: frames; frames and the streamed metrics (what a sweep runs); the streamed metrics
            // alone (no frames read back). The CPU records frames.
            let modes: Vec<(bool, Option<&StreamPlan>)> = if ctx.is_some() {
                vec![(true, None), (true, Some(&plan)), (false, Some(&plan))]
            } else {
                vec![(true, None)]
            };
            let mut rates = Vec::new();
            for (frames, stream) in modes {
                let t = Instant::now();
                let recs = match ctx.as_mut() {
                    None => run_batch(&variants, &base, h, 5, Precision::F32),
                    Some(ctx) => {
                        ctx.record_frames = frames;
                        ctx.run(&variants, &base, h, 5, stream).expect("GPU run")
                    }
                };
                let wall = t.elapsed().as_secs_f64();
                assert!(recs.iter().all(|r| r.status == ridesweep::solver::VariantStatus::Ok));
                rates.push(batch as f64 * seconds / wall);
            }
            let rate = rates[0];
            let gflops = rate / h * flops_per_step as f64 / 1e9;
            let of_peak = match peak {
                Some(p) => format!(" ({:.2} % of the f32 peak)", 100.0 * gflops / *p),
                None => " (f32 peak of this adapter unknown)".to_string(),
            };
            let streamed = match rates[1..] {
                [with, alone] => format!(
                    "; with the streamed metrics {with:.1} ({:.2}×), metrics alone {alone:.1} ({:.2}×)",
                    with / rate,
                    alone / rate
                ),
                _ => String::new(),
            };
            println!(
                "  {name:<44} batch {batch:>6}: {rate:>10.1} occupant-s/s, {gflops:>8.2} GFLOP/s{of_peak}{streamed}"
            );
        }
    }
    println!("f32 peak of this CPU: {cpu_peak:.0} GFLOP/s");
}

/// Bytes read back per variant and throughput of a sweep's reductions (streamed ISO 2631-1 values,
/// the seat force's and efforts' moments, Welch spectra of every spectral channel at the 40 bins of
/// 0.5–20 Hz with 2 s segments) at records of 20 s and 120 s, without frames and with them (20 s), on
/// every GPU adapter: without frames the readback does not grow with the record (issue 18).
fn readback_by_record_length(model: &ridesweep::model::Model, eq: &ridesweep::solver::State<f64>) {
    use ridesweep::metrics::streaming::{SpectraStream, StreamPlan};
    use ridesweep::solver::gpu::{AdapterChoice, GpuContext, device::readback_bytes};
    use ridesweep::solver::request::BatchRequest;
    let h = DEFAULT_TIME_STEP_S;
    let contexts: Vec<(GpuContext, usize)> = [(AdapterChoice::Gpu, 16_384), (AdapterChoice::Software, 8)]
        .into_iter()
        .filter_map(|(choice, batch)| GpuContext::new(choice).ok().map(|c| (c, batch)))
        .collect();
    println!("readback per variant with the sweep's reductions (records of 20 s and 120 s):");
    for (ctx, batch) in &contexts {
        let variants: Vec<_> = (0..*batch).map(|_| (model.clone(), eq.clone())).collect();
        for (seconds, frames) in [(20.0, false), (120.0, false), (20.0, true)] {
            let excitation = RandomWideband::vertical(1.0, 1.0, seconds - 1.0, 1);
            let motion = excitation.sample(h);
            let base = motion.base_motion(model.gravity_mps2);
            let samples = motion.analysis_start / 5..(base.len() - 1).div_ceil(5);
            let spectra = SpectraStream {
                input_axis: 2,
                start_sample: samples.start,
                segment_len: 400,
                bins: (1..=40).collect(),
                sensors: None,
            };
            let plan = StreamPlan {
                spectra: Some(spectra),
                moments: true,
                ..StreamPlan::seat_weighted(&["head", "pelvis"], samples)
            };
            let request = BatchRequest {
                variants: &variants,
                base: &base,
                step: ridesweep::solver::StepSettings {
                    time_step_s: h,
                    decimation: 5,
                    integrator: ridesweep::solver::Integrator::Rk4,
                },
                stream: Some(&plan),
                frames,
            };
            let before = readback_bytes();
            let t = Instant::now();
            let recs = ctx.run_request(&request).expect("GPU run");
            let wall = t.elapsed().as_secs_f64();
            assert!(recs.iter().all(|r| r.status == ridesweep::solver::VariantStatus::Ok && r.reduced.is_some()));
            let per_variant = (readback_bytes() - before) as f64 / *batch as f64;
            println!(
                "  {:<40} batch {batch:>6}, {seconds:>5.0} s, frames {frames:<5}: {per_variant:>12.0} bytes per variant, {:>10.1} occupant-s/s",
                ctx.info.name,
                *batch as f64 * seconds / wall
            );
        }
    }
}

/// Counted flops of one RK4 step (four evaluations of the dynamics function) and of one ROS34PW2
/// step, and where an evaluation's go (kinematics, forces, articulated-body algorithm); prints them
/// and returns the RK4 step's.
fn count_flops(model: &ridesweep::model::Model, eq: &ridesweep::solver::State<f64>, h: f64) -> u64 {
    let mut stepper = Stepper::new(Dynamics::<FlopCounter>::new(model));
    let mut state = eq.convert::<FlopCounter>();
    let rest = BaseMotion {
        accel_mps2: ridesweep::math::Vec3::from_f64([0.0, 0.0, 0.3]),
        ang_vel_radps: ridesweep::math::Vec3::zero(),
        ang_acc_radps2: ridesweep::math::Vec3::zero(),
        gravity_mps2: ridesweep::math::Vec3::from_f64([0.0, 0.0, -9.81]),
        floor_offset_m: ridesweep::math::Vec3::zero(),
        floor_velocity_mps: ridesweep::math::Vec3::zero(),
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
    // The same for ROS34PW2 at 5 ms (three evaluations, four solves, the linear-exact corrections),
    // and both per simulated second at their steps (RK4 at its default 1 ms).
    {
        let implicit_h = 5.0e-3;
        let lin = ridesweep::solver::linearise(model, eq);
        let part = ridesweep::solver::rosenbrock::ImplicitPart::<FlopCounter>::new(
            &[(&lin, eq)],
            model.dof_count(),
            model.controllers.len(),
            implicit_h,
        )
        .expect("the M50's iteration matrix is regular");
        let mut stepper = Stepper::rosenbrock(Dynamics::<FlopCounter>::new(model), part);
        let mut state = eq.convert::<FlopCounter>();
        let mut at_rest = BaseMotion::<f64>::at_rest(9.81);
        at_rest.accel_mps2 = ridesweep::math::Vec3::from_f64([0.0, 0.0, 0.3]);
        let samples = vec![at_rest; 4];
        FlopCounter::reset();
        stepper.evaluate(&mut state, &rest);
        stepper.advance(&mut state, &samples, 1, FlopCounter(implicit_h));
        let implicit = FlopCounter::count();
        println!(
            "flops per ROS34PW2 step (counted): {implicit}; per simulated second: RK4 at 1 ms {:.2e}, ROS34PW2 at 5 ms {:.2e} ({:.1}× fewer)",
            flops_per_step as f64 / h,
            implicit as f64 / implicit_h,
            (flops_per_step as f64 / h) / (implicit as f64 / implicit_h)
        );
    }
    // Where an evaluation's flops go: the tree recursions (kinematics, articulated-body algorithm) are
    // sequential along a chain; the forces are per element, what a workgroup per variant could spread.
    {
        let d = Dynamics::<FlopCounter>::new(model);
        let mut ws = ridesweep::solver::Workspace::new(&d);
        let s = eq.convert::<FlopCounter>();
        let mut anchors = s.anchors.clone();
        let count = |f: &mut dyn FnMut()| {
            FlopCounter::reset();
            f();
            FlopCounter::count()
        };
        let kin = count(&mut || d.kinematics(&mut ws, &s.q, &s.qd, rest.ang_vel_radps));
        let forces = count(&mut || d.forces(&mut ws, &s.q, &s.qd, &s.z, &mut anchors, rest.ang_vel_radps, true));
        let aba = count(&mut || d.accelerations(&mut ws, &rest));
        let total = (kin + forces + aba) as f64;
        println!(
            "flops per evaluation: kinematics {kin} ({:.0} %), forces {forces} ({:.0} %), articulated-body algorithm {aba} ({:.0} %)",
            100.0 * kin as f64 / total,
            100.0 * forces as f64 / total,
            100.0 * aba as f64 / total
        );
    }

    flops_per_step
}

fn main() {
    let model = assemble_ehm(Subject::ehm_m50(), Posture::erect_high(), &EhmParameters::default()).unwrap();
    let eq = solve_equilibrium(&model).unwrap().state;
    // `BENCH_ONLY=readback cargo bench --bench throughput`: the readback section alone.
    if std::env::var("BENCH_ONLY").as_deref() == Ok("readback") {
        readback_by_record_length(&model, &eq);
        return;
    }
    let h = DEFAULT_TIME_STEP_S;
    let seconds = 10.0;
    let excitation = RandomWideband::vertical(1.0, 1.0, seconds - 1.0, 1);
    let base = excitation.sample(h).base_motion(model.gravity_mps2);

    let flops_per_step = count_flops(&model, &eq, h);
    if std::env::var("BENCH_ONLY").as_deref() == Ok("flops") {
        return;
    }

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
    batch_sizes(&model, &eq, flops_per_step);
    readback_by_record_length(&model, &eq);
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
