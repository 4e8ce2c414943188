//! Evaluation of responses: ISO 2631-1 weightings and measures of comfort, spectral estimation (Welch,
//! H1, coherence), seed 000's first FFT peak, muscle effort, and the papers' model-fit criteria.

pub mod effort;
pub mod exposure;
pub mod fit;
pub mod iso2631;
pub mod peaks;
pub mod reduction;
pub mod spectral;
pub mod streaming;
pub mod weighting;
