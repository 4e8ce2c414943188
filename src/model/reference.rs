//! Reference problems with closed-form solutions, built from the same tables as the occupant so that the
//! tests exercise the one generic stepper: a rigid body on one vertical contact spring-damper, and a
//! compound pendulum on a revolute joint.

use super::elements::{ContactElement, Sensor, ShearLaw, Surface};

use super::topology::{JointKind, Link, MassProperties, Topology};
use super::{Model, Posture, Sex, Subject};

fn subject(label: &str, mass_kg: f64) -> Subject {
    Subject {
        label: label.into(),
        sex: Sex::Male,
        stature_m: 0.0,
        mass_kg,
        sitting_height_m: 0.0,
        scaling: Default::default(),
        features: Vec::new(),
    }
}

/// A reference model: no controllers, the given contacts and one sensor, `sensor`, on the last link.
fn passive_model(
    label: &str,
    mass_kg: f64,
    topology: Topology,
    contacts: Vec<ContactElement>,
    (sensor, sensor_m): (&str, [f64; 3]),
) -> Model {
    let n = topology.links.len();
    Model {
        subject: subject(label, mass_kg),
        posture: Posture::erect_high(),
        controllers: vec![],
        head_in_space: vec![],
        head_link: n - 1,
        contacts,
        sensors: vec![Sensor { name: sensor.into(), link: n - 1, point_m: sensor_m }],
        gravity_mps2: 9.81,
        nominal_q: vec![0.0; n],
        topology,
    }
}

/// A compression-only contact under the origin of `link`, on a horizontal seat pan at z = 0.
fn seat_pad(
    name: &str,
    link: usize,
    stiffness_n_per_m: f64,
    damping_n_s_per_m: f64,
    shear: ShearLaw,
) -> ContactElement {
    ContactElement {
        name: name.into(),
        surface: Surface::SeatPan,
        link,
        surface_link: None,
        point_m: [0.0; 3],
        normal: [0.0, 0.0, 1.0],
        tangents: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        surface_point_m: [0.0; 3],
        anchor_m: [0.0; 3],
        stiffness_n_per_m,
        damping_n_s_per_m,
        shear,
        foam: Default::default(),
        bonded: false,
        on_stationary_floor: false,
    }
}

fn body(mass_kg: f64, com_m: [f64; 3], i: f64) -> MassProperties {
    MassProperties { mass_kg, com_m, inertia_com_kgm2: [[i, 0.0, 0.0], [0.0, i, 0.0], [0.0, 0.0, i]] }
}

/// A rigid body of `mass_kg` on a prismatic vertical joint, resting on one compression-only contact of
/// `stiffness_n_per_m` and `damping_n_s_per_m`, with a sensor at the body. Its base-excitation
/// transmissibility is `(k + jωc) / (k − mω² + jωc)` and its apparent mass `m` times that.
pub fn sdof_on_contact(mass_kg: f64, stiffness_n_per_m: f64, damping_n_s_per_m: f64) -> Model {
    let mut topology = Topology::default();
    topology.push(Link {
        name: "body.z".into(),
        parent: None,
        kind: JointKind::Prismatic,
        axis: [0.0, 0.0, 1.0],
        origin_in_parent_m: [0.0; 3],
        mass: body(mass_kg, [0.0; 3], 0.1),
        body: Some("body".into()),
    });
    let contact = seat_pad("spring", 0, stiffness_n_per_m, damping_n_s_per_m, ShearLaw::None);
    passive_model("sdof", mass_kg, topology, vec![contact], ("body", [0.0; 3]))
}

/// Two bodies stacked on vertical prismatic joints: `lower` (mass kg, contact stiffness N/m, damping
/// N·s/m) on the seat pan, `upper` resting on the lower body through a body–body contact whose surface
/// moves with the lower body; `bonded` ties both elements in tension as in compression; sensor on the
/// upper body. Base-excitation transmissibility of the upper body: the two-degree-of-freedom closed form
/// (`tests/reference_problems.rs`).
pub fn two_body_stack(lower: (f64, f64, f64), upper: (f64, f64, f64), bonded: bool) -> Model {
    let mut topology = Topology::default();
    for (name, m) in [("lower", lower.0), ("upper", upper.0)] {
        topology.push(Link {
            name: format!("{name}.z"),
            parent: None,
            kind: JointKind::Prismatic,
            axis: [0.0, 0.0, 1.0],
            origin_in_parent_m: [0.0; 3],
            mass: body(m, [0.0; 3], 0.1),
            body: Some(name.into()),
        });
    }
    let seat = ContactElement { bonded, ..seat_pad("seat", 0, lower.1, lower.2, ShearLaw::None) };
    let stack = ContactElement {
        surface: Surface::Body,
        surface_link: Some(0),
        bonded,
        ..seat_pad("stack", 1, upper.1, upper.2, ShearLaw::None)
    };
    passive_model("stack", lower.0 + upper.0, topology, vec![seat, stack], ("upper", [0.0; 3]))
}

/// A compound pendulum: a body of `mass_kg` whose centre of mass hangs `length_m` below a revolute
/// joint about y, with inertia `inertia_com_kgm2` about its centre of mass. Small oscillations have
/// ω² = m·g·l / (I_com + m·l²).
pub fn compound_pendulum(mass_kg: f64, length_m: f64, inertia_com_kgm2: f64) -> Model {
    let mut topology = Topology::default();
    topology.push(Link {
        name: "pivot.pitch".into(),
        parent: None,
        kind: JointKind::Revolute,
        axis: [0.0, 1.0, 0.0],
        origin_in_parent_m: [0.0; 3],
        mass: body(mass_kg, [0.0, 0.0, -length_m], inertia_com_kgm2),
        body: Some("bob".into()),
    });
    passive_model("pendulum", mass_kg, topology, vec![], ("bob", [0.0, 0.0, -length_m]))
}

/// A block of `mass_kg` on the seat pan, free to slide fore-aft (x) and to move vertically (z) on one
/// contact of normal stiffness `stiffness_n_per_m` (damped to ζ ≈ 0.7) with the tangential law `shear`.
/// Under a constant fore-aft seat acceleration `a` above `μ·g` it slides with the Coulomb acceleration
/// `a − μ·g` relative to the seat (once past a friction law's ramp velocity).
pub fn block_on_seat(mass_kg: f64, stiffness_n_per_m: f64, shear: ShearLaw) -> Model {
    let mut topology = Topology::default();
    let x = topology.push(Link {
        name: "block.x".into(),
        parent: None,
        kind: JointKind::Prismatic,
        axis: [1.0, 0.0, 0.0],
        origin_in_parent_m: [0.0; 3],
        mass: MassProperties::ZERO,
        body: None,
    });
    topology.push(Link {
        name: "block.z".into(),
        parent: Some(x),
        kind: JointKind::Prismatic,
        axis: [0.0, 0.0, 1.0],
        origin_in_parent_m: [0.0; 3],
        mass: body(mass_kg, [0.0; 3], 0.1),
        body: Some("block".into()),
    });
    let damping = 1.4 * (stiffness_n_per_m * mass_kg).sqrt();
    let contact = seat_pad("pad", 1, stiffness_n_per_m, damping, shear);
    passive_model("block", mass_kg, topology, vec![contact], ("block", [0.0; 3]))
}
