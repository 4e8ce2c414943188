//! Welch, cross spectra, H1 and coherence against scipy.signal (golden values recorded by
//! tests/golden/spectral_golden.py), and H1 of a known linear filter driven by noise.

use realfft::num_complex::Complex;
use ridesweep::metrics::spectral::{CrossSpectra, WelchConfig, Window, welch};
use std::f64::consts::TAU;

fn golden() -> serde_json::Value {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden/spectral_golden.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

/// |got − want| ≤ 1e-6·|want| (plus 1e-12 of the curve's largest value, for entries that are zero).
fn assert_close(what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    let top = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= 1e-6 * w.abs() + 1e-12 * top, "{what} bin {k}: {g} vs scipy {w}");
    }
}

#[test]
fn welch_csd_and_coherence_match_scipy() {
    let g = golden();
    let (x, y) = (floats(&g["x"]), floats(&g["y"]));
    let fs = g["sample_rate_hz"].as_f64().unwrap();
    let cases = g["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 3);
    for c in cases {
        let name = c["name"].as_str().unwrap();
        let config = WelchConfig {
            segment_len: c["nperseg"].as_u64().unwrap() as usize,
            overlap: c["noverlap"].as_u64().unwrap() as usize,
            window: match c["window"].as_str().unwrap() {
                "hann" => Window::Hann,
                "hamming" => Window::Hamming,
                w => panic!("window {w}"),
            },
            periodic: c["periodic"].as_bool().unwrap(),
            detrend_mean: c["detrend"].as_bool().unwrap(),
        };
        let s = CrossSpectra::estimate(&x, &y, fs, &config);
        assert_close(&format!("{name} freqs"), &s.freqs_hz, &floats(&c["freqs_hz"]));
        assert_close(&format!("{name} Pxx"), &s.pxx, &floats(&c["pxx"]));
        assert_close(&format!("{name} Pyy"), &s.pyy, &floats(&c["pyy"]));
        assert_close(&format!("{name} Re Pxy"), &s.pxy.iter().map(|v| v.re).collect::<Vec<_>>(), &floats(&c["pxy_re"]));
        assert_close(&format!("{name} Im Pxy"), &s.pxy.iter().map(|v| v.im).collect::<Vec<_>>(), &floats(&c["pxy_im"]));
        assert_close(&format!("{name} coherence"), &s.coherence(), &floats(&c["coherence"]));
        assert_close(&format!("{name} welch"), &welch(&x, fs, &config).1, &floats(&c["pxx"]));
    }
}

/// White noise through a 2-pole resonator y[n] = x[n] + 1.6 y[n−1] − 0.8 y[n−2], with 5 % measurement
/// noise on the output: H1 recovers H(z) = 1/(1 − 1.6z⁻¹ + 0.8z⁻²) within 2 % wherever the coherence
/// exceeds 0.95.
#[test]
fn h1_recovers_a_known_filter_where_coherence_is_high() {
    let fs = 100.0;
    let mut state: u64 = 99;
    let mut uniform = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let mut gauss = move || (-2.0 * uniform().ln()).sqrt() * (TAU * uniform()).cos();
    let n = 200_000;
    let x: Vec<f64> = (0..n).map(|_| gauss()).collect();
    let mut y = vec![0.0; n];
    for i in 0..n {
        y[i] = x[i] + if i > 0 { 1.6 * y[i - 1] } else { 0.0 } - if i > 1 { 0.8 * y[i - 2] } else { 0.0 };
    }
    let rms = (y.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    let y: Vec<f64> = y.iter().map(|v| v + 0.05 * rms * gauss()).collect();
    let s = CrossSpectra::estimate(&x, &y, fs, &WelchConfig::matlab(512));
    let (h1, coh) = (s.h1(), s.coherence());
    let mut checked = 0;
    for k in 1..s.freqs_hz.len() - 1 {
        if coh[k] > 0.95 {
            let z1 = Complex::from_polar(1.0, -TAU * s.freqs_hz[k] / fs);
            let exact = 1.0 / (1.0 - 1.6 * z1 + 0.8 * z1 * z1);
            assert!((h1[k] - exact).norm() < 0.02 * exact.norm(), "{} Hz: {} vs {}", s.freqs_hz[k], h1[k], exact);
            checked += 1;
        }
    }
    assert!(checked > 100, "only {checked} bins with coherence > 0.95");
}
