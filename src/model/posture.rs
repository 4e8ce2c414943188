//! Postures as data: seat geometry, back support and the reference angles of the joints.
//!
//! Joint angles are offsets from the configuration printed in seed 001 Tables 1–2 (the erect posture on
//! the reference seat: backrest 12° from vertical, seat pan 5°, footrest 5°, seed 001 §2.1). Sign
//! convention (right-handed, x forward, y left, z up): a positive pitch turns +x towards −z (the head
//! nods forward, the pelvis tilts forward).

use serde::Serialize;

/// Back support pads (seed 001 §3.1): the low pad at the posterior superior iliac spine, the high pad
/// at the inferior angle of the scapula. High support has both pads, low support only the lower one,
/// `None` no backrest at all (the condition of ISO 5982:2001 and of Fairley & Griffin 1989).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum BackSupport {
    High,
    Low,
    /// Only the upper pad, at the scapulae: a flat board meets an upright back there, and the lumbar
    /// lordosis keeps the low back off it.
    Upper,
    None,
}

/// What the occupant sits on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum SeatSurface {
    /// Today's pads (seed 004 Table 1): each seat contact lumps a cushion and the body's tissue.
    Cushion,
    /// A rigid flat seat and rigid backrest: each contact is the body's soft tissue alone
    /// (`EhmParameters::tissue`), the laboratory condition of ISO 5982 and of most biodynamic data.
    Rigid,
}

impl SeatSurface {
    /// Valid values of `[seat] surface`.
    pub const NAMES: [&'static str; 2] = ["cushion", "rigid"];

    /// The surface called `name`, or a message with the valid names.
    pub fn by_name(name: &str) -> Result<SeatSurface, String> {
        match name {
            "cushion" => Ok(SeatSurface::Cushion),
            "rigid" => Ok(SeatSurface::Rigid),
            _ => Err(format!("\"{name}\" is not a seat surface; valid: {}", SeatSurface::NAMES.join(", "))),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            SeatSurface::Cushion => "cushion",
            SeatSurface::Rigid => "rigid",
        }
    }
}

/// Where the feet rest.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Feet {
    /// On a footrest that moves with the seat (the default; seed 001's rig and ISO 5982's condition).
    Moving,
    /// On a floor that stays still while the seat moves (a seat shaken apart from the floor, as in
    /// many laboratory studies): the feet's contacts follow the floor, which moves relative to the seat
    /// by the seat's translation reversed (`excitation::BaseMotion::floor_offset_m`). Under a rotation of
    /// the seat the floor turns with it (only the translation is taken away).
    Stationary,
}

