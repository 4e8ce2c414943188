//! Spatial (6-D) vectors and inertias after Featherstone, *Rigid Body Dynamics Algorithms* (2008), ch. 2,
//! stored as pairs of 3-vectors and 3×3 blocks so that every product is written out once.
//!
//! Conventions: a motion vector is `(ω, v)` with `v` the velocity of the point at the frame origin; a
//! force vector is `(n, f)` with `n` the moment about the frame origin. A transform from a parent frame to
//! a child frame is `(E, r)`: `E` turns parent coordinates into child coordinates and `r` is the child
//! origin in parent coordinates.

use super::rotation::Rotation;
use super::{Mat3, Real, Vec3};

/// A spatial motion vector: angular part (rad/s or rad/s²) and linear part (m/s or m/s²).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion6<T> {
    pub ang: Vec3<T>,
    pub lin: Vec3<T>,
}

/// A spatial force vector: moment (N·m) about the frame origin and force (N).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force6<T> {
    pub ang: Vec3<T>,
    pub lin: Vec3<T>,
}

impl<T: Real> Motion6<T> {
    pub fn zero() -> Self {
        Motion6 { ang: Vec3::zero(), lin: Vec3::zero() }
    }
    /// `X · m` for the transform `(e, r)` from parent to child.
    #[inline]
    pub fn to_child(self, e: &impl Rotation<T>, r: Vec3<T>) -> Self {
        Motion6 { ang: e.apply(self.ang), lin: e.apply(self.lin - r.cross(self.ang)) }
    }
    /// `X · m` for a pure rotation `e` (`r = 0`).
    #[inline]
    pub fn rotated_to_child(self, e: &impl Rotation<T>) -> Self {
        Motion6 { ang: e.apply(self.ang), lin: e.apply(self.lin) }
    }
    /// `X · m` for a pure translation `r` (`E = 1`).
    #[inline]
    pub fn shifted_to_child(self, r: Vec3<T>) -> Self {
        Motion6 { ang: self.ang, lin: self.lin - r.cross(self.ang) }
    }
    /// The motion cross product `self × m` (Featherstone eq. 2.31).
    #[inline]
    pub fn cross_motion(self, m: Self) -> Self {
        Motion6 { ang: self.ang.cross(m.ang), lin: self.ang.cross(m.lin) + self.lin.cross(m.ang) }
    }
    /// The force cross product `self ×* f` (Featherstone eq. 2.32).
    #[inline]
    pub fn cross_force(self, f: Force6<T>) -> Force6<T> {
        Force6 { ang: self.ang.cross(f.ang) + self.lin.cross(f.lin), lin: self.ang.cross(f.lin) }
    }
    #[inline]
    pub fn plus(self, o: Self) -> Self {
        Motion6 { ang: self.ang + o.ang, lin: self.lin + o.lin }
    }
    #[inline]
    pub fn dot_force(self, f: Force6<T>) -> T {
        self.ang.dot(f.ang) + self.lin.dot(f.lin)
    }
}

impl<T: Real> Force6<T> {
    pub fn zero() -> Self {
        Force6 { ang: Vec3::zero(), lin: Vec3::zero() }
    }
    /// `Xᵀ · f`: a force in child coordinates expressed in the parent frame.
    #[inline]
    pub fn to_parent(self, e: &impl Rotation<T>, r: Vec3<T>) -> Self {
        let lin = e.apply_transpose(self.lin);
        Force6 { ang: e.apply_transpose(self.ang) + r.cross(lin), lin }
    }
    /// `Xᵀ · f` for a pure rotation `e` (`r = 0`).
    #[inline]
    pub fn rotated_to_parent(self, e: &impl Rotation<T>) -> Self {
        Force6 { ang: e.apply_transpose(self.ang), lin: e.apply_transpose(self.lin) }
    }
    /// `Xᵀ · f` for a pure translation `r` (`E = 1`).
    #[inline]
    pub fn shifted_to_parent(self, r: Vec3<T>) -> Self {
        Force6 { ang: self.ang + r.cross(self.lin), lin: self.lin }
    }
    /// The spatial force of a point force `force_n` applied at `point_m` (both in this frame).
    #[inline]
    pub fn from_point_force(point_m: Vec3<T>, force_n: Vec3<T>) -> Self {
        Force6 { ang: point_m.cross(force_n), lin: force_n }
    }
    #[inline]
    pub fn plus(self, o: Self) -> Self {
        Force6 { ang: self.ang + o.ang, lin: self.lin + o.lin }
    }
    #[inline]
    pub fn minus(self, o: Self) -> Self {
        Force6 { ang: self.ang - o.ang, lin: self.lin - o.lin }
    }
    #[inline]
    pub fn scale(self, s: T) -> Self {
        Force6 { ang: self.ang.scale(s), lin: self.lin.scale(s) }
    }
}

/// A symmetric 6×6 (articulated or rigid-body) spatial inertia `[[a, b], [bᵀ, c]]`:
/// `f = (a·ω + b·v, bᵀ·ω + c·v)`. Units: `a` kg·m², `b` kg·m, `c` kg.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ArticulatedInertia<T> {
    pub a: Mat3<T>,
    pub b: Mat3<T>,
    pub c: Mat3<T>,
}

