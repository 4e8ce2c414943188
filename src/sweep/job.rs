//! The main job: expand the plan into variants, solve each one's equilibrium, run the batch on the CPU
//! solver, reduce the time histories to spectra and write the outputs.

use super::spec::SweepPlan;
use crate::metrics::spectral::transfer_estimate;
use crate::model::{EhmParameters, Model, assemble_ehm};
use crate::output::parquet::{ColumnData, write_parquet};
use crate::solver::backend::{Backend, Runner};
use crate::solver::state::{Quantity, SURFACES};
use crate::solver::{
    INPUT_AXES, LinearModel, OutputLayout, Recording, State, VariantStatus, linearise, solve_equilibrium,
};
use std::path::Path;
use std::time::Instant;

/// Sensors whose accelerations are reduced to spectra.
pub const SPECTRUM_SENSORS: [&str; 6] = ["head", "head_forehead", "chest", "pelvis", "thigh_left", "thigh_right"];

#[derive(Clone, Debug, serde::Serialize)]
pub struct JobSummary {
    pub variants: usize,
    pub ok: usize,
    pub unstable: usize,
    pub simulated_s_per_variant: f64,
    pub wall_s: f64,
}

struct Variant {
    /// The variant's index in the whole sweep (the same in every shard).
    id: u64,
    model: Model,
    features: crate::model::Features,
    initial: State<f64>,
    residual: f64,
    /// The linearisation about `initial`: checks the time step, then gives the `linearised` spectra.
    linear: LinearModel,
}

/// A deterministic slice of a sweep's variants (DESIGN §9): shard `index` of `count` (1-based) runs the
/// contiguous block of variants ⌊(index−1)·V/count⌋ … ⌊index·V/count⌋ − 1 and writes its tables into
/// `shard-I-of-N/` under the output folder; the shards' tables together are the unsharded run's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let parsed = s.split_once('/').and_then(|(i, n)| Some((i.trim().parse().ok()?, n.trim().parse().ok()?)));
        match parsed {
            Some((index, count)) if count >= 1 && (1..=count).contains(&index) => Ok(Shard { index, count }),
            _ => Err(format!("--shard {s}: give I/N with 1 ≤ I ≤ N, for example 2/8")),
        }
    }
}

impl Shard {
    /// The variant ids of this shard out of `total`.
    pub fn range(&self, total: usize) -> std::ops::Range<usize> {
        (self.index - 1) * total / self.count..self.index * total / self.count
    }

    pub fn folder(&self) -> String {
        format!("shard-{}-of-{}", self.index, self.count)
    }
}

