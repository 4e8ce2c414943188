//! Seat-base motion on the six seat axes, sampled at the solver rate: the excitation library.
//!
//! Every signal is seeded and reproducible. Kinds (the `kind` key of an `[excitation]` table):
//! `random_wideband` (seed 001), `sine_dwell` (seed 000), `harmonic_displacement` (seed 004),
//! `swept_sine`, `multi_sine`, `vehicle_longitudinal` (seed 003), `measured` (CSV or Parquet), `road`
//! (ISO 8608 through a quarter car), and `combined` (a sum of parts, for several axes at once).

pub mod analytic;
pub mod base;
pub mod jet;
pub mod measured;
pub mod motion;
pub mod random;
pub mod road;
pub mod synth;

pub use analytic::{HarmonicDisplacement, MultiSine, SineDwell, SweptSine, VehicleLongitudinal};
pub use base::BaseMotion;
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

/// The excitation kinds as the files spell them.
pub const KINDS: [&str; 9] = [
    "random_wideband",
    "sine_dwell",
    "harmonic_displacement",
    "swept_sine",
    "multi_sine",
    "vehicle_longitudinal",
    "measured",
    "road",
    "combined",
];

impl Excitation {
    /// Reads an excitation table as its `kind`'s own struct, so that a wrong type names its key:
    /// `Err((key, message))` (the key relative to the table; empty for the table itself). serde's
    /// tagged enums read through a buffer that forgets where a value was, so a file's parse error points
    /// at the table header; this says which key it was.
    pub fn from_toml(value: &toml::Value) -> Result<Excitation, (String, String)> {
        let mut table = value.as_table().cloned().ok_or_else(|| (String::new(), "not a table".to_string()))?;
        let kind = match table.remove("kind") {
            Some(toml::Value::String(k)) => k,
            Some(other) => return Err(("kind".into(), format!("{other} is not a kind; valid: {}", KINDS.join(", ")))),
            None => return Err(("kind".into(), format!("missing; valid: {}", KINDS.join(", ")))),
        };
        fn read<T: serde::de::DeserializeOwned>(t: toml::Table) -> Result<T, (String, String)> {
            toml::Value::Table(t).try_into::<T>().map_err(|e| {
                let text = e.to_string();
                // toml names the key as "…\nin `key`".
                match text.rsplit_once("\nin `") {
                    Some((message, key)) => (key.trim().trim_end_matches('`').to_string(), message.trim().to_string()),
                    None => (String::new(), text.trim().to_string()),
                }
            })
        }
        match kind.as_str() {
            "random_wideband" => read(table).map(Excitation::RandomWideband),
            "sine_dwell" => read(table).map(Excitation::SineDwell),
            "harmonic_displacement" => read(table).map(Excitation::HarmonicDisplacement),
            "swept_sine" => read(table).map(Excitation::SweptSine),
            "multi_sine" => read(table).map(Excitation::MultiSine),
            "vehicle_longitudinal" => read(table).map(Excitation::VehicleLongitudinal),
            "measured" => read(table).map(Excitation::Measured),
            "road" => read(table).map(Excitation::Road),
            "combined" => {
                let parts = table.remove("parts").and_then(|p| p.as_array().cloned()).unwrap_or_default();
                if let Some(key) = table.keys().next() {
                    return Err((key.clone(), "unknown field; a combined excitation has only kind and parts".into()));
                }
                let parts = parts
                    .iter()
                    .enumerate()
                    .map(|(i, p)| Excitation::from_toml(p).map_err(|(k, m)| (join_key(&format!("parts[{i}]"), &k), m)))
                    .collect::<Result<Vec<_>, _>>()?;
                Ok(Excitation::Combined(Combined { parts }))
            }
            other => Err(("kind".into(), format!("\"{other}\" is not a kind; valid: {}", KINDS.join(", ")))),
        }
    }

    /// Why the excitation cannot run at `time_step_s` (a valid step), naming the key: its own values,
    /// then its length against `input::limits::MAX_STEPS_PER_VARIANT`.
    pub fn validate(&self, time_step_s: f64) -> Result<(), String> {
        self.validate_values(time_step_s)?;
        crate::input::limits::check_duration("duration_s", self.total_duration_s(), time_step_s)?;
        self.sample(time_step_s).check_peak_acceleration()
    }

    fn validate_values(&self, time_step_s: f64) -> Result<(), String> {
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
                // The parts' values; the length and the peak are checked once, on the sum.
                c.parts
                    .iter()
                    .enumerate()
                    .try_for_each(|(i, p)| p.validate_values(time_step_s).map_err(|e| format!("parts[{i}].{e}")))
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

/// `table.key`, or `table` where `key` is empty.
pub fn join_key(table: &str, key: &str) -> String {
    if key.is_empty() { table.to_string() } else { format!("{table}.{key}") }
}

/// A file's TOML parse error, located at the key when it lies inside one of its excitation tables:
/// `excitations` lists where those tables are (`excitation`, `conditions[2].excitation` …) in the
/// parsed document. Otherwise the parser's own message (which points at the line).
pub fn explain_parse_error(
    file: &str,
    text: &str,
    error: toml::de::Error,
    excitations: impl Fn(&toml::Table) -> Vec<(String, toml::Value)>,
) -> anyhow::Error {
    if let Ok(document) = toml::from_str::<toml::Table>(text) {
        for (path, value) in excitations(&document) {
            if let Err((key, message)) = Excitation::from_toml(&value) {
                let problem = format!("{}: {message}", join_key(&path, &key));
                return crate::input::report(file, text, &[problem]).into();
            }
        }
    }
    crate::input::toml_error(file, error).into()
}
