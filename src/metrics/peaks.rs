//! The first FFT peak of a sine-dwell response, as seed 000 §3 computed it: FFTs of 2 s windows with
//! 99 % overlap over the 16 s analysis record (20 s of excitation less 2 s at each end), averaged; the
//! first peak is the lowest-frequency local maximum that reaches half the spectrum's largest value (the
//! response at the excitation frequency, not its harmonics or low-frequency drift).
//!
//! Each window is Hann-weighted and amplitude-corrected (×2/Σw), so a sine on a bin reads its peak
//! amplitude. Off a bin the Hann window reads low by up to 15 % (half a bin, 0.25 Hz at 2 s windows);
//! seed 000's excitation frequencies (5, 10 Hz) sit on bins.

use realfft::RealFftPlanner;

/// Seed 000's FFT settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FftPeakConfig {
    /// Length of one FFT window (s); seed 000: 2 s.
    pub window_s: f64,
    /// Fraction of a window shared with the next; seed 000: 0.99.
    pub overlap: f64,
    /// A local maximum counts as the first peak when it reaches this fraction of the largest (0–1].
    pub min_fraction_of_max: f64,
}

impl Default for FftPeakConfig {
    fn default() -> Self {
        FftPeakConfig { window_s: 2.0, overlap: 0.99, min_fraction_of_max: 0.5 }
    }
}

/// An averaged single-sided amplitude spectrum (units of the signal, peak amplitude).
#[derive(Clone, Debug)]
pub struct AmplitudeSpectrum {
    pub freqs_hz: Vec<f64>,
    pub amplitude: Vec<f64>,
    pub windows: usize,
}

/// The averaged amplitude spectrum of `signal` (sampled at `sample_rate_hz`).
pub fn amplitude_spectrum(signal: &[f64], sample_rate_hz: f64, config: &FftPeakConfig) -> AmplitudeSpectrum {
    let n = ((config.window_s * sample_rate_hz).round() as usize).clamp(2, signal.len().max(2));
    let step = (((1.0 - config.overlap) * n as f64).round() as usize).max(1);
    let window: Vec<f64> = (0..n).map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / n as f64).cos()).collect();
    let gain = 2.0 / window.iter().sum::<f64>();
    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
    let bins = n / 2 + 1;
    let mut amplitude = vec![0.0; bins];
    let mut buf = vec![0.0; n];
    let mut spec = fft.make_output_vec();
    let mut windows = 0;
    let mut start = 0;
    while start + n <= signal.len() {
        for i in 0..n {
            buf[i] = signal[start + i] * window[i];
        }
        fft.process(&mut buf, &mut spec).expect("forward FFT");
        for k in 0..bins {
            amplitude[k] += spec[k].norm() * if k == 0 { gain / 2.0 } else { gain };
        }
        windows += 1;
        start += step;
    }
    amplitude.iter_mut().for_each(|a| *a /= windows.max(1) as f64);
    AmplitudeSpectrum {
        freqs_hz: (0..bins).map(|k| k as f64 * sample_rate_hz / n as f64).collect(),
        amplitude,
        windows,
    }
}

impl AmplitudeSpectrum {
    /// The first peak: (frequency in Hz, amplitude), or `None` for a silent signal.
    pub fn first_peak(&self, min_fraction_of_max: f64) -> Option<(f64, f64)> {
        let a = &self.amplitude;
        let top = a.iter().skip(1).fold(0.0f64, |m, v| m.max(*v));
        if top <= 0.0 {
            return None;
        }
        (1..a.len())
            .find(|&k| {
                let left = a[k - 1];
                let right = a.get(k + 1).copied().unwrap_or(0.0);
                a[k] >= min_fraction_of_max * top && a[k] >= left && a[k] >= right
            })
            .map(|k| (self.freqs_hz[k], a[k]))
    }
}

/// Seed 000's first FFT peak of `signal` (whole analysis record) with its settings.
pub fn first_fft_peak(signal: &[f64], sample_rate_hz: f64, config: &FftPeakConfig) -> Option<(f64, f64)> {
    amplitude_spectrum(signal, sample_rate_hz, config).first_peak(config.min_fraction_of_max)
}