/// Runs `plan` and writes `variants.parquet`, `metrics.parquet`, `effort.parquet`, `spectra.parquet`
/// (broadband excitations), `timeseries.parquet` (if asked), `manifest.json` and `summary.json` into `out_dir` (or into
/// its `shard-I-of-N/` for a shard). `log` receives progress lines.
pub fn run_job(
    plan: &SweepPlan,
    sweep_text: &str,
    out_dir: &Path,
    backend: Backend,
    shard: Option<Shard>,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<JobSummary> {
    let out_dir = &match shard {
        Some(s) => out_dir.join(s.folder()),
        None => out_dir.to_path_buf(),
    };
    let started = Instant::now();
    let started_utc =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    std::fs::create_dir_all(out_dir)
        .map_err(|e| anyhow::anyhow!("{}: cannot create the output folder: {e}", out_dir.display()))?;
    let mut variants = Vec::new();
    let combinations: Vec<_> = plan
        .subjects
        .iter()
        .flat_map(|s| plan.postures.iter().flat_map(move |p| plan.feature_sets.iter().map(move |f| (s, p, f))))
        .collect();
    let selected = shard.map_or(0..combinations.len(), |s| s.range(combinations.len()));
    for (id, &(subject, posture, features)) in combinations.iter().enumerate().filter(|(id, _)| selected.contains(id)) {
        // A subject's own features (from its population file) go on top of the sweep's.
        let features =
            &features.with_names(&subject.features).map_err(|e| anyhow::anyhow!("subject {}: {e}", subject.label))?;
        let params = EhmParameters { features: features.clone(), ..Default::default() };
        let model = assemble_ehm(subject.clone(), posture.clone(), &params)?;
        let eq = solve_equilibrium(&model)?;
        let linear = linearise(&model, &eq.state);
        linear.check_time_step(plan.time_step_s).map_err(|e| {
            anyhow::anyhow!(
                "{e}\n(subject {}, posture {}): set solver.time_step_s in the sweep file to at most the limit",
                subject.label,
                posture.name
            )
        })?;
        variants.push(Variant {
            id: id as u64,
            model,
            features: features.clone(),
            initial: eq.state,
            residual: eq.residual,
            linear,
        });
    }
    let g = variants.first().map_or(9.81, |v| v.model.gravity_mps2);
    let motion = plan.excitation.sample(plan.time_step_s);
    let base = motion.base_motion(g);
    let runner = Runner::new(backend, log)?;
    let on_cpu = matches!(runner, Runner::Cpu);
    log(&format!(
        "{}: {} variant(s), {:.1} s of seat motion at a {} s step",
        if on_cpu {
            format!("backend cpu ({} threads, {:?})", rayon::current_num_threads(), plan.precision)
        } else {
            format!("backend gpu ({}, F32)", runner.name())
        },
        variants.len(),
        plan.excitation.total_duration_s(),
        plan.time_step_s
    ));
    let batch: Vec<(Model, State<f64>)> = variants.iter().map(|v| (v.model.clone(), v.initial.clone())).collect();
    let t_run = Instant::now();
    let recordings = runner.run(&batch, &base, plan.time_step_s, plan.decimation, plan.precision)?;
    let run_s = t_run.elapsed().as_secs_f64();
    log(&format!(
        "simulated {:.0} occupant-seconds in {run_s:.2} s ({:.1} occupant-s/s)",
        variants.len() as f64 * plan.excitation.total_duration_s(),
        variants.len() as f64 * plan.excitation.total_duration_s() / run_s
    ));
    let analysis_start = motion.analysis_start / plan.decimation;
    write_variants(out_dir, &variants, &recordings)?;
    if let Some(band) = plan.excitation.spectral_band_hz() {
        write_spectra(out_dir, plan, motion.dominant_axis(), band, &variants, &recordings, analysis_start)?;
    }
    let models: Vec<&Model> = variants.iter().map(|v| &v.model).collect();
    let ids: Vec<u64> = variants.iter().map(|v| v.id).collect();
    let metric_values = super::metrics_table::write_metrics(out_dir, plan, &motion, &models, &ids, &recordings)?;
    if plan.timeseries {
        write_timeseries(out_dir, &variants, &recordings)?;
    }
    let ok = recordings.iter().filter(|r| r.status == VariantStatus::Ok).count();
    let summary = JobSummary {
        variants: variants.len(),
        ok,
        unstable: variants.len() - ok,
        simulated_s_per_variant: plan.excitation.total_duration_s(),
        wall_s: started.elapsed().as_secs_f64(),
    };
    let manifest = serde_json::json!({
        "ridesweep_version": env!("CARGO_PKG_VERSION"),
        "git_revision": env!("RIDESWEEP_GIT_REV"),
        "sweep_name": plan.name,
        "sweep_file_fnv1a64": format!("{:016x}", fnv1a(sweep_text.as_bytes())),
        "seed": plan.excitation.seed(),
        "shard": shard.map(|s| format!("{}/{}", s.index, s.count)),
        "variants_in_sweep": combinations.len(),
        "excitation": serde_json::to_value(&plan.excitation)?,
        "iso2631_valid_to_hz": (0.2 / (plan.time_step_s * plan.decimation as f64)).min(100.0),
        "backend": if on_cpu { "cpu" } else { "gpu" },
        "adapter": runner.name(),
        "precision": if on_cpu { format!("{:?}", plan.precision) } else { "F32".to_string() },
        "threads": rayon::current_num_threads(),
        "time_step_s": plan.time_step_s,
        "sample_rate_hz": 1.0 / (plan.time_step_s * plan.decimation as f64),
        "start_unix_s": started_utc,
        "end_unix_s": std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0),
        "wall_s": summary.wall_s,
        "status_counts": { "ok": summary.ok, "unstable": summary.unstable },
    });
    std::fs::write(out_dir.join("manifest.json"), serde_json::to_string_pretty(&manifest)?)?;
    let sexes: Vec<&str> = variants.iter().map(|v| v.model.subject.sex.label()).collect();
    let population = super::summary::summarize(&ids, &sexes, &metric_values);
    std::fs::write(out_dir.join("summary.json"), serde_json::to_string_pretty(&population)?)?;
    if !population.is_empty() {
        log("the main metrics over the variants (summary.json):");
        super::summary::table(&population).iter().for_each(|l| log(l));
    }
    Ok(summary)
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf29ce484222325u64, |h, b| (h ^ *b as u64).wrapping_mul(0x100000001b3))
}

