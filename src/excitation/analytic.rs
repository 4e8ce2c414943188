//! Excitations written as formulas of time: sine dwell (seed 000), harmonic displacement (seed 004),
//! swept sine, multi-sine, and the vehicle pull-away of seed 003. Each is a seat displacement formula;
//! velocity and acceleration are its exact derivatives (jets).

use super::jet::{Jet, Taper};
use super::motion::{AxisMotion, SampledMotion, de_axis, ser_axis};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

/// Standard gravity for amplitudes given in g (m/s²), ISO 80000-3.
pub const STANDARD_GRAVITY_MPS2: f64 = 9.80665;

/// An amplitude given as exactly one of `amplitude_mps2`, `amplitude_g` (translations) or
/// `amplitude_radps2` (rotations), in the axis's SI unit, or why it is not valid.
fn resolve_amplitude(axis: usize, [mps2, g, radps2]: [Option<f64>; 3]) -> Result<f64, String> {
    let given: Vec<(&str, f64)> = [("amplitude_mps2", mps2), ("amplitude_g", g), ("amplitude_radps2", radps2)]
        .into_iter()
        .filter_map(|(k, v)| v.map(|v| (k, v)))
        .collect();
    let [(key, value)] = given.as_slice() else {
        return Err(format!(
            "give exactly one of amplitude_mps2, amplitude_g (translations) or amplitude_radps2 (rotations); found {}",
            if given.is_empty() {
                "none".to_string()
            } else {
                given.iter().map(|g| g.0).collect::<Vec<_>>().join(", ")
            }
        ));
    };
    let rotation = axis >= 3;
    if rotation != (*key == "amplitude_radps2") {
        return Err(format!(
            "{key} does not suit a {} axis",
            if rotation {
                "rotational (use amplitude_radps2)"
            } else {
                "translational (use amplitude_mps2 or amplitude_g)"
            }
        ));
    }
    if !(value.is_finite() && *value > 0.0) {
        return Err(format!("{key} = {value} is not valid: need a finite value > 0"));
    }
    Ok(if *key == "amplitude_g" { value * STANDARD_GRAVITY_MPS2 } else { *value })
}

/// Samples `formula` (a displacement) over `duration_s`, raised-cosine ramps of `ramp_s` at both ends,
/// the analysis window from `window_s.0` to `duration_s − window_s.1`.
fn ramped(
    time_step_s: f64,
    axis: usize,
    duration_s: f64,
    ramp_s: f64,
    window_s: (f64, f64),
    formula: impl Fn(Jet) -> Jet,
) -> SampledMotion {
    let taper = Taper { start_s: 0.0, rise_s: ramp_s, end_s: duration_s, fall_s: ramp_s };
    let m = AxisMotion::from_formula(time_step_s, duration_s, tapered(taper, formula));
    let at = |s: f64| (s / time_step_s).round() as usize;
    SampledMotion::single(time_step_s, axis, m, at(window_s.0), at(duration_s - window_s.1))
}

/// Ramps of `ramp_s` at both ends must leave some of `duration_s`.
fn check_ramps(ramp_s: f64, duration_s: f64) -> Result<(), String> {
    if 2.0 * ramp_s >= duration_s {
        return Err(format!("ramp_s = {ramp_s} leaves nothing of duration_s = {duration_s}"));
    }
    Ok(())
}

/// w(t)·f(t): the taper's jet is already in t, so the product rule gives the derivatives.
fn tapered(taper: Taper, f: impl Fn(Jet) -> Jet) -> impl Fn(Jet) -> Jet {
    move |t: Jet| taper.at(t.value) * f(t)
}

