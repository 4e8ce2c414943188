//! The rotation `E` (parent → child coordinates) of a revolute joint, and the products with it that the
//! tree recursions need. Most of the occupant's joints turn about a coordinate axis of their parent
//! (a spherical joint is three of them), where `E` mixes only the two other coordinates: a product
//! then takes a third of the general one's flops (Featherstone 2008, §4.5: "exploit the sparsity of
//! the joint's transform"). Any other axis keeps the full matrix.

use super::{Mat3, Real, Vec3};

/// Runs `body(i, j)` with the two coordinates a rotation about `axis` mixes (right-handed order) as
/// constants in each arm, so that the lanes' arrays are indexed at compile time.
macro_rules! by_axis {
    ($axis:expr, |$i:ident, $j:ident| $body:expr) => {
        match $axis {
            0 => {
                const $i: usize = 1;
                const $j: usize = 2;
                $body
            }
            1 => {
                const $i: usize = 2;
                const $j: usize = 0;
                $body
            }
            _ => {
                const $i: usize = 0;
                const $j: usize = 1;
                $body
            }
        }
    };
}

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
            JointRotation::Coordinate { axis, cos, sin } => by_axis!(axis, |I, J| {
                let mut m = *parent;
                for row in &mut m.0 {
                    let (a, b) = (row[I], row[J]);
                    row[I] = cos * a + sin * b;
                    row[J] = cos * b - sin * a;
                }
                m
            }),
            JointRotation::General(e) => parent.mul_mat(&e.transpose()),
        }
    }
}

impl<T: Real> Rotation<T> for JointRotation<T> {
    #[inline]
    fn apply(&self, v: Vec3<T>) -> Vec3<T> {
        match *self {
            JointRotation::Coordinate { axis, cos, sin } => by_axis!(axis, |I, J| {
                let mut out = v;
                out.0[I] = cos * v.0[I] + sin * v.0[J];
                out.0[J] = cos * v.0[J] - sin * v.0[I];
                out
            }),
            JointRotation::General(e) => e.mul_vec(v),
        }
    }

    #[inline]
    fn apply_transpose(&self, v: Vec3<T>) -> Vec3<T> {
        match *self {
            JointRotation::Coordinate { axis, cos, sin } => by_axis!(axis, |I, J| {
                let mut out = v;
                out.0[I] = cos * v.0[I] - sin * v.0[J];
                out.0[J] = sin * v.0[I] + cos * v.0[J];
                out
            }),
            JointRotation::General(e) => e.tr_mul_vec(v),
        }
    }

    #[inline]
    fn congruence(&self, m: &Mat3<T>) -> Mat3<T> {
        match *self {
            // Eᵀ·m mixes rows I and J, then (Eᵀ·m)·E mixes columns I and J the same way.
            JointRotation::Coordinate { axis, cos, sin } => by_axis!(axis, |I, J| {
                let mut p = *m;
                for col in 0..3 {
                    let (a, b) = (m.0[I][col], m.0[J][col]);
                    p.0[I][col] = cos * a - sin * b;
                    p.0[J][col] = sin * a + cos * b;
                }
                for row in &mut p.0 {
                    let (a, b) = (row[I], row[J]);
                    row[I] = cos * a - sin * b;
                    row[J] = sin * a + cos * b;
                }
                p
            }),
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
