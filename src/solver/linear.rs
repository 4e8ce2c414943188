//! Linearisation about equilibrium and the frequency response of any output channel to any seat axis.
//!
//! `A, B, C, D` are central finite differences of the stepper's own dynamics function (the same code
//! the time-domain solver integrates), so the linear path checks the nonlinear one and not a second
//! model. State `x = [q, q̇, z, θ_seat, ω_seat]`, input `u = [a_x, a_y, a_z, α_roll, α_pitch, α_yaw]`
//! (seat translational acceleration in m/s², angular acceleration in rad/s²); the seat's angles and rates
//! are states so that a seat rotation also tilts gravity. Outputs are the channels of
//! [`OutputLayout`]. Shear anchors are held (no slip at small amplitude).

use super::dynamics::{BaseMotion, Dynamics, Workspace};
use super::state::{OutputLayout, State};
use crate::math::{Mat3, Vec3};
use crate::model::Model;
use nalgebra::{Complex, DMatrix, DVector};

/// The seat axes in input order.
pub const INPUT_AXES: [&str; 6] = ["x", "y", "z", "roll", "pitch", "yaw"];

/// `ẋ = A x + B u`, `y = C x + D u` about an equilibrium.
#[derive(Clone, Debug)]
pub struct LinearModel {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub d: DMatrix<f64>,
    pub layout: OutputLayout,
}

struct Evaluator {
    dynamics: Dynamics<f64>,
    ws: Workspace<f64>,
    surfaces: Vec<Option<usize>>,
    anchors: Vec<Vec3<f64>>,
    n: usize,
    n_controllers: usize,
    gravity_mps2: f64,
}

impl Evaluator {
    fn eval(&mut self, x: &DVector<f64>, u: &[f64; 6]) -> (DVector<f64>, DVector<f64>) {
        let (n, n_controllers) = (self.n, self.n_controllers);
        let q = &x.as_slice()[..n];
        let qd = &x.as_slice()[n..2 * n];
        let z = &x.as_slice()[2 * n..2 * n + n_controllers];
        let th = &x.as_slice()[2 * n + n_controllers..2 * n + n_controllers + 3];
        let om = &x.as_slice()[2 * n + n_controllers + 3..];
        let r = Mat3::rotation(Vec3::new(0.0, 0.0, 1.0), th[2])
            .mul_mat(&Mat3::rotation(Vec3::new(0.0, 1.0, 0.0), th[1]))
            .mul_mat(&Mat3::rotation(Vec3::new(1.0, 0.0, 0.0), th[0]));
        let base = BaseMotion {
            accel_mps2: Vec3::new(u[0], u[1], u[2]),
            ang_vel_radps: Vec3::new(om[0], om[1], om[2]),
            ang_acc_radps2: Vec3::new(u[3], u[4], u[5]),
            gravity_mps2: r.tr_mul_vec(Vec3::new(0.0, 0.0, -self.gravity_mps2)),
        };
        let mut zd = vec![0.0; n_controllers];
        let mut anchors = self.anchors.clone();
        self.dynamics.derivative(&mut self.ws, q, qd, z, &mut anchors, &base, false, &mut zd);
        let mut xdot = DVector::zeros(x.len());
        xdot.as_mut_slice()[..n].copy_from_slice(qd);
        xdot.as_mut_slice()[n..2 * n].copy_from_slice(&self.ws.qdd);
        xdot.as_mut_slice()[2 * n..2 * n + n_controllers].copy_from_slice(&zd);
        xdot.as_mut_slice()[2 * n + n_controllers..2 * n + n_controllers + 3].copy_from_slice(om);
        xdot.as_mut_slice()[2 * n + n_controllers + 3..].copy_from_slice(&u[3..]);
        let mut frame = [Vec::new()];
        self.dynamics.write_frames(&self.ws, qd, &base, &self.surfaces, &mut frame);
        let [frame] = frame;
        (xdot, DVector::from_vec(frame))
    }
}