fn write_variants(out_dir: &Path, variants: &[Variant], recordings: &[Recording]) -> anyhow::Result<()> {
    let s = |f: &dyn Fn(&Variant) -> String| ColumnData::Str(variants.iter().map(f).collect());
    let x = |f: &dyn Fn(&Variant) -> f64| ColumnData::F64(variants.iter().map(f).collect());
    let first = |r: &Recording, name: &str, v: &Variant| {
        let layout = OutputLayout::new(&v.model);
        layout.index(name).and_then(|k| r.frames.first().map(|f| f[k])).unwrap_or(f64::NAN)
    };
    write_parquet(
        &out_dir.join("variants.parquet"),
        vec![
            ("variant_id", ColumnData::U64(variants.iter().map(|v| v.id).collect())),
            ("subject", s(&|v| v.model.subject.label.clone())),
            ("sex", s(&|v| v.model.subject.sex.label().to_string())),
            ("stature_m", x(&|v| v.model.subject.stature_m)),
            ("mass_kg", x(&|v| v.model.total_mass_kg())),
            ("sitting_height_m", x(&|v| v.model.subject.sitting_height_m)),
            ("posture", s(&|v| v.model.posture.name.clone())),
            ("back_support", s(&|v| format!("{:?}", v.model.posture.back_support).to_lowercase())),
            ("backrest_angle_deg", x(&|v| v.model.posture.backrest_angle_deg)),
            ("features", s(&|v| v.features.enabled().join(","))),
            ("feature_parameters_json", s(&|v| serde_json::to_string(&v.features).unwrap_or_default())),
            ("dof_count", ColumnData::U64(variants.iter().map(|v| v.model.dof_count() as u64).collect())),
            ("status", ColumnData::Str(recordings.iter().map(|r| r.status.label().to_string()).collect())),
            (
                "failed_at_s",
                ColumnData::OptF64(
                    recordings
                        .iter()
                        .map(|r| match r.status {
                            VariantStatus::Unstable { time_s, .. } => Some(time_s),
                            VariantStatus::Ok => None,
                        })
                        .collect(),
                ),
            ),
            ("equilibrium_residual", x(&|v| v.residual)),
            (
                "seat_pan_static_force_n",
                ColumnData::F64(
                    variants.iter().zip(recordings).map(|(v, r)| first(r, "seat_pan.force_z_n", v)).collect(),
                ),
            ),
            (
                "backrest_static_force_x_n",
                ColumnData::F64(
                    variants.iter().zip(recordings).map(|(v, r)| first(r, "backrest.force_x_n", v)).collect(),
                ),
            ),
        ],
    )
}

/// One spectral channel: the output channel index, and its labels.
struct SpectrumChannel {
    channel: usize,
    sensor: String,
    quantity: &'static str,
    output_axis: &'static str,
    /// The recorded channel is an angular velocity whose gain is reported as angular acceleration
    /// (H·jω): seed 001 Eq. 1's rotational gains, rad/s² per m/s² (or per rad/s²).
    differentiate: bool,
}

/// Sensors whose rotations are reduced to gains (seed 001 Eq. 1: head, trunk, pelvis).
pub const ROTATION_SENSORS: [&str; 3] = ["head", "chest", "pelvis"];

fn spectrum_channels(model: &Model, input_axis: usize) -> Vec<SpectrumChannel> {
    let layout = OutputLayout::new(model);
    let xyz = ["x", "y", "z"];
    let mut out = Vec::new();
    for sensor in SPECTRUM_SENSORS {
        for (k, a) in xyz.iter().enumerate() {
            if let Some(channel) = layout.find(sensor, Quantity::Accel, k) {
                out.push(SpectrumChannel {
                    channel,
                    sensor: sensor.into(),
                    quantity: "accel",
                    output_axis: a,
                    differentiate: false,
                });
            }
        }
    }
    for sensor in ROTATION_SENSORS {
        for (k, a) in ["roll", "pitch", "yaw"].iter().enumerate() {
            if let Some(channel) = layout.find(sensor, Quantity::AngVel, k) {
                out.push(SpectrumChannel {
                    channel,
                    sensor: sensor.into(),
                    quantity: "ang_accel",
                    output_axis: a,
                    differentiate: true,
                });
            }
        }
    }
    if input_axis < 3 {
        for (_, surface) in &SURFACES[..2] {
            let channel = layout.find(surface, Quantity::SurfaceForce, input_axis).expect("surface force");
            out.push(SpectrumChannel {
                channel,
                sensor: surface.to_string(),
                quantity: "apparent_mass",
                output_axis: xyz[input_axis],
                differentiate: false,
            });
        }
    }
    out
}

