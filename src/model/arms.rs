//! The `separate_arms` feature's bodies, joints and hand contacts (docs/design.md §4.2): each upper arm and
//! forearm (with its hand) taken out of seed 001's `upper_torso_with_arms` by de Leva's (1996) mass
//! fractions, hung on a spherical shoulder and a revolute elbow, the hand resting on the top of the
//! thigh (seed 004: "the hands laying down smoothly on top of the thighs", with its hand–thigh element).
//!
//! Geometry, in table coordinates of this project's frame (x forward, y left, z up, from the pelvis),
//! chosen for seed 001's 50th-percentile male and moved to each subject like every other point: the
//! shoulder joint centre 0.18 m beside the midline, 0.05 m below the lower neck joint and anterior to the
//! spine; the hand's centre of mass on the top of the thigh at 0.30 m from the hip. Segment lengths are
//! de Leva's scaled by stature; the elbow is where the two segments meet, below the shoulder–hand line.

use super::Sex;
use super::features::SeparateArms;
use super::tables::{BodyRow, DELEVA_STATURE_M, JointRow, JointType, deleva_arm, mirror_y};
use super::topology::MassProperties;
use crate::math::Vec3;

/// The lumped body the arms are taken out of.
pub const UPPER_TORSO: &str = "upper_torso_with_arms";
/// Left shoulder joint centre (m, table coordinates; the right one mirrored).
const SHOULDER_LEFT_M: [f64; 3] = [-0.07, 0.18, 0.46];
/// Left hand's centre of mass resting on the thigh (m, table coordinates).
const HAND_LEFT_M: [f64; 3] = [0.33, 0.13, 0.125];
/// The arm is kept at most this fraction of its full reach when a subject's hand point is too far.
const MAX_REACH: f64 = 0.98;

/// One hand's contact with its thigh, in table coordinates: the hand's point, and the thigh surface's
/// normal (perpendicular to the femur, upwards) and tangents (along the femur, and across it).
#[derive(Clone, Debug, PartialEq)]
pub struct HandContact {
    pub name: String,
    pub hand_body: String,
    pub thigh_body: String,
    pub point_m: [f64; 3],
    pub normal: [f64; 3],
    pub tangents: [[f64; 3]; 2],
}

/// The arm joints' names (for their gains): `shoulder_left`, `elbow_right`, …
pub fn is_arm_joint(joint: &str) -> bool {
    joint.starts_with("shoulder_") || joint.starts_with("elbow_")
}

fn v(a: [f64; 3]) -> Vec3<f64> {
    Vec3(a)
}

/// A slender segment's mass properties (project frame): centre of mass at `com`, long axis `axis`,
/// radii of gyration `r` (m) about the antero-posterior, medio-lateral and long axes.
fn segment_mass(mass_kg: f64, com: Vec3<f64>, axis: Vec3<f64>, r: [f64; 3]) -> MassProperties {
    let y = v([0.0, 1.0, 0.0]);
    let ml = (y - axis.scale(y.dot(axis))).normalized();
    let ap = axis.cross(ml);
    let inertia = std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            [(ap, r[0]), (ml, r[1]), (axis, r[2])].iter().map(|(e, rk)| mass_kg * rk * rk * e.0[i] * e.0[j]).sum()
        })
    });
    MassProperties { mass_kg, com_m: com.0, inertia_com_kgm2: inertia }
}

/// The relaxed arm from `shoulder` reaching for `target` (m): the hand's centre on the line towards
/// it, at most `MAX_REACH` of the arm's length away, and the elbow with |E − S| = `l1`,
/// |H − E| = `l2`, in the plane of the shoulder–hand line and the vertical, below that line (law of
/// cosines). Returns (elbow, hand centre).
fn arm_pose(shoulder: Vec3<f64>, target: Vec3<f64>, l1: f64, l2: f64) -> (Vec3<f64>, Vec3<f64>) {
    let d_full = (target - shoulder).norm();
    let u = (target - shoulder).scale(1.0 / d_full);
    let d = d_full.min(MAX_REACH * (l1 + l2));
    let hand_com = shoulder + u.scale(d);
    let down = v([0.0, 0.0, -1.0]);
    let w = (down - u.scale(down.dot(u))).normalized();
    let a = (l1 * l1 - l2 * l2 + d * d) / (2.0 * d);
    let elbow = shoulder + u.scale(a) + w.scale((l1 * l1 - a * a).max(0.0).sqrt());
    (elbow, hand_com)
}

