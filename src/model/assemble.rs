//! Assembly of the EHM occupant (seed 001) from its tables, a posture and parameters: the tree of joint
//! primitives, the controllers, the seat contacts and the sensors.

use super::arms::{HandContact, add_arms, is_arm_joint};
use super::elements::{ContactElement, HeadInSpaceLoop, JointController, Sensor, ShearLaw, Surface};
use super::features::Features;
use super::posture::{BackSupport, Posture};
use super::scaling::BodyScaling;
use super::tables::{self, BodyRow, JointRow, JointType, mirror_y};
use super::topology::{BodyPlacement, JointKind, Link, MassProperties, Topology};
use super::{Model, ModelError, Subject};
use crate::math::{Mat3, Vec3};
use crate::solver::dynamics::{Dynamics, Workspace};

/// Coefficients of one kind of contact element.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ContactParameters {
    /// Normal (compression) stiffness, N/m, > 0.
    pub stiffness_n_per_m: f64,
    /// Normal damping, N·s/m, ≥ 0.
    pub damping_n_s_per_m: f64,
    /// Shear restraint stiffness and damping in the contact plane, N/m and N·s/m.
    pub shear_stiffness_n_per_m: f64,
    pub shear_damping_n_s_per_m: f64,
    /// Friction coefficient: the shear restraint's force limit (× normal force), or the stick-slip
    /// friction coefficient. Seed 001 §4.1: 1.6 seat base, 1.2 backrest, 5 feet.
    pub friction_coefficient: f64,
    /// Normal force at the nominal posture before equilibrium (N): the patch starts this far compressed.
    pub preload_n: f64,
}

/// Which tangential law the seat contacts use.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum ShearMode {
    /// Shear restraints with a force limit (seed 001 §4.2; the reference model).
    Restraint,
    /// Stick-slip friction only (seed 001 §4.1), with the ramp velocity RACO2 (m/s; Madymo default 0.1).
    Friction { ramp_velocity_mps: f64 },
}

/// Proportional and derivative gains of one DOF: N·m/rad and N·m·s/rad (N/m and N·s/m if prismatic).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct JointGains {
    pub kp: f64,
    pub kd: f64,
}

/// Everything about the EHM that is a parameter rather than a table.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EhmParameters {
    pub buttock: ContactParameters,
    pub thigh: ContactParameters,
    pub backrest: ContactParameters,
    pub foot: ContactParameters,
    pub shear_mode: ShearMode,
    /// Integral gain as a multiple of the proportional gain, 1/s: `ki = kp · integral_rate_per_s`.
    /// 0.5 1/s (integral time 2 s, well below the 0.5–20 Hz band) is chosen; 0 switches integral action off.
    pub integral_rate_per_s: f64,
    /// Head-in-space velocity gains (N·m·s/rad) for head pitch and roll (both neck joints) and yaw
    /// (upper neck). Seed 001 §6: 1.31–2.21 for pitch; roll and yaw chosen alike.
    pub his_pitch_nms_per_rad: f64,
    pub his_roll_nms_per_rad: f64,
    pub his_yaw_nms_per_rad: f64,
    /// Gains that replace [`default_gains`] for named DOFs (`t12.pitch`, `knee_left.flexion`…).
    pub gain_overrides: Vec<(String, JointGains)>,
    pub gravity_mps2: f64,
    /// Height of the upper backrest pads above their reference point at the inferior angle of the
    /// scapula, m along the trunk (table z); valid −0.15–0.15 m, 0 for seed 001's seat.
    pub back_high_pad_offset_m: f64,
    /// Left–right asymmetry of the buttock contacts: the left pad's stiffness × (1 + a), the right's
    /// × (1 − a); valid −0.5–0.5, 0 for a symmetric occupant. People do not sit symmetrically: seed 000's
    /// subjects show lateral head motion under fore-aft and vertical excitation (Table 4), which a
    /// symmetric model cannot produce.
    pub buttock_stiffness_asymmetry: f64,
    /// Switchable model features (DESIGN §4.2); the default is the reference occupant.
    pub features: Features,
}

