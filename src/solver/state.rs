//! The state of one occupant variant and what it records.

use crate::math::{Real, Vec3};
use crate::model::{Model, Surface};

use super::dynamics::{Dynamics, Workspace};
use crate::excitation::BaseMotion;

/// Integrated state: joint positions `q` (rad or m), velocities `qd`, controller integrator states `z`
/// (∫(q − reference)dt, one per controller), and the shear anchors of the contacts (seat frame, m), which
/// move only when a contact slips.
#[derive(Clone, Debug, PartialEq)]
pub struct State<T> {
    pub q: Vec<T>,
    pub qd: Vec<T>,
    pub z: Vec<T>,
    pub anchors: Vec<Vec3<T>>,
}

impl<T: Real> State<T> {
    /// The nominal posture at rest with empty integrators (before the equilibrium solve).
    pub fn nominal(model: &Model) -> Self {
        State {
            q: model.nominal_q.iter().map(|&v| T::from_f64(v)).collect(),
            qd: vec![T::zero(); model.dof_count()],
            z: vec![T::zero(); model.controllers.len()],
            anchors: model.contacts.iter().map(|c| Vec3::from_f64(c.anchor_m)).collect(),
        }
    }

    /// One state per lane, packed into the lanes of `T`.
    pub fn from_lanes(states: &[&State<f64>]) -> Self {
        let pack = |get: &dyn Fn(&State<f64>) -> &Vec<f64>| -> Vec<T> {
            (0..get(states[0]).len())
                .map(|i| T::from_lanes(&states.iter().map(|s| get(s)[i]).collect::<Vec<_>>()))
                .collect()
        };
        State {
            q: pack(&|s| &s.q),
            qd: pack(&|s| &s.qd),
            z: pack(&|s| &s.z),
            anchors: (0..states[0].anchors.len())
                .map(|k| Vec3::from_lanes(&states.iter().map(|s| s.anchors[k].0).collect::<Vec<_>>()))
                .collect(),
        }
    }

    /// The state of lane `i`.
    pub fn lane(&self, i: usize) -> State<f64> {
        State {
            q: self.q.iter().map(|v| v.lane(i)).collect(),
            qd: self.qd.iter().map(|v| v.lane(i)).collect(),
            z: self.z.iter().map(|v| v.lane(i)).collect(),
            anchors: self.anchors.iter().map(|a| Vec3(a.lane(i))).collect(),
        }
    }

    /// This one-lane state in another one-lane scalar type.
    pub fn convert<U: Real>(&self) -> State<U> {
        State::from_lanes(&[&self.lane(0)])
    }
}

/// The quantity measured by an output channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Absolute linear acceleration of a sensor point, gravity excluded, seat axes (m/s²).
    Accel,
    /// Absolute angular velocity of a sensor's body, seat axes (rad/s).
    AngVel,
    /// Orientation of a sensor's body relative to the seat: roll, pitch, yaw (rad, ZYX Cardan angles).
    Orientation,
    /// Force of a seat surface on the occupant, seat axes (N).
    SurfaceForce,
    /// Actuator (controller) torque on a DOF (N·m, or N for the prismatic spinal DOF).
    Torque,
    /// Rate of a controlled DOF (rad/s, or m/s for the prismatic spinal DOF): with `Torque`, the
    /// actuator power τ·q̇ of the muscle-effort measures.
    JointRate,
}

/// One output channel: which source, which quantity, which axis (0–2 = x/y/z or roll/pitch/yaw).
#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    pub source: String,
    pub quantity: Quantity,
    pub axis: usize,
    pub name: String,
}

/// The channels of a recorded frame, in order: per sensor accel, angular velocity and orientation; per
/// seat surface the contact force; per controlled DOF the actuator torque, then per controlled DOF its rate.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputLayout {
    pub channels: Vec<Channel>,
}

pub const SURFACES: [(Surface, &str); 3] =
    [(Surface::SeatPan, "seat_pan"), (Surface::Backrest, "backrest"), (Surface::Floor, "floor")];

