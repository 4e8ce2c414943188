//! The generic stepper's dynamics function: forward kinematics, force elements and Featherstone's
//! articulated-body algorithm over the model's link table, in the seat frame, for any [`Real`].
//!
//! The seat moves; the occupant's coordinates are relative to it. The seat's motion enters as a base
//! acceleration (Featherstone 2008 §5.3, the gravity trick): the base link has spatial velocity
//! `(ω_seat, 0)` and acceleration `(α_seat, a_seat − g)`, all in seat axes, which is exact for any seat
//! translation and rotation (the result depends on the frame's angular velocity, angular acceleration
//! and origin acceleration only). Link velocities are therefore absolute (inertial) velocities expressed
//! in link axes; contact damping uses the velocity relative to the seat.
//!
//! `kernels/step.wgsl` mirrors this file function by function, on the layouts of `solver::gpu::layout`;
//! the parity tests (`tests/gpu_parity.rs`) hold the two together.

use crate::math::{ArticulatedInertia, Force6, JointRotation, Mat3, Motion6, Real, Vec3};
use crate::model::{Model, ShearLaw, Surface};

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

/// A link of the table in the stepper's scalar type.
#[derive(Clone, Debug)]
pub struct LinkConst<T> {
    pub parent: Option<usize>,
    pub prismatic: bool,
    /// A revolute link whose origin is its parent's in every lane: its transform is a pure rotation,
    /// and the stepper skips the translation terms (the helper links of spherical joints).
    pub pure_rotation: bool,
    pub axis: Vec3<T>,
    /// `Some(k)` when `axis` is the parent's coordinate axis k (0, 1, 2 for x, y, z) in every lane:
    /// the products with the joint's motion subspace and rotation then read one or two coordinates.
    pub coordinate_axis: Option<usize>,
    pub origin: Vec3<T>,
    pub inertia: ArticulatedInertia<T>,
    pub mass_kg: T,
    pub com_m: Vec3<T>,
}

impl<T: Real> LinkConst<T> {
    /// `axis · s`: the joint's motion subspace times a joint rate or acceleration.
    #[inline]
    pub fn along_axis(&self, s: T) -> Vec3<T> {
        let z = T::zero();
        match self.coordinate_axis {
            Some(0) => Vec3([s, z, z]),
            Some(1) => Vec3([z, s, z]),
            Some(_) => Vec3([z, z, s]),
            None => self.axis.scale(s),
        }
    }
    /// `v + axis · s`.
    #[inline]
    pub fn plus_along_axis(&self, v: Vec3<T>, s: T) -> Vec3<T> {
        let [x, y, z] = v.0;
        match self.coordinate_axis {
            Some(0) => Vec3([x + s, y, z]),
            Some(1) => Vec3([x, y + s, z]),
            Some(_) => Vec3([x, y, z + s]),
            None => v + self.axis.scale(s),
        }
    }
    /// `m · axis`.
    #[inline]
    pub fn times_axis(&self, m: &Mat3<T>) -> Vec3<T> {
        let m3 = &m.0;
        match self.coordinate_axis {
            Some(0) => Vec3([m3[0][0], m3[1][0], m3[2][0]]),
            Some(1) => Vec3([m3[0][1], m3[1][1], m3[2][1]]),
            Some(_) => Vec3([m3[0][2], m3[1][2], m3[2][2]]),
            None => m.mul_vec(self.axis),
        }
    }
    /// `mᵀ · axis`.
    #[inline]
    pub fn tr_times_axis(&self, m: &Mat3<T>) -> Vec3<T> {
        match self.coordinate_axis {
            Some(0) => Vec3(m.0[0]),
            Some(1) => Vec3(m.0[1]),
            Some(_) => Vec3(m.0[2]),
            None => m.tr_mul_vec(self.axis),
        }
    }
    /// `axis · v`.
    #[inline]
    pub fn axis_dot(&self, v: Vec3<T>) -> T {
        match self.coordinate_axis {
            Some(0) => v.0[0],
            Some(1) => v.0[1],
            Some(_) => v.0[2],
            None => self.axis.dot(v),
        }
    }
}

