//! A sharded run as one: its shards checked to be of one sweep (the same inputs, the same binary, the
//! same backend and precision), their tables concatenated in shard order (which is variant order, as
//! each shard is a contiguous block of ids), and `ridesweep merge OUT` writing them as one run folder.
//!
//! The merge is streamed: each table is copied slice by slice (`parts::merge_parquet`), so its memory
//! is bounded by a slice, not by the run; the summary and plots read the variants and metrics tables
//! (about 1 kB per variant) and scan the spectra in slices, as a single run's do.

use super::inputs::RunInputs;
use super::job::Shard;
use super::job::read_manifest;
use super::parts::TABLES;
use super::shards::ShardState;
use crate::output::atomic::write_atomically;
use std::path::{Path, PathBuf};

/// The done shards of a sharded run, checked to be of one sweep.
pub struct ShardedRun {
    pub out: PathBuf,
    pub count: usize,
    /// The shards read (all of them unless the run was opened partial), in order.
    pub shards: Vec<Shard>,
    manifests: Vec<serde_json::Value>,
}

impl ShardedRun {
    /// Opens the sharded run in `out`: every shard must be done, unless `allow_partial` (then the done
    /// ones are read and the rest named in a warning through `log`).
    pub fn open(out: &Path, allow_partial: bool, log: &mut dyn FnMut(&str)) -> anyhow::Result<ShardedRun> {
        let (count, states) = super::shards::states(out).map_err(|e| anyhow::anyhow!(e))?;
        let undone: Vec<(usize, &ShardState)> =
            states.iter().enumerate().filter(|(_, s)| **s != ShardState::Done).map(|(i, s)| (i + 1, s)).collect();
        if !undone.is_empty() {
            let list: Vec<String> = undone.iter().map(|(i, s)| format!("{i} ({s})")).collect();
            let indices: Vec<usize> = undone.iter().map(|(i, _)| *i).collect();
            let what = format!("{}: shard(s) {} of {count} not done", out.display(), list.join(", "));
            if !allow_partial {
                anyhow::bail!(
                    "{what}; run them (sbatch --array={} …; `ridesweep shards {}` says more), or give --allow-partial to use the done shards only",
                    super::shards::array_list(&indices),
                    out.display()
                );
            }
            log(&format!("warning: {what}: reading the other {} only (--allow-partial)", count - undone.len()));
        }
        let shards: Vec<Shard> =
            (1..=count).filter(|i| states[i - 1] == ShardState::Done).map(|index| Shard { index, count }).collect();
        if shards.is_empty() {
            anyhow::bail!("{}: no shard of {count} is done yet; nothing to read", out.display());
        }
        let manifests = shards.iter().map(|s| read_manifest(&out.join(s.folder()))).collect::<anyhow::Result<_>>()?;
        let run = ShardedRun { out: out.to_path_buf(), count, shards, manifests };
        run.check_one_sweep()?;
        Ok(run)
    }

    /// The folder of each shard read.
    pub fn folders(&self) -> Vec<PathBuf> {
        self.shards.iter().map(|s| self.out.join(s.folder())).collect()
    }

    /// The paths of `table` (`variants`, `metrics`, `effort`, `spectra`) in the shards, in order.
    pub fn table_paths(&self, table: &str) -> Vec<PathBuf> {
        self.folders().iter().map(|f| f.join(format!("{table}.parquet"))).collect()
    }

    /// Whether every shard of the run is read.
    pub fn is_complete(&self) -> bool {
        self.shards.len() == self.count
    }

    /// Refuses shards of different sweeps: other inputs (naming the file), another binary, another
    /// variant count, backend or precision.
    fn check_one_sweep(&self) -> anyhow::Result<()> {
        let first = &self.manifests[0];
        let first_name = self.shards[0].folder();
        let inputs = |m: &serde_json::Value, folder: &str| {
            RunInputs::from_manifest(m).ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: its manifest records no inputs (written by an earlier version); run the shard again",
                    self.out.join(folder).display()
                )
            })
        };
        let reference = inputs(first, &first_name)?;
        for (shard, manifest) in self.shards.iter().zip(&self.manifests).skip(1) {
            let folder = shard.folder();
            let why = inputs(manifest, &folder)?.mismatch(&reference, &first_name);
            if let Some(why) = why {
                anyhow::bail!("{}: {why}; its shards are of different sweeps", self.out.join(&folder).display());
            }
            for key in ["variants_in_sweep", "backend", "precision"] {
                if manifest[key] != first[key] {
                    anyhow::bail!(
                        "{}: {key} = {} but {first_name} has {}; the shards of one run must share it",
                        self.out.join(&folder).display(),
                        manifest[key],
                        first[key]
                    );
                }
            }
        }
        Ok(())
    }

    /// The merged run's manifest: the first shard's, with the shards listed (each one's backend,
    /// adapter, wall time, start and end), the status counts summed, and no `shard`.
    pub fn manifest(&self) -> serde_json::Value {
        let mut merged = self.manifests[0].clone();
        let sum = |key: &str| -> u64 { self.manifests.iter().filter_map(|m| m["status_counts"][key].as_u64()).sum() };
        let listed: Vec<serde_json::Value> = self
            .manifests
            .iter()
            .map(|m| {
                let keep =
                    ["shard", "backend", "adapter", "threads", "wall_s", "start_unix_s", "end_unix_s", "resumed"];
                keep.iter().map(|k| (k.to_string(), m[*k].clone())).collect::<serde_json::Map<_, _>>().into()
            })
            .collect();
        merged["shard"] = serde_json::Value::Null;
        merged["shards"] = listed.into();
        merged["shard_count"] = self.count.into();
        merged["partial"] = (!self.is_complete()).into();
        merged["status_counts"] = serde_json::json!({ "ok": sum("ok"), "unstable": sum("unstable") });
        merged["batches"] = self.manifests.iter().filter_map(|m| m["batches"].as_u64()).sum::<u64>().into();
        merged["wall_s"] = self.manifests.iter().filter_map(|m| m["wall_s"].as_f64()).sum::<f64>().into();
        merged["peak_resident_memory_bytes"] =
            self.manifests.iter().filter_map(|m| m["peak_resident_memory_bytes"].as_u64()).max().into();
        merged
    }
}

