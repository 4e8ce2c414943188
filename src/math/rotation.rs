//! The rotation `E` (parent → child coordinates) of a revolute joint, and the products with it that the
//! tree recursions need. Most of the occupant's joints turn about a coordinate axis of their parent
//! (a spherical joint is three of them), where `E` mixes only the two other coordinates: a product
//! then takes a third of the general one's flops (Featherstone 2008, §4.5: "exploit the sparsity of
//! the joint's transform"). Any other axis keeps the full matrix.

use super::{Mat3, Real, Vec3};

/// What a spatial transform needs of its rotation `E`.
pub trait Rotation<T: Real> {
    /// `E · v`.
    fn apply(&self, v: Vec3<T>) -> Vec3<T>;
    /// `Eᵀ · v`.
    fn apply_transpose(&self, v: Vec3<T>) -> Vec3<T>;
    /// `Eᵀ · m · E`.
    fn congruence(&self, m: &Mat3<T>) -> Mat3<T>;
}

impl<T: Real> Rotation<T> for Mat3<T> {
    #[inline]
    fn apply(&self, v: Vec3<T>) -> Vec3<T> {
        self.mul_vec(v)
    }
    #[inline]
    fn apply_transpose(&self, v: Vec3<T>) -> Vec3<T> {
        self.tr_mul_vec(v)
    }
    #[inline]
    fn congruence(&self, m: &Mat3<T>) -> Mat3<T> {
        self.transpose().mul_mat(&m.mul_mat(self))
    }
}

/// `E = R(axis, q)ᵀ` of a revolute joint turned by `q` (rad) about its unit `axis`.
#[derive(Clone, Copy, Debug)]
pub enum JointRotation<T> {
    /// About coordinate axis `axis` (0, 1, 2 for x, y, z) of the parent: `cos q` and `sin q`.
    Coordinate { axis: usize, cos: T, sin: T },
    /// About any other axis: the matrix.
    General(Mat3<T>),
}

impl<T: Real> Default for JointRotation<T> {
    fn default() -> Self {
        JointRotation::identity()
    }
}

impl<T: Real> JointRotation<T> {
    pub fn identity() -> Self {
        JointRotation::Coordinate { axis: 0, cos: T::one(), sin: T::zero() }
    }

    /// The joint's `E` at angle `q_rad` about `axis`, which is coordinate axis `coordinate` of the
    /// parent when that is `Some` (the caller checks it; `axis` is then not read).
    #[inline]
    pub fn new(coordinate: Option<usize>, axis: Vec3<T>, q_rad: T) -> Self {
        match coordinate {
            Some(k) => {
                let (sin, cos) = q_rad.sin_cos();
                JointRotation::Coordinate { axis: k, cos, sin }
            }
            None => JointRotation::General(Mat3::rotation(axis, q_rad).transpose()),
        }
    }

    /// The child's orientation `parent · Eᵀ` (child → seat coordinates) from its parent's.
    #[inline]
    pub fn child_orientation(&self, parent: &Mat3<T>) -> Mat3<T> {
        match *self {
            JointRotation::Coordinate { axis, cos, sin } => {
                let (i, j) = others(axis);
                let mut m = *parent;
                for row in &mut m.0 {
                    let (a, b) = (row[i], row[j]);
                    row[i] = cos * a + sin * b;
                    row[j] = cos * b - sin * a;
                }
                m
            }
            JointRotation::General(e) => parent.mul_mat(&e.transpose()),
        }
    }
}

/// The two coordinates a rotation about `axis` mixes, in right-handed order.
#[inline]
fn others(axis: usize) -> (usize, usize) {
    ((axis + 1) % 3, (axis + 2) % 3)
}

impl<T: Real> Rotation<T> for JointRotation<T> {
    #[inline]
    fn apply(&self, v: Vec3<T>) -> Vec3<T> {
        match *self {
            JointRotation::Coordinate { axis, cos, sin } => {
                let (i, j) = others(axis);
                let mut out = v;
                out.0[i] = cos * v.0[i] + sin * v.0[j];
                out.0[j] = cos * v.0[j] - sin * v.0[i];
                out
            }
            JointRotation::General(e) => e.mul_vec(v),
        }
    }

    #[inline]
    fn apply_transpose(&self, v: Vec3<T>) -> Vec3<T> {
        match *self {
            JointRotation::Coordinate { axis, cos, sin } => {
                let (i, j) = others(axis);
                let mut out = v;
                out.0[i] = cos * v.0[i] - sin * v.0[j];
                out.0[j] = sin * v.0[i] + cos * v.0[j];
                out
            }
            JointRotation::General(e) => e.tr_mul_vec(v),
        }
    }

    #[inline]
    fn congruence(&self, m: &Mat3<T>) -> Mat3<T> {
        match *self {
            JointRotation::Coordinate { axis, cos, sin } => {
                let (i, j) = others(axis);
                // Eᵀ·m mixes rows i and j, then (Eᵀ·m)·E mixes columns i and j the same way.
                let mut p = *m;
                for col in 0..3 {
                    let (a, b) = (m.0[i][col], m.0[j][col]);
                    p.0[i][col] = cos * a - sin * b;
                    p.0[j][col] = sin * a + cos * b;
                }
                for row in &mut p.0 {
                    let (a, b) = (row[i], row[j]);
                    row[i] = cos * a - sin * b;
                    row[j] = sin * a + cos * b;
                }
                p
            }
            JointRotation::General(e) => e.congruence(m),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// About each coordinate axis, every product equals the same product with the full matrix
    /// `Mat3::rotation(axis, q)ᵀ` (Rodrigues).
    #[test]
    fn coordinate_rotations_match_the_full_matrix() {
        let m = Mat3::<f64>::from_f64([[0.3, -0.1, 0.25], [0.7, 0.2, -0.4], [0.05, 0.9, -0.6]]);
        let v = Vec3::new(0.2, -1.3, 0.7);
        for axis in 0..3 {
            let mut unit = [0.0; 3];
            unit[axis] = 1.0;
            let q = 0.83;
            let fast = JointRotation::new(Some(axis), Vec3::from_f64(unit), q);
            let full = JointRotation::new(None, Vec3::from_f64(unit), q);
            let close = |a: Vec3<f64>, b: Vec3<f64>| (0..3).all(|k| (a.0[k] - b.0[k]).abs() < 1e-14);
            assert!(close(fast.apply(v), full.apply(v)), "axis {axis}");
            assert!(close(fast.apply_transpose(v), full.apply_transpose(v)), "axis {axis}");
            let (a, b) = (fast.congruence(&m), full.congruence(&m));
            let (c, d) = (fast.child_orientation(&m), full.child_orientation(&m));
            for r in 0..3 {
                assert!(close(Vec3(a.0[r]), Vec3(b.0[r])), "axis {axis}: {a:?} vs {b:?}");
                assert!(close(Vec3(c.0[r]), Vec3(d.0[r])), "axis {axis}: {c:?} vs {d:?}");
            }
        }
    }
}
