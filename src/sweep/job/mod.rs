//! The main job: expand the plan into variants, solve each one's equilibrium, run the batch on the chosen
//! backend (CPU or GPU), reduce the time histories to spectra and write the outputs.
//!
//! One file per job: this one (the options, the batches' sizes, `run_job` and its preparation),
//! `resume` (what a finished or interrupted run left), `batches` (each batch assembled, stepped and
//! written) and `finish` (the derived tables, the summary, the manifest).

mod batches;
mod finish;
pub mod folder;
mod resume;

use batches::*;
pub(crate) use finish::write_derived;
use finish::*;
pub use finish::{SWEEP_COPY, peak_resident_memory_bytes};
use resume::*;
pub(crate) use resume::{promised_outputs, read_manifest};

use crate::model::{EhmParameters, assemble_ehm};
use crate::solver::OutputLayout;
use crate::solver::backend::{Backend, Runner};
use crate::sweep::parts::{PartStore, RunIdentity};
use crate::sweep::spec::SweepPlan;
use crate::sweep::variant::{VariantKey, expand};
use std::path::Path;
use std::time::Instant;

#[derive(Clone, Debug, serde::Serialize)]
pub struct JobSummary {
    pub variants: usize,
    pub ok: usize,
    pub unstable: usize,
    pub simulated_s_per_variant: f64,
    pub wall_s: f64,
    /// The main metrics over the variants (`summary.json`; empty for a run resumed when complete).
    pub population: Vec<crate::sweep::summary::MetricSummary>,
}

/// A deterministic slice of a sweep's variants (docs/design.md §9): shard `index` of `count` (1-based) runs the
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

/// How to run a sweep: the backend, a shard, whether to resume an interrupted run, whether to draw the
/// progress bar, and which variants to record for rerun.
pub struct RunOptions {
    pub backend: Backend,
    pub shard: Option<Shard>,
    pub resume: bool,
    pub progress: bool,
    pub rerun: Option<crate::sweep::rerun::RerunTarget>,
    pub rerun_variants: Vec<u64>,
}

impl RunOptions {
    /// CPU, unsharded, fresh, silent, no recording: what tests use.
    pub fn cpu() -> RunOptions {
        RunOptions {
            backend: Backend::Cpu,
            shard: None,
            resume: false,
            progress: false,
            rerun: None,
            rerun_variants: vec![],
        }
    }
}

/// Recording memory per batch that the default batch size keeps to (bytes).
const BATCH_MEMORY_BYTES: f64 = 256.0 * 1024.0 * 1024.0;

/// Variants per batch: the sweep's `solver.batch_variants`, or as many as keep a batch's recordings
/// (frames × channels × 8 bytes, the largest model of the sweep) within [`BATCH_MEMORY_BYTES`].
fn batch_size(plan: &SweepPlan) -> anyhow::Result<usize> {
    if let Some(n) = plan.batch_variants {
        return Ok(n);
    }
    let mut channels = 0;
    for features in &plan.feature_sets {
        let params = EhmParameters { features: features.clone(), ..Default::default() };
        let model = assemble_ehm(crate::model::Subject::ehm_m50(), plan.postures[0].clone(), &params)?;
        channels = channels.max(OutputLayout::new(&model).len() + 6);
    }
    let frames = plan.max_duration_s() / (plan.time_step_s * plan.decimation as f64);
    let bytes = frames * channels as f64 * 8.0 * 1.25;
    Ok(((BATCH_MEMORY_BYTES / bytes) as usize).clamp(1, 1024))
}

/// The batches of `selected` (variant ids): contiguous runs of at most `size` ids sharing one
/// excitation. An empty selection is one empty batch, so that an empty shard writes empty tables.
fn batches(keys: &[VariantKey], selected: std::ops::Range<usize>, size: usize) -> Vec<std::ops::Range<usize>> {
    let mut out: Vec<std::ops::Range<usize>> = Vec::new();
    for id in selected.clone() {
        match out.last_mut() {
            Some(b) if b.len() < size && keys[b.start].excitation == keys[id].excitation => b.end = id + 1,
            _ => out.push(id..id + 1),
        }
    }
    if out.is_empty() {
        out.push(selected.start..selected.start);
    }
    out
}

