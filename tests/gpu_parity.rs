//! The WGSL kernel against the CPU stepper in f32, on the software Vulkan adapter (Mesa lavapipe), or on
//! a real GPU with RIDESWEEP_GPU_ADAPTER=gpu (scripts/gpu-check.sh). Without an adapter these tests say
//! that they were skipped; with RIDESWEEP_REQUIRE_GPU=1 (as `.ci/run` sets) a missing adapter fails them.

mod common;
use common::ReplaceOnce;
use common::*;
use ridesweep::model::{EhmParameters, Model, Posture, ShearMode, Subject, assemble_ehm};
use ridesweep::solver::batch::{Precision, run_batch};
use ridesweep::solver::gpu::GpuContext;
use ridesweep::solver::{BaseMotion, DEFAULT_TIME_STEP_S, OutputLayout, Quantity, Recording, State, VariantStatus};

fn software_gpu() -> Option<GpuContext> {
    or_skip(GpuContext::new(gpu_choice()))
}

/// Occupants, postures and supports varied: three postures with high support at two seat settings,
/// the low-support posture (another contact set), stick-slip friction (another contact law), and the
/// reference condition on a rigid seat — no backrest, and a vertical board at the scapulae (other
/// contact sets, the tissue's coefficients) — and the feet on a stationary floor (the base record's
/// floor offset).
fn batch() -> Vec<(Model, State<f64>)> {
    let mut out = Vec::new();
    let mut push = |posture: &str, params: &EhmParameters| {
        let (name, rigid) = posture.strip_suffix(":rigid").map_or((posture, false), |p| (p, true));
        let (name, stationary) = name.strip_suffix(":stationary").map_or((name, false), |p| (p, true));
        let mut posture = Posture::by_name(name).unwrap();
        if rigid {
            posture.surface = ridesweep::model::SeatSurface::Rigid;
        }
        if stationary {
            posture.feet = ridesweep::model::Feet::Stationary;
        }
        let model = assemble_ehm(Subject::ehm_m50(), posture, params).unwrap();
        let eq = equilibrium(&model);
        out.push((model, eq));
    };
    for posture in ["erect_high", "slouched_high", "rig_david"] {
        for scale in [0.8, 1.25] {
            let mut params = EhmParameters::default();
            params.buttock.stiffness_n_per_m *= scale;
            params.backrest.damping_n_s_per_m *= scale;
            push(posture, &params);
        }
    }
    push("erect_low", &EhmParameters::default());
    push("erect_no_backrest:rigid", &EhmParameters::default());
    push("erect_vertical_backrest:rigid", &EhmParameters::default());
    push("erect_no_backrest:stationary", &EhmParameters::default());
    push(
        "erect_high",
        &EhmParameters { shear_mode: ShearMode::Friction { ramp_velocity_mps: 0.1 }, ..Default::default() },
    );
    out
}

fn base(seconds: f64) -> Vec<BaseMotion<f64>> {
    vertical_random(1.0, seconds, 4).sample(DEFAULT_TIME_STEP_S).base_motion(9.81)
}

/// Per channel: the largest difference between two recordings, the channel's scale (its r.m.s. in `b`,
/// or, for a numerically zero channel — lateral, roll and yaw of a symmetric occupant under vertical
/// motion, whose values are round-off — 1 % of the largest r.m.s. among the channels of its quantity),
/// and whether it carries signal (r.m.s. above that floor). A NaN (a sample the kernel did not write: outputs are
/// pre-filled with NaN) is an infinite difference.
fn channel_differences(layout: &OutputLayout, a: &Recording, b: &Recording) -> Vec<(f64, f64, bool)> {
    assert_eq!(a.frames.len(), b.frames.len(), "sample counts differ");
    let nch = b.frames[0].len();
    let rms: Vec<f64> = (0..nch)
        .map(|ch| (b.frames.iter().map(|f| f[ch] * f[ch]).sum::<f64>() / b.frames.len() as f64).sqrt())
        .collect();
    let scale =
        |q: Quantity| (0..nch).filter(|&k| layout.channels[k].quantity == q).map(|k| rms[k]).fold(0.0, f64::max) * 1e-2;
    (0..nch)
        .map(|ch| {
            let floor = scale(layout.channels[ch].quantity);
            let diff = a
                .frames
                .iter()
                .zip(&b.frames)
                .map(|(x, y)| (x[ch] - y[ch]).abs())
                .map(|d| if d.is_nan() { f64::INFINITY } else { d })
                .fold(0.0, f64::max);
            (diff, rms[ch].max(floor).max(1e-12), rms[ch] > floor)
        })
        .collect()
}

