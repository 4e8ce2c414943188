//! The occupant's contacts: the seat-pan, backrest and floor points of seed 001 Fig. 2 with seed 004's
//! coefficients, the hands resting on the thighs (`separate_arms`), and the bonded coupling of the
//! wobbling viscera, each placed on its link in the nominal posture.

use super::arms::HandContact;
use super::ehm_parameters::{ContactParameters, EhmParameters, ShearMode};
use super::elements::{ContactElement, ShearLaw, Surface};
use super::geometry::{X, Y, mat_vec, place};
use super::posture::{BackSupport, Posture, SeatSurface};
use super::topology::{BodyPlacement, LinkPoses, MassProperties};
use super::{Model, ModelError};
use crate::math::Vec3;

/// Contact points of the body in table coordinates (this project's frame: y to the left), chosen on
/// the body surface of seed 001 Fig. 2: buttocks under the ischial tuberosities at ±0.086 m (seed 001
/// §4.3 prints "0.86 m"), mid-thigh undersides, back pads at ±0.07 m (seed 001 §4.3) at the posterior
/// superior iliac spine (low) and the inferior angle of the scapula (high), the soles under the feet.
const CONTACT_POINTS: [(&str, &str, Surface, [f64; 3]); 10] = [
    ("buttock_left", "pelvis", Surface::SeatPan, [-0.03, 0.086, -0.09]),
    ("buttock_right", "pelvis", Surface::SeatPan, [-0.03, -0.086, -0.09]),
    ("thigh_left", "thigh_left", Surface::SeatPan, [0.25, 0.11, -0.045]),
    ("thigh_right", "thigh_right", Surface::SeatPan, [0.25, -0.11, -0.045]),
    ("back_low_left", "lower_torso", Surface::Backrest, [-0.16, 0.07, 0.07]),
    ("back_low_right", "lower_torso", Surface::Backrest, [-0.16, -0.07, 0.07]),
    ("back_high_left", "upper_torso_with_arms", Surface::Backrest, [-0.20, 0.07, 0.37]),
    ("back_high_right", "upper_torso_with_arms", Surface::Backrest, [-0.20, -0.07, 0.37]),
    ("foot_left", "foot_left", Surface::Floor, [0.76, 0.17, -0.37]),
    ("foot_right", "foot_right", Surface::Floor, [0.76, -0.17, -0.37]),
];

/// Unit normal and tangents of a seat surface inclined by `angle_deg`: the seat pan and footrest rise
/// towards the front (normal tilted back), the backrest leans back from vertical (normal forward-up).
fn surface_frame(surface: Surface, posture: &Posture) -> ([f64; 3], [[f64; 3]; 2]) {
    match surface {
        Surface::SeatPan | Surface::Floor => {
            let deg = if surface == Surface::SeatPan { posture.seat_pan_angle_deg } else { posture.footrest_angle_deg };
            let (s, c) = deg.to_radians().sin_cos();
            ([-s, 0.0, c], [[c, 0.0, s], Y])
        }
        Surface::Backrest => {
            let (s, c) = posture.backrest_angle_deg.to_radians().sin_cos();
            ([c, 0.0, s], [Y, [-s, 0.0, c]])
        }
        Surface::Body => unreachable!("body surfaces move with their link (place_contacts)"),
    }
}

/// The tangential law of a contact with coefficients `cp` under the shear mode in force.
fn shear_law(mode: ShearMode, cp: &ContactParameters) -> ShearLaw {
    match mode {
        ShearMode::Restraint => ShearLaw::Restraint {
            stiffness_n_per_m: cp.shear_stiffness_n_per_m,
            damping_n_s_per_m: cp.shear_damping_n_s_per_m,
            slip_coefficient: cp.friction_coefficient,
        },
        ShearMode::Friction { ramp_velocity_mps } => {
            ShearLaw::Friction { coefficient: cp.friction_coefficient, ramp_velocity_mps }
        }
    }
}