impl Feet {
    /// Valid values of `[seat] feet`.
    pub const NAMES: [&'static str; 2] = ["moving", "stationary"];

    /// The feet called `name`, or a message with the valid names.
    pub fn by_name(name: &str) -> Result<Feet, String> {
        match name {
            "moving" => Ok(Feet::Moving),
            "stationary" => Ok(Feet::Stationary),
            _ => Err(format!("\"{name}\" is not a place for the feet; valid: {}", Feet::NAMES.join(", "))),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Feet::Moving => "moving",
            Feet::Stationary => "stationary",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Posture {
    pub name: String,
    /// Backrest angle from vertical, degrees (seed 001: 12°, seed 004: 23°); valid 0–45°.
    pub backrest_angle_deg: f64,
    /// Seat pan angle from horizontal, front edge up, degrees (seed 001: 5°); valid −10–30°.
    pub seat_pan_angle_deg: f64,
    /// Footrest angle from horizontal, toe up, degrees (seed 001: 5°, seed 004: 20°); valid −10–45°.
    pub footrest_angle_deg: f64,
    pub back_support: BackSupport,
    /// The seat's surface: cushion pads (default) or rigid (`[seat] surface`).
    pub surface: SeatSurface,
    /// Where the feet rest: a footrest moving with the seat (default) or a stationary floor
    /// (`[seat] feet`).
    pub feet: Feet,
    /// Reference angles (rad) of degrees of freedom, by DOF name (`pelvis.pitch`, `knee_left.flexion`…);
    /// DOFs not named stay at 0.
    pub joint_angles_rad: Vec<(String, f64)>,
    /// Angles (rad) at which locked joints are locked, by joint name (`ankle_left`…).
    pub locked_angles_rad: Vec<(String, f64)>,
}

fn both_sides(name: &str, value: f64) -> [(String, f64); 2] {
    let (joint, dof) = name.split_once('.').expect("joint.dof");
    [(format!("{joint}_left.{dof}"), value), (format!("{joint}_right.{dof}"), value)]
}

impl Posture {
    /// Names of the built-in postures.
    pub const BUILT_IN: [&'static str; 6] =
        ["erect_high", "erect_low", "slouched_high", "rig_david", "erect_no_backrest", "erect_vertical_backrest"];

    /// Seed 001 erect posture with high back support (Fig. 2, the printed configuration).
    pub fn erect_high() -> Posture {
        Posture {
            name: "erect_high".into(),
            backrest_angle_deg: 12.0,
            seat_pan_angle_deg: 5.0,
            footrest_angle_deg: 5.0,
            back_support: BackSupport::High,
            surface: SeatSurface::Cushion,
            feet: Feet::Moving,
            joint_angles_rad: vec![],
            locked_angles_rad: vec![],
        }
    }

    /// Seed 001 erect posture with only the low back support pad (Fig. 4 right).
    pub fn erect_low() -> Posture {
        Posture { name: "erect_low".into(), back_support: BackSupport::Low, ..Posture::erect_high() }
    }

    /// Upright without a backrest (ISO 5982:2001's condition; Fairley & Griffin 1989): the erect
    /// configuration of seed 001 Tables 1–2 (head over the pelvis within 4°), no back contact. The arms
    /// are lumped into the upper torso, so the hands are in the lap in effect; with `separate_arms` they
    /// rest on the thighs.
    pub fn erect_no_backrest() -> Posture {
        Posture { name: "erect_no_backrest".into(), back_support: BackSupport::None, ..Posture::erect_high() }
    }

    /// Upright against a flat vertical backrest (0°): the rigid vertical backrest of the backrest
    /// studies (e.g. Toward & Griffin 2009; Paddan & Griffin 1988). The line through the two back pads
    /// of the printed posture leans back atan(0.04/0.30) = 7.6° (`model::contacts`), so the pelvis tilts
    /// forward by that much, the hips take it up to keep the thighs on the seat and the neck to keep
    /// the head level. The back meets the board at the scapulae only (`BackSupport::Upper`): at static
    /// equilibrium a lumbar pad on the same vertical plane carries no load.
    pub fn erect_vertical_backrest() -> Posture {
        let upright = (0.04f64 / 0.30).atan();
        let mut angles = vec![
            ("pelvis.pitch".to_string(), upright),
            ("lower_neck.pitch".to_string(), -upright / 2.0),
            ("upper_neck.pitch".to_string(), -upright / 2.0),
        ];
        angles.extend(both_sides("hip.pitch", -upright));
        Posture {
            name: "erect_vertical_backrest".into(),
            backrest_angle_deg: 0.0,
            back_support: BackSupport::Upper,
            joint_angles_rad: angles,
            ..Posture::erect_high()
        }
    }

    /// Seed 001 slouched posture with high support (Fig. 4 left). Seed 001 Table 3 (the pelvis–T8 angles)
    /// is not in the text we have: the angles here are chosen — pelvis tilted back 12°, taken up by lumbar
    /// (L4/L5 6°, T12 4°) and neck flexion so that the head stays level, hips flexed to keep the thighs on
    /// the seat.
    pub fn slouched_high() -> Posture {
        let pelvis_tilt = -12f64.to_radians();
        let mut angles = vec![
            ("pelvis.pitch".to_string(), pelvis_tilt),
            ("l4_l5.pitch".to_string(), 6f64.to_radians()),
            ("t12.pitch".to_string(), 4f64.to_radians()),
            ("lower_neck.pitch".to_string(), 1f64.to_radians()),
            ("upper_neck.pitch".to_string(), 1f64.to_radians()),
        ];
        angles.extend(both_sides("hip.pitch", -pelvis_tilt));
        Posture { name: "slouched_high".into(), joint_angles_rad: angles, ..Posture::erect_high() }
    }

    /// Seed 004's SEDYA rig posture (§3): backrest 23°, knee angle 117°, foot 20° from horizontal. The
    /// trunk reclines 11° more than the printed posture (pelvis pitch −11°, hips +11° keep the thighs on
    /// the seat, the neck takes up the head's 11°); the printed knee angle is 113.4°, so the knees extend
    /// 3.6°; the ankles are locked so that the feet sit at 20°.
    pub fn rig_david() -> Posture {
        let recline = -11f64.to_radians();
        let knee = -3.6f64.to_radians();
        let foot_extra = -15f64.to_radians();
        let mut angles = vec![
            ("pelvis.pitch".to_string(), recline),
            ("lower_neck.pitch".to_string(), -recline / 2.0),
            ("upper_neck.pitch".to_string(), -recline / 2.0),
        ];
        angles.extend(both_sides("hip.pitch", -recline));
        angles.extend(both_sides("knee.flexion", knee));
        let ankle = foot_extra - knee;
        Posture {
            name: "rig_david".into(),
            backrest_angle_deg: 23.0,
            footrest_angle_deg: 20.0,
            joint_angles_rad: angles,
            locked_angles_rad: vec![("ankle_left".into(), ankle), ("ankle_right".into(), ankle)],
            ..Posture::erect_high()
        }
    }

    /// A built-in posture by name.
    pub fn by_name(name: &str) -> Option<Posture> {
        Some(match name {
            "erect_high" => Posture::erect_high(),
            "erect_low" => Posture::erect_low(),
            "slouched_high" => Posture::slouched_high(),
            "rig_david" => Posture::rig_david(),
            "erect_no_backrest" => Posture::erect_no_backrest(),
            "erect_vertical_backrest" => Posture::erect_vertical_backrest(),
            _ => return None,
        })
    }

    pub fn joint_angle(&self, dof: &str) -> f64 {
        self.joint_angles_rad.iter().find(|(n, _)| n == dof).map_or(0.0, |(_, v)| *v)
    }

    pub fn locked_angle(&self, joint: &str) -> f64 {
        self.locked_angles_rad.iter().find(|(n, _)| n == joint).map_or(0.0, |(_, v)| *v)
    }
}