#[derive(Clone, Debug)]
pub struct ContactConst<T> {
    pub link: usize,
    /// The link carrying the surface (body–body contact), or `None` for a seat surface; `normal`,
    /// `tangents`, `surface_point` and the contact's anchor are in that link's frame.
    pub surface_link: Option<usize>,
    pub point: Vec3<T>,
    pub normal: Vec3<T>,
    pub tangents: [Vec3<T>; 2],
    pub surface_point: Vec3<T>,
    pub stiffness: T,
    pub damping: T,
    pub shear: ShearConst<T>,
    pub surface: Surface,
    /// Tied to the surface point in all three directions (`ContactElement::bonded`).
    pub bonded: bool,
    /// `ContactElement::law_code`: the law as the kernel's topology carries it.
    pub law_code: u32,
    /// Foam law (model::FoamLaw): stiffening s (1/m²), hysteresis h, 1/v_h (s/m).
    pub stiffening: T,
    pub hysteresis: T,
    pub inv_hysteresis_velocity: T,
    /// 1 for a contact on a stationary floor (`ContactElement::on_stationary_floor`), else 0: the factor
    /// on the floor's offset and velocity.
    pub stationary_floor: T,
}

/// A contact's surface in the seat frame at one instant (see [`Dynamics::surface_at`]).
#[derive(Clone, Copy, Debug)]
pub struct SurfaceState<T> {
    pub normal: Vec3<T>,
    pub tangents: [Vec3<T>; 2],
    /// A point of the undeformed surface and the shear anchor (seat frame, m).
    pub point: Vec3<T>,
    pub anchor: Vec3<T>,
    /// The surface's velocity relative to the seat at the contact point (m/s; zero for a seat surface).
    pub velocity: Vec3<T>,
}

#[derive(Clone, Copy, Debug)]
pub enum ShearConst<T> {
    None,
    Restraint { stiffness: T, damping: T, slip_coefficient: T },
    Friction { coefficient: T, ramp_velocity: T },
}

#[derive(Clone, Debug)]
pub struct ControllerConst<T> {
    pub dof: usize,
    pub reference: T,
    pub kp: T,
    pub ki: T,
    pub kd: T,
    /// The state's leak (1/s): 0 for integral action, λ for a lagged (delayed) reflex.
    pub leak: T,
}

/// The model in the stepper's scalar type: every table the dynamics function reads.
#[derive(Clone, Debug)]
pub struct Dynamics<T> {
    pub links: Vec<LinkConst<T>>,
    pub controllers: Vec<ControllerConst<T>>,
    /// The leading controllers with torque and rate channels (`Model::channel_controllers`).
    pub channel_controllers: usize,
    /// `(dof, gain)` of the head-in-space loops.
    pub head_in_space: Vec<(usize, T)>,
    pub head_link: usize,
    pub contacts: Vec<ContactConst<T>>,
    /// `(link, point)` of each sensor.
    pub sensors: Vec<(usize, Vec3<T>)>,
}

/// Scratch arrays of one dynamics evaluation, allocated once per variant.
#[derive(Clone, Debug)]
pub struct Workspace<T> {
    /// `E` (parent → child coordinates) and `r` (child origin in parent) of each link.
    pub e: Vec<JointRotation<T>>,
    pub r: Vec<Vec3<T>>,
    /// Orientation (link → seat axes) and origin position (seat frame, m) of each link.
    pub rot: Vec<Mat3<T>>,
    pub pos: Vec<Vec3<T>>,
    /// Absolute spatial velocity of each link in link axes, and its velocity-product term.
    pub v: Vec<Motion6<T>>,
    pub c: Vec<Motion6<T>>,
    pub ia: Vec<ArticulatedInertia<T>>,
    pub pa: Vec<Force6<T>>,
    pub u_vec: Vec<Force6<T>>,
    pub d: Vec<T>,
    pub u: Vec<T>,
    /// Spatial acceleration of each link in link axes (including −g, the gravity trick).
    pub a: Vec<Motion6<T>>,
    /// Generalised actuator force on each DOF (N·m or N) and external force on each link.
    pub tau: Vec<T>,
    pub fext: Vec<Force6<T>>,
    /// Force of each contact on the body (seat axes, N) and its normal component (N).
    pub contact_force: Vec<Vec3<T>>,
    pub contact_normal_force: Vec<T>,
    pub qdd: Vec<T>,
    /// The stationary floor's offset (m) and velocity (m/s) relative to the seat at this evaluation
    /// (`BaseMotion::floor_offset_m`).
    pub floor_offset: Vec3<T>,
    pub floor_velocity: Vec3<T>,
}