/// Linearises `model` about the equilibrium `state`.
pub fn linearise(model: &Model, state: &State<f64>) -> LinearModel {
    let dynamics = Dynamics::<f64>::new(model);
    let ws = Workspace::new(&dynamics);
    let surfaces = dynamics.contact_surfaces();
    let n = model.dof_count();
    let n_controllers = model.controllers.len();
    let mut ev = Evaluator {
        dynamics,
        ws,
        surfaces,
        anchors: state.anchors.clone(),
        n,
        n_controllers,
        gravity_mps2: model.gravity_mps2,
    };
    let nx = 2 * n + n_controllers + 6;
    let mut x0 = DVector::zeros(nx);
    x0.as_mut_slice()[..n].copy_from_slice(&state.q);
    x0.as_mut_slice()[n..2 * n].copy_from_slice(&state.qd);
    x0.as_mut_slice()[2 * n..2 * n + n_controllers].copy_from_slice(&state.z);
    let u0 = [0.0; 6];
    let (_, y0) = ev.eval(&x0, &u0);
    let ny = y0.len();
    let mut a = DMatrix::zeros(nx, nx);
    let mut c = DMatrix::zeros(ny, nx);
    for j in 0..nx {
        let h = 1e-6 * x0[j].abs().max(1e-2);
        let (mut xp, mut xm) = (x0.clone(), x0.clone());
        xp[j] += h;
        xm[j] -= h;
        let (fp, yp) = ev.eval(&xp, &u0);
        let (fm, ym) = ev.eval(&xm, &u0);
        a.set_column(j, &((fp - fm) / (2.0 * h)));
        c.set_column(j, &((yp - ym) / (2.0 * h)));
    }
    let mut b = DMatrix::zeros(nx, 6);
    let mut d = DMatrix::zeros(ny, 6);
    for j in 0..6 {
        let h = 1e-4;
        let (mut up, mut um) = (u0, u0);
        up[j] += h;
        um[j] -= h;
        let (fp, yp) = ev.eval(&x0, &up);
        let (fm, ym) = ev.eval(&x0, &um);
        b.set_column(j, &((fp - fm) / (2.0 * h)));
        d.set_column(j, &((yp - ym) / (2.0 * h)));
    }
    LinearModel { a, b, c, d, layout: OutputLayout::new(model) }
}

impl LinearModel {
    /// Complex frequency response `H(f)` of the output channels `outputs` to seat input axis `input`
    /// (index into [`INPUT_AXES`]) at each frequency (Hz): output units per input unit (m/s² per m/s² is
    /// a transmissibility, N per m/s² an apparent mass in kg).
    ///
    /// A is reduced once to upper Hessenberg form H = QᵀAQ (orthogonal, so backward stable), and each
    /// frequency solves (jωI − H) y = Qᵀb in O(n²) by elimination along the subdiagonal with partial
    /// pivoting (Laub 1981, "Efficient multivariable frequency response computations", IEEE TAC 26).
    pub fn frequency_response(&self, freqs_hz: &[f64], input: usize, outputs: &[usize]) -> Vec<Vec<Complex<f64>>> {
        let nx = self.a.nrows();
        let (q, h) = self.a.clone().hessenberg().unpack();
        let bq = q.transpose() * self.b.column(input);
        let cq: Vec<Vec<f64>> = outputs.iter().map(|&o| (self.c.row(o) * &q).iter().copied().collect()).collect();
        let mut m = vec![Complex::new(0.0, 0.0); nx * nx];
        let mut y = vec![Complex::new(0.0, 0.0); nx];
        freqs_hz
            .iter()
            .map(|&f| {
                let w = 2.0 * std::f64::consts::PI * f;
                for i in 0..nx {
                    for j in 0..nx {
                        m[i * nx + j] = Complex::new(-h[(i, j)], if i == j { w } else { 0.0 });
                    }
                    y[i] = Complex::new(bq[i], 0.0);
                }
                solve_hessenberg(&mut m, &mut y, nx);
                outputs
                    .iter()
                    .zip(&cq)
                    .map(|(&o, row)| {
                        let mut g = Complex::new(self.d[(o, input)], 0.0);
                        for j in 0..nx {
                            g += y[j] * row[j];
                        }
                        g
                    })
                    .collect()
            })
            .collect()
    }

