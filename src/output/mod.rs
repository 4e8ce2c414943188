//! Writers of run outputs: Parquet tables (polars) and atomic writes.

pub mod atomic;
pub mod parquet;

pub use atomic::write_atomically;
pub use parquet::write_parquet;