impl<T: Real> Workspace<T> {
    pub fn new(dynamics: &Dynamics<T>) -> Self {
        let n = dynamics.links.len();
        let n_contacts = dynamics.contacts.len();
        Workspace {
            e: vec![JointRotation::identity(); n],
            r: vec![Vec3::zero(); n],
            rot: vec![Mat3::identity(); n],
            pos: vec![Vec3::zero(); n],
            v: vec![Motion6::zero(); n],
            c: vec![Motion6::zero(); n],
            ia: vec![ArticulatedInertia::default(); n],
            pa: vec![Force6::zero(); n],
            u_vec: vec![Force6::zero(); n],
            d: vec![T::zero(); n],
            u: vec![T::zero(); n],
            a: vec![Motion6::zero(); n],
            tau: vec![T::zero(); n],
            fext: vec![Force6::zero(); n],
            contact_force: vec![Vec3::zero(); n_contacts],
            contact_normal_force: vec![T::zero(); n_contacts],
            qdd: vec![T::zero(); n],
            floor_offset: Vec3::zero(),
            floor_velocity: Vec3::zero(),
        }
    }
}

/// Why a set of models cannot share one batch: the tables differ in structure (not only in values).
#[derive(Debug, thiserror::Error)]
#[error(
    "variant {variant} cannot be batched with variant 0: {what} differ(s); variants of one batch must share the tree, the force elements and the sensors (only their values may differ)"
)]
pub struct StructureMismatch {
    pub variant: usize,
    pub what: &'static str,
}

/// The structure of a model's tables (indices and kinds, no values): models that share it can share a
/// batch.
pub fn structure_of(m: &Model) -> [Vec<(usize, usize, usize)>; 5] {
    let links = m.topology.links.iter().map(|l| (l.parent.map_or(usize::MAX, |p| p), l.kind as usize, 0)).collect();
    let contacts = m
        .contacts
        .iter()
        .map(|c| (c.link, c.surface as usize + 8 * c.law_code() as usize, c.surface_link.unwrap_or(usize::MAX)))
        .collect();
    let controllers = m.controllers.iter().map(|c| (c.dof, 0, 0)).collect();
    let loops = m.head_in_space.iter().map(|h| (h.dof, m.head_link, 0)).collect();
    let sensors = m.sensors.iter().map(|s| (s.link, 0, 0)).collect();
    [links, contacts, controllers, loops, sensors]
}

/// The variants `models` in groups of equal structure (`structure_of`), each group in input order and
/// the groups in the order of their structures: what both backends batch together.
pub fn group_by_structure<'a>(models: impl Iterator<Item = &'a Model>) -> Vec<Vec<usize>> {
    let keys: Vec<_> = models.map(structure_of).collect();
    let mut order: Vec<usize> = (0..keys.len()).collect();
    order.sort_by(|&a, &b| keys[a].cmp(&keys[b]));
    order.chunk_by(|&a, &b| keys[a] == keys[b]).map(<[usize]>::to_vec).collect()
}

/// A value per lane: `g` of each lane's model.
fn lanes<T: Real>(models: &[&Model], g: &dyn Fn(&Model) -> f64) -> T {
    T::from_lanes(&models.iter().map(|m| g(m)).collect::<Vec<_>>())
}

/// A 3-vector per lane.
fn vec_lanes<T: Real>(models: &[&Model], g: &dyn Fn(&Model) -> [f64; 3]) -> Vec3<T> {
    Vec3::from_lanes(&models.iter().map(|m| g(m)).collect::<Vec<_>>())
}