/// Largest difference of any channel relative to its scale (see [`channel_differences`]), and the
/// largest among the channels that carry signal, each with its channel.
fn relative_difference(layout: &OutputLayout, gpu: &Recording, cpu: &Recording) -> ((f64, usize), (f64, usize)) {
    let mut worst = (0.0, 0);
    let mut worst_signal = (0.0, 0);
    for (ch, (diff, scale, signal)) in channel_differences(layout, gpu, cpu).into_iter().enumerate() {
        if diff / scale > worst.0 {
            worst = (diff / scale, ch);
        }
        if signal && diff / scale > worst_signal.0 {
            worst_signal = (diff / scale, ch);
        }
    }
    (worst, worst_signal)
}

#[test]
fn gpu_time_histories_and_transmissibility_match_the_cpu_in_f32() {
    let Some(gpu) = software_gpu() else { return };
    println!("adapter: {} ({:?})", gpu.info.name, gpu.info.device_type);
    let vs = batch();
    let base = base(14.0);
    let cpu = run_batch(&vs, &base, DEFAULT_TIME_STEP_S, 5, Precision::F32);
    let out = gpu.run(&vs, &base, DEFAULT_TIME_STEP_S, 5, None).unwrap();
    let layout = OutputLayout::new(&vs[0].0);
    for (i, ((m, _), (g, c))) in vs.iter().zip(out.iter().zip(&cpu)).enumerate() {
        assert_eq!(g.status, VariantStatus::Ok, "variant {i}");
        let ((rel, ch), (rel_s, ch_s)) = relative_difference(&layout, g, c);
        println!(
            "variant {i} ({}): largest time-history difference {:.2e} of the r.m.s. ({}); among channels carrying signal {:.2e} ({})",
            m.posture.name, rel, layout.channels[ch].name, rel_s, layout.channels[ch_s].name
        );
        // Stated tolerance: 5 % of a channel's r.m.s. (or of 1e-3 of its quantity's largest r.m.s. for
        // the numerically-zero channels); reached only by weakly excited lateral channels, where f32
        // round-off of a symmetric model dominates. The transmissibility criterion follows.
        // Stick-slip friction is path dependent: in its lateral channels, which only round-off excites
        // (a symmetric occupant under vertical motion), the two f32 implementations part ways within
        // seconds. For that variant the transmissibility criterion below is the check.
        let friction = matches!(m.contacts[0].shear, ridesweep::model::ShearLaw::Friction { .. });
        assert!(friction || rel < 0.05, "variant {i}: {} differs by {rel:.3e} of its r.m.s.", layout.channels[ch].name);
        let start = 2 * 200;
        let eg = h1(m, g, start, ("head", Quantity::Accel, 2), 2, 1024);
        let ec = h1(m, c, start, ("head", Quantity::Accel, 2), 2, 1024);
        for k in 0..eg.freqs_hz.len() {
            if (0.5..=20.0).contains(&eg.freqs_hz[k]) {
                let rel = (eg.h1[k].norm() - ec.h1[k].norm()).abs() / ec.h1[k].norm();
                assert!(
                    rel < 0.005,
                    "variant {i}: head transmissibility at {:.2} Hz differs by {:.3} %",
                    eg.freqs_hz[k],
                    100.0 * rel
                );
            }
        }
    }
}

