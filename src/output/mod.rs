//! Writers of run outputs: Parquet tables (polars) and the run manifest.

pub mod parquet;
pub mod rerun_log;

pub use parquet::write_parquet;
