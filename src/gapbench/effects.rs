//! What a benchmark case withholds: a library effect drawn at a strength (its parameters drawn from
//! ranges inside the feature's valid range, scaled from its null value at strength 0 to about its
//! default's size at 1), or an effect outside the library (a seat-frame resonance in series with the
//! seat; a low-pass in the accelerometers' signal chain), or a perturbation of the base parameters.

use crate::model::Features;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// The library effects a case can withhold (every feature of `model::features`).
pub const LIBRARY: [&str; 10] = crate::model::features::FEATURE_NAMES;

/// An effect outside the library, applied to the truth's excitation or records.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum OutOfLibrary {
    /// The seat pan rides on a frame that resonates (a base-excited oscillator) between the measured
    /// input and the occupant.
    FrameResonance { frequency_hz: f64, damping_ratio: f64 },
    /// Every body accelerometer's signal passes a two-pole Butterworth low-pass.
    SensorLowpass { cutoff_hz: f64 },
}

/// One withheld library effect: its candidate name, the features and parameter values of the truth.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Withheld {
    /// The candidate that models it (`wobbling_viscera`, `spine_compression`, `sensor_mounting:head`).
    pub candidate: String,
    pub feature: String,
    /// Parameter values by calibration name.
    pub parameters: Vec<(String, f64)>,
}

/// Whether a library feature is on in the reference occupant (then a case withholding it runs a
/// base with it off).
pub fn on_by_default(feature: &str) -> bool {
    Features::default().enabled().contains(&feature)
}

fn u(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// Draws the parameters of `feature` at `strength`; `sensor` names one skin-mounted sensor for a
/// sensor artefact.
pub fn draw(feature: &str, strength: f64, sensor: Option<&str>, rng: &mut ChaCha8Rng) -> Withheld {
    let s = strength;
    let f = |name: &str| format!("feature.{feature}.{name}");
    let parameters: Vec<(String, f64)> = match feature {
        "spine_compression" => vec![("gain.t12.axial.kp".into(), (u(rng, 30_000.0, 70_000.0) / s).clamp(5e3, 2e5))],
        "head_in_space" => vec![("his.pitch".into(), s * u(rng, 1.0, 3.0)), ("his.roll".into(), s * u(rng, 1.0, 3.0))],
        "seat_shear" => vec![],
        "wobbling_viscera" => vec![
            (f("thoracic_mass_kg"), (s * u(rng, 3.0, 6.0)).min(8.0)),
            (f("abdominal_mass_kg"), (s * u(rng, 6.0, 12.0)).min(15.0)),
            (f("natural_frequency_hz"), u(rng, 3.5, 7.0)),
            (f("damping_ratio"), u(rng, 0.2, 0.5)),
        ],
        "separate_arms" => vec![
            (f("mass_fraction"), (s * u(rng, 0.6, 1.0)).min(1.0)),
            (f("shoulder_stiffness_nm_per_rad"), u(rng, 15.0, 60.0)),
        ],
        // The damping factor stays at or below 1.3, where the default 1 ms step is stable.
        "muscle_tension" => vec![
            (f("stiffness_factor"), 1.0 + s * u(rng, 0.6, 1.2)),
            (f("damping_factor"), 1.0 + (s * u(rng, 0.15, 0.3)).min(0.3)),
        ],
        "foam_nonlinearity" => vec![
            (f("doubling_depth_m"), (u(rng, 0.012, 0.03) / s).clamp(0.004, 0.5)),
            (f("hysteresis"), (s * u(rng, 0.1, 0.25)).min(0.6)),
        ],
        "sensor_mounting" => vec![
            (f("mass_kg"), (s * u(rng, 0.05, 0.2)).min(0.5)),
            (f("natural_frequency_hz"), u(rng, 8.0, 20.0)),
            (f("damping_ratio"), u(rng, 0.1, 0.3)),
        ],
        "pelvis_mobility" => vec![
            (f("stiffness_nm_per_rad"), (u(rng, 200.0, 600.0) / s).clamp(20.0, 10_000.0)),
            (f("damping_nms_per_rad"), u(rng, 15.0, 50.0)),
        ],
        "reflex_delay" => {
            vec![(f("reflex_fraction"), (s * u(rng, 0.4, 0.7)).min(1.0)), (f("delay_s"), u(rng, 0.02, 0.08))]
        }
        _ => vec![],
    };
    let candidate = match sensor {
        Some(sensor) => format!("{feature}:{sensor}"),
        None => feature.to_string(),
    };
    Withheld { candidate, feature: feature.to_string(), parameters }
}

/// Draws an effect outside the library at `strength`.
pub fn draw_outside(index: usize, strength: f64, rng: &mut ChaCha8Rng) -> OutOfLibrary {
    if index.is_multiple_of(2) {
        OutOfLibrary::FrameResonance {
            frequency_hz: u(rng, 6.0, 11.0),
            damping_ratio: (u(rng, 0.15, 0.3) / strength).clamp(0.05, 1.5),
        }
    } else {
        OutOfLibrary::SensorLowpass { cutoff_hz: (u(rng, 6.0, 10.0) / strength).clamp(2.0, 40.0) }
    }
}

/// The truth's features: the reference with each withheld effect on (at its defaults; its
/// parameters are set by name), and the `sensor` of a sensor artefact alone mounted.
pub fn truth_features(withheld: &[Withheld]) -> Features {
    let mut f = Features::default();
    for w in withheld {
        f.set(&w.feature, true).expect("a library feature");
        if let (Some((_, sensor)), Some(m)) = (w.candidate.split_once(':'), f.sensor_mounting.as_mut()) {
            m.sensors = vec![sensor.to_string()];
        }
    }
    f
}

/// The base model's feature names for a case withholding `withheld` (default-on ones turned off).
pub fn base_feature_names(withheld: &[Withheld]) -> Vec<String> {
    withheld.iter().filter(|w| on_by_default(&w.feature)).map(|w| format!("no_{}", w.feature)).collect()
}
