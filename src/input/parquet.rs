//! Reading a Parquet file (a measured excitation, a run's own tables).

use polars::prelude::*;
use std::path::Path;

/// Reads a Parquet file into a data frame; the error names the file.
pub fn read_parquet(path: &Path) -> anyhow::Result<DataFrame> {
    let file = std::fs::File::open(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    ParquetReader::new(file).finish().map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}
