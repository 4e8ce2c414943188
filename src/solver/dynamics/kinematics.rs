//! Forward kinematics: link poses and absolute velocities, points on links.

use super::{BaseMotion, Dynamics, Workspace};
use crate::math::{JointRotation, Mat3, Motion6, Real, Vec3};

impl<T: Real> Dynamics<T> {
    /// Forward kinematics: link transforms, poses in the seat frame, absolute velocities and
    /// velocity-product terms, for joint positions `q` and velocities `qd`.
    pub fn kinematics(&self, ws: &mut Workspace<T>, q: &[T], qd: &[T], seat_ang_vel: Vec3<T>) {
        for (i, l) in self.links.iter().enumerate() {
            let (e, r) = if l.prismatic {
                (JointRotation::identity(), l.origin + l.along_axis(q[i]))
            } else {
                (JointRotation::new(l.coordinate_axis, l.axis, q[i]), l.origin)
            };
            let (rot_p, pos_p, v_p) = match l.parent {
                Some(p) => (ws.rot[p], ws.pos[p], ws.v[p]),
                None => (Mat3::identity(), Vec3::zero(), Motion6 { ang: seat_ang_vel, lin: Vec3::zero() }),
            };
            ws.rot[i] = if l.prismatic { rot_p } else { e.child_orientation(&rot_p) };
            ws.pos[i] = pos_p + rot_p.mul_vec(r);
            let vj = l.along_axis(qd[i]);
            let vj = if l.prismatic {
                Motion6 { ang: Vec3::zero(), lin: vj }
            } else {
                Motion6 { ang: vj, lin: Vec3::zero() }
            };
            let v = if l.prismatic {
                v_p.shifted_to_child(r)
            } else if l.pure_rotation {
                v_p.rotated_to_child(&e)
            } else {
                v_p.to_child(&e, r)
            }
            .plus(vj);
            ws.v[i] = v;
            ws.c[i] = v.cross_motion(vj);
            ws.e[i] = e;
            ws.r[i] = r;
        }
    }

    /// Position (seat frame) and velocity relative to the seat (seat axes) of a point on link `link`.
    #[inline]
    pub fn point_state(
        &self,
        ws: &Workspace<T>,
        link: usize,
        point: Vec3<T>,
        seat_ang_vel: Vec3<T>,
    ) -> (Vec3<T>, Vec3<T>) {
        let rot = &ws.rot[link];
        let p = ws.pos[link] + rot.mul_vec(point);
        let v = ws.v[link];
        let v_abs = rot.mul_vec(v.lin + v.ang.cross(point));
        (p, v_abs - seat_ang_vel.cross(p))
    }

    /// Absolute acceleration (gravity excluded, seat axes, m/s²) of a point on a link, after
    /// [`Dynamics::accelerations`].
    pub fn point_acceleration(&self, ws: &Workspace<T>, link: usize, point: Vec3<T>, base: &BaseMotion<T>) -> Vec3<T> {
        let (v, a) = (ws.v[link], ws.a[link]);
        let a_pt = a.lin + v.ang.cross(v.lin) + a.ang.cross(point) + v.ang.cross(v.ang.cross(point));
        ws.rot[link].mul_vec(a_pt) + base.gravity_mps2
    }
}
