//! The streaming ISO 2631-1 evaluation on a GPU: the flat coefficient and state layouts shared with
//! `kernels/weighting.wgsl` (its constants are generated from here), and the signals the stepping
//! kernel weights and accumulates as it runs ([`StreamPlan`]). The host runner that weights many host
//! signals at once (`kernels/iso2631.wgsl`) is `solver::gpu::iso2631`.
//!
//! The kernel implements the recurrences of [`super::weighting::FilterState::step`] and
//! [`super::iso2631::VibrationAccumulator::push`] in f32, with the exponential running r.m.s. of
//! ISO 2631-1 Eq. (5) for MTVV (the linear-window form of Eq. (4) would need τ·fs samples of history
//! per signal). A parity test holds the two together.

use super::weighting::{CORRECTION_TAPS, Weighting, WeightingFilter};

/// Most second-order sections of a weighting (Wk has four).
pub const MAX_SECTIONS: usize = 4;
/// Floats of one signal's coefficients: section count, MAX_SECTIONS × (g, k, m_hp, m_bp, m_lp), FIR taps.
pub const COEFF_FLOATS: usize = 1 + 5 * MAX_SECTIONS + CORRECTION_TAPS;
/// Filter state of the sections (two integrators each) and history of the FIR correction.
pub const ACC_SECTION_FLOATS: usize = 2 * MAX_SECTIONS;
pub const FIR_HISTORY: usize = CORRECTION_TAPS - 1;
/// State slots of one signal (each slot is one f32 per signal); `_C` are Kahan compensations.
pub const ACC_SECTIONS: usize = 0;
pub const ACC_FIR: usize = ACC_SECTIONS + ACC_SECTION_FLOATS;
pub const ACC_SUM_SQ: usize = ACC_FIR + FIR_HISTORY;
pub const ACC_SUM_SQ_C: usize = ACC_SUM_SQ + 1;
pub const ACC_SUM_4TH: usize = ACC_SUM_SQ_C + 1;
pub const ACC_SUM_4TH_C: usize = ACC_SUM_4TH + 1;
pub const ACC_PEAK: usize = ACC_SUM_4TH_C + 1;
pub const ACC_EXP_SQ: usize = ACC_PEAK + 1;
pub const ACC_MTVV_EXP: usize = ACC_EXP_SQ + 1;
pub const ACC_FLOATS: usize = ACC_MTVV_EXP + 1;
/// Samples per dispatch.
pub const CHUNK_SAMPLES: usize = 4096;

/// The coefficients of `filter` in the kernel's layout.
pub fn pack_coefficients(filter: &WeightingFilter) -> [f32; COEFF_FLOATS] {
    assert!(filter.sections.len() <= MAX_SECTIONS, "more sections than the kernel holds");
    let mut c = [0.0f32; COEFF_FLOATS];
    c[0] = filter.sections.len() as f32;
    for (j, s) in filter.sections.iter().enumerate() {
        c[1 + 5 * j..1 + 5 * j + 5].copy_from_slice(&[s.g, s.k, s.m_hp, s.m_bp, s.m_lp].map(|v| v as f32));
    }
    for (k, t) in filter.correction.iter().enumerate() {
        c[1 + 5 * MAX_SECTIONS + k] = *t as f32;
    }
    c
}

/// The constants of `kernels/weighting.wgsl` and the shared weighting code, for every kernel that
/// weights signals.
pub fn weighting_source() -> String {
    let mut s = String::from("// Generated from src/metrics/streaming.rs — do not edit here.\n");
    for (name, value) in [
        ("MAX_SECTIONS", MAX_SECTIONS),
        ("COEFF_FLOATS", COEFF_FLOATS),
        ("ACC_SECTION_FLOATS", ACC_SECTION_FLOATS),
        ("FIR_HISTORY", FIR_HISTORY),
        ("ACC_SECTIONS", ACC_SECTIONS),
        ("ACC_FIR", ACC_FIR),
        ("ACC_SUM_SQ", ACC_SUM_SQ),
        ("ACC_SUM_SQ_C", ACC_SUM_SQ_C),
        ("ACC_SUM_4TH", ACC_SUM_4TH),
        ("ACC_SUM_4TH_C", ACC_SUM_4TH_C),
        ("ACC_PEAK", ACC_PEAK),
        ("ACC_EXP_SQ", ACC_EXP_SQ),
        ("ACC_MTVV_EXP", ACC_MTVV_EXP),
        ("ACC_FLOATS", ACC_FLOATS),
    ] {
        s.push_str(&format!("const {name}: u32 = {value}u;\n"));
    }
    s.push_str(include_str!("../../kernels/weighting.wgsl"));
    s
}

