//! The end of a run: the derived tables, plots and summary, and the manifest written last.

use super::*;
use crate::output::atomic::write_atomically;
use crate::output::parquet::{column_str, column_u64, read_parquet};
use crate::sweep::parts::TABLES;
use crate::sweep::spec::SweepPlan;
use std::path::Path;

/// Merges the parts into the run's tables, writes the summary, the manifest and the plots, and the
/// rerun recording where asked.
pub(super) fn finish(
    plan: &SweepPlan,
    job: PreparedJob,
    out_dir: &Path,
    options: &RunOptions,
    started: &Started,
    readback: &Readback,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<JobSummary> {
    let parts = &job.parts;
    for table in TABLES {
        parts.merge(table, job.batches.len(), &out_dir.join(format!("{table}.parquet")))?;
    }
    let series: Vec<std::path::PathBuf> =
        (0..job.batches.len()).map(|b| parts.part("timeseries", b)).filter(|p| p.exists()).collect();
    if !series.is_empty() {
        let folder = out_dir.join("timeseries");
        std::fs::create_dir_all(&folder)?;
        for p in &series {
            std::fs::rename(p, folder.join(p.file_name().expect("part name")))?;
        }
    }
    let derived = write_derived(out_dir, log)?;
    let mut summary = JobSummary {
        variants: derived.variants,
        ok: derived.ok,
        unstable: derived.variants - derived.ok,
        simulated_s_per_variant: plan.max_duration_s(),
        wall_s: started.at.elapsed().as_secs_f64(),
        population: Vec::new(),
    };
    let plots = &derived.plots;
    // The manifest, which marks the run complete, comes once every output it lists is in place; a run
    // killed before it resumes here (its parts are all done).
    let mut manifest = manifest(plan, &job, options, started, &summary)?;
    if !job.on_cpu() {
        // Over the batches this process ran (a resumed run's earlier batches are not in it).
        manifest["device_readback_bytes"] = readback.bytes.into();
        manifest["device_readback_variants"] = readback.variants.into();
        manifest["device_frame_variants"] = readback.frame_variants.into();
    }
    // The sweep as this run read it, so that the folder says what made it.
    write_atomically(&out_dir.join(SWEEP_COPY), plan.source_text.as_bytes())?;
    let mut outputs = promised_outputs(out_dir, plots);
    outputs.push(SWEEP_COPY.to_string());
    manifest["outputs"] = outputs.into();
    write_atomically(&out_dir.join("manifest.json"), serde_json::to_string_pretty(&manifest)?.as_bytes())?;
    job.parts.remove()?;
    if let Some(target) = &options.rerun {
        let chosen: Vec<u64> = if options.rerun_variants.is_empty() {
            derived.ids.iter().copied().take(3).collect()
        } else {
            options.rerun_variants.clone()
        };
        crate::sweep::rerun::record(plan, &job.keys, &chosen, out_dir, target, log)?;
    }
    summary.population = derived.population;
    Ok(summary)
}

/// The copy of the sweep file in a run's folder.
pub const SWEEP_COPY: &str = "sweep.toml";

/// What a run folder's tables give once they are in place: its variant and ok counts, the
/// population summary (written as `summary.json`) and the plots (drawn into `plots/`).
pub(crate) struct Derived {
    pub variants: usize,
    pub ok: usize,
    pub ids: Vec<u64>,
    pub population: Vec<crate::sweep::summary::MetricSummary>,
    pub plots: Vec<std::path::PathBuf>,
}

/// Writes `summary.json` and the plots of the run in `out_dir` from its tables.
pub(crate) fn write_derived(out_dir: &Path, log: &mut dyn FnMut(&str)) -> anyhow::Result<Derived> {
    let variant_table = read_parquet(&out_dir.join("variants.parquet"))?;
    let metric_table = read_parquet(&out_dir.join("metrics.parquet"))?;
    let ids = column_u64(&variant_table, "variant_id")?;
    let sexes = column_str(&variant_table, "sex")?;
    let ok = column_str(&variant_table, "status")?.iter().filter(|s| *s == "ok").count();
    let sex_refs: Vec<&str> = sexes.iter().map(String::as_str).collect();
    let population =
        crate::sweep::summary::summarize(&ids, &sex_refs, &crate::sweep::summary::main_metrics(&metric_table));
    write_atomically(&out_dir.join("summary.json"), serde_json::to_string_pretty(&population)?.as_bytes())?;
    let plots = crate::sweep::plots::write_run_plots(out_dir, &variant_table, &metric_table)?;
    log(&format!("{} plot(s) in {}", plots.len(), out_dir.join("plots").display()));
    Ok(Derived { variants: ids.len(), ok, ids, population, plots })
}

/// The run's `manifest.json`: what ran, on what, how long, and how it ended.
pub(super) fn manifest(
    plan: &SweepPlan,
    job: &PreparedJob,
    options: &RunOptions,
    started: &Started,
    summary: &JobSummary,
) -> anyhow::Result<serde_json::Value> {
    let first = &plan.excitations[0].1;
    let on_cpu = job.on_cpu();
    Ok(serde_json::json!({
        "ridesweep_version": env!("CARGO_PKG_VERSION"),
        "git_revision": env!("RIDESWEEP_GIT_REV"),
        "sweep_name": plan.name,
        "sweep_file_blake3": plan.inputs.files.first().map(|f| f.blake3.clone()),
        "inputs": plan.inputs,
        "seed": first.seed(),
        "shard": options.shard.map(|s| format!("{}/{}", s.index, s.count)),
        "variants_in_sweep": job.keys.len(),
        "excitation": serde_json::to_value(first)?,
        "excitations": plan.excitations.iter().enumerate().map(|(i, (label, e))| serde_json::json!({
            "excitation_id": i, "label": label, "excitation": e,
        })).collect::<Vec<_>>(),
        "seat_design": plan.design,
        "batches": job.batches.len(),
        "batch_variants": job.batch_variants,
        "iso2631_valid_to_hz": (0.2 / (plan.time_step_s * plan.decimation as f64)).min(100.0),
        "backend": if on_cpu { "cpu" } else { "gpu" },
        "adapter": job.runner.name(),
        "precision": if on_cpu { format!("{:?}", plan.precision) } else { "F32".to_string() },
        "threads": rayon::current_num_threads(),
        "time_step_s": plan.time_step_s,
        "integrator": plan.integrator.name(),
        "sample_rate_hz": 1.0 / (plan.time_step_s * plan.decimation as f64),
        "start_unix_s": started.unix_s,
        "end_unix_s": unix_now(),
        "wall_s": summary.wall_s,
        "resumed": job.already > 0,
        "peak_resident_memory_bytes": peak_resident_memory_bytes(),
        "status_counts": { "ok": summary.ok, "unstable": summary.unstable },
    }))
}

/// The process's peak resident set size (bytes), from `VmHWM` in /proc/self/status (Linux; None
/// elsewhere): the memory benchmark reads it from the manifest.
pub fn peak_resident_memory_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

pub(super) fn unix_now() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0)
}
