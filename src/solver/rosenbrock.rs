//! The linearly implicit step: the Rosenbrock-W method ROS34PW2 of Rang & Angermann (2005, "New
//! Rosenbrock W-methods of order 3 for partial differential algebraic equations of index 1", BIT 45,
//! 761–787, Table 4.2): four stages, order 3 for *any* matrix `W` in place of the Jacobian, L-stable,
//! stiffly accurate.
//!
//! The stiff part of the occupant is linear: the controllers' and contacts' stiffness and damping on
//! light bodies (the neck's damping on the head sets RK4's 1.07 ms limit). `W` is the Jacobian of the
//! model at its static equilibrium (`linear::linearise`, the same finite differences of the same
//! dynamics function), factorised once per variant; the nonlinear remainder (lift-off, stick-slip, the
//! foam law, large rotations) is evaluated at every stage, so the step still integrates the nonlinear
//! model, and because ROS34PW2 is a W-method, a `W` that is not the current Jacobian (a contact that
//! has lifted off) costs no order. The seat motion enters through `f`'s explicit time dependence at the
//! stage times, which the W-method's order conditions cover without a ∂f/∂t term.
//!
//! In the transformed variables of Hairer & Wanner (Solving ODEs II, §IV.7, eq. 7.25), with
//! `u_i = Σ_j γ_ij k_j`, each stage is one evaluation and one solve:
//! `(I/(hγ) − W) u_i = f(t + α_i h, y + Σ_{j<i} a_ij u_j) + Σ_{j<i} (c_ij / h) u_j`, `y₁ = y + Σ m_i u_i`.
//!
//! The state is `[q, q̇, z]` and `W`'s first block row is `[0, I, 0]` (`q̇` is the derivative of `q`),
//! so the solve eliminates `u_q = hγ (r_q + u_v)` and keeps a dense `(n + n_z) × (2n + n_z)` matrix
//! per lane, precomputed: one matrix–vector product per stage.
//!
//! **Linear-exact correction.** On the linearised occupant `y' = W y` one step of the method is the
//! matrix `R(hW)` (R the stability function), not `e^{hW}`; the difference shifts each mode's pole by
//! the method's dispersion, which a lightly damped mode turns into a transmissibility error: the
//! head's 15 Hz mode (ζ ≈ 0.06) took 2.3 % at a 4 ms step in the linear regime (`tests/implicit_step.rs`).
//! Each step therefore adds `K (y_n − y_eq)` with `K = e^{hW} − R(hW)`, precomputed per lane, so that
//! the step is exact on the linearisation about the equilibrium `y_eq`. `K = O(h⁴)`: it leaves the
//! method's order and the nonlinear model untouched (the correction vanishes as h → 0), costs one
//! matrix–vector product per step, and vanishes on the stiff modes too (there both `R` and `e^{hW}`
//! are ≈ 0: ROS34PW2 is L-stable).
//!
//! The seat's translation enters the same way: the step's response to the seat acceleration, which
//! the stages see through the 4-point interpolation of the samples `n−1 … n+2`, differs from the exact
//! response of the linearisation to that cubic, `∫₀ʰ e^{W(h−s)} B a(t_n + s) ds`, by `Σ_k D_k a_k`
//! (`D` = exact − method, per axis and node, precomputed from the augmented matrix exponential of
//! `[hW, hB; 0, N]`). Stiff modes driven by the seat (the contacts, the soft tissue) otherwise suffer
//! the order reduction of Rosenbrock methods on stiff forced problems. With both corrections a step
//! is exact on the linearisation for a seat acceleration that is cubic over the four samples; what
//! remains is the method's order-3 error in the nonlinear remainder. The first and last steps, whose
//! interpolation nodes are shifted inwards, and the seat's rotation take the method without the input
//! correction.

use super::linear::LinearModel;
use super::state::State;
use crate::math::Real;
use nalgebra::DMatrix;