impl Default for EhmParameters {
    /// Seed 004 Table 1 for the contacts (backrest shear, which it does not give, chosen), seed
    /// 001 §4.1 friction coefficients, seed 001 §6 head-in-space gains.
    fn default() -> Self {
        let cushion_shear = (10_000.0, 50.0);
        EhmParameters {
            buttock: ContactParameters {
                stiffness_n_per_m: 37_000.0,
                damping_n_s_per_m: 140.0,
                shear_stiffness_n_per_m: cushion_shear.0,
                shear_damping_n_s_per_m: cushion_shear.1,
                friction_coefficient: 1.6,
                preload_n: 0.0,
            },
            thigh: ContactParameters {
                stiffness_n_per_m: 11_000.0,
                damping_n_s_per_m: 47.0,
                shear_stiffness_n_per_m: cushion_shear.0,
                shear_damping_n_s_per_m: cushion_shear.1,
                friction_coefficient: 1.6,
                preload_n: 0.0,
            },
            // Chosen: 25 N per pad before equilibrium, so that the back rests on its pads; seed 001
            // reports static backrest forces were measured (its ref. [7]) but gives no value. Backrest
            // shear, which seed 004 does not give and seed 001 fitted to the vertical case (§7): 3 kN/m
            // and 50 N·s/m per pad; the cushion's 10 kN/m hangs the back on the backrest and lifts the
            // vertical resonance to 6.8 Hz, above the 4–6 Hz of the literature.
            backrest: ContactParameters {
                stiffness_n_per_m: 37_000.0,
                damping_n_s_per_m: 140.0,
                shear_stiffness_n_per_m: 3_000.0,
                shear_damping_n_s_per_m: 50.0,
                friction_coefficient: 1.2,
                preload_n: 25.0,
            },
            foot: ContactParameters {
                stiffness_n_per_m: 10_000.0,
                damping_n_s_per_m: 50.0,
                shear_stiffness_n_per_m: 50_000.0,
                shear_damping_n_s_per_m: 50.0,
                friction_coefficient: 5.0,
                preload_n: 0.0,
            },
            shear_mode: ShearMode::Restraint,
            integral_rate_per_s: 0.5,
            his_pitch_nms_per_rad: 1.8,
            his_roll_nms_per_rad: 1.8,
            his_yaw_nms_per_rad: 1.0,
            gain_overrides: vec![],
            gravity_mps2: 9.81,
            back_high_pad_offset_m: 0.0,
            buttock_stiffness_asymmetry: 0.0,
            features: Features::default(),
        }
    }
}

/// Default PID gains per joint primitive (chosen; seed 001 Table A1 is not in the text available).
///
/// - Lumbar pitch (T12 and L4/L5) 400 N·m/rad and 180 N·m·s/rad, inside seed 001 §6's ranges (KP
///   200–742, KD 24–200 for J3 and J4); lumbar roll and yaw alike in stiffness, less damped.
/// - Spinal compression (T12 axial) 48 kN/m, seed 004's chest–pelvis element, with 550 N·s/m (seed 004's
///   1000 N·s/m lumps the whole torso of DAViD and overdamps the EHM's 5 Hz mode).
/// - Neck pitch 1400 N·m/rad and 2 N·m·s/rad at both neck joints. This is far above the passive neck
///   bending stiffness that seed 001 §2.3 mentions: with a soft neck (30–80 N·m/rad) the head isolates
///   in pitch above 3 Hz and its vertical acceleration near the 5 Hz resonance falls below the trunk's,
///   against seed 001 §5.1 (vertical acceleration grows from pelvis to trunk to head). The gain lumps
///   reflexive and co-contraction stiffness, and the head-in-space loop still acts; neck roll and yaw
///   stay soft (80 and 20 N·m/rad). A search over lumbar, neck, spinal, hip and backrest-shear values
///   found the growth only with neck pitch gains above about 1000 N·m/rad.
/// - Hips 260 N·m/rad in flexion (26 N·m·s/rad), 200 in abduction, 100 in rotation; knees 100. The
///   seat and floor carry the legs.
pub fn default_gains(joint: &str, primitive: &str) -> JointGains {
    let (kp, kd) = match (joint.trim_end_matches("_left").trim_end_matches("_right"), primitive) {
        ("upper_neck" | "lower_neck", "pitch") => (1_400.0, 2.0),
        ("upper_neck", "yaw") => (20.0, 1.0),
        ("upper_neck" | "lower_neck", _) => (80.0, 3.0),
        ("t12", "axial") => (48_000.0, 550.0),
        ("t12" | "l4_l5", "pitch") => (400.0, 180.0),
        ("t12" | "l4_l5", "yaw") => (300.0, 30.0),
        ("t12" | "l4_l5", _) => (400.0, 40.0),
        ("hip", "pitch") => (260.0, 26.0),
        ("hip", "yaw") => (100.0, 10.0),
        ("hip", _) => (200.0, 20.0),
        ("knee", _) => (100.0, 10.0),
        _ => (100.0, 10.0),
    };
    JointGains { kp, kd }
}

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

