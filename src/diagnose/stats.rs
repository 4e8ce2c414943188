//! The statistics of a diagnosis: the χ² survival function for integer degrees of freedom (closed
//! forms: Abramowitz & Stegun 26.4.4–26.4.5), the χ̄² mixture of a likelihood-ratio test whose null
//! value lies on the boundary of the parameter space (Self & Liang 1987: for k such parameters
//! Σᵢ C(k, i)/2ᵏ · χ²ᵢ), percentile bootstrap intervals, and Wilson score intervals of a proportion.

use crate::population::percentile::normal_cdf;
use rand::{RngExt, SeedableRng};

/// P(χ²_k > x) for k ≥ 1 degrees of freedom (1 for x ≤ 0).
pub fn chi2_survival(x: f64, k: usize) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    if x <= 0.0 || k == 0 {
        return 1.0;
    }
    if k > 300 {
        // Wilson–Hilferty: (χ²/k)^(1/3) is nearly normal.
        let kf = k as f64;
        let z = ((x / kf).cbrt() - (1.0 - 2.0 / (9.0 * kf))) / (2.0 / (9.0 * kf)).sqrt();
        return 1.0 - normal_cdf(z);
    }
    let half = x / 2.0;
    if k.is_multiple_of(2) {
        // e^(−x/2) Σ_{i<k/2} (x/2)^i / i!
        let mut term = 1.0;
        let mut sum = 1.0;
        for i in 1..k / 2 {
            term *= half / i as f64;
            sum += term;
        }
        (-half).exp() * sum
    } else {
        // 2(1 − Φ(√x)) + e^(−x/2) √(2x/π) Σ x^i / (3·5···(2i+1)), i < (k−1)/2
        let tail = 2.0 * (1.0 - normal_cdf(x.sqrt()));
        let mut term = (2.0 * x / std::f64::consts::PI).sqrt() * (-half).exp();
        let mut sum = 0.0;
        for i in 0..(k - 1) / 2 {
            if i > 0 {
                term *= x / (2 * i + 1) as f64;
            }
            sum += term;
        }
        tail + sum
    }
}

/// The p-value of a likelihood-ratio statistic `d` for `k` parameters whose null value is on a bound.
pub fn chi_bar_squared_p(d: f64, k: usize) -> f64 {
    if k == 0 {
        return f64::NAN;
    }
    let mut p = 0.0;
    let mut binomial = 1.0;
    for i in 1..=k {
        binomial *= (k - i + 1) as f64 / i as f64;
        p += binomial / 2f64.powi(k as i32) * chi2_survival(d, i);
    }
    p
}

/// Percentile bootstrap of the sum of `cells` (resampled with replacement): (2.5 %, 97.5 %, sd).
pub fn bootstrap_sum(cells: &[f64], resamples: usize, seed: u64) -> (f64, f64, f64) {
    bootstrap(cells.len(), resamples, seed, |pick| pick.iter().map(|&i| cells[i]).sum())
}

/// A percentile bootstrap of `statistic` over resamples of `n` cells (its indices, with replacement).
pub fn bootstrap(n: usize, resamples: usize, seed: u64, statistic: impl Fn(&[usize]) -> f64) -> (f64, f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut values: Vec<f64> = (0..resamples)
        .map(|_| {
            let pick: Vec<usize> = (0..n).map(|_| rng.random_range(0..n)).collect();
            statistic(&pick)
        })
        .filter(|v| v.is_finite())
        .collect();
    if values.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    values.sort_by(f64::total_cmp);
    let q = |p: f64| values[((p * (values.len() - 1) as f64).round() as usize).min(values.len() - 1)];
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64).sqrt();
    (q(0.025), q(0.975), sd)
}

/// The Wilson score 95 % interval of `successes` out of `n`.
pub fn wilson_interval(successes: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let z: f64 = 1.959_963_984_540_054;
    let (nf, p) = (n as f64, successes as f64 / n as f64);
    let centre = (p + z * z / (2.0 * nf)) / (1.0 + z * z / nf);
    let half = z / (1.0 + z * z / nf) * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi_squared_tails_match_published_critical_values() {
        // Critical values of χ² at p = 0.05 and 0.01 (Abramowitz & Stegun Table 26.8).
        for (k, x05, x01) in
            [(1, 3.841, 6.635), (2, 5.991, 9.210), (3, 7.815, 11.345), (4, 9.488, 13.277), (10, 18.307, 23.209)]
        {
            assert!((chi2_survival(x05, k) - 0.05).abs() < 2e-4, "k = {k}: {}", chi2_survival(x05, k));
            assert!((chi2_survival(x01, k) - 0.01).abs() < 1e-4, "k = {k}: {}", chi2_survival(x01, k));
        }
        // Wilson–Hilferty beyond 300 degrees of freedom: the 95 % point of χ²_400 is 447.63.
        assert!((chi2_survival(447.63, 400) - 0.05).abs() < 2e-3);
        // Half χ²₀, half χ²₁: the 5 % point is χ²₁'s 10 % point, 2.706.
        assert!((chi_bar_squared_p(2.706, 1) - 0.05).abs() < 2e-4);
    }

    #[test]
    fn wilson_intervals_match_the_published_example() {
        // Newcombe (1998), Table I: 81 of 263 gives 0.2553–0.3662.
        let (lo, hi) = wilson_interval(81, 263);
        assert!((lo - 0.2553).abs() < 5e-4 && (hi - 0.3662).abs() < 5e-4, "{lo} {hi}");
    }
}
