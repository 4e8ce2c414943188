//! What a finished or interrupted run left in its folder: the outputs it promised, its manifest, its
//! inputs unchanged.

use super::*;
use crate::output::parquet::read_parquet;
use crate::sweep::parts::TABLES;
use crate::sweep::spec::SweepPlan;
use std::path::Path;

/// The files a finished run promises, relative to its folder: the tables, the summary and `plots`.
pub(crate) fn promised_outputs(out_dir: &Path, plots: &[std::path::PathBuf]) -> Vec<String> {
    let fixed = TABLES.iter().map(|t| format!("{t}.parquet")).chain(["summary.json".to_string()]);
    let drawn = plots.iter().filter_map(|p| p.strip_prefix(out_dir).ok()).map(|p| p.display().to_string());
    fixed.chain(drawn).collect()
}

/// A complete run whose plots are missing (deleted, or killed while they were drawn by a version that
/// wrote the manifest first) has them redrawn from its tables; a missing table or summary is an error
/// that says how to get it back.
pub(super) fn complete_derived_outputs(
    out_dir: &Path,
    manifest: &serde_json::Value,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<()> {
    let listed: Vec<String> = match manifest["outputs"].as_array() {
        Some(list) => list.iter().filter_map(|v| v.as_str().map(str::to_string)).collect(),
        None => promised_outputs(out_dir, &[]),
    };
    let missing: Vec<&String> = listed.iter().filter(|f| !out_dir.join(f.as_str()).exists()).collect();
    if let Some(data) = missing.iter().find(|f| !f.starts_with("plots")) {
        anyhow::bail!(
            "{}: the run's manifest is there but {data} is not; it cannot be rebuilt from a finished run: run the sweep again without --resume",
            out_dir.display()
        );
    }
    let plots_folder_empty = std::fs::read_dir(out_dir.join("plots")).map_or(true, |mut d| d.next().is_none());
    if !missing.is_empty() || plots_folder_empty {
        let variants = read_parquet(&out_dir.join("variants.parquet"))?;
        let metrics = read_parquet(&out_dir.join("metrics.parquet"))?;
        let plots = crate::sweep::plots::write_run_plots(out_dir, &variants, &metrics)?;
        log(&format!("{} plot(s) were missing: redrawn in {}", plots.len(), out_dir.join("plots").display()));
    }
    Ok(())
}

/// The `manifest.json` of the run in `folder`.
pub(crate) fn read_manifest(folder: &Path) -> anyhow::Result<serde_json::Value> {
    let path = folder.join("manifest.json");
    let text = std::fs::read_to_string(&path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

/// A finished run resumed with inputs that differ from those its manifest records is refused, naming
/// the file: its tables are not this sweep's.
pub(super) fn check_inputs_unchanged(
    plan: &SweepPlan,
    out_dir: &Path,
    manifest: &serde_json::Value,
) -> anyhow::Result<()> {
    let recorded = crate::sweep::inputs::RunInputs::from_manifest(manifest);
    if let Some(why) = recorded.and_then(|r| plan.inputs.mismatch(&r, "the finished run")) {
        anyhow::bail!(
            "{}: {why}; its tables are not this sweep's: run without --resume to compute them again",
            out_dir.display()
        );
    }
    Ok(())
}

/// The summary of a run that is already complete, from its manifest.
pub(super) fn completed_summary(plan: &SweepPlan, manifest: &serde_json::Value, started: &Started) -> JobSummary {
    let count = |k: &str| manifest["status_counts"][k].as_u64().unwrap_or(0) as usize;
    JobSummary {
        variants: count("ok") + count("unstable"),
        ok: count("ok"),
        unstable: count("unstable"),
        simulated_s_per_variant: plan.max_duration_s(),
        wall_s: started.at.elapsed().as_secs_f64(),
        population: Vec::new(),
    }
}
