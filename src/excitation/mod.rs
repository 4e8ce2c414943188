//! Seat-base motion on the six seat axes, sampled at the solver rate: the excitation library.
//!
//! Every signal is seeded and reproducible. Kinds (the `kind` key of an `[excitation]` table):
//! `random_wideband` (seed 001), `sine_dwell` (seed 000), `harmonic_displacement` (seed 004),
//! `swept_sine`, `multi_sine`, `vehicle_longitudinal` (seed 003), `measured` (CSV or Parquet), `road`
//! (ISO 8608 through a quarter car), and `combined` (a sum of parts, for several axes at once).

pub mod analytic;
pub mod jet;
pub mod measured;
pub mod motion;
pub mod random;
pub mod road;
pub mod synth;

pub use analytic::{HarmonicDisplacement, MultiSine, SineDwell, SweptSine, VehicleLongitudinal};
pub use measured::{MeasuredExcitation, TimeSeries};
pub use motion::{AXIS_NAMES, AxisMotion, SampledMotion, parse_axis};
pub use random::RandomWideband;
pub use road::RoadExcitation;

/// One excitation of a sweep.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Excitation {
    RandomWideband(RandomWideband),
    SineDwell(SineDwell),
    HarmonicDisplacement(HarmonicDisplacement),
    SweptSine(SweptSine),
    MultiSine(MultiSine),
    VehicleLongitudinal(VehicleLongitudinal),
    Measured(MeasuredExcitation),
    Road(RoadExcitation),
    Combined(Combined),
}

/// A sum of excitations (for example random vibration on x and z at once, with their own seeds).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Combined {
    pub parts: Vec<Excitation>,
}

impl Excitation {
    /// Why the excitation cannot run at `time_step_s`, naming the key.
    pub fn validate(&self, time_step_s: f64) -> Result<(), String> {
        match self {
            Excitation::RandomWideband(e) => e.validate(time_step_s),
            Excitation::SineDwell(e) => e.validate(time_step_s),
            Excitation::HarmonicDisplacement(e) => e.validate(time_step_s),
            Excitation::SweptSine(e) => e.validate(time_step_s),
            Excitation::MultiSine(e) => e.validate(time_step_s),
            Excitation::VehicleLongitudinal(e) => e.validate(time_step_s),
            Excitation::Measured(e) => e.validate(time_step_s),
            Excitation::Road(e) => e.validate(time_step_s),
            Excitation::Combined(c) => {
                if c.parts.is_empty() {
                    return Err("parts: a combined excitation needs at least one part".to_string());
                }
                c.parts
                    .iter()
                    .enumerate()
                    .try_for_each(|(i, p)| p.validate(time_step_s).map_err(|e| format!("parts[{i}].{e}")))
            }
        }
    }

    /// Reads what the excitation needs from files (measured records), relative to `base_dir`.
    pub fn load(&mut self, base_dir: &std::path::Path) -> anyhow::Result<()> {
        match self {
            Excitation::Measured(e) => e.load(base_dir),
            Excitation::Combined(c) => c.parts.iter_mut().try_for_each(|p| p.load(base_dir)),
            _ => Ok(()),
        }
    }

    /// Samples the motion every `time_step_s` (a validated excitation).
    pub fn sample(&self, time_step_s: f64) -> SampledMotion {
        match self {
            Excitation::RandomWideband(e) => e.sample(time_step_s),
            Excitation::SineDwell(e) => e.sample(time_step_s),
            Excitation::HarmonicDisplacement(e) => e.sample(time_step_s),
            Excitation::SweptSine(e) => e.sample(time_step_s),
            Excitation::MultiSine(e) => e.sample(time_step_s),
            Excitation::VehicleLongitudinal(e) => e.sample(time_step_s),
            Excitation::Measured(e) => e.sample(time_step_s),
            Excitation::Road(e) => e.sample(time_step_s),
            Excitation::Combined(c) => {
                let mut parts = c.parts.iter().map(|p| p.sample(time_step_s));
                let first = parts.next().expect("validated: at least one part");
                parts.fold(first, |acc, p| acc.superpose(&p))
            }
        }
    }

