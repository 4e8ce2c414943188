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
    nc: usize,
    gravity_mps2: f64,
}

impl Evaluator {
    fn eval(&mut self, x: &DVector<f64>, u: &[f64; 6]) -> (DVector<f64>, DVector<f64>) {
        let (n, nc) = (self.n, self.nc);
        let q = &x.as_slice()[..n];
        let qd = &x.as_slice()[n..2 * n];
        let z = &x.as_slice()[2 * n..2 * n + nc];
        let th = &x.as_slice()[2 * n + nc..2 * n + nc + 3];
        let om = &x.as_slice()[2 * n + nc + 3..];
        let r = Mat3::rotation(Vec3::new(0.0, 0.0, 1.0), th[2])
            .mul_mat(&Mat3::rotation(Vec3::new(0.0, 1.0, 0.0), th[1]))
            .mul_mat(&Mat3::rotation(Vec3::new(1.0, 0.0, 0.0), th[0]));
        let base = BaseMotion {
            accel_mps2: Vec3::new(u[0], u[1], u[2]),
            ang_vel_radps: Vec3::new(om[0], om[1], om[2]),
            ang_acc_radps2: Vec3::new(u[3], u[4], u[5]),
            gravity_mps2: r.tr_mul_vec(Vec3::new(0.0, 0.0, -self.gravity_mps2)),
        };
        let mut zd = vec![0.0; nc];
        let mut anchors = self.anchors.clone();
        self.dynamics.derivative(&mut self.ws, q, qd, z, &mut anchors, &base, false, &mut zd);
        let mut xdot = DVector::zeros(x.len());
        xdot.as_mut_slice()[..n].copy_from_slice(qd);
        xdot.as_mut_slice()[n..2 * n].copy_from_slice(&self.ws.qdd);
        xdot.as_mut_slice()[2 * n..2 * n + nc].copy_from_slice(&zd);
        xdot.as_mut_slice()[2 * n + nc..2 * n + nc + 3].copy_from_slice(om);
        xdot.as_mut_slice()[2 * n + nc + 3..].copy_from_slice(&u[3..]);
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
    let nc = model.controllers.len();
    let mut ev =
        Evaluator { dynamics, ws, surfaces, anchors: state.anchors.clone(), n, nc, gravity_mps2: model.gravity_mps2 };
    let nx = 2 * n + nc + 6;
    let mut x0 = DVector::zeros(nx);
    x0.as_mut_slice()[..n].copy_from_slice(&state.q);
    x0.as_mut_slice()[n..2 * n].copy_from_slice(&state.qd);
    x0.as_mut_slice()[2 * n..2 * n + nc].copy_from_slice(&state.z);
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
    pub fn frequency_response(&self, freqs_hz: &[f64], input: usize, outputs: &[usize]) -> Vec<Vec<Complex<f64>>> {
        let nx = self.a.nrows();
        let a_c = self.a.map(|v| Complex::new(-v, 0.0));
        let b_c = self.b.column(input).map(|v| Complex::new(v, 0.0));
        freqs_hz
            .iter()
            .map(|&f| {
                let w = 2.0 * std::f64::consts::PI * f;
                let mut m = a_c.clone();
                for i in 0..nx {
                    m[(i, i)] += Complex::new(0.0, w);
                }
                let x =
                    m.lu().solve(&b_c).expect("jωI − A is singular: the model has an undamped mode at this frequency");
                outputs
                    .iter()
                    .map(|&o| {
                        let mut h = Complex::new(self.d[(o, input)], 0.0);
                        for j in 0..nx {
                            h += x[j] * self.c[(o, j)];
                        }
                        h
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