/// The link table of lane models of one structure: the tree shared, masses, axes and origins per lane.
fn lane_links<T: Real>(models: &[&Model]) -> Vec<LinkConst<T>> {
    let m0 = models[0];
    let f = |g: &dyn Fn(&Model) -> f64| lanes::<T>(models, g);
    let v = |g: &dyn Fn(&Model) -> [f64; 3]| vec_lanes::<T>(models, g);
    let m3 = |g: &dyn Fn(&Model) -> [[f64; 3]; 3]| Mat3::from_lanes(&models.iter().map(|m| g(m)).collect::<Vec<_>>());
    (0..m0.topology.links.len())
        .map(|i| {
            let l = &m0.topology.links[i];
            let mass = f(&|m| m.topology.links[i].mass.mass_kg);
            let com = v(&|m| m.topology.links[i].mass.com_m);
            LinkConst {
                parent: l.parent,
                prismatic: l.kind == crate::model::JointKind::Prismatic,
                pure_rotation: l.kind == crate::model::JointKind::Revolute
                    && models.iter().all(|m| m.topology.links[i].origin_in_parent_m == [0.0; 3]),
                axis: v(&|m| m.topology.links[i].axis),
                coordinate_axis: (0..3).find(|&k| {
                    models.iter().all(|m| {
                        let a = m.topology.links[i].axis;
                        (0..3).all(|j| a[j] == if j == k { 1.0 } else { 0.0 })
                    })
                }),
                origin: v(&|m| m.topology.links[i].origin_in_parent_m),
                inertia: ArticulatedInertia::rigid_body(mass, com, m3(&|m| m.topology.links[i].mass.inertia_com_kgm2)),
                mass_kg: mass,
                com_m: com,
            }
        })
        .collect()
}

/// The contact table of lane models of one structure: the laws shared, coefficients per lane.
fn lane_contacts<T: Real>(models: &[&Model]) -> Vec<ContactConst<T>> {
    let m0 = models[0];
    let f = |g: &dyn Fn(&Model) -> f64| lanes::<T>(models, g);
    let v = |g: &dyn Fn(&Model) -> [f64; 3]| vec_lanes::<T>(models, g);
    (0..m0.contacts.len())
        .map(|k| {
            let c = &m0.contacts[k];
            let shear_value = |field: usize| {
                f(&|m| match m.contacts[k].shear {
                    ShearLaw::None => 0.0,
                    ShearLaw::Restraint { stiffness_n_per_m, damping_n_s_per_m, slip_coefficient } => {
                        [stiffness_n_per_m, damping_n_s_per_m, slip_coefficient][field]
                    }
                    ShearLaw::Friction { coefficient, ramp_velocity_mps } => {
                        [coefficient, ramp_velocity_mps, 0.0][field]
                    }
                })
            };
            ContactConst {
                link: c.link,
                surface_link: c.surface_link,
                point: v(&|m| m.contacts[k].point_m),
                normal: v(&|m| m.contacts[k].normal),
                tangents: [v(&|m| m.contacts[k].tangents[0]), v(&|m| m.contacts[k].tangents[1])],
                surface_point: v(&|m| m.contacts[k].surface_point_m),
                stiffness: f(&|m| m.contacts[k].stiffness_n_per_m),
                damping: f(&|m| m.contacts[k].damping_n_s_per_m),
                stiffening: f(&|m| m.contacts[k].foam.stiffening_per_m2),
                hysteresis: f(&|m| m.contacts[k].foam.hysteresis),
                inv_hysteresis_velocity: f(&|m| 1.0 / m.contacts[k].foam.hysteresis_velocity_mps),
                stationary_floor: f(&|m| if m.contacts[k].on_stationary_floor { 1.0 } else { 0.0 }),
                shear: match c.shear {
                    ShearLaw::None => ShearConst::None,
                    ShearLaw::Restraint { .. } => ShearConst::Restraint {
                        stiffness: shear_value(0),
                        damping: shear_value(1),
                        slip_coefficient: shear_value(2),
                    },
                    ShearLaw::Friction { .. } => {
                        ShearConst::Friction { coefficient: shear_value(0), ramp_velocity: shear_value(1) }
                    }
                },
                surface: c.surface,
                bonded: c.bonded,
                law_code: c.law_code(),
            }
        })
        .collect()
}

