//! Random wideband vibration (seed 001 §3.2, Fig. 5): a multi-sine with seeded random phases over a
//! band, flat or sloped in acceleration, with settling and a phase-in before full amplitude.

use super::jet::Taper;
use super::motion::{SampledMotion, de_axis, ser_axis};
use super::synth::{grid, synthesize};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use realfft::num_complex::Complex;

/// Random vibration over a band: `settling_s` of rest, a raised-cosine phase-in of `phase_in_s`, then
/// `duration_s` at full amplitude.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomWideband {
    /// Seat axis: 0–2 = x, y, z (translation), 3–5 = roll, pitch, yaw (rotation); by name in files.
    #[serde(deserialize_with = "de_axis", serialize_with = "ser_axis")]
    pub axis: usize,
    /// Band edges (Hz), 0 < low < high < half the sample rate.
    pub band_hz: [f64; 2],
    /// r.m.s. of the acceleration at full amplitude (over the multi-sine's period, which is the whole
    /// record): m/s² for a translation, rad/s² for a rotation.
    #[serde(alias = "rms_mps2", alias = "rms_radps2")]
    pub rms: f64,
    pub settling_s: f64,
    pub phase_in_s: f64,
    pub duration_s: f64,
    pub seed: u64,
    /// Spectral slope of the acceleration amplitude (dB per octave, from the band's low edge): 0 is
    /// flat, −6 falls as 1/f (a flat velocity spectrum), −12 a flat displacement spectrum.
    #[serde(default)]
    pub slope_db_per_octave: f64,
}

impl RandomWideband {
    /// Vertical random vibration, flat 0.5–20 Hz at `rms` m/s², with no settling (runs start in
    /// equilibrium) and a `phase_in_s` ramp before `duration_s` at full amplitude.
    pub fn vertical(rms: f64, phase_in_s: f64, duration_s: f64, seed: u64) -> Self {
        RandomWideband {
            axis: 2,
            band_hz: [0.5, 20.0],
            rms,
            settling_s: 0.0,
            phase_in_s,
            duration_s,
            seed,
            slope_db_per_octave: 0.0,
        }
    }

    pub fn total_duration_s(&self) -> f64 {
        self.settling_s + self.phase_in_s + self.duration_s
    }

    pub fn validate(&self, time_step_s: f64) -> Result<(), String> {
        let nyquist = 0.5 / time_step_s;
        let [lo, hi] = self.band_hz;
        if !(lo > 0.0 && lo < hi && hi < nyquist) {
            return Err(format!(
                "band_hz = [{lo}, {hi}] is not valid: need 0 < low < high < {nyquist} Hz (half the solver rate)"
            ));
        }
        if !(self.rms.is_finite() && self.rms > 0.0) {
            return Err(format!("rms = {} is not valid: need a finite value > 0", self.rms));
        }
        if !self.slope_db_per_octave.is_finite() || self.slope_db_per_octave.abs() > 24.0 {
            return Err(format!("slope_db_per_octave = {} is not valid: need −24 to 24", self.slope_db_per_octave));
        }
        super::check_durations(&[
            ("settling_s", self.settling_s, false),
            ("phase_in_s", self.phase_in_s, false),
            ("duration_s", self.duration_s, true),
        ])?;
        let (df, _) = grid(time_step_s, self.total_duration_s());
        if hi - lo < df {
            return Err(format!(
                "band_hz = [{lo}, {hi}] is narrower than the line spacing {df} Hz of a {} s record",
                self.total_duration_s()
            ));
        }
        Ok(())
    }