/// γ, the diagonal of ROS34PW2's Γ (Rang & Angermann 2005, Table 4.2).
const GAMMA: f64 = 4.358_665_215_084_59e-1;

/// The method's α (strictly lower triangular), rows = stages.
const ALPHA: [[f64; 4]; 4] = [
    [0.0, 0.0, 0.0, 0.0],
    [8.717_330_430_169_18e-1, 0.0, 0.0, 0.0],
    [8.445_706_001_536_942e-1, -1.129_906_423_648_418e-1, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
];

/// The method's Γ below the diagonal (the diagonal is [`GAMMA`]).
const GAMMA_BELOW: [[f64; 4]; 4] = [
    [0.0, 0.0, 0.0, 0.0],
    [-8.717_330_430_169_18e-1, 0.0, 0.0, 0.0],
    [-9.033_805_701_304_408e-1, 5.418_067_238_809_533e-2, 0.0, 0.0],
    [2.421_238_070_609_535e-1, -1.223_250_583_904_515, 5.452_602_553_351_021e-1, 0.0],
];

/// The weights `b` of the solution.
const WEIGHTS: [f64; 4] =
    [2.421_238_070_609_535e-1, -1.223_250_583_904_515, 1.545_260_255_335_102, 4.358_665_215_084_59e-1];

/// ROS34PW2 in the transformed variables: `a = α Γ⁻¹`, `c = diag(1/γ) − Γ⁻¹`, `m = bᵀ Γ⁻¹`, and the
/// stage times `α_i = Σ_j α_ij` as fractions of the step.
#[derive(Clone, Copy, Debug)]
pub struct Tableau {
    pub a: [[f64; 4]; 4],
    pub c: [[f64; 4]; 4],
    pub m: [f64; 4],
    pub stage_time: [f64; 4],
    pub gamma: f64,
}

impl Tableau {
    #[allow(clippy::needless_range_loop)] // triangular index arithmetic reads clearer with indices
    pub fn ros34pw2() -> Tableau {
        // Γ⁻¹ of the lower triangular Γ by forward substitution, column by column.
        let mut g = GAMMA_BELOW;
        for (i, row) in g.iter_mut().enumerate() {
            row[i] = GAMMA;
        }
        let mut inv = [[0.0; 4]; 4];
        for j in 0..4 {
            for i in j..4 {
                let e = if i == j { 1.0 } else { 0.0 };
                let s: f64 = (j..i).map(|k| g[i][k] * inv[k][j]).sum();
                inv[i][j] = (e - s) / g[i][i];
            }
        }
        let mut t = Tableau { a: [[0.0; 4]; 4], c: [[0.0; 4]; 4], m: [0.0; 4], stage_time: [0.0; 4], gamma: GAMMA };
        for i in 0..4 {
            for j in 0..i {
                t.a[i][j] = (j..i).map(|k| ALPHA[i][k] * inv[k][j]).sum();
                t.c[i][j] = -inv[i][j];
            }
            t.m[i] = (i..4).map(|k| WEIGHTS[k] * inv[k][i]).sum();
            t.stage_time[i] = ALPHA[i].iter().sum();
        }
        t
    }
}

/// The solve of every stage for one group of lanes: `(I/(hγ) − W) u = r` with `W` the equilibrium
/// Jacobian of each lane's model at step `h`.
#[derive(Clone, Debug)]
pub struct ImplicitPart<T> {
    /// DOFs `n`.
    n: usize,
    /// `hγ` (s).
    h_gamma: T,
    /// `P = M⁻¹ [ [W_vq; W_zq] / σ | I ]`, column-major, `(n + n_z)` rows of `2n + n_z`, σ = 1/(hγ):
    /// `[u_v; u_z] = P [r_q; r_v; r_z]`. Column-major, so that a product is a sum of columns whose
    /// rows accumulate independently (a row-major dot product waits on its one accumulator).
    p: Vec<T>,
    /// `K = e^{hW} − R(hW)`, column-major, `2n + n_z` square.
    correction: Vec<T>,
    /// The state `[q, q̇, z]` each lane was linearised about.
    equilibrium: Vec<T>,
    /// `D`, column-major, `2n + n_z` rows of 12 columns: seat axis x, y, z × the samples `n−1 … n+2`.
    forcing: Vec<T>,
}

/// Why the implicit part could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ImplicitError {
    #[error(
        "the iteration matrix I/(hγ) − W of lane {lane} is singular at time_step_s = {h} s; a smaller step or the rk4 integrator would run"
    )]
    Singular { lane: usize, h: f64 },
}

