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

/// Writes `columns` (equal lengths) as a Parquet file at `path`, through a temporary file
/// (`NAME.tmp`) renamed when complete, so a file under its final name is always whole.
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
    let tmp = crate::output::atomic::temporary(path);
    let file = std::fs::File::create(&tmp).map_err(|e| {
        anyhow::anyhow!("{}: cannot create the file: {e}; check that the output folder is writable", path.display())
    })?;
    ParquetWriter::new(file)
        .finish(&mut df)
        .map_err(|e| anyhow::anyhow!("{}: cannot write Parquet: {e}", path.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| anyhow::anyhow!("{}: cannot rename into place: {e}", path.display()))
}

/// Reads a Parquet file into a data frame (`input::parquet`: a run's own tables are read as any input).
pub use crate::input::parquet::read_parquet;

/// Column `name` of `df` as optional numbers (any numeric type), or an error naming the column.
pub fn column_f64(df: &DataFrame, name: &str) -> anyhow::Result<Vec<Option<f64>>> {
    let c = df.column(name).map_err(|_| anyhow::anyhow!("the table has no column {name}"))?;
    let c = c.cast(&DataType::Float64).map_err(|e| anyhow::anyhow!("column {name}: {e}"))?;
    let ca = c.f64().map_err(|e| anyhow::anyhow!("column {name}: {e}"))?;
    Ok((0..ca.len()).map(|i| ca.get(i)).collect())
}

/// Column `name` of `df` as unsigned integers (nulls as 0).
pub fn column_u64(df: &DataFrame, name: &str) -> anyhow::Result<Vec<u64>> {
    let c = df.column(name).map_err(|_| anyhow::anyhow!("the table has no column {name}"))?;
    let ca = c.u64().map_err(|e| anyhow::anyhow!("column {name}: {e}"))?;
    Ok((0..ca.len()).map(|i| ca.get(i).unwrap_or_default()).collect())
}

/// Column `name` of `df` as strings (nulls as "").
pub fn column_str(df: &DataFrame, name: &str) -> anyhow::Result<Vec<String>> {
    let c = df.column(name).map_err(|_| anyhow::anyhow!("the table has no column {name}"))?;
    let ca = c.str().map_err(|e| anyhow::anyhow!("column {name}: {e}"))?;
    Ok((0..ca.len()).map(|i| ca.get(i).unwrap_or_default().to_string()).collect())
}

/// Rows per slice of [`for_each_slice`].
pub const SLICE_ROWS: usize = 1 << 20;

/// Calls `f` on successive slices (at most [`SLICE_ROWS`] rows, only `columns` where given) of a Parquet file,
/// so that a table larger than memory (a big run's spectra) can be reduced.
pub fn for_each_slice(
    path: &Path,
    columns: Option<&[&str]>,
    f: &mut dyn FnMut(&DataFrame) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let open = || std::fs::File::open(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()));
    let rows = ParquetReader::new(open()?).num_rows().map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let mut offset = 0;
    while offset < rows {
        let df = ParquetReader::new(open()?)
            .with_columns(columns.map(|c| c.iter().map(|c| c.to_string()).collect()))
            .with_slice(Some((offset, SLICE_ROWS)))
            .finish()
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        f(&df)?;
        offset += SLICE_ROWS;
    }
    Ok(())
}

/// The union of the files' columns, in the order first seen (from their footers: no data read).
pub fn union_schema(files: &[std::path::PathBuf]) -> anyhow::Result<Schema> {
    let mut schema = Schema::default();
    for p in files {
        let file = std::fs::File::open(p).map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
        let arrow = ParquetReader::new(file).schema().map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
        for (name, dtype) in Schema::from_arrow_schema(&arrow).iter() {
            if schema.get(name).is_none() {
                schema.with_column(name.clone(), dtype.clone());
            }
        }
    }
    Ok(schema)
}

/// `df` with exactly `schema`'s columns in its order: cast where the type differs, null where `df`
/// lacks one (`source` names it in messages).
pub fn conform(df: &DataFrame, schema: &Schema, source: &Path) -> anyhow::Result<DataFrame> {
    let height = df.height();
    let columns: Vec<Column> = schema
        .iter()
        .map(|(name, dtype)| match df.column(name) {
            Ok(c) => c.cast(dtype).map_err(|e| anyhow::anyhow!("{}: column {name}: {e}", source.display())),
            Err(_) => Ok(Column::full_null(name.clone(), height, dtype)),
        })
        .collect::<anyhow::Result<_>>()?;
    DataFrame::new(height, columns).map_err(|e| anyhow::anyhow!("{}: {e}", source.display()))
}

/// The Parquet files read and stacked in order, with the union of their columns (null where a file
/// lacks one).
pub fn read_concatenated(files: &[std::path::PathBuf]) -> anyhow::Result<DataFrame> {
    let schema = union_schema(files)?;
    let mut out = DataFrame::empty_with_schema(&schema);
    for p in files {
        let df = conform(&read_parquet(p)?, &schema, p)?;
        out.vstack_mut(&df).map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
    }
    Ok(out)
}