/// Takes the arms out of the upper torso (it keeps its centre of gravity and its inertia per kilogram)
/// and adds, per side, the upper arm and forearm-with-hand bodies and the shoulder and elbow joints;
/// returns the hand contacts. `move_point` moves a reference point of a body to this subject. Nothing is
/// added at `mass_fraction` 0.
pub fn add_arms(
    arms: &SeparateArms,
    sex: Sex,
    stature_m: f64,
    bodies: &mut Vec<BodyRow>,
    joints: &mut Vec<JointRow>,
    move_point: &dyn Fn(&str, [f64; 3]) -> [f64; 3],
) -> Vec<HandContact> {
    let Some(torso_index) = bodies.iter().position(|b| b.name == UPPER_TORSO) else { return vec![] };
    if arms.mass_fraction <= 0.0 {
        return vec![];
    }
    let torso_mass = bodies[torso_index].mass_kg;
    let group = super::scaling::deleva_group_percent(UPPER_TORSO, sex);
    let reference_stature = DELEVA_STATURE_M.iter().find(|(s, _)| *s == sex).expect("sex").1;
    let (upper, fore, hand) = (deleva_arm("upper_arm", sex), deleva_arm("forearm", sex), deleva_arm("hand", sex));
    let length = |l: f64| l * stature_m / reference_stature;
    let mass = |pct: f64| torso_mass * arms.mass_fraction * pct / group;
    let leg_joints: Vec<(String, Vec3<f64>)> =
        joints.iter().map(|j| (j.name.clone(), v(mirror_y(j.position_printed_m)))).collect();
    let joint_at = |name: &str| leg_joints.iter().find(|(n, _)| n == name).map(|j| j.1).expect("leg joint");
    let mut contacts = Vec::new();
    let mut taken = 0.0;
    for (side, sign) in [("left", 1.0), ("right", -1.0)] {
        let mirror = |p: [f64; 3]| [p[0], sign * p[1], p[2]];
        let thigh = format!("thigh_{side}");
        let shoulder = v(move_point(UPPER_TORSO, mirror(SHOULDER_LEFT_M)));
        let (l1, l_fore, l_hand) = (length(upper.length_m), length(fore.length_m), length(hand.length_m));
        let l2 = l_fore + l_hand * hand.com_pct / 100.0;
        let target = v(move_point(&thigh, mirror(HAND_LEFT_M)));
        let (elbow, hand_com) = arm_pose(shoulder, target, l1, l2);
        let upper_axis = (elbow - shoulder).normalized();
        let fore_axis = (hand_com - elbow).normalized();
        let radii = |s: &super::tables::DeLevaSegment, l: f64| {
            [s.r_sagittal_pct, s.r_transverse_pct, s.r_longitudinal_pct].map(|r| r / 100.0 * l)
        };
        let m_upper = mass(upper.mass_pct);
        let upper_mp = segment_mass(
            m_upper,
            shoulder + (elbow - shoulder).scale(upper.com_pct / 100.0),
            upper_axis,
            radii(&upper, l1),
        );
        let fore_mp = segment_mass(
            mass(fore.mass_pct),
            elbow + fore_axis.scale(l_fore * fore.com_pct / 100.0),
            fore_axis,
            radii(&fore, l_fore),
        );
        let hand_mp = segment_mass(mass(hand.mass_pct), hand_com, fore_axis, radii(&hand, l_hand));
        let forearm_hand = fore_mp.combine(&hand_mp);
        taken += upper_mp.mass_kg + forearm_hand.mass_kg;
        let (upper_name, fore_name) = (format!("upper_arm_{side}"), format!("forearm_hand_{side}"));
        bodies.push(BodyRow::from_mass_properties(&upper_name, &upper_mp));
        bodies.push(BodyRow::from_mass_properties(&fore_name, &forearm_hand));
        joints.extend(arm_joints(side, shoulder, elbow));
        let femur = (joint_at(&format!("knee_{side}")) - joint_at(&format!("hip_{side}"))).normalized();
        contacts.push(hand_contact(side, fore_name, thigh, hand_com, femur));
    }
    let torso = &mut bodies[torso_index];
    let keep = (torso.mass_kg - taken) / torso.mass_kg;
    torso.mass_kg -= taken;
    torso.inertia_kgm2 = torso.inertia_kgm2.map(|i| i * keep);
    torso.products_kgm2 = torso.products_kgm2.map(|i| i * keep);
    contacts
}