/// One signal the stepping kernel weights and accumulates: an acceleration axis of a named sensor.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamSignal {
    pub sensor: String,
    /// 0, 1, 2: x, y, z in the seat frame.
    pub axis: usize,
    pub weighting: Weighting,
}

/// What the stepping kernel accumulates per variant while it runs: each signal, weighted at the
/// recording rate, over the recorded samples `samples` (the filters start at its first sample, as an
/// evaluation of that slice of the recording does).
#[derive(Clone, Debug, PartialEq)]
pub struct StreamPlan {
    pub samples: std::ops::Range<usize>,
    pub signals: Vec<StreamSignal>,
    /// Welch spectra reduced as the solver runs (`metrics::reduction`), or none.
    pub spectra: Option<SpectraStream>,
    /// Whether the seat-pan force's moments and each actuated DOF's effort integrals are reduced over
    /// `samples` (`solver::channels::moment_signals`).
    pub moments: bool,
}

/// The spectra a solver reduces as it runs: every spectral channel (`solver::channels`) of the kept
/// sensors against the seat input on `input_axis`, at DFT `bins` of `segment_len`-sample Welch
/// segments, over the recorded samples from `start_sample` to the end of the record.
#[derive(Clone, Debug, PartialEq)]
pub struct SpectraStream {
    /// 0–5: x, y, z, roll, pitch, yaw of the seat input.
    pub input_axis: usize,
    pub start_sample: usize,
    pub segment_len: usize,
    pub bins: Vec<usize>,
    /// The sensors kept; all when absent (`output.spectra.sensors`).
    pub sensors: Option<Vec<String>>,
}

impl StreamPlan {
    /// The x, y and z accelerations of `sensors` in the seat surface's weightings (Wd, Wd, Wk; ISO
    /// 2631-1 Table 1), over `samples`.
    pub fn seat_weighted(sensors: &[&str], samples: std::ops::Range<usize>) -> StreamPlan {
        use super::iso2631::{Point, comfort_weighting};
        let signals = sensors
            .iter()
            .flat_map(|sensor| {
                (0..3).map(move |axis| StreamSignal {
                    sensor: sensor.to_string(),
                    axis,
                    weighting: comfort_weighting(Point::Seat, axis).expect("seat translations are weighted").0,
                })
            })
            .collect();
        StreamPlan { samples, signals, spectra: None, moments: false }
    }
}

/// A signal's statistics as the stepping kernel accumulated them.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamedStats {
    pub sensor: String,
    pub axis: usize,
    pub stats: StreamStats,
}

/// What the streaming evaluation reports per signal (units of the input).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StreamStats {
    pub rms: f64,
    pub vdv: f64,
    pub peak: f64,
    /// Largest exponential running r.m.s. (τ = 1 s), ISO 2631-1 Eq. (5).
    pub mtvv_exponential: f64,
}

impl StreamStats {
    /// The statistics from a signal's accumulator slots (`slot(k)` is slot k) after `samples` samples
    /// at interval `dt_s`.
    pub fn from_slots(slot: impl Fn(usize) -> f64, samples: usize, dt_s: f64) -> StreamStats {
        StreamStats {
            rms: (slot(ACC_SUM_SQ) / samples.max(1) as f64).sqrt(),
            vdv: (slot(ACC_SUM_4TH) * dt_s).powf(0.25),
            peak: slot(ACC_PEAK),
            mtvv_exponential: slot(ACC_MTVV_EXP).sqrt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_weighting_fits_the_layout() {
        for w in super::super::weighting::Weighting::ALL {
            let f = WeightingFilter::design(w, 1000.0).unwrap();
            assert!(f.sections.len() <= MAX_SECTIONS);
            let c = pack_coefficients(&f);
            assert_eq!(c[0] as usize, f.sections.len());
        }
    }
}
