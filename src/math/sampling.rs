//! Space-filling samples of the unit hypercube shared by the population designs and the seat designs,
//! and the percentile of a sample.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// A Latin hypercube of `n` points in [0, 1)^`d`: each coordinate has one point in each of the `n`
/// equal strata (a random permutation of the strata per coordinate, drawn first, then a uniform
/// position inside each stratum, point by point).
pub fn latin_hypercube(n: usize, d: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
    let strata: Vec<Vec<usize>> = (0..d)
        .map(|_| {
            let mut v: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                v.swap(i, rng.random_range(0..=i));
            }
            v
        })
        .collect();
    (0..n).map(|i| (0..d).map(|k| (strata[k][i] as f64 + rng.random::<f64>()) / n as f64).collect()).collect()
}

/// A range mapped from the unit interval, linearly or logarithmically (designs, calibration bounds).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct UnitRange {
    pub min: f64,
    pub max: f64,
    pub log: bool,
}

impl UnitRange {
    /// The value at `u` ∈ [0, 1].
    pub fn value(&self, u: f64) -> f64 {
        if self.log {
            (self.min.ln() + u * (self.max / self.min).ln()).exp()
        } else {
            self.min + u * (self.max - self.min)
        }
    }

    /// d value / d u at `u`.
    pub fn slope(&self, u: f64) -> f64 {
        if self.log { self.value(u) * (self.max / self.min).ln() } else { self.max - self.min }
    }

    /// The `u` ∈ [0, 1] of `value` (clamped to the range): the inverse of [`UnitRange::value`].
    pub fn unit(&self, value: f64) -> f64 {
        let u = if self.log {
            (value.max(self.min) / self.min).ln() / (self.max / self.min).ln()
        } else {
            (value - self.min) / (self.max - self.min)
        };
        u.clamp(0.0, 1.0)
    }
}

/// The `p`-th percentile (0–100) of `values` by linear interpolation between order statistics
/// (numpy's default, the method of `data/README.md`).
pub fn percentile(values: &[f64], p: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    let pos = p / 100.0 * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn every_stratum_of_every_coordinate_holds_one_point() {
        let points = latin_hypercube(10, 3, &mut ChaCha8Rng::seed_from_u64(1));
        for k in 0..3 {
            let mut strata: Vec<usize> = points.iter().map(|p| (p[k] * 10.0) as usize).collect();
            strata.sort();
            assert_eq!(strata, (0..10).collect::<Vec<_>>());
        }
    }
}