/// The seat, floor and body contacts of `model` in its nominal posture: the seat points of
/// `CONTACT_POINTS`, the hands on the thighs (`separate_arms`) and the viscera coupling.
pub(super) fn place_contacts(
    model: &Model,
    params: &EhmParameters,
    move_point: &dyn Fn(&str, [f64; 3]) -> [f64; 3],
    hands: &[HandContact],
) -> Result<Vec<ContactElement>, ModelError> {
    let poses = model.topology.poses(&model.nominal_q);
    let mut contacts = Vec::new();
    for (name, body, surface, p) in CONTACT_POINTS {
        let support = model.posture.back_support;
        let absent = match surface {
            Surface::Backrest => match support {
                BackSupport::High => false,
                BackSupport::Low => name.starts_with("back_high"),
                BackSupport::Upper => name.starts_with("back_low"),
                BackSupport::None => true,
            },
            _ => false,
        };
        if absent {
            continue;
        }
        let rigid = model.posture.surface == SeatSurface::Rigid;
        let mut cp = match (surface, name.starts_with("buttock")) {
            (Surface::SeatPan, true) if rigid => params.tissue.buttock,
            (Surface::SeatPan, false) if rigid => params.tissue.thigh,
            (Surface::Backrest, _) if rigid => params.tissue.back,
            (Surface::SeatPan, true) => params.buttock,
            (Surface::SeatPan, false) => params.thigh,
            (Surface::Backrest, _) => params.backrest,
            (Surface::Floor, _) => params.foot,
            (Surface::Body, _) => unreachable!("the seat's contact points are on seat surfaces"),
        };
        if name.starts_with("buttock") {
            let side = if name.ends_with("_left") { 1.0 } else { -1.0 };
            cp.stiffness_n_per_m *= 1.0 + side * params.buttock_stiffness_asymmetry;
        }
        let p = if name.starts_with("back_high") { [p[0], p[1], p[2] + params.back_high_pad_offset_m] } else { p };
        let (link, point_m) = place(&model.topology, &format!("contact.{name}"), body, move_point(body, p))?;
        let (normal, tangents) = surface_frame(surface, &model.posture);
        let nominal = poses.point(link, Vec3(point_m));
        let precompression = cp.preload_n / cp.stiffness_n_per_m;
        let shear = shear_law(params.shear_mode, &cp);
        contacts.push(ContactElement {
            name: name.into(),
            surface,
            link,
            surface_link: None,
            point_m,
            normal,
            tangents,
            surface_point_m: (nominal - Vec3(normal).scale(precompression)).0,
            anchor_m: nominal.0,
            stiffness_n_per_m: cp.stiffness_n_per_m,
            damping_n_s_per_m: cp.damping_n_s_per_m,
            shear,
            // The foam law is the cushion's: a rigid seat has none.
            foam: match (&params.features.foam_nonlinearity, surface) {
                (Some(f), Surface::SeatPan | Surface::Backrest) if !rigid => f.law(),
                _ => Default::default(),
            },
            bonded: false,
            on_stationary_floor: surface == Surface::Floor && model.posture.feet == super::Feet::Stationary,
        });
    }
    if let Some(arms) = &params.features.separate_arms {
        contacts.extend(hand_contacts(model, params, &poses, arms, hands)?);
    }
    if let Some(v) = &params.features.wobbling_viscera {
        contacts.extend(viscera_coupling(model, &poses, v));
    }
    Ok(contacts)
}