fn write_spectra(
    out_dir: &Path,
    plan: &SweepPlan,
    axis: usize,
    [f_lo, f_hi]: [f64; 2],
    variants: &[Variant],
    recordings: &[Recording],
    analysis_start: usize,
) -> anyhow::Result<()> {
    let (mut vid, mut input_axis, mut sensor, mut quantity, mut output_axis, mut method) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    let (mut freq, mut gain, mut phase, mut coherence) = (vec![], vec![], vec![], vec![]);
    for (v, r) in variants.iter().zip(recordings) {
        let id = v.id;
        if r.status != VariantStatus::Ok || r.frames.len() <= analysis_start + plan.welch_segment_len {
            continue;
        }
        let channels = spectrum_channels(&v.model, axis);
        let input: Vec<f64> = r.input[analysis_start..].iter().map(|u| u[axis]).collect();
        let fs = 1.0 / r.sample_interval_s;
        let outputs: Vec<usize> = channels.iter().map(|c| c.channel).collect();
        let mut first_grid = None;
        for (k, ch) in channels.iter().enumerate() {
            let output: Vec<f64> = r.frames[analysis_start..].iter().map(|f| f[ch.channel]).collect();
            let est = transfer_estimate(&input, &output, fs, plan.welch_segment_len);
            let picks: Vec<usize> =
                (0..est.freqs_hz.len()).filter(|&i| est.freqs_hz[i] >= f_lo && est.freqs_hz[i] <= f_hi).collect();
            let freqs: Vec<f64> = picks.iter().map(|&i| est.freqs_hz[i]).collect();
            if first_grid.is_none() {
                first_grid = Some(v.linear.frequency_response(&freqs, axis, &outputs));
            }
            let lin = first_grid.as_ref().expect("grid");
            for (j, &i) in picks.iter().enumerate() {
                let jw = if ch.differentiate {
                    realfft::num_complex::Complex::new(0.0, std::f64::consts::TAU * est.freqs_hz[i])
                } else {
                    realfft::num_complex::Complex::new(1.0, 0.0)
                };
                for (m, h, coh) in
                    [("welch_h1", est.h1[i] * jw, Some(est.coherence[i])), ("linearised", lin[j][k] * jw, None)]
                {
                    vid.push(id);
                    input_axis.push(INPUT_AXES[axis].to_string());
                    sensor.push(ch.sensor.clone());
                    quantity.push(ch.quantity.to_string());
                    output_axis.push(ch.output_axis.to_string());
                    method.push(m.to_string());
                    freq.push(est.freqs_hz[i]);
                    gain.push(h.norm());
                    phase.push(h.arg().to_degrees());
                    coherence.push(coh);
                }
            }
        }
    }
    write_parquet(
        &out_dir.join("spectra.parquet"),
        vec![
            ("variant_id", ColumnData::U64(vid)),
            ("input_axis", ColumnData::Str(input_axis)),
            ("sensor", ColumnData::Str(sensor)),
            ("quantity", ColumnData::Str(quantity)),
            ("output_axis", ColumnData::Str(output_axis)),
            ("method", ColumnData::Str(method)),
            ("freq_hz", ColumnData::F64(freq)),
            ("gain", ColumnData::F64(gain)),
            ("phase_deg", ColumnData::F64(phase)),
            ("coherence", ColumnData::OptF64(coherence)),
        ],
    )
}

fn write_timeseries(out_dir: &Path, variants: &[Variant], recordings: &[Recording]) -> anyhow::Result<()> {
    let Some(first) = variants.first() else { return Ok(()) };
    let layout = OutputLayout::new(&first.model);
    let mut vid = Vec::new();
    let mut time = Vec::new();
    let mut inputs: [Vec<f64>; 6] = Default::default();
    let mut channels: Vec<Vec<f64>> = vec![Vec::new(); layout.len()];
    for (v, r) in variants.iter().zip(recordings) {
        for (n, (frame, u)) in r.frames.iter().zip(&r.input).enumerate() {
            vid.push(v.id);
            time.push(n as f64 * r.sample_interval_s);
            for k in 0..6 {
                inputs[k].push(u[k]);
            }
            for (k, v) in frame.iter().enumerate() {
                channels[k].push(*v);
            }
        }
    }
    let input_names = [
        "seat.accel_x_mps2",
        "seat.accel_y_mps2",
        "seat.accel_z_mps2",
        "seat.ang_acc_roll_radps2",
        "seat.ang_acc_pitch_radps2",
        "seat.ang_acc_yaw_radps2",
    ];
    let mut cols: Vec<(&str, ColumnData)> =
        vec![("variant_id", ColumnData::U64(vid)), ("time_s", ColumnData::F64(time))];
    for (name, data) in input_names.iter().zip(inputs) {
        cols.push((name, ColumnData::F64(data)));
    }
    for (ch, data) in layout.channels.iter().zip(channels) {
        cols.push((ch.name.as_str(), ColumnData::F64(data)));
    }
    write_parquet(&out_dir.join("timeseries.parquet"), cols)
}