/// A workgroup size outside the device's limits is refused with the range that is valid.
#[test]
fn a_workgroup_size_outside_the_device_limits_is_refused() {
    if software_gpu().is_none() {
        return;
    }
    for size in [0, 1 << 20] {
        let Err(e) = GpuContext::with_workgroup_size(gpu_choice(), size) else { panic!("size {size} was accepted") };
        let message = e.to_string();
        assert!(
            message.contains(&format!("a workgroup of {size} invocations is outside this device's 1–")),
            "{message}"
        );
    }
}

/// The metric signals the kernel weights and accumulates as it steps (head and pelvis, Wd Wd Wk, over a
/// window that starts after 2 s) against the host's f64 ISO 2631-1 evaluation of the same window of
/// the recording: of the GPU's own frames (the same samples: only the arithmetic differs), and of the
/// CPU's f32 run. Without the frames (`record_frames = false`), and with dispatches too long for
/// lavapipe, the streamed statistics are the same to the bit.
#[test]
fn gpu_weights_and_accumulates_the_metric_signals_like_the_host() {
    use ridesweep::metrics::iso2631::WeightedChannel;
    use ridesweep::metrics::streaming::StreamPlan;
    let Some(gpu) = software_gpu() else { return };
    let vs: Vec<_> = batch().into_iter().step_by(3).collect();
    let base = base(8.0);
    let fs = 1.0 / (5.0 * DEFAULT_TIME_STEP_S);
    let recorded = (base.len() - 1).div_ceil(5);
    let samples = 400..recorded;
    let plan = StreamPlan::seat_weighted(&["head", "pelvis"], samples.clone());
    let signals = plan.signals.clone();
    let out = gpu.run(&vs, &base, DEFAULT_TIME_STEP_S, 5, Some(&plan)).unwrap();
    let mut metrics_only = GpuContext::new(gpu_choice()).unwrap();
    metrics_only.record_frames = false;
    // More steps per dispatch than lavapipe's loop limit lets an invocation finish: the kernel's canary
    // tells the host, which retries with fewer (on a real GPU the dispatches simply run).
    metrics_only.steps_per_dispatch = 500;
    for (with, without) in out.iter().zip(metrics_only.run(&vs, &base, DEFAULT_TIME_STEP_S, 5, Some(&plan)).unwrap()) {
        assert!(without.frames.is_empty());
        assert_eq!(with.streamed, without.streamed, "the streamed statistics changed without the frames");
        assert_eq!(with.final_state.q, without.final_state.q);
    }
    let cpu = run_batch(&vs, &base, DEFAULT_TIME_STEP_S, 5, Precision::F32);
    let mut worst_own: f64 = 0.0;
    let mut worst_cpu: f64 = 0.0;
    for (i, ((m, _), (g, c))) in vs.iter().zip(out.iter().zip(&cpu)).enumerate() {
        assert_eq!(g.streamed.len(), signals.len(), "variant {i}");
        let layout = OutputLayout::new(m);
        // (signal, statistic, kernel, host on the GPU's frames, host on the CPU's frames)
        let mut rows = Vec::new();
        for (signal, streamed) in signals.iter().zip(&g.streamed) {
            assert_eq!((&streamed.sensor, streamed.axis), (&signal.sensor, signal.axis));
            let ch = layout.find(&signal.sensor, Quantity::Accel, signal.axis).unwrap();
            let host = |r: &Recording| {
                let x: Vec<f64> = r.frames[samples.clone()].iter().map(|f| f[ch]).collect();
                WeightedChannel::evaluate(signal.weighting, fs, &x).unwrap()
            };
            let (own, reference) = (host(g), host(c));
            let s = &streamed.stats;
            rows.push((signal, "a_w", s.rms, own.rms, reference.rms));
            rows.push((signal, "VDV", s.vdv, own.vdv, reference.vdv));
            rows.push((signal, "peak", s.peak, own.peak, reference.peak));
            rows.push((signal, "MTVV (exp.)", s.mtvv_exponential, own.mtvv_exponential, reference.mtvv_exponential));
        }
        // The lateral axes of a symmetric occupant under vertical motion carry only round-off: each
        // statistic is compared on the scale of 1e-3 of its largest value among the signals.
        for (signal, name, kernel, own, reference) in &rows {
            let floor = 1e-3 * rows.iter().filter(|r| r.1 == *name).map(|r| r.4).fold(0.0, f64::max);
            let (d_own, d_cpu) =
                ((kernel - own).abs() / own.max(floor), (kernel - reference).abs() / reference.max(floor));
            let what = format!("variant {i} {} axis {}: {name} {kernel:.6e}", signal.sensor, signal.axis);
            assert!(d_own < 1e-4, "{what} against {own:.6e} on the GPU's frames");
            assert!(d_cpu < 0.01, "{what} against {reference:.6e} on the CPU's");
            worst_own = worst_own.max(d_own);
            worst_cpu = worst_cpu.max(d_cpu);
        }
    }
    println!(
        "streamed ISO 2631-1 statistics: largest difference {worst_own:.2e} from the host's f64 evaluation of the GPU's frames, {worst_cpu:.2e} of the CPU f32 run's"
    );
}

