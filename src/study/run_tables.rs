//! A finished run's tables, read back for a study: `variants.parquet` and `metrics.parquet` (row for
//! row the same variants) and `manifest.json`; `spectra.parquet` is scanned in slices where needed
//! (`sweep::batch_tables::SpectraColumns::scan`). A sharded run is read directly, its shards' tables
//! stacked in order (the same rows as the unsharded run); one shard alone, or a run with shards not
//! done, is refused unless the study is told `--allow-partial`.

use crate::output::parquet::{column_f64, column_str, column_u64, read_concatenated, read_parquet};
use polars::prelude::DataFrame;
use std::path::{Path, PathBuf};

pub struct RunTables {
    pub dir: PathBuf,
    pub variants: DataFrame,
    pub metrics: DataFrame,
    pub manifest: serde_json::Value,
    pub ids: Vec<u64>,
    /// The spectra tables, in variant order: one, or one per shard.
    pub spectra: Vec<PathBuf>,
}

/// What a study needs, said after a missing or unreadable manifest or table.
const NEEDS_A_FINISHED_RUN: &str = "a study reads the tables of a finished `ridesweep run` (its manifest, variants and metrics): give its output folder, or run the sweep again into a new folder";

/// A table of a finished run; a missing or unreadable one says what the study needs.
fn read_run_table(path: &Path) -> anyhow::Result<DataFrame> {
    read_parquet(path).map_err(|e| anyhow::anyhow!("{e}; {NEEDS_A_FINISHED_RUN}"))
}

impl RunTables {
    /// Opens the finished run (or merged, or sharded run) in `dir`; `allow_partial` lets a study read
    /// one shard, or the done shards of a run whose others are not, warning through `log`.
    pub fn open(dir: &Path, allow_partial: bool, log: &mut dyn FnMut(&str)) -> anyhow::Result<RunTables> {
        if dir.join(".parts").exists() {
            anyhow::bail!(
                "{}: the run is not finished (it has .parts/); finish it with `ridesweep run … --resume` first",
                dir.display()
            );
        }
        let manifest_path = dir.join("manifest.json");
        if !manifest_path.exists() && crate::sweep::shards::states(dir).is_ok() {
            return Self::open_sharded(dir, allow_partial, log);
        }
        let text = std::fs::read_to_string(&manifest_path)
            .map_err(|e| anyhow::anyhow!("{}: {e}; {NEEDS_A_FINISHED_RUN}", manifest_path.display()))?;
        let manifest: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", manifest_path.display()))?;
        crate::sweep::merge::check_merge_current(dir, &manifest)?;
        if let Some(shard) = manifest["shard"].as_str() {
            let what = format!("{}: this is shard {shard} of a sharded run", dir.display());
            if !allow_partial {
                anyhow::bail!(
                    "{what}, so its population statistics would be a slice's; give the run's folder (the one holding the shards), merge it (`ridesweep merge`), or give --allow-partial"
                );
            }
            log(&format!("warning: {what}: studying this slice only (--allow-partial)"));
        }
        let variants = read_run_table(&dir.join("variants.parquet"))?;
        let metrics = read_run_table(&dir.join("metrics.parquet"))?;
        Self::new(dir, variants, metrics, manifest, vec![dir.join("spectra.parquet")])
    }

    /// The shards of the run in `dir`, stacked.
    fn open_sharded(dir: &Path, allow_partial: bool, log: &mut dyn FnMut(&str)) -> anyhow::Result<RunTables> {
        let run = crate::sweep::merge::ShardedRun::open(dir, allow_partial, log)?;
        let variants = read_concatenated(&run.table_paths("variants"))?;
        let metrics = read_concatenated(&run.table_paths("metrics"))?;
        Self::new(dir, variants, metrics, run.manifest(), run.table_paths("spectra"))
    }

    fn new(
        dir: &Path,
        variants: DataFrame,
        metrics: DataFrame,
        manifest: serde_json::Value,
        spectra: Vec<PathBuf>,
    ) -> anyhow::Result<RunTables> {
        let ids = column_u64(&variants, "variant_id")?;
        if column_u64(&metrics, "variant_id")? != ids {
            anyhow::bail!(
                "{}: variants.parquet and metrics.parquet do not list the same variants in the same order",
                dir.display()
            );
        }
        Ok(RunTables { dir: dir.to_path_buf(), variants, metrics, manifest, ids, spectra })
    }

    /// A metric column (by name), or an error listing the metrics the run has.
    pub fn metric(&self, name: &str) -> anyhow::Result<Vec<Option<f64>>> {
        column_f64(&self.metrics, name).map_err(|_| {
            let names: Vec<String> = self
                .metrics
                .get_column_names()
                .iter()
                .map(|s| s.to_string())
                .filter(|s| s != "variant_id" && s != "status")
                .collect();
            anyhow::anyhow!(
                "{}: metrics.parquet has no metric \"{name}\"; it has: {}",
                self.dir.display(),
                names.join(", ")
            )
        })
    }

    pub fn variant_f64(&self, name: &str) -> anyhow::Result<Vec<Option<f64>>> {
        column_f64(&self.variants, name).map_err(|e| anyhow::anyhow!("{}: variants.parquet: {e}", self.dir.display()))
    }

    pub fn variant_str(&self, name: &str) -> anyhow::Result<Vec<String>> {
        column_str(&self.variants, name).map_err(|e| anyhow::anyhow!("{}: variants.parquet: {e}", self.dir.display()))
    }

    pub fn variant_u64(&self, name: &str) -> anyhow::Result<Vec<u64>> {
        column_u64(&self.variants, name).map_err(|e| anyhow::anyhow!("{}: variants.parquet: {e}", self.dir.display()))
    }

    /// The seat design variables of the run (`seat_*` columns of variants.parquet), without the prefix.
    pub fn seat_variables(&self) -> Vec<String> {
        self.variants
            .get_column_names()
            .iter()
            .filter_map(|s| s.strip_prefix(crate::model::seat::SEAT_COLUMN_PREFIX).map(str::to_string))
            .collect()
    }

    /// The first metric of `candidates` the run has.
    pub fn first_metric(&self, candidates: &[&str]) -> anyhow::Result<String> {
        candidates.iter().find(|m| column_f64(&self.metrics, m).is_ok()).map(|m| m.to_string()).ok_or_else(|| {
            anyhow::anyhow!("{}: none of the metrics {candidates:?} is in metrics.parquet", self.dir.display())
        })
    }

    /// A study's output folder `OUT/study_<name>/`.
    pub fn study_dir(&self, name: &str) -> anyhow::Result<PathBuf> {
        let dir = self.dir.join(format!("study_{name}"));
        std::fs::create_dir_all(&dir).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", dir.display()))?;
        Ok(dir)
    }
}