    /// Length of the whole record (s).
    pub fn total_duration_s(&self) -> f64 {
        match self {
            Excitation::RandomWideband(e) => e.total_duration_s(),
            Excitation::SineDwell(e) => e.duration_s,
            Excitation::HarmonicDisplacement(e) => e.duration_s,
            Excitation::SweptSine(e) => e.duration_s,
            Excitation::MultiSine(e) => e.duration_s,
            Excitation::VehicleLongitudinal(e) => e.settling_s + e.duration_s,
            Excitation::Measured(e) => e.total_duration_s(),
            Excitation::Road(e) => e.total_duration_s(),
            Excitation::Combined(c) => c.parts.iter().map(Excitation::total_duration_s).fold(0.0, f64::max),
        }
    }

    /// The band over which transfer functions are meaningful (Hz), for broadband kinds; `None` for a
    /// single frequency or a transient.
    pub fn spectral_band_hz(&self) -> Option<[f64; 2]> {
        let span = |fs: &[f64]| {
            Some([fs.iter().copied().fold(f64::INFINITY, f64::min), fs.iter().copied().fold(0.0, f64::max)])
        };
        match self {
            Excitation::RandomWideband(e) => Some(e.band_hz),
            Excitation::SweptSine(e) => span(&[e.start_hz, e.end_hz]),
            Excitation::MultiSine(e) => span(&e.frequencies_hz),
            Excitation::Road(e) => Some(e.band_hz),
            Excitation::Measured(_) => Some([0.5, 80.0]),
            Excitation::Combined(c) => {
                let bands: Vec<[f64; 2]> = c.parts.iter().filter_map(Excitation::spectral_band_hz).collect();
                (!bands.is_empty()).then(|| {
                    [
                        bands.iter().map(|b| b[0]).fold(f64::INFINITY, f64::min),
                        bands.iter().map(|b| b[1]).fold(0.0, f64::max),
                    ]
                })
            }
            Excitation::SineDwell(_) | Excitation::HarmonicDisplacement(_) | Excitation::VehicleLongitudinal(_) => None,
        }
    }

    /// The excitation frequency of a single-frequency kind (Hz).
    pub fn dwell_frequency_hz(&self) -> Option<f64> {
        match self {
            Excitation::SineDwell(e) => Some(e.frequency_hz),
            Excitation::HarmonicDisplacement(e) => Some(e.frequency_hz),
            _ => None,
        }
    }

    /// The random seed, for kinds that have one.
    pub fn seed(&self) -> Option<u64> {
        match self {
            Excitation::RandomWideband(e) => Some(e.seed),
            Excitation::MultiSine(e) => Some(e.seed),
            Excitation::Road(e) => Some(e.seed),
            Excitation::Combined(c) => c.parts.iter().find_map(Excitation::seed),
            _ => None,
        }
    }
}

/// Checks durations: (key, value, must be positive rather than merely ≥ 0).
pub(crate) fn check_durations(items: &[(&str, f64, bool)]) -> Result<(), String> {
    for (key, v, positive) in items {
        let ok = v.is_finite() && if *positive { *v > 0.0 } else { *v >= 0.0 };
        if !ok {
            return Err(format!(
                "{key} = {v} is not valid: need a finite value {} 0 s",
                if *positive { ">" } else { "≥" }
            ));
        }
    }
    Ok(())
}

/// Checks that a frequency is positive and below a tenth of the solver rate (ten steps per period
/// keep RK4's phase error under 0.1 %).
pub(crate) fn check_frequency(key: &str, f: f64, time_step_s: f64) -> Result<(), String> {
    let limit = 0.1 / time_step_s;
    if !(f.is_finite() && f > 0.0 && f <= limit) {
        return Err(format!("{key} = {f} is not valid: need 0 < f ≤ {limit} Hz (a tenth of the solver rate)"));
    }
    Ok(())
}