/// A merged run (`merged`, its manifest) whose shards were run again after the merge is stale: an
/// error saying so. Each shard's manifest is compared with what the merge recorded of it (its end and
/// wall time).
pub fn check_merge_current(out: &Path, merged: &serde_json::Value) -> anyhow::Result<()> {
    let Some(recorded) = merged["shards"].as_array() else { return Ok(()) };
    let Some(count) = merged["shard_count"].as_u64().map(|n| n as usize) else { return Ok(()) };
    for then in recorded {
        let Some(index) = then["shard"].as_str().and_then(|s| s.split_once('/')?.0.parse().ok()) else { continue };
        let Ok(now) = read_manifest(&out.join(Shard { index, count }.folder())) else { continue };
        if now["end_unix_s"] != then["end_unix_s"] || now["wall_s"] != then["wall_s"] {
            anyhow::bail!(
                "{}: shard {index} of {count} was run again after the merge, so the merged tables are stale; run `ridesweep merge {}` again",
                out.display(),
                out.display()
            );
        }
    }
    Ok(())
}

/// What `merge` did.
pub struct MergeSummary {
    pub shards: usize,
    pub variants: usize,
    pub ok: usize,
    pub spectra_rows: usize,
    /// Wall time of copying the tables, and of the summary and plots (s).
    pub tables_s: f64,
    pub derived_s: f64,
}

/// `ridesweep merge OUT`: the shards of the run in `out` into one run in `out` itself (its tables,
/// `timeseries/` with each shard's files prefixed by its folder, `summary.json`, the plots and one
/// manifest listing the shards). The shard folders stay; the manifest is written last.
pub fn merge(out: &Path, log: &mut dyn FnMut(&str)) -> anyhow::Result<MergeSummary> {
    let run = ShardedRun::open(out, false, log)?;
    // An earlier merge's manifest goes first: a merge killed midway then leaves no manifest, and
    // studies read the shards themselves rather than a half-replaced set of tables.
    let old = out.join("manifest.json");
    if old.exists() {
        std::fs::remove_file(&old).map_err(|e| anyhow::anyhow!("{}: cannot replace: {e}", old.display()))?;
    }
    let started = std::time::Instant::now();
    let mut spectra_rows = 0;
    for table in TABLES {
        let rows = super::parts::merge_parquet(&run.table_paths(table), &out.join(format!("{table}.parquet")))?;
        if table == "spectra" {
            spectra_rows = rows;
        }
    }
    link_timeseries(&run)?;
    let tables_s = started.elapsed().as_secs_f64();
    let derived = super::job::write_derived(out, log)?;
    let derived_s = started.elapsed().as_secs_f64() - tables_s;
    let mut manifest = run.manifest();
    manifest["merged_unix_s"] =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs()).into();
    manifest["outputs"] = super::job::promised_outputs(out, &derived.plots).into();
    write_atomically(&out.join("manifest.json"), serde_json::to_string_pretty(&manifest)?.as_bytes())?;
    Ok(MergeSummary {
        shards: run.shards.len(),
        variants: derived.variants,
        ok: derived.ok,
        spectra_rows,
        tables_s,
        derived_s,
    })
}

/// Each shard's time histories into `OUT/timeseries/`, as `shard-I-of-N_<file>` (hard links where the
/// file system allows, copies elsewhere).
fn link_timeseries(run: &ShardedRun) -> anyhow::Result<()> {
    for (shard, folder) in run.shards.iter().zip(run.folders()) {
        let Ok(entries) = std::fs::read_dir(folder.join("timeseries")) else { continue };
        let target = run.out.join("timeseries");
        std::fs::create_dir_all(&target).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", target.display()))?;
        for entry in entries.flatten() {
            let to = target.join(format!("{}_{}", shard.folder(), entry.file_name().to_string_lossy()));
            let _ = std::fs::remove_file(&to);
            if std::fs::hard_link(entry.path(), &to).is_err() {
                std::fs::copy(entry.path(), &to)
                    .map_err(|e| anyhow::anyhow!("{}: cannot copy to {}: {e}", entry.path().display(), to.display()))?;
            }
        }
    }
    Ok(())
}