    /// Refuses a time step above [`LinearModel::stability_limit_s`].
    pub fn check_time_step(&self, time_step_s: f64) -> Result<(), crate::model::ModelError> {
        if !(time_step_s.is_finite() && time_step_s > 0.0) {
            return Err(crate::model::ModelError::InvalidTimeStep { value: time_step_s });
        }
        let (limit, max_eigenvalue) = self.stability_limit_s();
        if time_step_s > limit {
            return Err(crate::model::ModelError::TimeStepAboveStabilityLimit {
                value: time_step_s,
                limit,
                max_eigenvalue,
            });
        }
        Ok(())
    }

    /// Eigenvalues of `A` (1/s).
    pub fn eigenvalues(&self) -> Vec<Complex<f64>> {
        self.a.clone().complex_eigenvalues().iter().copied().collect()
    }

    /// The largest RK4 step (s) for which every mode of `A` stays inside the stability region, taken
    /// as the disc |λ·h| ≤ 2.78 (the region's extent on the negative real axis; it reaches 2.83 on the
    /// imaginary axis), together with the largest eigenvalue modulus.
    pub fn stability_limit_s(&self) -> (f64, f64) {
        let max = self.eigenvalues().iter().map(|l| l.norm()).fold(0.0, f64::max);
        (2.78 / max, max)
    }
}

/// Solves the upper Hessenberg system `m` (row-major, n × n) in place, `y` the right-hand side on
/// entry and the solution on return: Gaussian elimination of each subdiagonal entry with partial
/// pivoting between the two rows it touches, then back substitution.
fn solve_hessenberg(m: &mut [Complex<f64>], y: &mut [Complex<f64>], n: usize) {
    for k in 0..n.saturating_sub(1) {
        if m[(k + 1) * n + k].norm() > m[k * n + k].norm() {
            for j in k..n {
                m.swap(k * n + j, (k + 1) * n + j);
            }
            y.swap(k, k + 1);
        }
        let pivot = m[k * n + k];
        assert!(pivot.norm() > 0.0, "jωI − A is singular: the model has an undamped mode at this frequency");
        let l = m[(k + 1) * n + k] / pivot;
        if l.norm() != 0.0 {
            for j in k..n {
                let v = m[k * n + j];
                m[(k + 1) * n + j] -= l * v;
            }
            let v = y[k];
            y[k + 1] -= l * v;
        }
    }
    for i in (0..n).rev() {
        let mut acc = y[i];
        for j in i + 1..n {
            acc -= m[i * n + j] * y[j];
        }
        let pivot = m[i * n + i];
        assert!(pivot.norm() > 0.0, "jωI − A is singular: the model has an undamped mode at this frequency");
        y[i] = acc / pivot;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Hessenberg solve against a dense LU solve of (jωI − A) x = b for a full, non-symmetric A.
    #[test]
    fn the_hessenberg_frequency_response_matches_a_dense_solve() {
        let n = 9;
        let a = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0 - if i == j { 12.0 } else { 0.0 });
        let b = DMatrix::from_fn(n, 6, |i, j| ((i + 2 * j) % 5) as f64 - 2.0);
        let c = DMatrix::from_fn(4, n, |i, j| ((3 * i + j) % 7) as f64 - 3.0);
        let d = DMatrix::from_fn(4, 6, |i, j| (i + j) as f64 * 0.1);
        let layout = OutputLayout { channels: Vec::new() };
        let model = LinearModel { a: a.clone(), b: b.clone(), c: c.clone(), d: d.clone(), layout };
        let freqs = [0.1, 1.0, 3.3, 20.0];
        let h = model.frequency_response(&freqs, 2, &[0, 3]);
        for (k, f) in freqs.iter().enumerate() {
            let w = 2.0 * std::f64::consts::PI * f;
            let m = DMatrix::from_fn(n, n, |i, j| Complex::new(-a[(i, j)], if i == j { w } else { 0.0 }));
            let x = m.lu().solve(&b.column(2).map(|v| Complex::new(v, 0.0))).unwrap();
            for (col, &o) in [0usize, 3].iter().enumerate() {
                let mut expect = Complex::new(d[(o, 2)], 0.0);
                for j in 0..n {
                    expect += x[j] * c[(o, j)];
                }
                assert!(
                    (h[k][col] - expect).norm() < 1e-12 * expect.norm().max(1.0),
                    "{f} Hz: {} vs {expect}",
                    h[k][col]
                );
            }
        }
    }
}
