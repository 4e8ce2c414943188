//! The streaming ISO 2631-1 kernel (kernels/iso2631.wgsl, f32) against the CPU weighting filters and
//! accumulators (f64), on lavapipe (or a real GPU with RIDESWEEP_GPU_ADAPTER=gpu).

mod common;
use common::{gpu_choice, or_skip};
use ridesweep::metrics::iso2631::WeightedChannel;
use ridesweep::metrics::weighting::{Weighting, WeightingFilter};
use ridesweep::solver::gpu::iso2631::evaluate_on_gpu;
use std::f64::consts::TAU;

/// Every weighting on a broadband record (sines at 0.3–40 Hz and a shock), 30 s at 1 kHz, several
/// chunks long: a_w, VDV, peak and exponential MTVV agree within 0.01 % (measured: 3·10⁻⁶).
#[test]
fn gpu_weighting_and_accumulators_match_the_cpu() {
    let fs = 1000.0;
    let n = 30_000;
    let signal = |seed: f64| -> Vec<f64> {
        (0..n)
            .map(|i| {
                let t = i as f64 / fs;
                [0.3, 1.1, 2.7, 5.3, 8.9, 16.0, 40.0]
                    .iter()
                    .enumerate()
                    .map(|(k, f)| (TAU * f * t + seed * k as f64).sin() / (1.0 + k as f64 * 0.3))
                    .sum::<f64>()
                    + if i == 17_000 { 8.0 } else { 0.0 }
            })
            .collect()
    };
    let mut filters = Vec::new();
    let mut signals = Vec::new();
    for (k, w) in Weighting::ALL.iter().enumerate() {
        filters.push(WeightingFilter::design(*w, fs).unwrap());
        signals.push(signal(k as f64 + 0.5));
    }
    let Some(gpu) = or_skip(evaluate_on_gpu(gpu_choice(), &filters, &signals)) else { return };
    let mut worst: f64 = 0.0;
    for ((w, x), g) in Weighting::ALL.iter().zip(&signals).zip(&gpu) {
        let cpu = WeightedChannel::evaluate(*w, fs, x).unwrap();
        for (name, got, want) in [
            ("a_w", g.rms, cpu.rms),
            ("VDV", g.vdv, cpu.vdv),
            ("peak", g.peak, cpu.peak),
            ("MTVV (exponential)", g.mtvv_exponential, cpu.mtvv_exponential),
        ] {
            assert!((got - want).abs() < 1e-4 * want, "{} {name}: GPU {got} vs CPU {want}", w.name());
            worst = worst.max((got - want).abs() / want);
        }
    }
    println!("worst relative difference GPU f32 vs CPU f64: {worst:.2e}");
}