impl<T: Real> Dynamics<T> {
    /// Converts one model's tables (f64, SI) into the stepper's scalar type, the same in every lane.
    pub fn new(model: &Model) -> Self {
        Self::new_lanes(&vec![model; T::LANES]).expect("a model has the structure of itself")
    }

    /// Converts `T::LANES` models, one per lane, into one set of tables: the structure (tree, element
    /// lists, sensors) is shared and must be equal; every value (mass, stiffness, gain, axis…) is per lane.
    pub fn new_lanes(models: &[&Model]) -> Result<Self, StructureMismatch> {
        assert_eq!(models.len(), T::LANES, "one model per lane");
        let first = structure_of(models[0]);
        let names = ["the trees", "the contact elements", "the controllers", "the head-in-space loops", "the sensors"];
        for (variant, m) in models.iter().enumerate().skip(1) {
            let other = structure_of(m);
            if let Some(k) = (0..5).find(|&k| other[k] != first[k]) {
                return Err(StructureMismatch { variant, what: names[k] });
            }
        }
        let m0 = models[0];
        let f = |g: &dyn Fn(&Model) -> f64| lanes::<T>(models, g);
        let v = |g: &dyn Fn(&Model) -> [f64; 3]| vec_lanes::<T>(models, g);
        let links = lane_links(models);
        let contacts = lane_contacts(models);
        Ok(Dynamics {
            channel_controllers: m0.channel_controllers(),
            links,
            controllers: (0..m0.controllers.len())
                .map(|k| ControllerConst {
                    dof: m0.controllers[k].dof,
                    reference: f(&|m| m.controllers[k].reference),
                    kp: f(&|m| m.controllers[k].kp),
                    ki: f(&|m| m.controllers[k].ki),
                    kd: f(&|m| m.controllers[k].kd),
                    leak: f(&|m| m.controllers[k].leak_per_s),
                })
                .collect(),
            head_in_space: (0..m0.head_in_space.len())
                .map(|k| (m0.head_in_space[k].dof, f(&|m| m.head_in_space[k].gain_nms_per_rad)))
                .collect(),
            head_link: m0.head_link,
            contacts,
            sensors: (0..m0.sensors.len()).map(|k| (m0.sensors[k].link, v(&|m| m.sensors[k].point_m))).collect(),
        })
    }

    pub fn dof_count(&self) -> usize {
        self.links.len()
    }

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

    /// A contact's surface in the seat frame for the current kinematics, with the anchor `anchor` (in
    /// the surface's frame) and the surface's velocity at the seat-frame point `p`.
    #[inline(always)]
    pub fn surface_at(
        &self,
        ws: &Workspace<T>,
        c: &ContactConst<T>,
        anchor: Vec3<T>,
        p: Vec3<T>,
        seat_ang_vel: Vec3<T>,
    ) -> SurfaceState<T> {
        match c.surface_link {
            None => {
                // A seat surface, or the stationary floor moving by the seat's translation reversed.
                let offset = ws.floor_offset.scale(c.stationary_floor);
                SurfaceState {
                    normal: c.normal,
                    tangents: c.tangents,
                    point: c.surface_point + offset,
                    anchor: anchor + offset,
                    velocity: ws.floor_velocity.scale(c.stationary_floor),
                }
            }
            Some(s) => {
                let (rot, pos) = (&ws.rot[s], ws.pos[s]);
                let local = rot.tr_mul_vec(p - pos);
                SurfaceState {
                    normal: rot.mul_vec(c.normal),
                    tangents: [rot.mul_vec(c.tangents[0]), rot.mul_vec(c.tangents[1])],
                    point: pos + rot.mul_vec(c.surface_point),
                    anchor: pos + rot.mul_vec(anchor),
                    velocity: self.point_state(ws, s, local, seat_ang_vel).1,
                }
            }
        }
    }

    /// A seat-frame point in the frame of contact `c`'s surface (the seat frame itself for a seat surface).
    #[inline]
    pub fn to_surface(&self, ws: &Workspace<T>, c: &ContactConst<T>, p: Vec3<T>) -> Vec3<T> {
        match c.surface_link {
            None => p - ws.floor_offset.scale(c.stationary_floor),
            Some(s) => ws.rot[s].tr_mul_vec(p - ws.pos[s]),
        }
    }