impl<T: Real> ImplicitPart<T> {
    /// From each lane's linearisation and the state it was taken about (one per lane of `T`, the
    /// same structure), at step `h` (s).
    pub fn new(lanes: &[(&LinearModel, &State<f64>)], n: usize, n_z: usize, h: f64) -> Result<Self, ImplicitError> {
        let tableau = Tableau::ros34pw2();
        let cols = 2 * n + n_z;
        let sigma = 1.0 / (h * tableau.gamma);
        let mut solves: Vec<DMatrix<f64>> = Vec::with_capacity(lanes.len());
        let mut corrections = Vec::with_capacity(lanes.len());
        let mut forcings = Vec::with_capacity(lanes.len());
        for (lane, (l, _)) in lanes.iter().enumerate() {
            // A padded lane repeats the one before it (the same linearisation): its matrices too.
            if lane > 0 && std::ptr::eq(*l, lanes[lane - 1].0) {
                for v in [&mut solves, &mut corrections, &mut forcings] {
                    v.push(v[lane - 1].clone());
                }
                continue;
            }
            let singular = || ImplicitError::Singular { lane, h };
            solves.push(solve_matrix(&l.a, n, n_z, sigma).ok_or_else(singular)?);
            let w = l.a.view((0, 0), (cols, cols)).into_owned();
            let b = l.b.view((0, 0), (cols, 3)).into_owned();
            let (k, d) = linear_exact_corrections(&w, &b, &tableau, h).ok_or_else(singular)?;
            corrections.push(k);
            forcings.push(d);
        }
        // Column-major: element k is row k mod rows of column k / rows (nalgebra's own order).
        let lane_values =
            |m: &[DMatrix<f64>], k: usize| T::from_lanes(&m.iter().map(|x| x.as_slice()[k]).collect::<Vec<_>>());
        let equilibrium = (0..cols)
            .map(|k| {
                let at = |s: &State<f64>| {
                    if k < n {
                        s.q[k]
                    } else if k < 2 * n {
                        s.qd[k - n]
                    } else {
                        s.z[k - 2 * n]
                    }
                };
                T::from_lanes(&lanes.iter().map(|(_, s)| at(s)).collect::<Vec<_>>())
            })
            .collect();
        Ok(ImplicitPart {
            n,
            h_gamma: T::from_f64(h * tableau.gamma),
            p: (0..(n + n_z) * cols).map(|k| lane_values(&solves, k)).collect(),
            correction: (0..cols * cols).map(|k| lane_values(&corrections, k)).collect(),
            equilibrium,
            forcing: (0..cols * 12).map(|k| lane_values(&forcings, k)).collect(),
        })
    }

    /// `D a`: the input correction for the seat accelerations `a[axis][k]` (m/s²) at the samples
    /// `n−1 … n+2`, added to `out`.
    pub fn correct_input(&self, a: &[[f64; 4]; 3], out: &mut [T]) {
        let a: [T; 12] = std::array::from_fn(|k| T::from_f64(a[k / 4][k % 4]));
        accumulate(&self.forcing, &a, out);
    }