/// Sine dwell (seed 000 §3): `duration_s` (20 s) of a sine at `frequency_hz`, raised-cosine ramps of
/// `ramp_s` at both ends, analysed after dropping `drop_s` (2 s) at each end (16 s left).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SineDwell {
    #[serde(deserialize_with = "de_axis", serialize_with = "ser_axis")]
    pub axis: usize,
    pub frequency_hz: f64,
    /// Acceleration amplitude (peak): exactly one of these three.
    pub amplitude_mps2: Option<f64>,
    pub amplitude_g: Option<f64>,
    pub amplitude_radps2: Option<f64>,
    #[serde(default = "twenty")]
    pub duration_s: f64,
    #[serde(default = "one")]
    pub ramp_s: f64,
    #[serde(default = "two")]
    pub drop_s: f64,
}

fn twenty() -> f64 {
    20.0
}
fn one() -> f64 {
    1.0
}
fn two() -> f64 {
    2.0
}
fn ten() -> f64 {
    10.0
}

impl SineDwell {
    pub fn validate(&self, time_step_s: f64) -> Result<(), String> {
        resolve_amplitude(self.axis, [self.amplitude_mps2, self.amplitude_g, self.amplitude_radps2])?;
        super::check_frequency("frequency_hz", self.frequency_hz, time_step_s)?;
        super::check_durations(&[
            ("duration_s", self.duration_s, true),
            ("ramp_s", self.ramp_s, false),
            ("drop_s", self.drop_s, false),
        ])?;
        if 2.0 * self.drop_s >= self.duration_s || 2.0 * self.ramp_s > self.duration_s {
            return Err(format!(
                "drop_s = {} and ramp_s = {} leave nothing of duration_s = {}",
                self.drop_s, self.ramp_s, self.duration_s
            ));
        }
        Ok(())
    }

    pub fn sample(&self, time_step_s: f64) -> SampledMotion {
        let a =
            resolve_amplitude(self.axis, [self.amplitude_mps2, self.amplitude_g, self.amplitude_radps2]).unwrap_or(0.0);
        let w = TAU * self.frequency_hz;
        ramped(time_step_s, self.axis, self.duration_s, self.ramp_s, (self.drop_s, self.drop_s), move |t| {
            t.scale(w).sin().scale(-a / (w * w))
        })
    }
}

/// Harmonic seat displacement (seed 004 §2.4): D sin(2πft) at 0.5–15 Hz, with seed 004's amplitudes
/// when `displacement_m` is not given: vertical 0.05 m below 5 Hz and 0.01 m from 5 Hz, fore-aft
/// 0.03 m. Ramps of `ramp_s` at both ends; the analysis drops `settle_s` after the first ramp.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HarmonicDisplacement {
    #[serde(deserialize_with = "de_axis", serialize_with = "ser_axis")]
    pub axis: usize,
    pub frequency_hz: f64,
    /// Peak displacement (m, or rad for a rotation).
    pub displacement_m: Option<f64>,
    #[serde(default = "ten")]
    pub duration_s: f64,
    #[serde(default = "one")]
    pub ramp_s: f64,
    #[serde(default = "two")]
    pub settle_s: f64,
}

impl HarmonicDisplacement {
    /// Seed 004's displacement amplitude for an axis and frequency (m), where it gives one.
    pub fn seed004_amplitude_m(axis: usize, frequency_hz: f64) -> Option<f64> {
        match axis {
            0 => Some(0.03),
            2 if frequency_hz < 5.0 => Some(0.05),
            2 => Some(0.01),
            _ => None,
        }
    }

    fn amplitude_m(&self) -> Result<f64, String> {
        let d = self.displacement_m.or_else(|| Self::seed004_amplitude_m(self.axis, self.frequency_hz)).ok_or_else(
            || "displacement_m is needed: seed 004 gives amplitudes for the x and z axes only".to_string(),
        )?;
        if !(d.is_finite() && d > 0.0) {
            return Err(format!("displacement_m = {d} is not valid: need a finite value > 0"));
        }
        Ok(d)
    }

    pub fn validate(&self, time_step_s: f64) -> Result<(), String> {
        self.amplitude_m()?;
        super::check_frequency("frequency_hz", self.frequency_hz, time_step_s)?;
        super::check_durations(&[
            ("duration_s", self.duration_s, true),
            ("ramp_s", self.ramp_s, false),
            ("settle_s", self.settle_s, false),
        ])?;
        if 2.0 * self.ramp_s + self.settle_s >= self.duration_s {
            return Err(format!("ramps and settle_s leave nothing of duration_s = {}", self.duration_s));
        }
        Ok(())
    }

