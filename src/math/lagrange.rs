//! Cubic Lagrange interpolation through four equally spaced samples: the nodes σ = −1, 0, 1, 2 (σ in
//! sample intervals from the second node), as the implicit step reads the seat motion between
//! samples `n` and `n + 1` from the samples `n − 1 … n + 2` (error O(h⁴)).

/// The four basis polynomials as monomial coefficients: `ℓ_k(σ) = Σ_p L[k][p] σ^p`.
pub fn cubic_monomials() -> [[f64; 4]; 4] {
    let nodes = [-1.0, 0.0, 1.0, 2.0];
    let mut out = [[0.0; 4]; 4];
    for (k, row) in out.iter_mut().enumerate() {
        // Π_{j≠k} (σ − σ_j) / (σ_k − σ_j), multiplied out.
        let mut poly = vec![1.0];
        let mut denominator = 1.0;
        for sj in nodes.iter().enumerate().filter(|(j, _)| *j != k).map(|(_, &sj)| sj) {
            let mut next = vec![0.0; poly.len() + 1];
            for (p, c) in poly.iter().enumerate() {
                next[p + 1] += c;
                next[p] -= c * sj;
            }
            poly = next;
            denominator *= nodes[k] - sj;
        }
        for (p, c) in poly.iter().enumerate() {
            row[p] = c / denominator;
        }
    }
    out
}

/// The four samples' weights at `sigma` (any real σ; inside [0, 1] between the middle two), from the
/// product form (no allocation: the stepper calls it twice a step).
pub fn cubic_weights(sigma: f64) -> [f64; 4] {
    let s = sigma;
    [
        -s * (s - 1.0) * (s - 2.0) / 6.0,
        (s + 1.0) * (s - 1.0) * (s - 2.0) / 2.0,
        -(s + 1.0) * s * (s - 2.0) / 2.0,
        (s + 1.0) * s * (s - 1.0) / 6.0,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each basis polynomial is 1 at its node and 0 at the others, and the weights reproduce a cubic.
    #[test]
    fn the_basis_interpolates_cubics_exactly() {
        for (k, node) in [-1.0, 0.0, 1.0, 2.0].into_iter().enumerate() {
            let w = cubic_weights(node);
            for (j, wj) in w.iter().enumerate() {
                assert!((wj - if j == k { 1.0 } else { 0.0 }).abs() < 1e-14, "node {node}: {w:?}");
            }
        }
        let cubic = |x: f64| 2.0 - x + 0.5 * x * x - 0.25 * x * x * x;
        for sigma in [0.3, 0.731_579_96, 0.871_733_04, 1.7] {
            let w = cubic_weights(sigma);
            let got: f64 = [-1.0, 0.0, 1.0, 2.0].iter().zip(w).map(|(x, wk)| wk * cubic(*x)).sum();
            assert!((got - cubic(sigma)).abs() < 1e-13, "σ = {sigma}: {got} vs {}", cubic(sigma));
            // The monomial form (the implicit step's exact integrals) is the same polynomials.
            for (row, wk) in cubic_monomials().iter().zip(w) {
                let p: f64 = row.iter().rev().fold(0.0, |acc, c| acc * sigma + c);
                assert!((p - wk).abs() < 1e-13, "σ = {sigma}: {p} vs {wk}");
            }
        }
    }
}