/// Sensor points (table coordinates): head centre of gravity (seed 001 Table 1) and forehead; chest at
/// T8 on the back; pelvis on the sacrum; anterior mid-thighs (seed 000 §3.1, "anterior side of the mid
/// femur"). Positions off the CG are chosen on the body surface of seed 001 Fig. 2.
pub const SENSOR_POINTS: [(&str, &str, [f64; 3]); 6] = [
    ("head", "head", [-0.05, 0.0, 0.69]),
    ("head_forehead", "head", [0.045, 0.0, 0.73]),
    ("chest", "upper_torso_with_arms", [-0.18, 0.0, 0.38]),
    ("pelvis", "pelvis", [-0.12, 0.0, 0.03]),
    ("thigh_left", "thigh_left", [0.23, 0.115, 0.10]),
    ("thigh_right", "thigh_right", [0.23, -0.115, 0.10]),
];

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / n, v[1] / n, v[2] / n]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    Vec3(a).cross(Vec3(b)).0
}

fn mat_vec(r: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    Mat3(*r).mul_vec(Vec3(v)).0
}

/// The mass properties `mp` (table coordinates) in a frame where `p_link = r · p + t`.
fn place_mass(mp: &MassProperties, r: &[[f64; 3]; 3], t: [f64; 3]) -> MassProperties {
    let mut out = mp.rotated_about(r, [0.0; 3]);
    for (c, tk) in out.com_m.iter_mut().zip(t) {
        *c += tk;
    }
    out
}

/// The revolute axis of seed 001 Table 2: normal to the plane through the joint above, this joint and
/// the point below, oriented towards +y (left); a positive angle then flexes the limb.
fn limb_plane_axis(above: [f64; 3], at: [f64; 3], below: [f64; 3]) -> [f64; 3] {
    let a = unit(cross(sub(at, above), sub(below, at)));
    if a[1] < 0.0 { [-a[0], -a[1], -a[2]] } else { a }
}

const X: [f64; 3] = [1.0, 0.0, 0.0];
const Y: [f64; 3] = [0.0, 1.0, 0.0];
const Z: [f64; 3] = [0.0, 0.0, 1.0];

