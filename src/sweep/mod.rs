//! Sweep files and the main job: a sweep file names occupants, postures, an excitation, the solver
//! settings and the outputs; `run_job` expands it into variants, runs them and writes the results.

pub mod job;
pub mod metrics_table;
pub mod spec;
pub mod summary;

pub use job::{JobSummary, run_job};
pub use spec::{SweepSpec, load_sweep};