/// A sweep on the GPU backend, without frames (no time histories asked for: the kernel reduces the
/// spectra, the ISO 2631-1 values, the seat force's moments and the efforts as it runs), reports the
/// same sweep on the CPU in f32 with its frames: the same rows of `spectra.parquet`, the Welch H1 gains
/// within 0.5 % wherever the CPU's coherence is 0.9 or more (on a curve that carries signal), and every column of `metrics.parquet` and
/// `effort.parquet` within 0.5 % (of the column's largest value, for the values near zero that f32
/// round-off of a symmetric occupant makes: lateral responses to vertical input). The bytes read back
/// per variant do not grow with the record: a run twice as long reads back no more.
#[test]
fn a_gpu_sweep_without_frames_reports_the_spectra_and_metrics_of_the_cpu() {
    use ridesweep::output::parquet::read_parquet;
    use ridesweep::solver::backend::Backend;
    if software_gpu().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // The CPU run writes the time histories, so that it keeps its frames and reduces them afterwards.
    let text = |duration: &str, frames: bool| {
        let spectra = "\n[output.spectra]\nsensors = [\"head\", \"pelvis\", \"seat_pan\"]\nbins = 30\n";
        short_sweep(r#""ansur_F05", "M50", "ansur_M95""#, "", "")
            .replace_once(r#"precision = "f64""#, r#"precision = "f32""#)
            .replace_once("duration_s = 4.0", duration)
            .replace_once("timeseries = false\n", &format!("timeseries = {frames}\n{spectra}"))
    };
    let run = |backend: Backend, duration: &str| {
        let sweep = text(duration, backend == Backend::Cpu);
        let (_, plan) = ridesweep::sweep::spec::parse_sweep("s.toml", &sweep).unwrap();
        let out = dir.path().join(format!("{backend:?}-{duration}"));
        let options = ridesweep::sweep::RunOptions { backend, ..ridesweep::sweep::RunOptions::cpu() };
        ridesweep::sweep::run_job(&plan, &out, &options, &mut |_| {}).unwrap();
        let manifest: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
        let per_variant = if backend == Backend::Cpu {
            assert!(manifest.get("device_readback_bytes").is_none());
            0
        } else {
            assert_eq!(manifest["device_readback_variants"], 3);
            manifest["device_readback_bytes"].as_u64().expect("a GPU run counts its readback") / 3
        };
        let table = |name: &str| read_parquet(&out.join(name)).unwrap();
        (per_variant, table("spectra.parquet"), table("metrics.parquet"), table("effort.parquet"))
    };
    let gpu_backend = match gpu_choice() {
        ridesweep::solver::gpu::AdapterChoice::Gpu => Backend::Gpu,
        ridesweep::solver::gpu::AdapterChoice::Software => Backend::SoftwareGpu,
    };
    let (bytes, gpu_spectra, gpu_metrics, gpu_effort) = run(gpu_backend, "duration_s = 4.0");
    let (_, cpu_spectra, cpu_metrics, cpu_effort) = run(Backend::Cpu, "duration_s = 4.0");
    let (bytes_longer, ..) = run(gpu_backend, "duration_s = 8.0");
    println!("read back per variant: {bytes} bytes (5 s record), {bytes_longer} bytes (9 s record)");
    assert!(bytes_longer <= bytes && bytes < 100_000, "{bytes_longer} bytes per variant against {bytes}");
    let welch = spectra_within(&gpu_spectra, &cpu_spectra, 0.005);
    let metrics = columns_within(&gpu_metrics, &cpu_metrics, 0.005);
    let effort = columns_within(&gpu_effort, &cpu_effort, 0.005);
    println!(
        "GPU without frames against CPU f32 with frames: Welch H1 largest difference {:.2e} ({} rows with coherence ≥ 0.9), metrics {:.2e} ({}), effort {:.2e} ({})",
        welch.0, welch.1, metrics.0, metrics.1, effort.0, effort.1
    );
}

/// The two spectra tables have the same rows (labels and frequencies) and their Welch gains agree
/// within `tolerance` wherever `b`'s coherence is at least 0.9 and its gain at least 1e-3 of its
/// quantity's largest: (largest difference, rows compared).
fn spectra_within(a: &polars::prelude::DataFrame, b: &polars::prelude::DataFrame, tolerance: f64) -> (f64, usize) {
    use ridesweep::output::parquet::{column_f64, column_str, column_u64};
    assert_eq!(a.height(), b.height(), "spectra rows");
    assert_eq!(column_u64(a, "variant_id").unwrap(), column_u64(b, "variant_id").unwrap());
    for label in ["sensor", "quantity", "output_axis", "method"] {
        assert_eq!(column_str(a, label).unwrap(), column_str(b, label).unwrap(), "{label}");
    }
    assert_eq!(column_f64(a, "freq_hz").unwrap(), column_f64(b, "freq_hz").unwrap());
    let (ga, gb) = (column_f64(a, "gain").unwrap(), column_f64(b, "gain").unwrap());
    let coherence = column_f64(b, "coherence").unwrap();
    // A quantity's largest gain: the round-off responses of a symmetric occupant (1e-16 of it) are
    // coherent with the input, yet carry no signal.
    let quantity = column_str(b, "quantity").unwrap();
    let largest =
        |q: &str| quantity.iter().zip(&gb).filter(|(x, _)| *x == q).fold(0.0f64, |m, (_, g)| m.max(g.unwrap()));
    let method = column_str(b, "method").unwrap();
    let welch_rows = method.iter().filter(|m| *m == "welch_h1").count();
    let (mut worst, mut compared) = (0.0f64, 0);
    for (row, ((x, y), coh)) in ga.iter().zip(&gb).zip(&coherence).enumerate() {
        let (x, y) = (x.unwrap(), y.unwrap());
        if method[row] == "linearised" {
            // The host's frequency response of the same variant, whichever backend stepped it.
            assert_eq!(x, y, "spectra row {row}: linearised");
        } else if coh.is_some_and(|c| c >= 0.9) && y >= 1e-3 * largest(&quantity[row]) {
            let d = (x - y).abs() / y;
            assert!(d < tolerance, "spectra row {row}: GPU gain {x} against CPU {y}");
            worst = worst.max(d);
            compared += 1;
        }
    }
    assert!(compared > welch_rows / 4, "only {compared} of {welch_rows} Welch rows with coherence ≥ 0.9");
    (worst, compared)
}

/// Every numeric column of `a` is `b`'s within `tolerance` of the larger of the value and 1 % of the
/// largest magnitude among the columns of its unit (the name's last word: `mps2`, `n`, …); nulls in the
/// same places: (largest difference, columns compared).
fn columns_within(a: &polars::prelude::DataFrame, b: &polars::prelude::DataFrame, tolerance: f64) -> (f64, usize) {
    use ridesweep::output::parquet::column_f64;
    assert_eq!(a.get_column_names(), b.get_column_names());
    assert_eq!(a.height(), b.height());
    let numeric: Vec<String> = b
        .get_column_names()
        .iter()
        .filter(|n| b.column(n.as_str()).unwrap().dtype().is_primitive_numeric())
        .map(|n| n.to_string())
        .collect();
    let unit = |name: &str| name.rsplit('_').next().unwrap_or("").to_string();
    let largest = |u: &str| {
        numeric
            .iter()
            .filter(|n| unit(n) == u)
            .flat_map(|n| column_f64(b, n).unwrap())
            .flatten()
            .fold(0.0f64, |m, v| m.max(v.abs()))
    };
    let (mut worst, mut compared) = (0.0f64, 0);
    for name in &numeric {
        let (x, y) = (column_f64(a, name).unwrap(), column_f64(b, name).unwrap());
        let scale = largest(&unit(name));
        for (row, (x, y)) in x.iter().zip(&y).enumerate() {
            assert_eq!(x.is_some(), y.is_some(), "{name} row {row}: null in one run only");
            let (Some(x), Some(y)) = (x, y) else { continue };
            let d = (x - y).abs() / y.abs().max(0.01 * scale).max(f64::MIN_POSITIVE);
            assert!(d < tolerance, "{name} row {row}: GPU {x} against CPU {y}");
            worst = worst.max(d);
        }
        compared += 1;
    }
    (worst, compared)
}

/// Chunks of variants and of time steps: the state goes through the device buffers in f32, exactly.
/// (Batch size, order and an unstable neighbour are the conformance suite's, `tests/conformance.rs`.)
#[test]
fn gpu_results_do_not_depend_on_chunking() {
    let Some(mut gpu) = software_gpu() else { return };
    let vs = batch();
    let base = base(1.0);
    let all = gpu.run(&vs, &base, DEFAULT_TIME_STEP_S, 5, None).unwrap();
    gpu.max_variants_per_chunk = 4;
    gpu.steps_per_dispatch = 7;
    let chunked = gpu.run(&vs, &base, DEFAULT_TIME_STEP_S, 5, None).unwrap();
    for i in 0..vs.len() {
        assert_eq!(all[i].frames, chunked[i].frames, "variant {i} changed with the chunking");
    }
}

/// Another workgroup size (3 leaves a partial last workgroup of this batch of 8) gives the same frames.
#[test]
fn gpu_results_do_not_depend_on_the_workgroup_size() {
    let Some(gpu) = software_gpu() else { return };
    let vs = batch();
    let base = base(1.0);
    let all = gpu.run(&vs, &base, DEFAULT_TIME_STEP_S, 5, None).unwrap();
    let other = GpuContext::with_workgroup_size(gpu_choice(), 3).unwrap();
    let regrouped = other.run(&vs, &base, DEFAULT_TIME_STEP_S, 5, None).unwrap();
    for i in 0..vs.len() {
        assert_eq!(all[i].frames, regrouped[i].frames, "variant {i} changed with the workgroup size");
    }
}

/// Each feature set on the GPU as on the CPU (f32), 3 s of random vertical input: each channel within
/// 5 % of its scale of the CPU in f32 (see [`channel_differences`]), or, where the model itself is that
/// sensitive to round-off, no further from the f64 solution than three times the CPU's f32 is. A set
/// may name the sensors that `sensor_mounting` mounts.
fn check_feature_sets(gpu: &GpuContext, sets: &[(&[&str], Option<&[&str]>)]) {
    for (set, mounted) in sets {
        let mut features = ridesweep::model::Features::from_names(set).unwrap();
        if let (Some(s), Some(sensors)) = (&mut features.sensor_mounting, mounted) {
            s.sensors = sensors.iter().map(|n| n.to_string()).collect();
        }
        let params = EhmParameters { features, ..Default::default() };
        let m = assemble_ehm(Subject::ehm_m50(), Posture::erect_high(), &params).unwrap();
        check_model(gpu, &format!("{set:?}"), &m, set.len() == 1, 1.0);
    }
}

/// `m` on the GPU against the CPU in f32 and f64 under `rms_mps2` of vertical random vibration;
/// `at_default_step`: the model must run at the default step (else at 0.9 of its RK4 limit).
fn check_model(gpu: &GpuContext, set: &str, m: &Model, at_default_step: bool, rms_mps2: f64) {
    {
        let eq = ridesweep::solver::solve_equilibrium(m).unwrap().state;
        let vs = vec![(m.clone(), eq)];
        let limit = ridesweep::solver::linearise(m, &vs[0].1).stability_limit_s().0;
        assert!(!at_default_step || limit > DEFAULT_TIME_STEP_S, "{set}: limit {limit} s");
        let h = DEFAULT_TIME_STEP_S.min(0.9 * limit);
        let base = vertical_random(rms_mps2, 3.0, 4).sample(h).base_motion(9.81);
        let out = gpu.run(&vs, &base, h, 5, None).unwrap_or_else(|e| panic!("{set}: {e}"));
        let cpu = run_batch(&vs, &base, h, 5, Precision::F32);
        let cpu64 = run_batch(&vs, &base, h, 5, Precision::F64);
        let layout = OutputLayout::new(m);
        assert_eq!(out[0].status, VariantStatus::Ok, "{set}");
        // Each channel within 5 % of its scale of the CPU in f32; or, where the model itself is that
        // sensitive to round-off (stick-slip friction, slipping hands: the CPU's f32 and f64 runs part on
        // the near-zero lateral channels), the GPU's f32 no further from the f64 solution than three
        // times the CPU's f32 is.
        let precision = channel_differences(&layout, &cpu[0], &cpu64[0]);
        let to_f32 = channel_differences(&layout, &out[0], &cpu[0]);
        let to_f64 = channel_differences(&layout, &out[0], &cpu64[0]);
        let (mut excess, mut at) = (0.0, 0);
        for ch in 0..precision.len() {
            let (diff, scale, _) = to_f32[ch];
            let e = (diff / (0.05 * scale)).min(to_f64[ch].0 / (3.0 * precision[ch].0));
            if e > excess {
                (excess, at) = (e, ch);
            }
        }
        let ((rel, ch), (rel_s, ch_s)) = relative_difference(&layout, &out[0], &cpu[0]);
        println!(
            "{set}: largest difference {rel:.2e} ({}), among signal channels {rel_s:.2e} ({}); of what is allowed {excess:.2} ({})",
            layout.channels[ch].name, layout.channels[ch_s].name, layout.channels[at].name
        );
        assert!(excess <= 1.0, "{set}: {} differs by {excess:.2} of what is allowed", layout.channels[at].name);
    }
}

/// Every feature alone, the reference's three off, and a sample of pairs (sensor mounting with two
/// mounted sensors); the sets that add the most links are the next test.
#[test]
fn gpu_runs_every_feature_like_the_cpu() {
    let Some(gpu) = software_gpu() else { return };
    let sets: Vec<(&[&str], Option<&[&str]>)> = vec![
        (&["spine_compression"], None),
        (&["head_in_space"], None),
        (&["seat_shear"], None),
        (&["wobbling_viscera"], None),
        (&["muscle_tension"], None),
        (&["foam_nonlinearity"], None),
        (&["sensor_mounting"], Some(&["head", "pelvis"])),
        (&["pelvis_mobility"], None),
        (&["reflex_delay"], None),
        (&["muscle_thixotropy"], None),
        (&["no_spine_compression"], None),
        (&["no_head_in_space"], None),
        (&["no_seat_shear"], None),
        (&["no_spine_compression", "wobbling_viscera"], None),
        (&["foam_nonlinearity", "reflex_delay"], None),
    ];
    let covered: Vec<&str> = sets.iter().flat_map(|(s, _)| s.iter().copied()).collect();
    for f in ridesweep::model::Features::built() {
        assert!(f == "separate_arms" || covered.contains(&f), "{f} is in no GPU feature set");
    }
    check_feature_sets(&gpu, &sets);
}

/// The largest models: `separate_arms` (34 links), alone and with stick-slip friction, and
/// `sensor_mounting` with its three default sensors (35 links). The kernel has one workspace layout for
/// every size, so these run through the same compiled kernel as the reference occupant.
#[test]
fn gpu_runs_the_features_that_add_the_most_links_like_the_cpu() {
    let Some(gpu) = software_gpu() else { return };
    check_feature_sets(
        &gpu,
        &[(&["separate_arms"], None), (&["separate_arms", "no_seat_shear"], None), (&["sensor_mounting"], None)],
    );
}

/// A suspension seat (`model::suspension`: one more link, its spring a bonded element, its end stops
/// contacts, the seat's contacts on it), with 3 cm of travel under 2 m/s² so that the stops engage.
#[test]
fn gpu_runs_a_suspension_seat_like_the_cpu() {
    let Some(gpu) = software_gpu() else { return };
    let suspension = ridesweep::model::suspension::Suspension {
        mass_kg: 15.0,
        stiffness_n_per_m: 12_000.0,
        damping_n_s_per_m: 600.0,
        travel_m: 0.03,
        stop_stiffness_n_per_m: 200_000.0,
        preload_n: 0.0,
    };
    let params = EhmParameters { suspension: Some(suspension), ..Default::default() };
    let m = ridesweep::solver::assemble_levelled(Subject::ehm_m50(), Posture::erect_high(), &params).unwrap();
    check_model(&gpu, "suspension", &m, true, 2.0);
}

/// The kernel's elements between two bodies (the surface on a moving link, the reaction on it), in
/// contact and bonded, on the two-body stack of the closed-form test at 4 m/s² r.m.s., where the
/// contacts lift off and land again: within 1 % of each channel's r.m.s. of the CPU in f32.
#[test]
fn gpu_runs_body_to_body_elements_like_the_cpu() {
    let Some(gpu) = software_gpu() else { return };
    for bonded in [false, true] {
        let m = ridesweep::model::reference::two_body_stack((30.0, 60_000.0, 400.0), (20.0, 40_000.0, 350.0), bonded);
        let eq = equilibrium(&m);
        let vs = vec![(m.clone(), eq)];
        let base = vertical_random(4.0, 5.0, 7).sample(DEFAULT_TIME_STEP_S).base_motion(9.81);
        let out = gpu.run(&vs, &base, DEFAULT_TIME_STEP_S, 5, None).unwrap();
        let cpu = run_batch(&vs, &base, DEFAULT_TIME_STEP_S, 5, Precision::F32);
        let layout = OutputLayout::new(&m);
        assert_eq!(out[0].status, VariantStatus::Ok);
        let upper_z = layout.find("upper", Quantity::Accel, 2).unwrap();
        let rms = |r: &Recording| {
            (r.frames.iter().map(|f| f[upper_z] * f[upper_z]).sum::<f64>() / r.frames.len() as f64).sqrt()
        };
        let ((rel, ch), _) = relative_difference(&layout, &out[0], &cpu[0]);
        println!(
            "stack, bonded {bonded}: upper body z r.m.s. {:.4} (GPU) / {:.4} m/s² (CPU); largest difference {rel:.2e} of the r.m.s. ({})",
            rms(&out[0]),
            rms(&cpu[0]),
            layout.channels[ch].name
        );
        assert!(rms(&cpu[0]) > 1.0);
        assert!(rel < 0.01, "bonded {bonded}: {rel:.3e} ({})", layout.channels[ch].name);
    }
}

/// The kernels integrate with RK4 only: a request for the implicit integrator is refused with a
/// message that names the way out, not run with the wrong method.
#[test]
fn the_gpu_refuses_the_implicit_integrator() {
    let Some(gpu) = software_gpu() else { return };
    let m = m50("erect_high");
    let vs = vec![(m.clone(), equilibrium(&m))];
    let base = vec![BaseMotion::<f64>::at_rest(9.81); 11];
    let request = ridesweep::solver::backend::BatchRequest {
        variants: &vs,
        base: &base,
        step: ridesweep::solver::StepSettings {
            time_step_s: 4.0e-3,
            decimation: 1,
            integrator: ridesweep::solver::Integrator::Ros34pw2,
        },
        stream: None,
        frames: true,
    };
    let err = gpu.run_request(&request).expect_err("refused").to_string();
    assert!(err.contains("integrate with rk4, not ros34pw2") && err.contains("--backend cpu"), "{err}");
}
