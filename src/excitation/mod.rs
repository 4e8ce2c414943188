//! Seat-base motion signals on the six seat axes, sampled at the solver rate.
//!
//! Only the random wideband excitation of seed 001 lives here so far (the rest of the library is the
//! excitation issue's). Every signal is seeded and reproducible.

pub mod measured;

use crate::math::{Mat3, Vec3};
use crate::solver::BaseMotion;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use realfft::RealFftPlanner;
use realfft::num_complex::Complex;

/// Random vibration with a flat acceleration spectrum over a band (seed 001 §3.2, Fig. 5): `settling_s`
/// of rest, a raised-cosine phase-in of `phase_in_s`, then `duration_s` at full amplitude.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomWideband {
    /// Seat axis: 0–2 = x, y, z (translation), 3–5 = roll, pitch, yaw (rotation).
    pub axis: usize,
    /// Band edges (Hz), 0 < low < high < half the sample rate.
    pub band_hz: [f64; 2],
    /// r.m.s. of the acceleration at full amplitude (over the multi-sine's period, which is the whole
    /// record): m/s² for a translation, rad/s² for a rotation.
    pub rms: f64,
    pub settling_s: f64,
    pub phase_in_s: f64,
    pub duration_s: f64,
    pub seed: u64,
}

/// A sampled seat motion: one axis's displacement, velocity and acceleration, plus the samples the
/// solver consumes.
#[derive(Clone, Debug)]
pub struct SampledMotion {
    pub time_step_s: f64,
    pub axis: usize,
    pub displacement: Vec<f64>,
    pub velocity: Vec<f64>,
    pub acceleration: Vec<f64>,
    /// Index of the first sample at full amplitude (after settling and phase-in).
    pub analysis_start: usize,
}

impl RandomWideband {
    /// Vertical random vibration, flat 0.5–20 Hz at `rms` m/s², with no settling (runs start in
    /// equilibrium) and a `phase_in_s` ramp before `duration_s` at full amplitude.
    pub fn vertical(rms: f64, phase_in_s: f64, duration_s: f64, seed: u64) -> Self {
        RandomWideband { axis: 2, band_hz: [0.5, 20.0], rms, settling_s: 0.0, phase_in_s, duration_s, seed }
    }

    pub fn total_duration_s(&self) -> f64 {
        self.settling_s + self.phase_in_s + self.duration_s
    }

    pub fn validate(&self, time_step_s: f64) -> Result<(), String> {
        let nyquist = 0.5 / time_step_s;
        if self.axis > 5 {
            return Err(format!("axis = {} is not a seat axis; valid: x, y, z, roll, pitch, yaw", self.axis));
        }
        let [lo, hi] = self.band_hz;
        if !(lo > 0.0 && lo < hi && hi < nyquist) {
            return Err(format!(
                "band_hz = [{lo}, {hi}] is not valid: need 0 < low < high < {nyquist} Hz (half the solver rate)"
            ));
        }
        if !(self.rms.is_finite() && self.rms > 0.0) {
            return Err(format!("rms = {} is not valid: need a finite value > 0", self.rms));
        }
        for (k, v) in [("settling_s", self.settling_s), ("phase_in_s", self.phase_in_s)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{k} = {v} is not valid: need a finite value ≥ 0 s"));
            }
        }
        if !(self.duration_s.is_finite() && self.duration_s > 0.0) {
            return Err(format!("duration_s = {} is not valid: need a finite value > 0 s", self.duration_s));
        }
        Ok(())
    }

    /// Samples the signal every `time_step_s` seconds (`total / step + 1` samples).
    ///
    /// The signal is a multi-sine on the grid `k / total_duration_s`, with one seeded random phase per
    /// grid line up to the band's top, so the same seed gives the same continuous signal at any time step
    /// (the convergence test compares steps on identical excitation).
    pub fn sample(&self, time_step_s: f64) -> SampledMotion {
        let nfft = (self.total_duration_s() / time_step_s).round() as usize;
        let n = nfft + 1;
        let df = 1.0 / (nfft as f64 * time_step_s);
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let bins = nfft / 2 + 1;
        let mut spec_a = vec![Complex::new(0.0, 0.0); bins];
        let mut spec_v = spec_a.clone();
        let mut spec_d = spec_a.clone();
        for k in 1..bins - 1 {
            let f = k as f64 * df;
            if f > self.band_hz[1] {
                break;
            }
            let phase = rng.random::<f64>() * std::f64::consts::TAU;
            if f >= self.band_hz[0] {
                let a = Complex::from_polar(1.0, phase);
                let jw = Complex::new(0.0, std::f64::consts::TAU * f);
                spec_a[k] = a;
                spec_v[k] = a / jw;
                spec_d[k] = a / (jw * jw);
            }
        }
        let inverse = RealFftPlanner::<f64>::new().plan_fft_inverse(nfft);
        let run = |spec: &mut Vec<Complex<f64>>| {
            let mut out = vec![0.0; nfft];
            inverse.process(spec, &mut out).expect("inverse FFT of a Hermitian spectrum");
            // The signal is periodic over the record: the last sample repeats the first.
            out.push(out[0]);
            out
        };
        let lines_kept = spec_a.clone();
        let (a0, v0, d0) = (run(&mut spec_a), run(&mut spec_v), run(&mut spec_d));
        // Taper w(t) and its derivatives: the displacement is w·d0, so velocity and acceleration follow
        // by the product rule and stay consistent.
        let (t0, tp) = (self.settling_s, self.phase_in_s);
        let taper = |t: f64| -> (f64, f64, f64) {
            if t <= t0 {
                (0.0, 0.0, 0.0)
            } else if t >= t0 + tp {
                (1.0, 0.0, 0.0)
            } else {
                let w = std::f64::consts::PI / tp;
                let x = w * (t - t0);
                (0.5 * (1.0 - x.cos()), 0.5 * w * x.sin(), 0.5 * w * w * x.cos())
            }
        };
        let mut displacement = vec![0.0; n];
        let mut velocity = vec![0.0; n];
        let mut acceleration = vec![0.0; n];
        for i in 0..n {
            let (w, w1, w2) = taper(i as f64 * time_step_s);
            displacement[i] = w * d0[i];
            velocity[i] = w * v0[i] + w1 * d0[i];
            acceleration[i] = w * a0[i] + 2.0 * w1 * v0[i] + w2 * d0[i];
        }
        let analysis_start = (((t0 + tp) / time_step_s).round() as usize).min(n - 1);
        // Each of the `lines` unit-amplitude spectral lines is a sinusoid of amplitude 2 after the
        // unnormalised inverse FFT, so the untapered signal's r.m.s. over its period is √(2·lines):
        // scaling by that (not by a sampled r.m.s.) keeps the signal the same at any time step.
        let lines = lines_kept.iter().filter(|c| c.norm() > 0.0).count();
        let scale = if lines > 0 { self.rms / (2.0 * lines as f64).sqrt() } else { 0.0 };
        for v in displacement.iter_mut().chain(velocity.iter_mut()).chain(acceleration.iter_mut()) {
            *v *= scale;
        }
        SampledMotion { time_step_s, axis: self.axis, displacement, velocity, acceleration, analysis_start }
    }
}

