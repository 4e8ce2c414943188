//! Welch spectral estimates: auto and cross power spectral densities, the H1 transfer-function
//! estimate `H1 = Pxy / Pxx` and the magnitude-squared coherence `|Pxy|² / (Pxx·Pyy)`.
//!
//! Conventions are scipy.signal's (`welch`, `csd`, `coherence`): one-sided densities (units²/Hz, bins
//! other than DC and Nyquist doubled), `Pxy = mean(conj(X)·Y)·scale` with scale = 1/(fs·Σw²), segments
//! of `segment_len` samples stepped by `segment_len − overlap`. [`WelchConfig::scipy`] is scipy's
//! default (periodic Hann, 50 % overlap, segment mean removed); [`WelchConfig::matlab`] is the default
//! window of MATLAB's `tfestimate`/`mscohere` (symmetric Hamming, 50 % overlap, no detrending).

use realfft::RealFftPlanner;
use realfft::num_complex::Complex;

/// Segment window.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Window {
    Hann,
    Hamming,
    Rectangular,
}

/// How segments are cut, windowed and detrended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WelchConfig {
    pub segment_len: usize,
    /// Samples shared by consecutive segments (< `segment_len`).
    pub overlap: usize,
    pub window: Window,
    /// Periodic (DFT-even, scipy's default) or symmetric (MATLAB's `hann`/`hamming`) window.
    pub periodic: bool,
    /// Whether each segment's mean is removed before windowing.
    pub detrend_mean: bool,
}

impl WelchConfig {
    pub fn scipy(segment_len: usize) -> Self {
        WelchConfig { segment_len, overlap: segment_len / 2, window: Window::Hann, periodic: true, detrend_mean: true }
    }

    pub fn matlab(segment_len: usize) -> Self {
        WelchConfig {
            segment_len,
            overlap: segment_len / 2,
            window: Window::Hamming,
            periodic: false,
            detrend_mean: false,
        }
    }

    /// The window's samples.
    pub fn window_samples(&self) -> Vec<f64> {
        let n = self.segment_len;
        let denom = if self.periodic { n as f64 } else { (n.max(2) - 1) as f64 };
        (0..n)
            .map(|i| {
                let c = (std::f64::consts::TAU * i as f64 / denom).cos();
                match self.window {
                    Window::Hann => 0.5 - 0.5 * c,
                    Window::Hamming => 0.54 - 0.46 * c,
                    Window::Rectangular => 1.0,
                }
            })
            .collect()
    }
}

/// Averaged one-sided spectral densities of an input `x` and an output `y`.
#[derive(Clone, Debug)]
pub struct CrossSpectra {
    pub freqs_hz: Vec<f64>,
    pub pxx: Vec<f64>,
    pub pyy: Vec<f64>,
    pub pxy: Vec<Complex<f64>>,
    /// Segments averaged.
    pub segments: usize,
}

impl CrossSpectra {
    /// Welch estimate from `x` and `y` (same length, sampled at `sample_rate_hz`).
    pub fn estimate(x: &[f64], y: &[f64], sample_rate_hz: f64, config: &WelchConfig) -> CrossSpectra {
        assert_eq!(x.len(), y.len(), "input and output must have the same length");
        let n = config.segment_len.min(x.len());
        let config = WelchConfig { segment_len: n, overlap: config.overlap.min(n.saturating_sub(1)), ..*config };
        let window = config.window_samples();
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
        let bins = n / 2 + 1;
        let (mut pxx, mut pyy) = (vec![0.0; bins], vec![0.0; bins]);
        let mut pxy = vec![Complex::new(0.0, 0.0); bins];
        let mut buf = vec![0.0; n];
        let mut sx = vec![Complex::new(0.0, 0.0); bins];
        let mut sy = sx.clone();
        let step = n - config.overlap;
        let mut segments = 0;
        let mut start = 0;
        while start + n <= x.len() {
            for (signal, spec) in [(x, &mut sx), (y, &mut sy)] {
                let seg = &signal[start..start + n];
                let mean = if config.detrend_mean { seg.iter().sum::<f64>() / n as f64 } else { 0.0 };
                for i in 0..n {
                    buf[i] = (seg[i] - mean) * window[i];
                }
                fft.process(&mut buf, spec).expect("forward FFT");
            }
            for k in 0..bins {
                pxx[k] += sx[k].norm_sqr();
                pyy[k] += sy[k].norm_sqr();
                pxy[k] += sx[k].conj() * sy[k];
            }
            segments += 1;
            start += step;
        }
        let sum_w2: f64 = window.iter().map(|w| w * w).sum();
        for k in 0..bins {
            let one_sided = if k == 0 || (n.is_multiple_of(2) && k == bins - 1) { 1.0 } else { 2.0 };
            let scale = one_sided / (sample_rate_hz * sum_w2 * segments.max(1) as f64);
            pxx[k] *= scale;
            pyy[k] *= scale;
            pxy[k] *= scale;
        }
        let freqs_hz = (0..bins).map(|k| k as f64 * sample_rate_hz / n as f64).collect();
        CrossSpectra { freqs_hz, pxx, pyy, pxy, segments }
    }

    /// H1 = Pxy / Pxx (0 where the input has no power).
    pub fn h1(&self) -> Vec<Complex<f64>> {
        self.pxy.iter().zip(&self.pxx).map(|(c, p)| if *p > 0.0 { c / p } else { Complex::new(0.0, 0.0) }).collect()
    }

    /// |Pxy|² / (Pxx·Pyy), in [0, 1].
    pub fn coherence(&self) -> Vec<f64> {
        (0..self.pxx.len())
            .map(|k| {
                let d = self.pxx[k] * self.pyy[k];
                if d > 0.0 { self.pxy[k].norm_sqr() / d } else { 0.0 }
            })
            .collect()
    }
}

/// Welch power spectral density of `x` (units²/Hz): frequencies and densities.
pub fn welch(x: &[f64], sample_rate_hz: f64, config: &WelchConfig) -> (Vec<f64>, Vec<f64>) {
    let s = CrossSpectra::estimate(x, x, sample_rate_hz, config);
    (s.freqs_hz, s.pxx)
}

/// A transfer-function estimate on the Welch frequency grid.
#[derive(Clone, Debug)]
pub struct TransferEstimate {
    pub freqs_hz: Vec<f64>,
    pub h1: Vec<Complex<f64>>,
    pub coherence: Vec<f64>,
}

/// Estimates the transfer function from `input` to `output` with scipy's default Welch settings and
/// segments of `segment_len` samples.
pub fn transfer_estimate(input: &[f64], output: &[f64], sample_rate_hz: f64, segment_len: usize) -> TransferEstimate {
    let s = CrossSpectra::estimate(input, output, sample_rate_hz, &WelchConfig::scipy(segment_len));
    TransferEstimate { h1: s.h1(), coherence: s.coherence(), freqs_hz: s.freqs_hz }
}