/// Builds the tree: a free pelvis (three translations, then yaw, pitch, roll, so that the pelvis
/// orientation is `Rz·Ry·Rx`), then every joint of the table as its primitives, locked joints merged.
pub fn build_topology(bodies: &[BodyRow], joints: &[JointRow], posture: &Posture) -> Result<Topology, ModelError> {
    for b in bodies {
        b.mass_properties().validate(&b.name)?;
    }
    let valid = bodies.iter().map(|b| b.name.clone()).collect::<Vec<_>>().join(", ");
    let find_body = |key: String, name: &str| {
        bodies.iter().find(|b| b.name == name).ok_or_else(|| ModelError::UnknownBody {
            key,
            name: name.into(),
            valid: valid.clone(),
        })
    };
    let pelvis = find_body("root".into(), "pelvis")?;
    let mut topo = Topology::default();
    let mut parent = None;
    let root_primitives = [
        ("x", JointKind::Prismatic, X),
        ("y", JointKind::Prismatic, Y),
        ("z", JointKind::Prismatic, Z),
        ("yaw", JointKind::Revolute, Z),
        ("pitch", JointKind::Revolute, Y),
        ("roll", JointKind::Revolute, X),
    ];
    for (k, (suffix, kind, axis)) in root_primitives.iter().enumerate() {
        let carries = k == root_primitives.len() - 1;
        let idx = topo.push(Link {
            name: format!("pelvis.{suffix}"),
            parent,
            kind: *kind,
            axis: *axis,
            origin_in_parent_m: [0.0; 3],
            mass: if carries { pelvis.mass_properties() } else { MassProperties::ZERO },
            body: carries.then(|| "pelvis".to_string()),
        });
        parent = Some(idx);
    }
    let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    topo.bodies.push(BodyPlacement {
        name: "pelvis".into(),
        link: parent.expect("root"),
        rotation: identity,
        translation_m: [0.0; 3],
    });

    let position = |j: &JointRow| mirror_y(j.position_printed_m);
    let mut pending: Vec<&JointRow> = joints.iter().collect();
    while !pending.is_empty() {
        let before = pending.len();
        let mut rest = Vec::new();
        for j in pending {
            let Some(placement) = topo.body(&j.parent).cloned() else {
                rest.push(j);
                continue;
            };
            let child = find_body(format!("{}.child", j.name), &j.child)?;
            let at = position(j);
            let joint_above = joints.iter().find(|o| o.child == j.parent).map(position);
            let joint_below = joints.iter().find(|o| o.parent == j.child).map(position);
            let mp = child.mass_properties();
            let r = placement.rotation;
            if j.joint_type == JointType::Locked {
                let axis = match (joint_above, child.name.contains("foot") || j.name.contains("ankle")) {
                    (Some(above), true) => limb_plane_axis(above, at, mp.com_m),
                    _ => Y,
                };
                let lock = Mat3::<f64>::rotation(Vec3(axis), posture.locked_angle(&j.name)).0;
                let rotation = Mat3(r).mul_mat(&Mat3(lock)).0;
                let shifted = sub(at, mat_vec(&lock, at));
                let rt = mat_vec(&r, shifted);
                let translation = std::array::from_fn(|k| rt[k] + placement.translation_m[k]);
                let merged = place_mass(&mp, &rotation, translation);
                let link = &mut topo.links[placement.link];
                link.mass = link.mass.combine(&merged);
                topo.bodies.push(BodyPlacement {
                    name: child.name.clone(),
                    link: placement.link,
                    rotation,
                    translation_m: translation,
                });
                continue;
            }
            let primitives: Vec<(&str, JointKind, [f64; 3])> = match j.joint_type {
                JointType::Spherical => {
                    vec![
                        ("yaw", JointKind::Revolute, Z),
                        ("pitch", JointKind::Revolute, Y),
                        ("roll", JointKind::Revolute, X),
                    ]
                }
                JointType::UniversalRollPitch => {
                    vec![("pitch", JointKind::Revolute, Y), ("roll", JointKind::Revolute, X)]
                }
                JointType::SphericalTranslation => {
                    let below = joint_above.ok_or_else(|| ModelError::InvalidParameter {
                        key: format!("{}.type", j.name),
                        value: f64::NAN,
                        valid:
                            "spherical+translation needs a joint below it (the spinal line J3–J4 of seed 001 Table 2)"
                                .into(),
                    })?;
                    vec![
                        ("axial", JointKind::Prismatic, unit(sub(at, below))),
                        ("yaw", JointKind::Revolute, Z),
                        ("pitch", JointKind::Revolute, Y),
                        ("roll", JointKind::Revolute, X),
                    ]
                }
                JointType::Revolute => {
                    let above = joint_above.unwrap_or(sub(at, X));
                    let below = joint_below.unwrap_or(mp.com_m);
                    vec![("flexion", JointKind::Revolute, limb_plane_axis(above, at, below))]
                }
                JointType::Translation => {
                    vec![("x", JointKind::Prismatic, X), ("y", JointKind::Prismatic, Y), ("z", JointKind::Prismatic, Z)]
                }
                JointType::Locked => unreachable!(),
            };
            let origin = placement.link_point(at);
            let rt = mat_vec(&r, at);
            let translation = [-rt[0], -rt[1], -rt[2]];
            let mut parent = placement.link;
            for (k, (suffix, kind, axis)) in primitives.iter().enumerate() {
                let carries = k == primitives.len() - 1;
                parent = topo.push(Link {
                    name: format!("{}.{suffix}", j.name),
                    parent: Some(parent),
                    kind: *kind,
                    axis: mat_vec(&r, *axis),
                    origin_in_parent_m: if k == 0 { origin } else { [0.0; 3] },
                    mass: if carries { place_mass(&mp, &r, translation) } else { MassProperties::ZERO },
                    body: carries.then(|| child.name.clone()),
                });
            }
            topo.bodies.push(BodyPlacement {
                name: child.name.clone(),
                link: parent,
                rotation: r,
                translation_m: translation,
            });
        }
        if rest.len() == before {
            let j = rest[0];
            return Err(ModelError::UnknownBody {
                key: format!("{}.parent", j.name),
                name: j.parent.clone(),
                valid: topo.bodies.iter().map(|b| b.name.clone()).collect::<Vec<_>>().join(", "),
            });
        }
        pending = rest;
    }
    Ok(topo)
}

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

