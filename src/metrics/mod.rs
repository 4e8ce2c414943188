//! Evaluation of responses. So far: spectral estimation (Welch, H1, coherence).

pub mod spectral;
