//! Parquet tables through polars, built from named columns.

use polars::prelude::*;
use std::path::Path;

/// A column of a table being built.
pub enum ColumnData {
    U64(Vec<u64>),
    F64(Vec<f64>),
    OptF64(Vec<Option<f64>>),
    Str(Vec<String>),
}

/// Writes `columns` (equal lengths) as a Parquet file at `path`.
pub fn write_parquet<S: AsRef<str>>(path: &Path, columns: Vec<(S, ColumnData)>) -> anyhow::Result<()> {
    let cols: Vec<Column> = columns
        .into_iter()
        .map(|(name, data)| match data {
            ColumnData::U64(v) => Column::new(name.as_ref().into(), v),
            ColumnData::F64(v) => Column::new(name.as_ref().into(), v),
            ColumnData::OptF64(v) => Column::new(name.as_ref().into(), v),
            ColumnData::Str(v) => Column::new(name.as_ref().into(), v),
        })
        .collect();
    let mut df = DataFrame::new_infer_height(cols)
        .map_err(|e| anyhow::anyhow!("{}: cannot build the table: {e}", path.display()))?;
    let file = std::fs::File::create(path).map_err(|e| {
        anyhow::anyhow!("{}: cannot create the file: {e}; check that the output folder is writable", path.display())
    })?;
    ParquetWriter::new(file)
        .finish(&mut df)
        .map_err(|e| anyhow::anyhow!("{}: cannot write Parquet: {e}", path.display()))?;
    Ok(())
}

/// Reads a Parquet file into a data frame (for tests and tools).
pub fn read_parquet(path: &Path) -> anyhow::Result<DataFrame> {
    let file = std::fs::File::open(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    ParquetReader::new(file).finish().map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}