/// Assembles the EHM of seed 001 for `subject` in `posture` with `params`, scaled from seed 001's
/// 50th-percentile male by `scaling::BodyScaling` (tables, contact and sensor points, contact
/// coefficients, gains; every factor is 1 for the reference male).
pub fn assemble_ehm(subject: Subject, posture: Posture, params: &EhmParameters) -> Result<Model, ModelError> {
    validate_parameters(params)?;
    let scaling = BodyScaling::for_subject(&subject);
    let (bodies, joints) = scaling.scale_tables(&tables::ehm_bodies(), &tables::ehm_joints());
    let scaled = scaling.scale_parameters(params);
    assemble_with(subject, posture, &scaled, &bodies, &joints, Some(&scaling))
}

/// The `reflex_delay` feature: the reflexive share r of every joint controller (not the hung masses'
/// passive springs) acts through a first-order lag of time constant T (λ = 1/T), the Padé (0, 1)
/// approximation of the loop's transport delay e^(−sT): the controller keeps (1 − r) of its
/// proportional and derivative gains, and a second, leaky controller on the same DOF gives
/// −λ/(s + λ)·r·(kp + kd·s)·e, realised as −r·kd·λ·e − r·(kp·λ − kd·λ²)·z with ż = e − λz. In steady
/// state the two sum to the original gains, so the equilibrium does not move.
fn add_reflex_delay(
    controllers: &mut Vec<JointController>,
    hung: &[HungMass],
    topology: &Topology,
    r: super::features::ReflexDelay,
) {
    let lambda = 1.0 / r.delay_s;
    let share = r.reflex_fraction;
    let mut delayed = Vec::new();
    for c in controllers.iter_mut() {
        let joint = topology.links[c.dof].name.split_once('.').map_or("", |(j, _)| j);
        if hung.iter().any(|h| h.0 == joint) {
            continue;
        }
        delayed.push(JointController {
            dof: c.dof,
            reference: c.reference,
            kp: share * c.kd * lambda,
            ki: share * (c.kp * lambda - c.kd * lambda * lambda),
            kd: 0.0,
            leak_per_s: lambda,
        });
        c.kp *= 1.0 - share;
        c.kd *= 1.0 - share;
    }
    controllers.extend(delayed);
}

/// The springs of the features' hung masses: (joint, mass kg, natural frequency Hz, damping ratio).
type HungMass = (String, f64, f64, f64);

/// The tables and parameters after the features (see [`apply_features`]).
struct Featured {
    params: EhmParameters,
    bodies: Vec<BodyRow>,
    joints: Vec<JointRow>,
    hung: Vec<HungMass>,
    hands: Vec<HandContact>,
}

/// Applies the features to the tables and parameters: arms separated, joints locked or freed, masses
/// hung on springs (visceral masses scaled with body mass), the tangential law, the head-in-space gains.
fn apply_features(
    params: &EhmParameters,
    subject: &Subject,
    bodies: &[BodyRow],
    joints: &[JointRow],
    mass_ratio: f64,
    move_point: &dyn Fn(&str, [f64; 3]) -> [f64; 3],
) -> Featured {
    let f = &params.features;
    let mut p = params.clone();
    if !f.seat_shear && p.shear_mode == ShearMode::Restraint {
        // Madymo's default ramp velocity; a `shear_mode` given as friction keeps its own.
        p.shear_mode = ShearMode::Friction { ramp_velocity_mps: 0.1 };
    }
    if !f.head_in_space {
        (p.his_pitch_nms_per_rad, p.his_roll_nms_per_rad, p.his_yaw_nms_per_rad) = (0.0, 0.0, 0.0);
    }
    let mut bodies = bodies.to_vec();
    let mut joints = joints.to_vec();
    let hands = match &f.separate_arms {
        Some(a) => add_arms(a, subject.sex, subject.stature_m, &mut bodies, &mut joints, move_point),
        None => vec![],
    };
    let mut scaled = f.clone();
    if let Some(v) = &mut scaled.wobbling_viscera {
        v.thoracic_mass_kg *= mass_ratio;
        v.abdominal_mass_kg *= mass_ratio;
    }
    let added = scaled.edit_tables(&mut bodies, &mut joints);
    let mut hung: Vec<HungMass> = added
        .iter()
        .map(|j| {
            let v = scaled.wobbling_viscera.expect("viscera added");
            let m = bodies.iter().find(|b| b.name == j.child).map_or(0.0, |b| b.mass_kg);
            (j.name.clone(), m, v.natural_frequency_hz, v.damping_ratio)
        })
        .collect();
    joints.extend(added);
    if let Some(s) = &f.sensor_mounting
        && s.mass_kg > 0.0
    {
        for name in &s.sensors {
            if let Some((_, body, point)) = SENSOR_POINTS.iter().find(|(n, _, _)| n == name) {
                let at = tables::mirror_y(move_point(body, *point));
                let joint =
                    super::features::take_mass(&mut bodies, &format!("sensor_{name}"), s.mass_kg, &[body], Some(at));
                hung.push((joint.name.clone(), s.mass_kg, s.natural_frequency_hz, s.damping_ratio));
                joints.push(joint);
            }
        }
    }
    Featured { params: p, bodies, joints, hung, hands }
}

