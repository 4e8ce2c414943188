//! The run's parts on disk, for bounded memory and `--resume`: each finished batch writes its tables as
//! part files under `OUT/.parts/`, each under a temporary name renamed when complete, and then a marker
//! that says the batch is done. Merging streams the parts into the final tables one part at a time
//! (one Parquet row group per part), again under temporary names; the parts are removed last.
//!
//! A run killed at any point therefore leaves either finished batches (whose markers exist) or nothing
//! of a batch that counts; `--resume` reruns only the batches without a marker and then merges.

use crate::output::atomic::{temporary, write_atomically};
use polars::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What a part folder belongs to: a resume must match it exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunIdentity {
    pub inputs: super::inputs::RunInputs,
    pub shard: Option<String>,
    pub variants: usize,
    pub batches: usize,
    pub batch_variants: usize,
    pub backend: String,
}

pub struct PartStore {
    dir: PathBuf,
}

/// The tables a batch writes.
pub const TABLES: [&str; 4] = ["variants", "metrics", "effort", "spectra"];

impl PartStore {
    /// Opens the part folder of a run in `out_dir`: a fresh run clears any old parts; a resume checks
    /// that the parts there are this run's.
    pub fn open(out_dir: &Path, identity: &RunIdentity, resume: bool) -> anyhow::Result<PartStore> {
        let dir = out_dir.join(".parts");
        let id_path = dir.join("run.json");
        if resume && dir.exists() {
            let text = std::fs::read_to_string(&id_path).map_err(|e| {
                anyhow::anyhow!(
                    "{}: cannot read the interrupted run's identity: {e}; run again without --resume",
                    id_path.display()
                )
            })?;
            let mut found: RunIdentity = serde_json::from_str(&text).map_err(|e| {
                anyhow::anyhow!(
                    "{}: {e}: written by an earlier version, or damaged; run again without --resume",
                    id_path.display()
                )
            })?;
            if let Some(why) = identity.inputs.mismatch(&found.inputs, "the interrupted run") {
                anyhow::bail!(
                    "{}: {why}; a resumed run must read the same inputs: put the file back, or run without --resume to start again",
                    out_dir.display()
                );
            }
            // The inputs are the same by content (where they were read from may differ: another
            // working folder); the rest of the identity must be equal.
            found.inputs = identity.inputs.clone();
            if &found != identity {
                anyhow::bail!(
                    "{}: the interrupted run in {} is not this one (it was {}; this is {}); run without --resume to start again, or give another --out",
                    id_path.display(),
                    out_dir.display(),
                    serde_json::to_string(&found)?,
                    serde_json::to_string(identity)?
                );
            }
        } else {
            if dir.exists() {
                std::fs::remove_dir_all(&dir)
                    .map_err(|e| anyhow::anyhow!("{}: cannot clear old parts: {e}", dir.display()))?;
            }
            std::fs::create_dir_all(&dir).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", dir.display()))?;
            write_atomically(&id_path, serde_json::to_string_pretty(identity)?.as_bytes())?;
        }
        Ok(PartStore { dir })
    }

    /// The path of table `table` of batch `batch`.
    pub fn part(&self, table: &str, batch: usize) -> PathBuf {
        self.dir.join(format!("{table}-{batch:06}.parquet"))
    }

    fn marker(&self, batch: usize) -> PathBuf {
        self.dir.join(format!("batch-{batch:06}.done"))
    }

    pub fn is_done(&self, batch: usize) -> bool {
        self.marker(batch).exists()
    }

    /// Marks `batch` done (after all its parts are in place).
    pub fn mark_done(&self, batch: usize) -> anyhow::Result<()> {
        write_atomically(&self.marker(batch), b"done\n")
    }

    /// Merges the parts of `table` (batches 0..`batches`, those present) into `out`, written under a
    /// temporary name and renamed; columns are the union over the parts in the order first seen, null
    /// where a part lacks one. Returns the number of rows.
    pub fn merge(&self, table: &str, batches: usize, out: &Path) -> anyhow::Result<usize> {
        let parts: Vec<PathBuf> = (0..batches).map(|b| self.part(table, b)).filter(|p| p.exists()).collect();
        merge_parquet(&parts, out)
    }

    /// Removes the part folder (after every final table and the manifest are in place).
    pub fn remove(self) -> anyhow::Result<()> {
        std::fs::remove_dir_all(&self.dir).map_err(|e| anyhow::anyhow!("{}: cannot remove: {e}", self.dir.display()))
    }
}

/// Streams Parquet files into one (`out`, via a temporary name), slice by slice (at most
/// `output::parquet::SLICE_ROWS` rows in memory, one row group each); columns are the union over the
/// files. Returns the number of rows.
pub fn merge_parquet(parts: &[PathBuf], out: &Path) -> anyhow::Result<usize> {
    let schema = crate::output::parquet::union_schema(parts)?;
    let tmp = temporary(out);
    let file = std::fs::File::create(&tmp).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", tmp.display()))?;
    let mut writer =
        ParquetWriter::new(file).batched(&schema).map_err(|e| anyhow::anyhow!("{}: {e}", out.display()))?;
    let mut rows = 0;
    for p in parts {
        crate::output::parquet::for_each_slice(p, None, &mut |df| {
            rows += df.height();
            writer
                .write_batch(&crate::output::parquet::conform(df, &schema, p)?)
                .map_err(|e| anyhow::anyhow!("{}: {e}", out.display()))
        })?;
    }
    writer.finish().map_err(|e| anyhow::anyhow!("{}: {e}", out.display()))?;
    std::fs::rename(&tmp, out).map_err(|e| anyhow::anyhow!("{}: cannot rename into place: {e}", out.display()))?;
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::parquet::{ColumnData, read_parquet, write_parquet};

    #[test]
    fn merging_takes_the_union_of_columns_with_nulls() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.parquet");
        let b = dir.path().join("b.parquet");
        write_parquet(&a, vec![("id", ColumnData::U64(vec![0, 1])), ("x", ColumnData::OptF64(vec![Some(1.0), None]))])
            .unwrap();
        write_parquet(&b, vec![("id", ColumnData::U64(vec![2])), ("y", ColumnData::OptF64(vec![Some(3.0)]))]).unwrap();
        let out = dir.path().join("all.parquet");
        assert_eq!(merge_parquet(&[a, b], &out).unwrap(), 3);
        let df = read_parquet(&out).unwrap();
        let names: Vec<&str> = df.get_column_names().iter().map(|s| s.as_str()).collect();
        assert_eq!(names, ["id", "x", "y"]);
        let y = df.column("y").unwrap().f64().unwrap();
        assert_eq!((y.get(0), y.get(2)), (None, Some(3.0)));
        assert!(!temporary(&out).exists());
    }
}
