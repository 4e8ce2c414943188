//! Periodic multi-sine synthesis on the grid k / T by inverse FFT, with a taper applied by the product
//! rule so displacement, velocity and acceleration stay consistent.

use super::jet::Taper;
use super::motion::AxisMotion;
use realfft::RealFftPlanner;
use realfft::num_complex::Complex;

/// Synthesises Σ_k |A_k| cos(2π f_k t + arg A_k) over `total_s` (period `total_s`, so the last sample
/// repeats the first), with f_k = k / total_s and `lines[k] = A_k` the complex peak amplitude of the
/// acceleration at line k (index 0 and the Nyquist line are ignored). Velocity and displacement are the
/// lines divided by jω and (jω)²; then `taper` multiplies the displacement.
pub fn synthesize(time_step_s: f64, total_s: f64, lines: &[Complex<f64>], taper: &Taper) -> AxisMotion {
    let nfft = (total_s / time_step_s).round() as usize;
    let bins = nfft / 2 + 1;
    let df = 1.0 / (nfft as f64 * time_step_s);
    let mut spec_a = vec![Complex::new(0.0, 0.0); bins];
    let mut spec_v = spec_a.clone();
    let mut spec_d = spec_a.clone();
    for (k, a) in lines.iter().enumerate().take(bins - 1).skip(1) {
        let jw = Complex::new(0.0, std::f64::consts::TAU * k as f64 * df);
        // The unnormalised inverse real FFT turns bin value c into 2·Re(c e^{jωt}).
        let c = a * 0.5;
        spec_a[k] = c;
        spec_v[k] = c / jw;
        spec_d[k] = c / (jw * jw);
    }
    let inverse = RealFftPlanner::<f64>::new().plan_fft_inverse(nfft);
    let run = |spec: &mut Vec<Complex<f64>>| {
        let mut out = vec![0.0; nfft];
        inverse.process(spec, &mut out).expect("inverse FFT of a Hermitian spectrum");
        out.push(out[0]);
        out
    };
    let (a0, v0, d0) = (run(&mut spec_a), run(&mut spec_v), run(&mut spec_d));
    let mut m = AxisMotion::default();
    for i in 0..=nfft {
        let w = taper.at(i as f64 * time_step_s);
        m.displacement.push(w.value * d0[i]);
        m.velocity.push(w.value * v0[i] + w.d1 * d0[i]);
        m.acceleration.push(w.value * a0[i] + 2.0 * w.d1 * v0[i] + w.d2 * d0[i]);
    }
    m
}

/// The line spacing (Hz) and line count below Nyquist of a record of `total_s` at `time_step_s`.
pub fn grid(time_step_s: f64, total_s: f64) -> (f64, usize) {
    let nfft = (total_s / time_step_s).round() as usize;
    (1.0 / (nfft as f64 * time_step_s), nfft / 2 + 1)
}