/// The hands resting on the thighs (`separate_arms`): each hand's contact against the thigh's surface,
/// in the thigh's link frame, under the hand where the nominal posture puts it (the relaxed arm then
/// settles onto it at equilibrium).
fn hand_contacts(
    model: &Model,
    params: &EhmParameters,
    poses: &LinkPoses,
    arms: &super::features::SeparateArms,
    hands: &[HandContact],
) -> Result<Vec<ContactElement>, ModelError> {
    let mut contacts = Vec::new();
    let cp = ContactParameters {
        stiffness_n_per_m: arms.hand_stiffness_n_per_m,
        damping_n_s_per_m: arms.hand_damping_n_s_per_m,
        shear_stiffness_n_per_m: arms.hand_shear_stiffness_n_per_m,
        shear_damping_n_s_per_m: arms.hand_shear_damping_n_s_per_m,
        friction_coefficient: arms.hand_friction_coefficient,
        preload_n: 0.0,
    };
    for h in hands {
        // The thigh's surface, in the thigh's link frame, under the hand where the nominal posture
        // puts it (the relaxed arm then settles onto it at equilibrium).
        let (link, point_m) = place(&model.topology, &format!("contact.{}", h.name), &h.hand_body, h.point_m)?;
        let thigh = model.topology.body(&h.thigh_body).expect("thigh");
        let nominal = poses.point(link, Vec3(point_m));
        let local = poses.local(thigh.link, nominal).0;
        let direction = |d: [f64; 3]| mat_vec(&thigh.rotation, d);
        contacts.push(ContactElement {
            name: h.name.clone(),
            surface: Surface::Body,
            link,
            surface_link: Some(thigh.link),
            point_m,
            normal: direction(h.normal),
            tangents: h.tangents.map(direction),
            surface_point_m: local,
            anchor_m: local,
            stiffness_n_per_m: cp.stiffness_n_per_m,
            damping_n_s_per_m: cp.damping_n_s_per_m,
            shear: shear_law(params.shear_mode, &cp),
            foam: Default::default(),
            bonded: false,
            on_stationary_floor: false,
        });
    }
    Ok(contacts)
}

/// The bonded spring-damper between the thoracic and the abdominal wobbling masses
/// (`WobblingViscera::coupling_ratio`), at the midpoint of their centres in the nominal posture; none
/// when either mass or the ratio is zero.
fn viscera_coupling(model: &Model, poses: &LinkPoses, v: &super::features::WobblingViscera) -> Option<ContactElement> {
    let (thorax, abdomen) = (model.topology.body("thoracic_viscera")?, model.topology.body("abdominal_viscera")?);
    if v.coupling_ratio <= 0.0 {
        return None;
    }
    let mass = |b: &BodyPlacement| model.topology.links[b.link].mass;
    let (mt, ma) = (mass(thorax), mass(abdomen));
    let centre = |b: &BodyPlacement, m: &MassProperties| poses.point(b.link, Vec3(m.com_m));
    let (ct, ca) = (centre(thorax, &mt), centre(abdomen, &ma));
    let midpoint = (ct + ca).scale(0.5);
    let w = std::f64::consts::TAU * v.natural_frequency_hz;
    let stiffness = v.coupling_ratio * mt.mass_kg * w * w;
    let reduced = mt.mass_kg * ma.mass_kg / (mt.mass_kg + ma.mass_kg);
    let local = |b: &BodyPlacement, p: Vec3<f64>| poses.local(b.link, p);
    // The normal from the abdominal towards the thoracic mass, in the abdominal link's axes.
    let normal = poses.rot[abdomen.link].tr_mul_vec((ct - ca).normalized());
    let across = if normal.0[1].abs() < 0.9 { Vec3(Y) } else { Vec3(X) };
    let t1 = across.cross(normal).normalized();
    let surface_point = local(abdomen, midpoint).0;
    Some(ContactElement {
        name: "viscera_coupling".into(),
        surface: Surface::Body,
        link: thorax.link,
        surface_link: Some(abdomen.link),
        point_m: local(thorax, midpoint).0,
        normal: normal.0,
        tangents: [t1.0, normal.cross(t1).0],
        surface_point_m: surface_point,
        anchor_m: surface_point,
        stiffness_n_per_m: stiffness,
        damping_n_s_per_m: 2.0 * v.damping_ratio * (stiffness * reduced).sqrt(),
        shear: ShearLaw::None,
        foam: Default::default(),
        bonded: true,
        on_stationary_floor: false,
    })
}