    /// The force of contact `c` on its body point `p` (seat axes) and the normal force: compression-only
    /// normal law (foam) and the shear law, with the anchor `anchor_state` (surface frame) slid when the
    /// restraint's limit is exceeded and `project_anchors` is set.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn contact_law(
        &self,
        ws: &Workspace<T>,
        c: &ContactConst<T>,
        p: Vec3<T>,
        v_rel: Vec3<T>,
        s: &SurfaceState<T>,
        anchor_state: &mut Vec3<T>,
        project_anchors: bool,
    ) -> (Vec3<T>, T) {
        let (zero, one) = (T::zero(), T::one());
        // Below 1e-12 a magnitude is treated as zero (guards the divisions of the limit laws).
        let tiny = T::from_f64(1e-12);
        let depth = (s.point - p).dot(s.normal);
        // Foam law (exactly k·δ when linear: both factors are then 1), then compression only, and no
        // adhesion: the damper cannot pull the body onto the seat.
        let rate = -v_rel.dot(s.normal);
        let r = rate * c.inv_hysteresis_velocity;
        let elastic = c.stiffness
            * depth
            * (one + c.stiffening * depth * depth)
            * (one + c.hysteresis * r / (one + r * r).sqrt());
        let pushing = (elastic + c.damping * rate).max(zero);
        let normal_force = depth.select_gt(zero, pushing, zero);
        let mut force = s.normal.scale(normal_force);
        let t = s.tangents;
        match c.shear {
            ShearConst::None => {}
            ShearConst::Restraint { stiffness, damping, slip_coefficient } => {
                let limit = slip_coefficient * normal_force;
                let mut anchor = s.anchor;
                if project_anchors {
                    let d = p - anchor;
                    let (d1, d2) = (d.dot(t[0]), d.dot(t[1]));
                    let elastic = stiffness * (d1 * d1 + d2 * d2).sqrt();
                    // Beyond the limit the anchor slides until the elastic force equals the limit.
                    let slide = elastic.select_gt(limit, one - limit / elastic.max(tiny), zero);
                    anchor += t[0].scale(d1 * slide) + t[1].scale(d2 * slide);
                    *anchor_state = self.to_surface(ws, c, anchor);
                }
                let d = p - anchor;
                let f1 = -(stiffness * d.dot(t[0]) + damping * v_rel.dot(t[0]));
                let f2 = -(stiffness * d.dot(t[1]) + damping * v_rel.dot(t[1]));
                let magnitude = (f1 * f1 + f2 * f2).sqrt();
                let scale = magnitude.select_gt(limit, limit / magnitude.max(tiny), one);
                force += (t[0].scale(f1) + t[1].scale(f2)).scale(scale);
            }
            ShearConst::Friction { coefficient, ramp_velocity } => {
                let (v1, v2) = (v_rel.dot(t[0]), v_rel.dot(t[1]));
                let speed = (v1 * v1 + v2 * v2).sqrt();
                let magnitude = coefficient * normal_force * (speed / ramp_velocity).min(one);
                let s = -magnitude / speed.max(tiny);
                force += t[0].scale(v1 * s) + t[1].scale(v2 * s);
            }
        }
        (force, normal_force)
    }

    /// Actuator torques (PID, head-in-space) and contact forces for the current kinematics.
    /// With `project_anchors`, shear anchors that the limited force has been exceeded at are moved
    /// first (the contact slips); this is done once per time step, at its first stage.
    #[allow(clippy::too_many_arguments)]
    pub fn forces(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: &[T],
        z: &[T],
        anchors: &mut [Vec3<T>],
        seat_ang_vel: Vec3<T>,
        project_anchors: bool,
    ) {
        for t in ws.tau.iter_mut() {
            *t = T::zero();
        }
        for f in ws.fext.iter_mut() {
            *f = Force6::zero();
        }
        for (k, c) in self.controllers.iter().enumerate() {
            ws.tau[c.dof] -= c.kp * (q[c.dof] - c.reference) + c.ki * z[k] + c.kd * qd[c.dof];
        }
        if !self.head_in_space.is_empty() {
            let head_omega = ws.rot[self.head_link].mul_vec(ws.v[self.head_link].ang);
            for &(dof, gain) in &self.head_in_space {
                let axis_seat = ws.rot[dof].mul_vec(self.links[dof].axis);
                ws.tau[dof] -= gain * head_omega.dot(axis_seat);
            }
        }
        for (k, c) in self.contacts.iter().enumerate() {
            let (p, v_body) = self.point_state(ws, c.link, c.point, seat_ang_vel);
            let s = self.surface_at(ws, c, anchors[k], p, seat_ang_vel);
            let v_rel = v_body - s.velocity;
            let (force, normal_force) = if c.bonded {
                let force = -((p - s.point).scale(c.stiffness) + v_rel.scale(c.damping));
                (force, force.dot(s.normal))
            } else {
                self.contact_law(ws, c, p, v_rel, &s, &mut anchors[k], project_anchors)
            };
            ws.contact_force[k] = force;
            ws.contact_normal_force[k] = normal_force;
            let f_link = ws.rot[c.link].tr_mul_vec(force);
            ws.fext[c.link] = ws.fext[c.link].plus(Force6::from_point_force(c.point, f_link));
            if let Some(sl) = c.surface_link {
                // The reaction on the surface's body, at the material point under the contact point.
                let f_surface = ws.rot[sl].tr_mul_vec(-force);
                let at = self.to_surface(ws, c, p);
                ws.fext[sl] = ws.fext[sl].plus(Force6::from_point_force(at, f_surface));
            }
        }
    }

    /// Featherstone's articulated-body algorithm: joint accelerations into `ws.qdd` and link
    /// accelerations into `ws.a`, from the kinematics and forces already in `ws`.
    pub fn accelerations(&self, ws: &mut Workspace<T>, base: &BaseMotion<T>) {
        let n = self.links.len();
        for i in 0..n {
            let inertia = self.links[i].inertia;
            let v = ws.v[i];
            ws.ia[i] = inertia;
            ws.pa[i] = v.cross_force(inertia.mul_motion(v)).minus(ws.fext[i]);
        }
        for i in (0..n).rev() {
            let l = &self.links[i];
            // The articulated inertias are large (27 lanes-wide numbers each): work on them in place.
            let (parents, rest) = ws.ia.split_at_mut(i);
            let ia = &mut rest[0];
            let (u_vec, d, s_dot_pa) = if l.prismatic {
                let u = Force6 { ang: l.times_axis(&ia.b), lin: l.times_axis(&ia.c) };
                (u, l.axis_dot(u.lin), l.axis_dot(ws.pa[i].lin))
            } else {
                let u = Force6 { ang: l.times_axis(&ia.a), lin: l.tr_times_axis(&ia.b) };
                (u, l.axis_dot(u.ang), l.axis_dot(ws.pa[i].ang))
            };
            let u = ws.tau[i] - s_dot_pa;
            ws.u_vec[i] = u_vec;
            ws.d[i] = d;
            ws.u[i] = u;
            if let Some(p) = l.parent {
                let inv_d = T::one() / d;
                ia.sub_outer(u_vec, inv_d);
                let pa_art = ws.pa[i].plus(ia.mul_motion(ws.c[i])).plus(u_vec.scale(u * inv_d));
                let pa_p = if l.prismatic {
                    ia.add_to_parent::<JointRotation<T>>(None, Some(ws.r[i]), &mut parents[p]);
                    pa_art.shifted_to_parent(ws.r[i])
                } else if l.pure_rotation {
                    ia.add_to_parent(Some(&ws.e[i]), None, &mut parents[p]);
                    pa_art.rotated_to_parent(&ws.e[i])
                } else {
                    ia.add_to_parent(Some(&ws.e[i]), Some(ws.r[i]), &mut parents[p]);
                    pa_art.to_parent(&ws.e[i], ws.r[i])
                };
                ws.pa[p] = ws.pa[p].plus(pa_p);
            }
        }
        let a_base = Motion6 { ang: base.ang_acc_radps2, lin: base.accel_mps2 - base.gravity_mps2 };
        for i in 0..n {
            let l = &self.links[i];
            let a_p = match l.parent {
                Some(p) => ws.a[p],
                None => a_base,
            };
            let a1 = if l.prismatic {
                a_p.shifted_to_child(ws.r[i])
            } else if l.pure_rotation {
                a_p.rotated_to_child(&ws.e[i])
            } else {
                a_p.to_child(&ws.e[i], ws.r[i])
            }
            .plus(ws.c[i]);
            let qdd = (ws.u[i] - a1.dot_force(ws.u_vec[i])) / ws.d[i];
            ws.qdd[i] = qdd;
            ws.a[i] = if l.prismatic {
                Motion6 { ang: a1.ang, lin: l.plus_along_axis(a1.lin, qdd) }
            } else {
                Motion6 { ang: l.plus_along_axis(a1.ang, qdd), lin: a1.lin }
            };
        }
    }

    /// Absolute acceleration (gravity excluded, seat axes, m/s²) of a point on a link, after
    /// [`Dynamics::accelerations`].
    pub fn point_acceleration(&self, ws: &Workspace<T>, link: usize, point: Vec3<T>, base: &BaseMotion<T>) -> Vec3<T> {
        let (v, a) = (ws.v[link], ws.a[link]);
        let a_pt = a.lin + v.ang.cross(v.lin) + a.ang.cross(point) + v.ang.cross(v.ang.cross(point));
        ws.rot[link].mul_vec(a_pt) + base.gravity_mps2
    }

    /// The full derivative: `qdd` (in `ws.qdd`) and the integrator rates `zd = q − reference`.
    #[allow(clippy::too_many_arguments)]
    pub fn derivative(
        &self,
        ws: &mut Workspace<T>,
        q: &[T],
        qd: &[T],
        z: &[T],
        anchors: &mut [Vec3<T>],
        base: &BaseMotion<T>,
        project_anchors: bool,
        zd: &mut [T],
    ) {
        self.kinematics(ws, q, qd, base.ang_vel_radps);
        ws.floor_offset = base.floor_offset_m;
        ws.floor_velocity = base.floor_velocity_mps;
        self.forces(ws, q, qd, z, anchors, base.ang_vel_radps, project_anchors);
        self.accelerations(ws, base);
        for (k, c) in self.controllers.iter().enumerate() {
            zd[k] = q[c.dof] - c.reference - c.leak * z[k];
        }
    }

    /// Mechanical energy (J) relative to the seat frame at rest under `gravity`: kinetic energy,
    /// gravitational potential, and the potentials of the contact springs, shear restraints and the
    /// controllers' proportional terms. Damping, integral and head-in-space terms have no potential; the
    /// energy is conserved only when they are zero (the energy test). Needs [`Dynamics::kinematics`].
    pub fn energy(&self, ws: &Workspace<T>, q: &[T], anchors: &[Vec3<T>], gravity: Vec3<T>) -> T {
        let half = T::from_f64(0.5);
        let mut e = T::zero();
        for (i, l) in self.links.iter().enumerate() {
            let v = ws.v[i];
            e += half * v.dot_force(l.inertia.mul_motion(v));
            let com = ws.pos[i] + ws.rot[i].mul_vec(l.com_m);
            e -= l.mass_kg * gravity.dot(com);
        }
        for (k, c) in self.contacts.iter().enumerate() {
            let p = ws.pos[c.link] + ws.rot[c.link].mul_vec(c.point);
            let s = self.surface_at(ws, c, anchors[k], p, Vec3::zero());
            if c.bonded {
                let d = p - s.point;
                e += half * c.stiffness * d.dot(d);
                continue;
            }
            let depth = (s.point - p).dot(s.normal);
            e += depth.select_gt(T::zero(), half * c.stiffness * depth * depth, T::zero());
            if let ShearConst::Restraint { stiffness, .. } = c.shear {
                let d = p - s.anchor;
                let (d1, d2) = (d.dot(s.tangents[0]), d.dot(s.tangents[1]));
                e += half * stiffness * (d1 * d1 + d2 * d2);
            }
        }
        for c in &self.controllers {
            let err = q[c.dof] - c.reference;
            e += half * c.kp * err * err;
        }
        e
    }
}