/// Assembles a model from body and joint tables as given (for example read with
/// [`tables::parse_body_table`]), without scaling.
pub fn assemble(
    subject: Subject,
    posture: Posture,
    params: &EhmParameters,
    bodies: &[BodyRow],
    joints: &[JointRow],
) -> Result<Model, ModelError> {
    validate_parameters(params)?;
    assemble_with(subject, posture, params, bodies, joints, None)
}

fn assemble_with(
    subject: Subject,
    posture: Posture,
    params: &EhmParameters,
    bodies: &[BodyRow],
    joints: &[JointRow],
    scaling: Option<&BodyScaling>,
) -> Result<Model, ModelError> {
    let reference_hips = {
        let hip = |side: &str| {
            tables::ehm_joints()
                .iter()
                .find(|j| j.name == format!("hip_{side}"))
                .map_or([0.0; 3], |j| mirror_y(j.position_printed_m))
        };
        [("left", hip("left")), ("right", hip("right"))]
    };
    let move_point = |body: &str, p: [f64; 3]| match scaling {
        Some(s) => s.point(body, p, &reference_hips),
        None => p,
    };
    let mass_ratio = scaling.map_or(1.0, |s| s.mass_ratio);
    let Featured { params, bodies, joints, hung, hands } =
        apply_features(params, &subject, bodies, joints, mass_ratio, &move_point);
    let params = &params;
    let topology = build_topology(&bodies, &joints, &posture)?;
    // A joint freed by a feature starts where the posture locked it.
    let nominal_q: Vec<f64> = topology
        .links
        .iter()
        .map(|l| match (posture.joint_angles_rad.iter().find(|(n, _)| *n == l.name), l.name.split_once('.')) {
            (Some((_, v)), _) => *v,
            (None, Some((joint, "pitch"))) => posture.locked_angle(joint),
            _ => 0.0,
        })
        .collect();
    let mut controllers = Vec::new();
    for (dof, link) in topology.links.iter().enumerate() {
        let (joint, primitive) = link.name.split_once('.').expect("joint.primitive");
        if joint == "pelvis" {
            continue;
        }
        if let Some((_, m, f_hz, zeta)) = hung.iter().find(|h| h.0 == joint) {
            // A hung mass's spring-damper: no integral action, so it sags under gravity.
            let w = std::f64::consts::TAU * f_hz;
            controllers.push(JointController {
                dof,
                reference: 0.0,
                kp: m * w * w,
                ki: 0.0,
                kd: 2.0 * zeta * m * w,
                leak_per_s: 0.0,
            });
            continue;
        }
        let mut gains = params
            .gain_overrides
            .iter()
            .find(|(n, _)| *n == link.name)
            .map_or_else(|| default_gains(joint, primitive), |(_, g)| *g);
        if let (Some(p), "sacroiliac") = (&params.features.pelvis_mobility, joint) {
            gains = JointGains { kp: p.stiffness_nm_per_rad, kd: p.damping_nms_per_rad };
        }
        // Relaxed arms (separate_arms): passive spring-dampers without integral action, so the forearms
        // settle onto the thighs under their weight.
        let relaxed_arm = match (&params.features.separate_arms, is_arm_joint(joint)) {
            (Some(a), true) => {
                gains = if joint.starts_with("shoulder") {
                    JointGains { kp: a.shoulder_stiffness_nm_per_rad, kd: a.shoulder_damping_nms_per_rad }
                } else {
                    JointGains { kp: a.elbow_stiffness_nm_per_rad, kd: a.elbow_damping_nms_per_rad }
                };
                true
            }
            _ => false,
        };
        let integral_rate = if relaxed_arm { 0.0 } else { params.integral_rate_per_s };
        let factor = scaling.map_or(1.0, |s| s.gain_factor(joint, primitive));
        let (tension_k, tension_c) =
            params.features.muscle_tension.map_or((1.0, 1.0), |t| (t.stiffness_factor, t.damping_factor));
        controllers.push(JointController {
            dof,
            reference: nominal_q[dof],
            kp: gains.kp * factor * tension_k,
            ki: gains.kp * factor * tension_k * integral_rate,
            kd: gains.kd * factor * tension_c,
            leak_per_s: 0.0,
        });
    }
    if let Some(r) = params.features.reflex_delay.filter(|r| r.reflex_fraction > 0.0) {
        add_reflex_delay(&mut controllers, &hung, &topology, r);
    }
    let dof = |name: &str| topology.link_index(name);
    let head_in_space = [
        ("upper_neck.pitch", params.his_pitch_nms_per_rad),
        ("lower_neck.pitch", params.his_pitch_nms_per_rad),
        ("upper_neck.roll", params.his_roll_nms_per_rad),
        ("lower_neck.roll", params.his_roll_nms_per_rad),
        ("upper_neck.yaw", params.his_yaw_nms_per_rad),
    ]
    .iter()
    .filter(|(_, g)| *g != 0.0)
    .filter_map(|(n, g)| dof(n).map(|d| HeadInSpaceLoop { dof: d, gain_nms_per_rad: *g }))
    .collect();
    let sensors = SENSOR_POINTS
        .iter()
        .map(|(name, body, p)| {
            // A skin-mounted sensor reads its own mass (sensor_mounting), at that mass's centre.
            let mounted = format!("sensor_{name}");
            let body = if topology.body(&mounted).is_some() { mounted.as_str() } else { body };
            place(&topology, &format!("sensor.{name}"), body, move_point(body, *p)).map(|(link, point_m)| Sensor {
                name: name.to_string(),
                link,
                point_m,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let head_link = topology.body("head").map(|b| b.link).unwrap_or(0);
    let mut model = Model {
        subject,
        posture,
        topology,
        controllers,
        head_in_space,
        head_link,
        contacts: vec![],
        sensors,
        gravity_mps2: params.gravity_mps2,
        nominal_q,
    };
    model.contacts = place_contacts(&model, params, &move_point, &hands)?;
    Ok(model)
}

/// The link carrying `body` and the table point `p` in that link's frame.
fn place(topology: &Topology, key: &str, body: &str, p: [f64; 3]) -> Result<(usize, [f64; 3]), ModelError> {
    let b = topology.body(body).ok_or_else(|| ModelError::UnknownBody {
        key: key.into(),
        name: body.into(),
        valid: topology.bodies.iter().map(|b| b.name.clone()).collect::<Vec<_>>().join(", "),
    })?;
    Ok((b.link, b.link_point(p)))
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

fn place_contacts(
    model: &Model,
    params: &EhmParameters,
    move_point: &dyn Fn(&str, [f64; 3]) -> [f64; 3],
    hands: &[HandContact],
) -> Result<Vec<ContactElement>, ModelError> {
    let dynamics = Dynamics::<f64>::new(model);
    let mut ws = Workspace::new(&dynamics);
    let zeros = vec![0.0; model.dof_count()];
    dynamics.kinematics(&mut ws, &model.nominal_q, &zeros, Vec3::zero());
    let mut contacts = Vec::new();
    for (name, body, surface, p) in CONTACT_POINTS {
        if name.starts_with("back_high") && model.posture.back_support == BackSupport::Low {
            continue;
        }
        let mut cp = match (surface, name.starts_with("buttock")) {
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
        let (nominal, _) = dynamics.point_state(&ws, link, Vec3(point_m), Vec3::zero());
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
            foam: match (&params.features.foam_nonlinearity, surface) {
                (Some(f), Surface::SeatPan | Surface::Backrest) => f.law(),
                _ => Default::default(),
            },
            bonded: false,
        });
    }
    if let Some(arms) = &params.features.separate_arms {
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
            let (nominal, _) = dynamics.point_state(&ws, link, Vec3(point_m), Vec3::zero());
            let local = ws.rot[thigh.link].tr_mul_vec(nominal - ws.pos[thigh.link]).0;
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
            });
        }
    }
    if let Some(v) = &params.features.wobbling_viscera {
        contacts.extend(viscera_coupling(model, &dynamics, &ws, v));
    }
    Ok(contacts)
}

/// The bonded spring-damper between the thoracic and the abdominal wobbling masses
/// (`WobblingViscera::coupling_ratio`), at the midpoint of their centres in the nominal posture; none
/// when either mass or the ratio is zero.
fn viscera_coupling(
    model: &Model,
    dynamics: &Dynamics<f64>,
    ws: &Workspace<f64>,
    v: &super::features::WobblingViscera,
) -> Option<ContactElement> {
    let (thorax, abdomen) = (model.topology.body("thoracic_viscera")?, model.topology.body("abdominal_viscera")?);
    if v.coupling_ratio <= 0.0 {
        return None;
    }
    let mass = |b: &BodyPlacement| model.topology.links[b.link].mass;
    let (mt, ma) = (mass(thorax), mass(abdomen));
    let centre =
        |b: &BodyPlacement, m: &MassProperties| dynamics.point_state(ws, b.link, Vec3(m.com_m), Vec3::zero()).0;
    let (ct, ca) = (centre(thorax, &mt), centre(abdomen, &ma));
    let midpoint = (ct + ca).scale(0.5);
    let w = std::f64::consts::TAU * v.natural_frequency_hz;
    let stiffness = v.coupling_ratio * mt.mass_kg * w * w;
    let reduced = mt.mass_kg * ma.mass_kg / (mt.mass_kg + ma.mass_kg);
    let local = |b: &BodyPlacement, p: Vec3<f64>| ws.rot[b.link].tr_mul_vec(p - ws.pos[b.link]);
    // The normal from the abdominal towards the thoracic mass, in the abdominal link's axes.
    let normal = ws.rot[abdomen.link].tr_mul_vec((ct - ca).normalized());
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
    })
}