    /// `K (y − y_eq)` for the state `y = [q, q̇, z]` given by parts, written to `out`.
    pub fn correct(&self, (q, qd, z): (&[T], &[T], &[T]), deviation: &mut [T], out: &mut [T]) {
        let y = q.iter().chain(qd).chain(z);
        for ((d, yk), e) in deviation.iter_mut().zip(y).zip(&self.equilibrium) {
            *d = *yk - *e;
        }
        out.fill(T::zero());
        accumulate(&self.correction, deviation, out);
    }

    /// `u = (I/(hγ) − W)⁻¹ r` for `r = [r_q, r_v, r_z]`, written to `u` (same layout).
    pub fn solve(&self, r: &[T], u: &mut [T]) {
        let n = self.n;
        let vz = &mut u[n..];
        vz.fill(T::zero());
        accumulate(&self.p, r, vz);
        for i in 0..n {
            u[i] = self.h_gamma * (r[i] + u[n + i]);
        }
    }
}

/// `out += M x` for `M` column-major with `out.len()` rows and `x.len()` columns.
fn accumulate<T: Real>(m: &[T], x: &[T], out: &mut [T]) {
    for (column, xj) in m.chunks_exact(out.len()).zip(x) {
        for (o, mij) in out.iter_mut().zip(column) {
            *o += *mij * *xj;
        }
    }
}

/// One step of the method from `y` on `y' = W y + g_i` (stage `i` sees the forcing `g_i`), for a
/// block of states at once (the columns of `y` and of each `g_i`): the stages' recursion with
/// matrices in place of vectors, `lu` the factorised `I/(hγ) − W`.
fn method_step(
    w: &DMatrix<f64>,
    lu: &nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
    t: &Tableau,
    h: f64,
    y: &DMatrix<f64>,
    forcing: &dyn Fn(usize) -> DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let mut u: Vec<DMatrix<f64>> = Vec::with_capacity(4);
    for i in 0..4 {
        let mut stage = y.clone();
        let mut r = forcing(i);
        for (j, uj) in u.iter().enumerate() {
            stage += uj * t.a[i][j];
            r += uj * (t.c[i][j] / h);
        }
        r += w * stage;
        u.push(lu.solve(&r)?);
    }
    Some(u.iter().zip(t.m).fold(y.clone(), |acc, (ui, mi)| acc + ui * mi))
}

/// `K = e^{hW} − R(hW)` and `D` of one lane (see the module notes). One matrix exponential gives both
/// exact parts: `exp([hW, C; 0, N])`, where for each seat axis `a` a 4×4 shift block `N_a` follows a
/// column `h b_a` of `C`, has `e^{hW}` top left and, in axis `a`'s column `p`, the integral
/// `∫₀¹ e^{hW(1−σ)} h b_a σ^p/p! dσ`: the exact response to the monomial `σ^p`, from which the
/// Lagrange basis functions' responses follow. `D`'s column (axis, node) is that minus the method's
/// response from rest to the same basis function.
fn linear_exact_corrections(
    w: &DMatrix<f64>,
    b: &DMatrix<f64>,
    t: &Tableau,
    h: f64,
) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    let dim = w.nrows();
    let identity = DMatrix::<f64>::identity(dim, dim);
    let lu = (&identity / (h * t.gamma) - w).lu();
    let mut aug = DMatrix::<f64>::zeros(dim + 12, dim + 12);
    aug.view_mut((0, 0), (dim, dim)).copy_from(&(w * h));
    for axis in 0..3 {
        aug.view_mut((0, dim + 4 * axis), (dim, 1)).copy_from(&(b.column(axis) * h));
        for p in 0..3 {
            aug[(dim + 4 * axis + p, dim + 4 * axis + p + 1)] = 1.0;
        }
    }
    let e = aug.exp();
    let free = method_step(w, &lu, t, h, &identity, &|_| DMatrix::zeros(dim, dim))?;
    let k = e.view((0, 0), (dim, dim)) - free;
    let basis = crate::math::lagrange::cubic_monomials();
    let factorial = [1.0, 1.0, 2.0, 6.0];
    // Column axis·4 + k: the forcing b_axis ℓ_k(α_i) at stage i.
    let forcing = |i: usize| {
        let weights = crate::math::lagrange::cubic_weights(t.stage_time[i]);
        DMatrix::from_fn(dim, 12, |r, c| b[(r, c / 4)] * weights[c % 4])
    };
    let method = method_step(w, &lu, t, h, &DMatrix::zeros(dim, 12), &forcing)?;
    let exact = DMatrix::from_fn(dim, 12, |r, c| {
        let (axis, node) = (c / 4, c % 4);
        (0..4).map(|p| e[(r, dim + 4 * axis + p)] * basis[node][p] * factorial[p]).sum()
    });
    Some((k, exact - method))
}

