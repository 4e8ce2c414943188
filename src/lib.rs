//! `ridesweep`: population variant sweeps of seated-occupant vibration comfort.
//!
//! See `ARCHITECTURE.md` for the map of modules.

pub mod biofidelity;
pub mod calibrate;
pub mod cli;
pub mod diagnose;
pub mod excitation;
pub mod export;
pub mod gapbench;
pub mod input;
pub mod math;
pub mod metrics;
pub mod model;
pub mod output;
pub mod plot;
pub mod population;
pub mod report;
pub mod solver;
pub mod study;
pub mod sweep;