/// Runs `plan` in batches and writes `variants.parquet`, `metrics.parquet`, `effort.parquet`,
/// `spectra.parquet`, `timeseries/` (if asked), `manifest.json` and `summary.json` into `out_dir` (or
/// its `shard-I-of-N/`), and the rerun recording if asked. Every batch's tables are written as parts
/// when it finishes (see `parts`), so memory is bounded by one batch and `resume` continues a killed
/// run. `log` receives progress lines.
pub fn run_job(
    plan: &SweepPlan,
    out_dir: &Path,
    options: &RunOptions,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<JobSummary> {
    let started = Started { at: Instant::now(), unix_s: unix_now() };
    let out_dir = &match options.shard {
        Some(s) => out_dir.join(s.folder()),
        None => out_dir.to_path_buf(),
    };
    std::fs::create_dir_all(out_dir)
        .map_err(|e| anyhow::anyhow!("{}: cannot create the output folder: {e}", out_dir.display()))?;
    if options.resume && !out_dir.join(".parts").exists() && out_dir.join("manifest.json").exists() {
        let manifest = read_manifest(out_dir)?;
        check_inputs_unchanged(plan, out_dir, &manifest)?;
        complete_derived_outputs(out_dir, &manifest, log)?;
        log(&format!("{}: the run is already complete; nothing to resume", out_dir.display()));
        return Ok(completed_summary(plan, &manifest, &started));
    }
    let job = prepare(plan, out_dir, options, log)?;
    let readback = run_batches(plan, &job, options, log)?;
    finish(plan, job, out_dir, options, &started, &readback, log)
}

/// When a run started: for its wall time and its manifest.
struct Started {
    at: Instant,
    unix_s: u64,
}

/// A run's plan in batches, its backend and its part store.
struct PreparedJob {
    keys: Vec<VariantKey>,
    batches: Vec<std::ops::Range<usize>>,
    batch_variants: usize,
    runner: Runner,
    parts: PartStore,
    /// Variants already done by an earlier, interrupted run.
    already: usize,
    /// The seat design and fixed variables, sorted: the variants table's seat columns.
    seat_variables: Vec<String>,
}

impl PreparedJob {
    pub(super) fn on_cpu(&self) -> bool {
        matches!(self.runner, Runner::Cpu)
    }
}

/// Expands the plan into this shard's batches, opens the backend and the part store (resuming where
/// asked), and says what will run.
fn prepare(
    plan: &SweepPlan,
    out_dir: &Path,
    options: &RunOptions,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<PreparedJob> {
    let keys = expand(plan);
    let selected = options.shard.map_or(0..keys.len(), |s| s.range(keys.len()));
    let size = batch_size(plan)?;
    let batches = batches(&keys, selected.clone(), size);
    let runner = Runner::new(options.backend, log)?;
    let on_cpu = matches!(runner, Runner::Cpu);
    let identity = RunIdentity {
        inputs: plan.inputs.clone(),
        shard: options.shard.map(|s| format!("{}/{}", s.index, s.count)),
        variants: selected.len(),
        batches: batches.len(),
        batch_variants: size,
        backend: if on_cpu { format!("cpu {:?}", plan.precision) } else { format!("gpu {}", runner.name()) },
    };
    let parts = PartStore::open(out_dir, &identity, options.resume)?;
    let already: usize = batches.iter().enumerate().filter(|(b, _)| parts.is_done(*b)).map(|(_, r)| r.len()).sum();
    let mut seat_variables: Vec<String> =
        plan.seats.iter().flat_map(|s| s.values.iter().map(|(k, _)| k.clone())).collect();
    seat_variables.sort();
    seat_variables.dedup();
    let job = PreparedJob { keys, batches, batch_variants: size, runner, parts, already, seat_variables };
    let line = format!(
        "{}: {} variant(s) in {} batch(es) of up to {size}, {} excitation(s), {} s step{}",
        if on_cpu {
            format!("backend cpu ({} threads, {:?})", rayon::current_num_threads(), plan.precision)
        } else {
            format!("backend gpu ({}, F32)", job.runner.name())
        },
        selected.len(),
        job.batches.len(),
        plan.excitations.len(),
        plan.time_step_s,
        if already > 0 { format!("; resuming: {already} variant(s) already done") } else { String::new() }
    );
    log(&line);
    Ok(job)
}
