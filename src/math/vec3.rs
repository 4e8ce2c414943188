//! 3-vectors and 3×3 matrices over any [`Real`], written out by hand so that the CPU stepper and the
//! WGSL kernel perform the same operations in the same order.

use super::Real;
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// A 3-vector (a position in m, a velocity in m/s, a force in N, …: the unit is in the variable name).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vec3<T>(pub [T; 3]);

impl<T: Real> Vec3<T> {
    #[inline]
    pub fn new(x: T, y: T, z: T) -> Self {
        Vec3([x, y, z])
    }
    #[inline]
    pub fn zero() -> Self {
        Vec3([T::zero(); 3])
    }
    pub fn from_f64(v: [f64; 3]) -> Self {
        Vec3([T::from_f64(v[0]), T::from_f64(v[1]), T::from_f64(v[2])])
    }
    /// Lane 0 as f64 (the value of a one-lane vector).
    pub fn to_f64(self) -> [f64; 3] {
        self.lane(0)
    }
    /// The vector of lane `i`.
    pub fn lane(self, i: usize) -> [f64; 3] {
        [self.0[0].lane(i), self.0[1].lane(i), self.0[2].lane(i)]
    }
    /// One vector per lane.
    pub fn from_lanes(values: &[[f64; 3]]) -> Self {
        Vec3(std::array::from_fn(|k| T::from_lanes(&values.iter().map(|v| v[k]).collect::<Vec<_>>())))
    }
    #[inline]
    pub fn x(self) -> T {
        self.0[0]
    }
    #[inline]
    pub fn y(self) -> T {
        self.0[1]
    }
    #[inline]
    pub fn z(self) -> T {
        self.0[2]
    }
    #[inline]
    pub fn dot(self, o: Self) -> T {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }
    #[inline]
    pub fn cross(self, o: Self) -> Self {
        let [a0, a1, a2] = self.0;
        let [b0, b1, b2] = o.0;
        Vec3([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
    }
    #[inline]
    pub fn scale(self, s: T) -> Self {
        Vec3([self.0[0] * s, self.0[1] * s, self.0[2] * s])
    }
    #[inline]
    pub fn norm(self) -> T {
        self.dot(self).sqrt()
    }
    /// This vector over its length.
    #[inline]
    pub fn normalized(self) -> Self {
        self.scale(T::one() / self.norm())
    }
}

impl<T: Real> Add for Vec3<T> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Vec3([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}
impl<T: Real> Sub for Vec3<T> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Vec3([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}
impl<T: Real> Neg for Vec3<T> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Vec3([-self.0[0], -self.0[1], -self.0[2]])
    }
}
impl<T: Real> AddAssign for Vec3<T> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<T: Real> SubAssign for Vec3<T> {
    #[inline]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

/// A 3×3 matrix, row-major: `m.0[row][col]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Mat3<T>(pub [[T; 3]; 3]);

impl<T: Real> Mat3<T> {
    pub fn identity() -> Self {
        let (o, z) = (T::one(), T::zero());
        Mat3([[o, z, z], [z, o, z], [z, z, o]])
    }
    pub fn zero() -> Self {
        Mat3([[T::zero(); 3]; 3])
    }
    pub fn from_f64(m: [[f64; 3]; 3]) -> Self {
        Mat3(m.map(|row| row.map(T::from_f64)))
    }
    pub fn to_f64(self) -> [[f64; 3]; 3] {
        self.0.map(|row| row.map(|v| v.lane(0)))
    }
    /// One matrix per lane.
    pub fn from_lanes(values: &[[[f64; 3]; 3]]) -> Self {
        Mat3(std::array::from_fn(|i| {
            std::array::from_fn(|j| T::from_lanes(&values.iter().map(|m| m[i][j]).collect::<Vec<_>>()))
        }))
    }
    pub fn diagonal(d: [T; 3]) -> Self {
        let z = T::zero();
        Mat3([[d[0], z, z], [z, d[1], z], [z, z, d[2]]])
    }
    /// The cross-product matrix: `skew(a) * b == a × b`.
    pub fn skew(a: Vec3<T>) -> Self {
        let [x, y, z] = a.0;
        let o = T::zero();
        Mat3([[o, -z, y], [z, o, -x], [-y, x, o]])
    }
    /// Rotation by `angle_rad` about the unit `axis` (Rodrigues): maps child coordinates to parent
    /// coordinates for a child frame turned by `angle_rad` about `axis` relative to its parent.
    pub fn rotation(axis: Vec3<T>, angle_rad: T) -> Self {
        let (s, c) = angle_rad.sin_cos();
        let t = T::one() - c;
        let [x, y, z] = axis.0;
        Mat3([
            [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
            [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
            [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
        ])
    }
    #[inline]
    pub fn mul_vec(&self, v: Vec3<T>) -> Vec3<T> {
        let m = &self.0;
        Vec3([
            m[0][0] * v.0[0] + m[0][1] * v.0[1] + m[0][2] * v.0[2],
            m[1][0] * v.0[0] + m[1][1] * v.0[1] + m[1][2] * v.0[2],
            m[2][0] * v.0[0] + m[2][1] * v.0[1] + m[2][2] * v.0[2],
        ])
    }
    /// `selfᵀ · v`.
    #[inline]
    pub fn tr_mul_vec(&self, v: Vec3<T>) -> Vec3<T> {
        let m = &self.0;
        Vec3([
            m[0][0] * v.0[0] + m[1][0] * v.0[1] + m[2][0] * v.0[2],
            m[0][1] * v.0[0] + m[1][1] * v.0[1] + m[2][1] * v.0[2],
            m[0][2] * v.0[0] + m[1][2] * v.0[1] + m[2][2] * v.0[2],
        ])
    }
    pub fn mul_mat(&self, o: &Self) -> Self {
        let mut r = Self::zero();
        for i in 0..3 {
            for j in 0..3 {
                r.0[i][j] = self.0[i][0] * o.0[0][j] + self.0[i][1] * o.0[1][j] + self.0[i][2] * o.0[2][j];
            }
        }
        r
    }
    pub fn transpose(&self) -> Self {
        let m = &self.0;
        Mat3([[m[0][0], m[1][0], m[2][0]], [m[0][1], m[1][1], m[2][1]], [m[0][2], m[1][2], m[2][2]]])
    }
    /// Roll, pitch, yaw (rad) of this rotation read as `Rz(yaw)·Ry(pitch)·Rx(roll)` (ZYX Cardan angles).
    pub fn roll_pitch_yaw(&self) -> [T; 3] {
        let m = &self.0;
        let pitch = (-m[2][0]).max(-T::one()).min(T::one()).asin();
        let roll = m[2][1].atan2(m[2][2]);
        let yaw = m[1][0].atan2(m[0][0]);
        [roll, pitch, yaw]
    }
}

impl<T: Real> Mul for Mat3<T> {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        self.mul_mat(&o)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_about_z_turns_x_into_y() {
        let r = Mat3::<f64>::rotation(Vec3::new(0.0, 0.0, 1.0), std::f64::consts::FRAC_PI_2);
        let v = r.mul_vec(Vec3::new(1.0, 0.0, 0.0));
        assert!((v.0[0]).abs() < 1e-15 && (v.0[1] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn roll_pitch_yaw_inverts_zyx_composition() {
        let (roll, pitch, yaw) = (0.1, -0.2, 0.3);
        let rz = Mat3::<f64>::rotation(Vec3::new(0.0, 0.0, 1.0), yaw);
        let ry = Mat3::<f64>::rotation(Vec3::new(0.0, 1.0, 0.0), pitch);
        let rx = Mat3::<f64>::rotation(Vec3::new(1.0, 0.0, 0.0), roll);
        let [r, p, y] = (rz * ry * rx).roll_pitch_yaw();
        assert!((r - roll).abs() < 1e-12 && (p - pitch).abs() < 1e-12 && (y - yaw).abs() < 1e-12);
    }
}
