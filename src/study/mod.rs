//! Studies over finished runs, each a command writing its own Parquet tables and SVG plots into
//! `OUT/study_<name>/`: population comfort statistics (`comfort`), seat design-space exploration
//! (`design_space`), and Monte-Carlo sensitivity (`sensitivity_study`, on the estimators of
//! `math::sensitivity`: Morris screening and Sobol indices from Saltelli samples).

pub mod comfort;
pub mod design_space;
pub mod run_tables;
pub mod sensitivity_study;

pub use run_tables::RunTables;
