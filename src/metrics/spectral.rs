//! Welch spectral estimates: auto and cross power spectra, the H1 transfer-function estimate
//! `H1 = Pxy / Pxx` and the magnitude-squared coherence `|Pxy|² / (Pxx·Pyy)`, as MATLAB's `tfestimate`
//! and `mscohere` (and scipy's `csd`) compute them, with a periodic Hann window, 50 % overlap and the
//! segment mean removed.

use realfft::RealFftPlanner;
use realfft::num_complex::Complex;

/// A transfer-function estimate on the Welch frequency grid.
#[derive(Clone, Debug)]
pub struct TransferEstimate {
    pub freqs_hz: Vec<f64>,
    pub h1: Vec<Complex<f64>>,
    pub coherence: Vec<f64>,
}

/// Estimates the transfer function from `input` to `output` (same length, sampled at `sample_rate_hz`)
/// with segments of `segment_len` samples.
pub fn transfer_estimate(input: &[f64], output: &[f64], sample_rate_hz: f64, segment_len: usize) -> TransferEstimate {
    assert_eq!(input.len(), output.len(), "input and output must have the same length");
    let n = segment_len.min(input.len());
    let step = n / 2;
    let window: Vec<f64> = (0..n).map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / n as f64).cos()).collect();
    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
    let bins = n / 2 + 1;
    let (mut pxx, mut pyy) = (vec![0.0; bins], vec![0.0; bins]);
    let mut pxy = vec![Complex::new(0.0, 0.0); bins];
    let mut buf = vec![0.0; n];
    let mut sx = vec![Complex::new(0.0, 0.0); bins];
    let mut sy = sx.clone();
    let mut start = 0;
    while start + n <= input.len() {
        for (signal, spec) in [(input, &mut sx), (output, &mut sy)] {
            let seg = &signal[start..start + n];
            let mean = seg.iter().sum::<f64>() / n as f64;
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
        start += step.max(1);
    }
    let freqs_hz = (0..bins).map(|k| k as f64 * sample_rate_hz / n as f64).collect();
    let h1 = pxy.iter().zip(&pxx).map(|(c, p)| if *p > 0.0 { c / p } else { Complex::new(0.0, 0.0) }).collect();
    let coherence = (0..bins)
        .map(|k| if pxx[k] > 0.0 && pyy[k] > 0.0 { pxy[k].norm_sqr() / (pxx[k] * pyy[k]) } else { 0.0 })
        .collect();
    TransferEstimate { freqs_hz, h1, coherence }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A known FIR filter y[n] = x[n] + 0.5·x[n−1] has H(f) = 1 + 0.5·e^(−j2πf/fs): the H1 estimate of
    /// white noise through it must match that closed form, with coherence 1.
    #[test]
    fn h1_of_a_known_filter_matches_its_closed_form() {
        let fs = 100.0;
        let mut state: u64 = 12345;
        let x: Vec<f64> = (0..20_000)
            .map(|_| {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
            })
            .collect();
        let y: Vec<f64> = (0..x.len()).map(|i| x[i] + if i > 0 { 0.5 * x[i - 1] } else { 0.0 }).collect();
        let est = transfer_estimate(&x, &y, fs, 256);
        for k in 1..est.freqs_hz.len() - 1 {
            let w = std::f64::consts::TAU * est.freqs_hz[k] / fs;
            let exact = Complex::new(1.0 + 0.5 * w.cos(), -0.5 * w.sin());
            assert!((est.h1[k] - exact).norm() < 0.01 * exact.norm(), "bin {k}: {} vs {}", est.h1[k], exact);
            assert!(est.coherence[k] > 0.999, "coherence {} at bin {k}", est.coherence[k]);
        }
    }
}