    pub fn sample(&self, time_step_s: f64) -> SampledMotion {
        let d = self.amplitude_m().unwrap_or(0.0);
        let omega = TAU * self.frequency_hz;
        let window = (self.ramp_s + self.settle_s, self.ramp_s);
        ramped(time_step_s, self.axis, self.duration_s, self.ramp_s, window, move |t| t.scale(omega).sin().scale(d))
    }
}

/// A swept sine of constant acceleration amplitude from `start_hz` to `end_hz` over `duration_s`,
/// linear or logarithmic in frequency, with ramps of `ramp_s` at both ends.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweptSine {
    #[serde(deserialize_with = "de_axis", serialize_with = "ser_axis")]
    pub axis: usize,
    pub start_hz: f64,
    pub end_hz: f64,
    /// Acceleration amplitude (peak): exactly one of these three.
    pub amplitude_mps2: Option<f64>,
    pub amplitude_g: Option<f64>,
    pub amplitude_radps2: Option<f64>,
    pub duration_s: f64,
    #[serde(default = "one")]
    pub ramp_s: f64,
    /// Logarithmic (constant octaves per second) rather than linear in frequency.
    #[serde(default)]
    pub logarithmic: bool,
}

impl SweptSine {
    pub fn validate(&self, time_step_s: f64) -> Result<(), String> {
        resolve_amplitude(self.axis, [self.amplitude_mps2, self.amplitude_g, self.amplitude_radps2])?;
        super::check_frequency("start_hz", self.start_hz, time_step_s)?;
        super::check_frequency("end_hz", self.end_hz, time_step_s)?;
        super::check_durations(&[("duration_s", self.duration_s, true), ("ramp_s", self.ramp_s, false)])?;
        check_ramps(self.ramp_s, self.duration_s)
    }

    /// Instantaneous angular frequency ω(t) (rad/s) as a jet of t.
    fn omega(&self, t: Jet) -> Jet {
        let (f0, f1, span) = (self.start_hz, self.end_hz, self.duration_s);
        if self.logarithmic {
            let k = (f1 / f0).ln() / span;
            t.scale(k).exp().scale(TAU * f0)
        } else {
            t.scale(TAU * (f1 - f0) / span) + Jet::constant(TAU * f0)
        }
    }

    /// Phase φ(t) = ∫ω dt (rad) as a jet of t.
    fn phase(&self, t: Jet) -> Jet {
        let (f0, f1, span) = (self.start_hz, self.end_hz, self.duration_s);
        if self.logarithmic {
            let k = (f1 / f0).ln() / span;
            (t.scale(k).exp() - Jet::constant(1.0)).scale(TAU * f0 / k)
        } else {
            t.scale(TAU * f0) + (t * t).scale(std::f64::consts::PI * (f1 - f0) / span)
        }
    }

    pub fn sample(&self, time_step_s: f64) -> SampledMotion {
        let a =
            resolve_amplitude(self.axis, [self.amplitude_mps2, self.amplitude_g, self.amplitude_radps2]).unwrap_or(0.0);
        // Displacement −A/ω(t)²·sin φ(t): acceleration A sin φ plus terms in ω̇/ω², small for a slow sweep.
        let formula = |t: Jet| {
            let w = self.omega(t);
            (w * w).recip() * self.phase(t).sin().scale(-a)
        };
        ramped(time_step_s, self.axis, self.duration_s, self.ramp_s, (self.ramp_s, self.ramp_s), formula)
    }
}

