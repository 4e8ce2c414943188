//! Writers of run outputs: Parquet tables (polars) and the run manifest.

pub mod parquet;

pub use parquet::write_parquet;