fn validate_parameters(params: &EhmParameters) -> Result<(), ModelError> {
    let positive = "a finite value > 0";
    let non_negative = "a finite value ≥ 0";
    let check = |key: String, value: f64, strictly: bool| {
        let ok = value.is_finite() && if strictly { value > 0.0 } else { value >= 0.0 };
        if ok {
            Ok(())
        } else {
            Err(ModelError::InvalidParameter {
                key,
                value,
                valid: (if strictly { positive } else { non_negative }).into(),
            })
        }
    };
    for (name, c) in
        [("buttock", params.buttock), ("thigh", params.thigh), ("backrest", params.backrest), ("foot", params.foot)]
    {
        check(format!("contact.{name}.stiffness_n_per_m"), c.stiffness_n_per_m, true)?;
        check(format!("contact.{name}.damping_n_s_per_m"), c.damping_n_s_per_m, false)?;
        check(format!("contact.{name}.shear_stiffness_n_per_m"), c.shear_stiffness_n_per_m, false)?;
        check(format!("contact.{name}.shear_damping_n_s_per_m"), c.shear_damping_n_s_per_m, false)?;
        check(format!("contact.{name}.friction_coefficient"), c.friction_coefficient, false)?;
        check(format!("contact.{name}.preload_n"), c.preload_n, false)?;
    }
    check("integral_rate_per_s".into(), params.integral_rate_per_s, false)?;
    check("gravity_mps2".into(), params.gravity_mps2, false)?;
    if params.buttock_stiffness_asymmetry.is_nan() || params.buttock_stiffness_asymmetry.abs() > 0.5 {
        return Err(ModelError::InvalidParameter {
            key: "buttock_stiffness_asymmetry".into(),
            value: params.buttock_stiffness_asymmetry,
            valid: "−0.5–0.5".into(),
        });
    }
    if params.back_high_pad_offset_m.is_nan() || params.back_high_pad_offset_m.abs() > 0.15 {
        return Err(ModelError::InvalidParameter {
            key: "back_high_pad_offset_m".into(),
            value: params.back_high_pad_offset_m,
            valid: "−0.15–0.15 m".into(),
        });
    }
    if let ShearMode::Friction { ramp_velocity_mps } = params.shear_mode {
        check("shear_mode.ramp_velocity_mps".into(), ramp_velocity_mps, true)?;
    }
    for (name, g) in &params.gain_overrides {
        check(format!("gains.{name}.kp"), g.kp, false)?;
        check(format!("gains.{name}.kd"), g.kd, false)?;
    }
    Ok(())
}