/// One side's spherical shoulder (upper torso to upper arm) and revolute elbow (upper arm to forearm).
fn arm_joints(side: &str, shoulder: Vec3<f64>, elbow: Vec3<f64>) -> [JointRow; 2] {
    [
        JointRow {
            name: format!("shoulder_{side}"),
            parent: UPPER_TORSO.into(),
            child: format!("upper_arm_{side}"),
            joint_type: JointType::Spherical,
            position_printed_m: mirror_y(shoulder.0),
        },
        JointRow {
            name: format!("elbow_{side}"),
            parent: format!("upper_arm_{side}"),
            child: format!("forearm_hand_{side}"),
            joint_type: JointType::Revolute,
            position_printed_m: mirror_y(elbow.0),
        },
    ]
}

/// One side's hand resting on its thigh at the hand's centre `hand_com`: the normal the vertical made
/// perpendicular to the femur's axis `femur`, the tangents along the femur and across it.
fn hand_contact(
    side: &str,
    hand_body: String,
    thigh_body: String,
    hand_com: Vec3<f64>,
    femur: Vec3<f64>,
) -> HandContact {
    let z = v([0.0, 0.0, 1.0]);
    let normal = (z - femur.scale(z.dot(femur))).normalized();
    HandContact {
        name: format!("hand_{side}"),
        hand_body,
        thigh_body,
        point_m: hand_com.0,
        normal: normal.0,
        tangents: [femur.0, normal.cross(femur).0],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tables::{ehm_bodies, ehm_joints};

    /// For seed 001's male: the segments meet at the elbow with de Leva's lengths scaled by stature
    /// (1.76/1.741), each arm takes de Leva's share of the upper torso, and the upper arm's moment of
    /// inertia about its own long axis is m·(r·L)².
    #[test]
    fn arms_have_de_leva_lengths_masses_and_inertias() {
        let (mut bodies, mut joints) = (ehm_bodies(), ehm_joints());
        let torso = bodies.iter().find(|b| b.name == UPPER_TORSO).unwrap().mass_kg;
        let hands = add_arms(&SeparateArms::default(), Sex::Male, 1.76, &mut bodies, &mut joints, &|_, p| p);
        assert_eq!(hands.len(), 2);
        let at = |name: &str| v(mirror_y(joints.iter().find(|j| j.name == name).unwrap().position_printed_m));
        let scale = 1.76 / 1.741;
        let (s, e) = (at("shoulder_left"), at("elbow_left"));
        assert!(((e - s).norm() - 0.2817 * scale).abs() < 1e-12);
        let hand = v(hands[0].point_m);
        assert!(((hand - e).norm() - (0.2689 + 0.0862 * 0.79) * scale).abs() < 1e-12);
        let upper = bodies.iter().find(|b| b.name == "upper_arm_left").unwrap();
        let share = 2.71 / (15.96 + 2.0 * (2.71 + 1.62 + 0.61));
        assert!((upper.mass_kg - torso * share).abs() < 1e-12);
        let i = upper.mass_properties().inertia_com_kgm2;
        let axis = (e - s).normalized().0;
        let about_axis: f64 =
            (0..3).flat_map(|a| (0..3).map(move |b| (a, b))).map(|(a, b)| axis[a] * i[a][b] * axis[b]).sum();
        let expected = upper.mass_kg * (0.158 * 0.2817 * scale).powi(2);
        assert!((about_axis - expected).abs() < 1e-12, "{about_axis} vs {expected}");
        let total = |bs: &[BodyRow]| bs.iter().map(|b| b.mass_kg).sum::<f64>();
        assert!((total(&bodies) - total(&ehm_bodies())).abs() < 1e-9, "mass kept");
    }
}
