//! A multivariate normal over body dimensions, sampled with an explicit seed (ChaCha8): the same seed
//! gives the same population, bit for bit.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

#[derive(Clone, Debug, PartialEq)]
pub struct MultivariateNormal<const N: usize> {
    pub mean: [f64; N],
    /// Lower Cholesky factor of the covariance.
    pub cholesky: [[f64; N]; N],
}

impl<const N: usize> MultivariateNormal<N> {
    /// Refuses a covariance that is not symmetric positive definite, naming the failing pivot.
    #[allow(clippy::needless_range_loop)] // the Cholesky recurrences read best as index loops
    pub fn new(mean: [f64; N], covariance: [[f64; N]; N]) -> Result<Self, String> {
        let mut l = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..N {
                if (covariance[i][j] - covariance[j][i]).abs()
                    > 1e-12 * (covariance[i][j].abs() + covariance[j][i].abs() + 1e-300)
                {
                    return Err(format!(
                        "covariance[{i}][{j}] = {} differs from covariance[{j}][{i}] = {}: a covariance is symmetric",
                        covariance[i][j], covariance[j][i]
                    ));
                }
            }
        }
        for i in 0..N {
            for j in 0..=i {
                let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
                if i == j {
                    let d = covariance[i][i] - s;
                    if d.is_nan() || d <= 0.0 {
                        return Err(format!(
                            "the covariance is not positive definite (pivot {i} is {d:e}); check the variances (> 0) and that the correlations are between −1 and 1 and consistent"
                        ));
                    }
                    l[i][i] = d.sqrt();
                } else {
                    l[i][j] = (covariance[i][j] - s) / l[j][j];
                }
            }
        }
        Ok(MultivariateNormal { mean, cholesky: l })
    }

    /// The marginal standard deviation of dimension `k`.
    pub fn sd(&self, k: usize) -> f64 {
        (0..=k).map(|j| self.cholesky[k][j] * self.cholesky[k][j]).sum::<f64>().sqrt()
    }

    /// Standard normal scores of a point: `L⁻¹ (x − mean)` (forward substitution).
    pub fn scores(&self, x: &[f64; N]) -> [f64; N] {
        let mut z = [0.0; N];
        for i in 0..N {
            let s: f64 = (0..i).map(|k| self.cholesky[i][k] * z[k]).sum();
            z[i] = (x[i] - self.mean[i] - s) / self.cholesky[i][i];
        }
        z
    }

    /// The point of standard normal scores `z`: `mean + L z`.
    pub fn from_scores(&self, z: &[f64; N]) -> [f64; N] {
        std::array::from_fn(|i| self.mean[i] + (0..=i).map(|k| self.cholesky[i][k] * z[k]).sum::<f64>())
    }

    /// `count` samples from the seed.
    pub fn sample(&self, count: usize, seed: u64) -> Vec<[f64; N]> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..count)
            .map(|_| {
                let z: [f64; N] = std::array::from_fn(|_| StandardNormal.sample(&mut rng));
                std::array::from_fn(|i| self.mean[i] + (0..=i).map(|k| self.cholesky[i][k] * z[k]).sum::<f64>())
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_moments_converge_to_the_distribution() {
        let cov = [[4.0, 1.2], [1.2, 1.0]];
        let mvn = MultivariateNormal::new([1.0, -2.0], cov).unwrap();
        let s = mvn.sample(200_000, 9);
        let n = s.len() as f64;
        let m: [f64; 2] = std::array::from_fn(|k| s.iter().map(|x| x[k]).sum::<f64>() / n);
        let c01 = s.iter().map(|x| (x[0] - m[0]) * (x[1] - m[1])).sum::<f64>() / n;
        assert!((m[0] - 1.0).abs() < 0.02 && (m[1] + 2.0).abs() < 0.01);
        assert!((c01 - 1.2).abs() < 0.03, "{c01}");
        assert_eq!(mvn.sample(10, 9), mvn.sample(10, 9));
        assert_ne!(mvn.sample(10, 9), mvn.sample(10, 10));
    }

    #[test]
    fn a_covariance_that_is_not_positive_definite_is_refused() {
        let err = MultivariateNormal::new([0.0, 0.0], [[1.0, 2.0], [2.0, 1.0]]).unwrap_err();
        assert!(err.contains("not positive definite"), "{err}");
    }
}
