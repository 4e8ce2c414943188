//! Evaluation of responses: ISO 2631-1 weightings and measures of comfort, spectral estimation (Welch,
//! H1, coherence).

pub mod iso2631;
pub mod spectral;
pub mod weighting;