    /// Samples the signal every `time_step_s` seconds (`total / step + 1` samples).
    ///
    /// The signal is a multi-sine on the grid `k / total_duration_s`, with one seeded random phase per
    /// grid line up to the band's top, so the same seed gives the same continuous signal at any time step
    /// (the convergence test compares steps on identical excitation).
    pub fn sample(&self, time_step_s: f64) -> SampledMotion {
        let total = self.total_duration_s();
        let (df, bins) = grid(time_step_s, total);
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut lines = vec![Complex::new(0.0, 0.0); bins];
        let octave_gain = 10f64.powf(self.slope_db_per_octave / 20.0);
        for (k, line) in lines.iter_mut().enumerate().take(bins - 1).skip(1) {
            let f = k as f64 * df;
            if f > self.band_hz[1] {
                break;
            }
            let phase = rng.random::<f64>() * std::f64::consts::TAU;
            if f >= self.band_hz[0] {
                *line = Complex::from_polar(octave_gain.powf((f / self.band_hz[0]).log2()), phase);
            }
        }
        // Lines of peak amplitude a_k have r.m.s. (Σ a_k²/2)^½ over the period: scale to the request.
        let power: f64 = lines.iter().map(|c| c.norm_sqr() / 2.0).sum();
        let scale = if power > 0.0 { self.rms / power.sqrt() } else { 0.0 };
        lines.iter_mut().for_each(|c| *c *= scale);
        let taper = Taper { start_s: self.settling_s, rise_s: self.phase_in_s, end_s: total, fall_s: 0.0 };
        let motion = synthesize(time_step_s, total, &lines, &taper);
        let n = motion.acceleration.len();
        let start = ((self.settling_s + self.phase_in_s) / time_step_s).round() as usize;
        SampledMotion::single(time_step_s, self.axis, motion, start.min(n - 1), n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn signal() -> RandomWideband {
        RandomWideband { settling_s: 1.0, ..RandomWideband::vertical(1.0, 2.0, 20.0, 7) }
    }

    #[test]
    fn full_amplitude_window_has_the_requested_rms_and_settling_is_still() {
        let s = signal().sample(1e-3);
        let a = &s.axis(2).unwrap().acceleration;
        let w = &a[s.analysis_start..];
        let rms = (w.iter().map(|v| v * v).sum::<f64>() / w.len() as f64).sqrt();
        assert!((rms - 1.0).abs() < 0.03, "r.m.s. over the analysis window {rms}");
        assert!(a[..1000].iter().all(|v| *v == 0.0));
    }

    #[test]
    fn velocity_is_the_integral_of_acceleration() {
        let s = signal().sample(1e-3);
        let m = s.axis(2).unwrap();
        let mut v = 0.0;
        let mut worst: f64 = 0.0;
        for i in 1..m.acceleration.len() {
            v += 0.5 * (m.acceleration[i] + m.acceleration[i - 1]) * 1e-3;
            worst = worst.max((v - m.velocity[i]).abs());
        }
        let v_rms = (m.velocity.iter().map(|x| x * x).sum::<f64>() / m.velocity.len() as f64).sqrt();
        assert!(worst < 0.02 * v_rms, "integration mismatch {worst} vs rms {v_rms}");
    }

    #[test]
    fn the_same_seed_gives_the_same_signal_at_half_the_step() {
        let coarse = signal().sample(1e-3).acceleration(2);
        let fine = signal().sample(5e-4).acceleration(2);
        for (i, a) in coarse.iter().enumerate() {
            assert!((a - fine[2 * i]).abs() < 1e-9, "sample {i}: {a} vs {}", fine[2 * i]);
        }
    }

    #[test]
    fn same_seed_same_signal_other_seed_other_signal() {
        let a = signal().sample(1e-3).acceleration(2);
        let b = signal().sample(1e-3).acceleration(2);
        let c = RandomWideband { seed: 8, ..signal() }.sample(1e-3).acceleration(2);
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    /// −6 dB per octave halves the amplitude per octave: the Welch PSD of acceleration at 8 Hz is a
    /// sixteenth of that at 2 Hz.
    #[test]
    fn a_sloped_spectrum_falls_by_its_slope() {
        let s = RandomWideband { slope_db_per_octave: -6.0206, band_hz: [1.0, 20.0], ..signal() }.sample(1e-3);
        let a = &s.acceleration(2)[s.analysis_start..];
        let (f, p) = crate::metrics::spectral::welch(a, 1000.0, &crate::metrics::spectral::WelchConfig::scipy(4000));
        let at = |hz: f64| {
            let k = f.iter().position(|x| *x >= hz).unwrap();
            p[k - 2..=k + 2].iter().sum::<f64>()
        };
        let ratio = at(2.0) / at(8.0);
        assert!((ratio - 16.0).abs() < 0.25 * 16.0, "PSD ratio 2 Hz / 8 Hz = {ratio}");
    }
}
