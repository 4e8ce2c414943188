//! Space-filling samples of the unit hypercube shared by the population designs and the seat designs.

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
