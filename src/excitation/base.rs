//! The seat frame's motion at one instant, as the steppers read it.

use crate::math::{Real, Vec3};

/// The seat frame's motion at one instant, in seat axes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BaseMotion<T> {
    /// Acceleration of the seat frame origin in space, gravity excluded (m/s²).
    pub accel_mps2: Vec3<T>,
    /// Angular velocity of the seat in space (rad/s).
    pub ang_vel_radps: Vec3<T>,
    /// Angular acceleration of the seat in space (rad/s²).
    pub ang_acc_radps2: Vec3<T>,
    /// Gravitational acceleration expressed in seat axes (m/s²): `(0, 0, −9.81)` for a level seat.
    pub gravity_mps2: Vec3<T>,
    /// Displacement (m) and velocity (m/s) of a stationary floor relative to the seat, in seat axes: the
    /// seat's translation from its start reversed (`model::Feet::Stationary`; unused by a footrest that
    /// moves with the seat).
    pub floor_offset_m: Vec3<T>,
    pub floor_velocity_mps: Vec3<T>,
}

impl BaseMotion<f64> {
    /// The same motion in every lane of `T`.
    pub fn cast<T: Real>(&self) -> BaseMotion<T> {
        BaseMotion {
            accel_mps2: Vec3::from_f64(self.accel_mps2.0),
            ang_vel_radps: Vec3::from_f64(self.ang_vel_radps.0),
            ang_acc_radps2: Vec3::from_f64(self.ang_acc_radps2.0),
            gravity_mps2: Vec3::from_f64(self.gravity_mps2.0),
            floor_offset_m: Vec3::from_f64(self.floor_offset_m.0),
            floor_velocity_mps: Vec3::from_f64(self.floor_velocity_mps.0),
        }
    }

    /// The motion at `n + theta` steps (`theta` in 0..1) of the samples `base` (one per step):
    /// 4-point Lagrange interpolation (error O(h⁴): 0.15 % of a 20 Hz component at a 4 ms step),
    /// the nodes shifted inwards at the ends of the record.
    pub fn interpolate(base: &[Self], n: usize, theta: f64) -> Self {
        if base.len() < 4 {
            return base[n].lerp(&base[(n + 1).min(base.len() - 1)], theta);
        }
        let start = n.saturating_sub(1).min(base.len() - 4);
        // σ from the second node, `start + 1`.
        let w = crate::math::lagrange::cubic_weights((n - start) as f64 + theta - 1.0);
        Self::combine([&base[start], &base[start + 1], &base[start + 2], &base[start + 3]], w)
    }
}

impl<T: Real> BaseMotion<T> {
    /// A level seat at rest under gravity `g_mps2`.
    pub fn at_rest(g_mps2: f64) -> Self {
        BaseMotion { gravity_mps2: Vec3::from_f64([0.0, 0.0, -g_mps2]), ..Default::default() }
    }

    /// The seat input as recorded beside each frame: acceleration x, y, z (m/s²) and angular
    /// acceleration roll, pitch, yaw (rad/s²).
    pub fn input_row(&self) -> [f64; 6] {
        let (a, w) = (self.accel_mps2.to_f64(), self.ang_acc_radps2.to_f64());
        [a[0], a[1], a[2], w[0], w[1], w[2]]
    }

    /// The samples' weighted sum `Σ w_k b_k` (an interpolation when the weights sum to 1).
    pub fn combine(samples: [&Self; 4], weights: [f64; 4]) -> Self {
        let sum = |f: &dyn Fn(&Self) -> Vec3<T>| {
            (0..4).fold(Vec3::zero(), |acc, k| acc + f(samples[k]).scale(T::from_f64(weights[k])))
        };
        BaseMotion {
            accel_mps2: sum(&|b| b.accel_mps2),
            ang_vel_radps: sum(&|b| b.ang_vel_radps),
            ang_acc_radps2: sum(&|b| b.ang_acc_radps2),
            gravity_mps2: sum(&|b| b.gravity_mps2),
            floor_offset_m: sum(&|b| b.floor_offset_m),
            floor_velocity_mps: sum(&|b| b.floor_velocity_mps),
        }
    }

    /// Linear interpolation between two samples (`s` in 0..1), used for the RK4 half steps.
    pub fn lerp(&self, o: &Self, s: T) -> Self {
        let l = |a: Vec3<T>, b: Vec3<T>| a + (b - a).scale(s);
        BaseMotion {
            accel_mps2: l(self.accel_mps2, o.accel_mps2),
            ang_vel_radps: l(self.ang_vel_radps, o.ang_vel_radps),
            ang_acc_radps2: l(self.ang_acc_radps2, o.ang_acc_radps2),
            gravity_mps2: l(self.gravity_mps2, o.gravity_mps2),
            floor_offset_m: l(self.floor_offset_m, o.floor_offset_m),
            floor_velocity_mps: l(self.floor_velocity_mps, o.floor_velocity_mps),
        }
    }
}