impl SampledMotion {
    /// The base motion samples the solver consumes, with gravity `g_mps2` tilted by seat rotations.
    pub fn base_motion(&self, g_mps2: f64) -> Vec<BaseMotion<f64>> {
        (0..self.acceleration.len())
            .map(|i| {
                let mut b = BaseMotion::at_rest(g_mps2);
                if self.axis < 3 {
                    b.accel_mps2.0[self.axis] = self.acceleration[i];
                } else {
                    let k = self.axis - 3;
                    b.ang_acc_radps2.0[k] = self.acceleration[i];
                    b.ang_vel_radps.0[k] = self.velocity[i];
                    let mut axis = [0.0; 3];
                    axis[k] = 1.0;
                    let seat_r = Mat3::rotation(Vec3(axis), self.displacement[i]);
                    b.gravity_mps2 = seat_r.tr_mul_vec(Vec3::new(0.0, 0.0, -g_mps2));
                }
                b
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn signal() -> RandomWideband {
        RandomWideband {
            axis: 2,
            band_hz: [0.5, 20.0],
            rms: 1.0,
            settling_s: 1.0,
            phase_in_s: 2.0,
            duration_s: 20.0,
            seed: 7,
        }
    }

    #[test]
    fn full_amplitude_window_has_the_requested_rms_and_settling_is_still() {
        let s = signal().sample(1e-3);
        let w = &s.acceleration[s.analysis_start..];
        let rms = (w.iter().map(|v| v * v).sum::<f64>() / w.len() as f64).sqrt();
        assert!((rms - 1.0).abs() < 0.03, "r.m.s. over the analysis window {rms}");
        assert!(s.acceleration[..1000].iter().all(|v| *v == 0.0));
    }

    #[test]
    fn velocity_is_the_integral_of_acceleration() {
        let s = signal().sample(1e-3);
        let mut v = 0.0;
        let mut worst: f64 = 0.0;
        for i in 1..s.acceleration.len() {
            v += 0.5 * (s.acceleration[i] + s.acceleration[i - 1]) * 1e-3;
            worst = worst.max((v - s.velocity[i]).abs());
        }
        let v_rms = (s.velocity.iter().map(|x| x * x).sum::<f64>() / s.velocity.len() as f64).sqrt();
        assert!(worst < 0.02 * v_rms, "integration mismatch {worst} vs rms {v_rms}");
    }

    #[test]
    fn the_same_seed_gives_the_same_signal_at_half_the_step() {
        let coarse = signal().sample(1e-3).acceleration;
        let fine = signal().sample(5e-4).acceleration;
        for (i, a) in coarse.iter().enumerate() {
            assert!((a - fine[2 * i]).abs() < 1e-9, "sample {i}: {a} vs {}", fine[2 * i]);
        }
    }

    #[test]
    fn same_seed_same_signal_other_seed_other_signal() {
        let a = signal().sample(1e-3).acceleration;
        let b = signal().sample(1e-3).acceleration;
        let c = RandomWideband { seed: 8, ..signal() }.sample(1e-3).acceleration;
        assert_eq!(a, b);
        assert_ne!(a, c);
    }
}