impl<T: Real> ArticulatedInertia<T> {
    /// The spatial inertia of a rigid body of `mass_kg` with centre of mass `com_m` (frame coordinates)
    /// and rotational inertia `inertia_com_kgm2` about its centre of mass (Featherstone eq. 2.63).
    pub fn rigid_body(mass_kg: T, com_m: Vec3<T>, inertia_com_kgm2: Mat3<T>) -> Self {
        let cx = Mat3::skew(com_m);
        let mut a = inertia_com_kgm2;
        let cxcx = cx.mul_mat(&cx);
        for i in 0..3 {
            for j in 0..3 {
                a.0[i][j] -= mass_kg * cxcx.0[i][j];
            }
        }
        let mut b = cx;
        for row in b.0.iter_mut() {
            for v in row.iter_mut() {
                *v *= mass_kg;
            }
        }
        ArticulatedInertia { a, b, c: Mat3::diagonal([mass_kg; 3]) }
    }

    #[inline]
    pub fn mul_motion(&self, m: Motion6<T>) -> Force6<T> {
        Force6 {
            ang: self.a.mul_vec(m.ang) + self.b.mul_vec(m.lin),
            lin: self.b.tr_mul_vec(m.ang) + self.c.mul_vec(m.lin),
        }
    }

    /// `self − u·uᵀ / d` for the 6-vector `u` given as a force (the articulated-body update).
    #[inline]
    pub fn sub_outer(&mut self, u: Force6<T>, inv_d: T) {
        for i in 0..3 {
            let ua = u.ang.0[i] * inv_d;
            let ul = u.lin.0[i] * inv_d;
            for j in 0..3 {
                self.a.0[i][j] -= ua * u.ang.0[j];
                self.b.0[i][j] -= ua * u.lin.0[j];
                self.c.0[i][j] -= ul * u.lin.0[j];
            }
        }
    }

    /// `Xᵀ · self · X`: this inertia, given in the child frame, expressed in the parent frame.
    pub fn to_parent(&self, e: &impl Rotation<T>, r: Vec3<T>) -> Self {
        self.rotated_to_parent(e).shifted_to_parent(r)
    }

    /// The pure-rotation part of [`ArticulatedInertia::to_parent`] (a transform with `r = 0`).
    pub fn rotated_to_parent(&self, e: &impl Rotation<T>) -> Self {
        ArticulatedInertia { a: e.congruence(&self.a), b: e.congruence(&self.b), c: e.congruence(&self.c) }
    }

    /// The pure-translation part of [`ArticulatedInertia::to_parent`] (a transform with `E = 1`):
    /// the inertia about a point `r` behind the frame origin.
    pub fn shifted_to_parent(&self, r: Vec3<T>) -> Self {
        let (a1, b1, c1) = (self.a, self.b, self.c);
        let rx = Mat3::skew(r);
        let b1rx = b1.mul_mat(&rx);
        let rxb1t = rx.mul_mat(&b1.transpose());
        let rxc1 = rx.mul_mat(&c1);
        let rxc1rx = rxc1.mul_mat(&rx);
        let mut a = a1;
        let mut b = b1;
        for i in 0..3 {
            for j in 0..3 {
                a.0[i][j] = a1.0[i][j] - b1rx.0[i][j] + rxb1t.0[i][j] - rxc1rx.0[i][j];
                b.0[i][j] = b1.0[i][j] + rxc1.0[i][j];
            }
        }
        ArticulatedInertia { a, b, c: c1 }
    }

    /// Adds `Xᵀ · self · X` to `parent`, for the transform `(e, r)` with either part possibly the
    /// identity (`None`): the same as `parent.add_assign(&self.to_parent(e, r))` without building the
    /// intermediate inertias.
    #[inline]
    pub fn add_to_parent<R: Rotation<T>>(&self, e: Option<&R>, r: Option<Vec3<T>>, parent: &mut Self) {
        let rotated;
        let source = match e {
            Some(e) => {
                rotated = self.rotated_to_parent(e);
                &rotated
            }
            None => self,
        };
        match r {
            Some(r) => parent.add_assign(&source.shifted_to_parent(r)),
            None => parent.add_assign(source),
        }
    }

    pub fn add_assign(&mut self, o: &Self) {
        for i in 0..3 {
            for j in 0..3 {
                self.a.0[i][j] += o.a.0[i][j];
                self.b.0[i][j] += o.b.0[i][j];
                self.c.0[i][j] += o.c.0[i][j];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Shifting a rigid body's spatial inertia to the parent frame must equal building it directly
    /// from the shifted and rotated centre of mass and inertia (parallel-axis theorem).
    #[test]
    fn inertia_transform_matches_direct_construction() {
        let mass = 2.5;
        let com = Vec3::new(0.1, -0.2, 0.3);
        let ic = Mat3::from_f64([[0.3, 0.01, 0.02], [0.01, 0.2, -0.03], [0.02, -0.03, 0.1]]);
        let child = ArticulatedInertia::<f64>::rigid_body(mass, com, ic);
        let parent_r_child = Mat3::rotation(Vec3::new(0.0, 0.6, 0.8), 0.7);
        let e = parent_r_child.transpose();
        let r = Vec3::new(0.5, 0.4, -0.1);
        let shifted = child.to_parent(&e, r);
        let com_p = r + parent_r_child.mul_vec(com);
        let ic_p = parent_r_child.mul_mat(&ic).mul_mat(&e);
        let direct = ArticulatedInertia::rigid_body(mass, com_p, ic_p);
        for (x, y) in [(shifted.a, direct.a), (shifted.b, direct.b), (shifted.c, direct.c)] {
            for i in 0..3 {
                for j in 0..3 {
                    assert!((x.0[i][j] - y.0[i][j]).abs() < 1e-12, "{x:?} vs {y:?}");
                }
            }
        }
    }
}
