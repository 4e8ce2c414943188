//! Sweep files and the main job: a sweep file names occupants, postures, an excitation, the solver
//! settings and the outputs; `run_job` expands it into variants, runs them and writes the results.

pub mod batch_tables;
pub mod design;
pub mod inputs;
pub mod job;
pub mod merge;
pub mod metrics_table;
pub mod parts;
pub mod plots;
pub mod progress;
pub mod rerun;
pub mod salib;
pub mod shards;
pub mod spec;
pub mod summary;
pub mod variant;

pub use job::{JobSummary, RunOptions, run_job};
pub use spec::{SweepSpec, load_sweep};