impl OutputLayout {
    pub fn new(model: &Model) -> Self {
        let xyz = ["x", "y", "z"];
        let rpy = ["roll", "pitch", "yaw"];
        let mut channels = Vec::new();
        let mut push = |source: &str, quantity, axis, name: String| {
            channels.push(Channel { source: source.into(), quantity, axis, name });
        };
        for s in &model.sensors {
            for (k, a) in xyz.iter().enumerate() {
                push(&s.name, Quantity::Accel, k, format!("{}.accel_{a}_mps2", s.name));
            }
            for (k, a) in xyz.iter().enumerate() {
                push(&s.name, Quantity::AngVel, k, format!("{}.ang_vel_{a}_radps", s.name));
            }
            for (k, a) in rpy.iter().enumerate() {
                push(&s.name, Quantity::Orientation, k, format!("{}.{a}_rad", s.name));
            }
        }
        for (_, name) in SURFACES {
            for (k, a) in xyz.iter().enumerate() {
                push(name, Quantity::SurfaceForce, k, format!("{name}.force_{a}_n"));
            }
        }
        let channelled = model.channel_controllers();
        for c in &model.controllers[..channelled] {
            let dof = &model.topology.links[c.dof].name;
            let unit = if model.topology.links[c.dof].kind == crate::model::JointKind::Prismatic { "n" } else { "nm" };
            push(dof, Quantity::Torque, 0, format!("torque.{dof}_{unit}"));
        }
        for c in &model.controllers[..channelled] {
            let dof = &model.topology.links[c.dof].name;
            let unit =
                if model.topology.links[c.dof].kind == crate::model::JointKind::Prismatic { "mps" } else { "radps" };
            push(dof, Quantity::JointRate, 0, format!("rate.{dof}_{unit}"));
        }
        debug_assert_eq!(channels.len(), Self::channel_count(model.sensors.len(), channelled));
        OutputLayout { channels }
    }

    pub fn len(&self) -> usize {
        self.channels.len()
    }

    /// How many channels `new` makes for a model with these counts: 9 per sensor (acceleration, angular
    /// velocity, orientation), 3 per seat surface, 2 per controller (torque, rate).
    pub fn channel_count(sensors: usize, controllers: usize) -> usize {
        9 * sensors + 3 * SURFACES.len() + 2 * controllers
    }

    pub fn is_empty(&self) -> bool {
        self.channels.is_empty()
    }

    pub fn index(&self, name: &str) -> Option<usize> {
        self.channels.iter().position(|c| c.name == name)
    }

    /// The channel index of `quantity` along `axis` at `source`.
    pub fn find(&self, source: &str, quantity: Quantity, axis: usize) -> Option<usize> {
        self.channels.iter().position(|c| c.source == source && c.quantity == quantity && c.axis == axis)
    }
}

impl<T: Real> Dynamics<T> {
    /// Writes one output frame per lane (see [`OutputLayout`]) from a workspace that holds a full
    /// derivative evaluation (kinematics, forces and accelerations) at `base` and joint rates `qd`.
    pub fn write_frames(
        &self,
        ws: &Workspace<T>,
        qd: &[T],
        base: &BaseMotion<T>,
        surfaces: &[Option<usize>],
        frames: &mut [Vec<f64>],
    ) {
        let mut sensor_values = Vec::with_capacity(self.sensors.len());
        for &(link, point) in &self.sensors {
            let accel = self.point_acceleration(ws, link, point, base);
            let omega = ws.rot[link].mul_vec(ws.v[link].ang);
            let rpy = ws.rot[link].roll_pitch_yaw();
            sensor_values.push((accel, omega, Vec3(rpy)));
        }
        for (lane, frame) in frames.iter_mut().enumerate() {
            frame.clear();
            for (accel, omega, rpy) in &sensor_values {
                frame.extend(accel.lane(lane));
                frame.extend(omega.lane(lane));
                frame.extend(rpy.lane(lane));
            }
            let start = frame.len();
            frame.extend([0.0; 9]);
            for (k, f) in ws.contact_force.iter().enumerate() {
                // A body–body contact (no seat surface) is internal: in no seat total.
                let Some(surface) = surfaces[k] else { continue };
                for (axis, v) in f.lane(lane).iter().enumerate() {
                    frame[start + 3 * surface + axis] += v;
                }
            }
            for c in &self.controllers[..self.channel_controllers] {
                frame.push(ws.tau[c.dof].lane(lane));
            }
            for c in &self.controllers[..self.channel_controllers] {
                frame.push(qd[c.dof].lane(lane));
            }
        }
        // Head-in-space torques are added to `tau` too, so the torque channels hold every actuator's total.
    }

    /// The seat surface index (into [`SURFACES`]) of each contact; `None` for a body–body contact.
    pub fn contact_surfaces(&self) -> Vec<Option<usize>> {
        self.contacts.iter().map(|c| SURFACES.iter().position(|(s, _)| *s == c.surface)).collect()
    }
}
