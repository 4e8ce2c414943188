//! The Sobol low-discrepancy sequence (Bratley & Fox 1988, Gray-code order) with the direction numbers
//! of Joe & Kuo (2008, `new-joe-kuo-6.21201`) for up to 8 dimensions, and a seeded random digital
//! shift (each dimension XOR-ed with a random 32-bit word) so that different seeds give different,
//! equally uniform point sets and no point sits on 0.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Dimensions with direction numbers here.
pub const MAX_DIMENSIONS: usize = 8;
const BITS: usize = 32;

/// Joe & Kuo's (s, a, m_1 … m_s) for dimensions 2–8 (dimension 1 is the van der Corput sequence).
const JOE_KUO: [(usize, u32, &[u32]); MAX_DIMENSIONS - 1] = [
    (1, 0, &[1]),
    (2, 1, &[1, 3]),
    (3, 1, &[1, 3, 1]),
    (3, 2, &[1, 1, 1]),
    (4, 1, &[1, 1, 3, 3]),
    (4, 4, &[1, 3, 5, 13]),
    (5, 2, &[1, 1, 5, 5, 17]),
];

/// A Sobol generator in `dims` dimensions.
#[derive(Clone, Debug)]
pub struct Sobol {
    directions: Vec<[u32; BITS]>,
    state: Vec<u32>,
    shift: Vec<u32>,
    index: u64,
}

impl Sobol {
    /// Unshifted (the classical sequence, starting at the origin) when `seed` is `None`.
    pub fn new(dims: usize, seed: Option<u64>) -> Sobol {
        assert!(
            (1..=MAX_DIMENSIONS).contains(&dims),
            "Sobol directions are tabulated for 1–{MAX_DIMENSIONS} dimensions"
        );
        let mut directions = Vec::with_capacity(dims);
        let mut first = [0u32; BITS];
        for (k, v) in first.iter_mut().enumerate() {
            *v = 1u32 << (BITS - 1 - k);
        }
        directions.push(first);
        for &(s, a, m) in JOE_KUO.iter().take(dims - 1) {
            let mut v = [0u32; BITS];
            for k in 0..s.min(BITS) {
                v[k] = m[k] << (BITS - 1 - k);
            }
            for k in s..BITS {
                let mut x = v[k - s] ^ (v[k - s] >> s);
                for j in 1..s {
                    if (a >> (s - 1 - j)) & 1 == 1 {
                        x ^= v[k - j];
                    }
                }
                v[k] = x;
            }
            directions.push(v);
        }
        let shift = match seed {
            None => vec![0; dims],
            Some(seed) => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                (0..dims).map(|_| rng.random::<u32>()).collect()
            }
        };
        Sobol { directions, state: vec![0; dims], shift, index: 0 }
    }

    /// The next point in [0, 1)^dims (with a shift: in (0, 1), at the centre of its 2⁻³² cell).
    pub fn next_point(&mut self) -> Vec<f64> {
        let scale = 1.0 / (1u64 << BITS) as f64;
        let shifted = self.shift.iter().any(|s| *s != 0);
        let point = self
            .state
            .iter()
            .zip(&self.shift)
            .map(|(x, s)| ((x ^ s) as f64 + if shifted { 0.5 } else { 0.0 }) * scale)
            .collect();
        // Gray code: the next point flips the direction of the lowest zero bit of the index.
        let c = (!self.index).trailing_zeros() as usize;
        for (x, v) in self.state.iter_mut().zip(&self.directions) {
            *x ^= v[c.min(BITS - 1)];
        }
        self.index += 1;
        point
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first 32 points of scipy.stats.qmc.Sobol(d=8, scramble=False), times 32.
    const SCIPY_X32: [[u32; 8]; 32] = [
        [0, 0, 0, 0, 0, 0, 0, 0],
        [16, 16, 16, 16, 16, 16, 16, 16],
        [24, 8, 8, 8, 24, 24, 8, 24],
        [8, 24, 24, 24, 8, 8, 24, 8],
        [12, 12, 20, 28, 12, 4, 12, 28],
        [28, 28, 4, 12, 28, 20, 28, 12],
        [20, 4, 28, 20, 20, 28, 4, 4],
        [4, 20, 12, 4, 4, 12, 20, 20],
        [6, 10, 30, 14, 18, 10, 14, 30],
        [22, 26, 14, 30, 2, 26, 30, 14],
        [30, 2, 22, 6, 10, 18, 6, 6],
        [14, 18, 6, 22, 26, 2, 22, 22],
        [10, 6, 10, 18, 30, 14, 2, 2],
        [26, 22, 26, 2, 14, 30, 18, 18],
        [18, 14, 2, 26, 6, 22, 10, 26],
        [2, 30, 18, 10, 22, 6, 26, 10],
        [3, 15, 15, 21, 9, 31, 17, 27],
        [19, 31, 31, 5, 25, 15, 1, 11],
        [27, 7, 7, 29, 17, 7, 25, 3],
        [11, 23, 23, 13, 1, 23, 9, 19],
        [15, 3, 27, 9, 5, 27, 29, 7],
        [31, 19, 11, 25, 21, 11, 13, 23],
        [23, 11, 19, 1, 29, 3, 21, 31],
        [7, 27, 3, 17, 13, 19, 5, 15],
        [5, 5, 17, 27, 27, 21, 31, 5],
        [21, 21, 1, 11, 11, 5, 15, 21],
        [29, 13, 25, 19, 3, 13, 23, 29],
        [13, 29, 9, 3, 19, 29, 7, 13],
        [9, 9, 5, 7, 23, 17, 19, 25],
        [25, 25, 21, 23, 7, 1, 3, 9],
        [17, 1, 13, 15, 15, 9, 27, 1],
        [1, 17, 29, 31, 31, 25, 11, 17],
    ];

    #[test]
    fn matches_scipy_unscrambled() {
        let mut s = Sobol::new(8, None);
        for (i, want) in SCIPY_X32.iter().enumerate() {
            let p = s.next_point();
            for d in 0..8 {
                assert_eq!(p[d] * 32.0, want[d] as f64, "point {i} dimension {d}");
            }
        }
    }

    /// Shifted: every one of 2^k consecutive points falls in its own 1/2^k cell per dimension (the net
    /// property survives a digital shift), and another seed gives other points.
    #[test]
    fn a_digital_shift_keeps_the_strata() {
        let mut s = Sobol::new(3, Some(9));
        let points: Vec<Vec<f64>> = (0..64).map(|_| s.next_point()).collect();
        for d in 0..3 {
            let mut cells: Vec<usize> = points.iter().map(|p| (p[d] * 64.0) as usize).collect();
            cells.sort();
            assert_eq!(cells, (0..64).collect::<Vec<_>>(), "dimension {d}");
            assert!(points.iter().all(|p| p[d] > 0.0 && p[d] < 1.0));
        }
        assert_ne!(Sobol::new(3, Some(10)).next_point(), points[0]);
    }
}