/// A sum of sines at `frequencies_hz` with acceleration amplitudes `amplitudes` (m/s², or rad/s² for
/// a rotation) and seeded random phases, ramped at both ends.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MultiSine {
    #[serde(deserialize_with = "de_axis", serialize_with = "ser_axis")]
    pub axis: usize,
    pub frequencies_hz: Vec<f64>,
    #[serde(alias = "amplitudes_mps2", alias = "amplitudes_radps2")]
    pub amplitudes: Vec<f64>,
    pub duration_s: f64,
    #[serde(default = "one")]
    pub ramp_s: f64,
    #[serde(default)]
    pub seed: u64,
}

impl MultiSine {
    pub fn validate(&self, time_step_s: f64) -> Result<(), String> {
        if self.frequencies_hz.is_empty() || self.frequencies_hz.len() != self.amplitudes.len() {
            return Err(format!(
                "frequencies_hz ({}) and amplitudes ({}) must be non-empty and of the same length",
                self.frequencies_hz.len(),
                self.amplitudes.len()
            ));
        }
        for (i, f) in self.frequencies_hz.iter().enumerate() {
            super::check_frequency(&format!("frequencies_hz[{i}]"), *f, time_step_s)?;
        }
        if let Some((i, a)) = self.amplitudes.iter().enumerate().find(|(_, a)| !(a.is_finite() && **a >= 0.0)) {
            return Err(format!("amplitudes[{i}] = {a} is not valid: need a finite value ≥ 0"));
        }
        super::check_durations(&[("duration_s", self.duration_s, true), ("ramp_s", self.ramp_s, false)])?;
        check_ramps(self.ramp_s, self.duration_s)
    }

    pub fn sample(&self, time_step_s: f64) -> SampledMotion {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let phases: Vec<f64> = self.frequencies_hz.iter().map(|_| rng.random::<f64>() * TAU).collect();
        let formula = |t: Jet| {
            self.frequencies_hz.iter().zip(&self.amplitudes).zip(&phases).fold(
                Jet::constant(0.0),
                |sum, ((f, a), p)| {
                    let w = TAU * f;
                    sum + (t.scale(w) + Jet::constant(*p)).sin().scale(-a / (w * w))
                },
            )
        };
        ramped(time_step_s, self.axis, self.duration_s, self.ramp_s, (self.ramp_s, self.ramp_s), formula)
    }
}

/// The vehicle pull-away of seed 003 §2: a steady fore-aft acceleration (0.861 m/s², a non-racing car
/// reaching about 30 mph) for `duration_s` (10 s), reached through a raised-cosine onset of `onset_s`
/// after `settling_s` at rest.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleLongitudinal {
    #[serde(default = "seed003_accel")]
    pub accel_mps2: f64,
    #[serde(default = "ten")]
    pub duration_s: f64,
    #[serde(default = "half")]
    pub onset_s: f64,
    #[serde(default)]
    pub settling_s: f64,
}

fn seed003_accel() -> f64 {
    0.861
}
fn half() -> f64 {
    0.5
}

impl VehicleLongitudinal {
    pub fn validate(&self, _time_step_s: f64) -> Result<(), String> {
        if !(self.accel_mps2.is_finite() && self.accel_mps2.abs() <= 30.0) {
            return Err(format!("accel_mps2 = {} is not valid: need |a| ≤ 30 m/s²", self.accel_mps2));
        }
        super::check_durations(&[
            ("duration_s", self.duration_s, true),
            ("onset_s", self.onset_s, false),
            ("settling_s", self.settling_s, false),
        ])
    }

    pub fn sample(&self, time_step_s: f64) -> SampledMotion {
        let total = self.settling_s + self.duration_s;
        let taper = Taper { start_s: self.settling_s, rise_s: self.onset_s, end_s: total, fall_s: 0.0 };
        let n = (total / time_step_s).round() as usize + 1;
        let accel: Vec<f64> = (0..n).map(|i| self.accel_mps2 * taper.at(i as f64 * time_step_s).value).collect();
        let m = AxisMotion::from_acceleration(time_step_s, accel);
        SampledMotion::single(time_step_s, 0, m, (self.settling_s / time_step_s).round() as usize, n)
    }
}