/// `P` of one lane: `A` is the linearisation's state matrix over `[q, q̇, z, θ_seat, ω_seat]` (the
/// seat's angles, inputs of the time-domain solver, are left out of `W`).
fn solve_matrix(a: &DMatrix<f64>, n: usize, n_z: usize, sigma: f64) -> Option<DMatrix<f64>> {
    let rows = n + n_z;
    // Rows v and z of A: columns q (the W_·q block) and v, z (the W_·v, W_·z blocks).
    let block = |i: usize, j: usize| a[(n + i, j)];
    let m = DMatrix::from_fn(rows, rows, |i, j| {
        let diag = if i == j { sigma } else { 0.0 };
        // Eliminating u_q = (r_q + u_v)/σ folds W_·q / σ into the v columns.
        let folded = if j < n { block(i, j) / sigma } else { 0.0 };
        diag - block(i, n + j) - folded
    });
    let rhs = DMatrix::from_fn(rows, 2 * n + n_z, |i, j| {
        if j < n {
            block(i, j) / sigma
        } else if j - n == i {
            1.0
        } else {
            0.0
        }
    });
    m.lu().solve(&rhs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    /// The transformed tableau reproduces the stability function of the method as written by Rang &
    /// Angermann, `R(z) = 1 + z bᵀ (I − z(α + Γ))⁻¹ 1`, and is L-stable: R(−∞) = 0 (stiffly accurate).
    #[test]
    fn the_transformed_tableau_is_ros34pw2() {
        let t = Tableau::ros34pw2();
        // One step of y' = λy in the transformed form: (1/(hγ) − λ) u_i = λ(y + Σ a u) + Σ c/h u.
        let step = |z: f64| {
            let mut u = [0.0; 4];
            for i in 0..4 {
                let y: f64 = 1.0 + (0..i).map(|j| t.a[i][j] * u[j]).sum::<f64>();
                let r = z * y + (0..i).map(|j| t.c[i][j] * u[j]).sum::<f64>();
                u[i] = r / (1.0 / t.gamma - z);
            }
            1.0 + (0..4).map(|i| t.m[i] * u[i]).sum::<f64>()
        };
        let mut ga = DMatrix::<f64>::zeros(4, 4);
        for i in 0..4 {
            for j in 0..4 {
                ga[(i, j)] = ALPHA[i][j] + GAMMA_BELOW[i][j] + if i == j { GAMMA } else { 0.0 };
            }
        }
        for z in [-0.3, -1.0, -5.0, 0.7] {
            let lhs = DMatrix::identity(4, 4) - ga.scale(z);
            let x = lhs.lu().solve(&DVector::from_element(4, 1.0)).unwrap();
            let r = 1.0 + z * DVector::from_column_slice(&WEIGHTS).dot(&x);
            assert!((step(z) - r).abs() < 1e-13, "z = {z}: {} vs {r}", step(z));
        }
        // Order 3: R(z) − e^z = O(z⁴).
        let e = (step(-0.01) - (-0.01f64).exp()).abs();
        assert!(e < 1e-9, "local error {e}");
        assert!(step(-1e9).abs() < 1e-6, "R(-inf) = {}", step(-1e9));
        assert!((t.stage_time[3] - 1.0).abs() < 1e-15);
    }
}
