//! Model features (docs/design.md §4.2): the effects the papers disagree about, as switchable, nested parts of
//! the occupant. A feature is data: it edits the joint and body tables (a degree of freedom locked or
//! freed, a mass taken out of a body and hung on a spring), the controllers' gains, or a contact law;
//! the stepper and the kernel run whatever tables result. At its null value a feature vanishes exactly
//! (a factor of 1, or the part not added at all).
//!
//! The reference occupant (seed 001's EHM) has `spine_compression`, `head_in_space` and `seat_shear` on
//! and the rest off.

pub mod registry;

use super::tables::{BodyRow, JointRow, JointType};
use registry::FEATURES;
use serde::{Deserialize, Serialize};

/// The arms as bodies of their own (seed 000 §2.1 models arms and forearms; seed 001's conclusion names
/// the lumped arms among its limitations; seed 004's DAViD rests the hands on the thighs): each upper arm
/// and forearm (with its hand) taken out of the upper torso by de Leva's (1996) mass fractions, on a
/// spherical shoulder and a revolute elbow, the hand resting on the thigh through seed 004's hand–thigh
/// spring-damper (built in `model::arms`). The arm joints are relaxed: PD without integral action, so the
/// forearms settle onto the thighs and the hands carry part of the arms' weight. Null value:
/// `mass_fraction` 0 (nothing taken out, no joints, no contacts).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SeparateArms {
    /// Share of de Leva's arm masses taken out of the upper torso (0–1); 1 by default.
    pub mass_fraction: f64,
    /// Shoulder stiffness about each axis (N·m/rad); chosen 30 (relaxed: passive tissue and low muscle
    /// tone, the order of the passive shoulder moments in the literature). Valid 1–1,000.
    pub shoulder_stiffness_nm_per_rad: f64,
    /// Shoulder damping (N·m·s/rad); chosen 3. Valid 0–100.
    pub shoulder_damping_nms_per_rad: f64,
    /// Elbow stiffness (N·m/rad); chosen 15. Valid 1–1,000.
    pub elbow_stiffness_nm_per_rad: f64,
    /// Elbow damping (N·m·s/rad); chosen 1.5. Valid 0–100.
    pub elbow_damping_nms_per_rad: f64,
    /// Hand–thigh normal stiffness (N/m) and damping (N·s/m): seed 004 Table 1, 100,000 and 50. Valid
    /// 1,000–1,000,000 and 0–5,000.
    pub hand_stiffness_n_per_m: f64,
    pub hand_damping_n_s_per_m: f64,
    /// Hand–thigh tangential stiffness (N/m) and damping (N·s/m): seed 004 Table 1, 25,000 and 50.
    /// Valid 0–1,000,000 and 0–5,000.
    pub hand_shear_stiffness_n_per_m: f64,
    pub hand_shear_damping_n_s_per_m: f64,
    /// Friction coefficient of the palm on the thigh (the shear's force limit); chosen 0.8 (skin on
    /// clothing, 0.4–1). Valid 0–5.
    pub hand_friction_coefficient: f64,
}

impl Default for SeparateArms {
    fn default() -> Self {
        SeparateArms {
            mass_fraction: 1.0,
            shoulder_stiffness_nm_per_rad: 30.0,
            shoulder_damping_nms_per_rad: 3.0,
            elbow_stiffness_nm_per_rad: 15.0,
            elbow_damping_nms_per_rad: 1.5,
            hand_stiffness_n_per_m: 100_000.0,
            hand_damping_n_s_per_m: 50.0,
            hand_shear_stiffness_n_per_m: 25_000.0,
            hand_shear_damping_n_s_per_m: 50.0,
            hand_friction_coefficient: 0.8,
        }
    }
}

/// Stiffening and hysteretic seat and backrest cushions (seed 001 §4.4, seed 004 Fig. 6), in the law
/// of [`super::FoamLaw`]. Null value: stiffening 0 and hysteresis 0 (the linear contact).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FoamNonlinearity {
    /// Compression (m) at which the cushion's elastic stiffness doubles; chosen 0.02 (the buttock
    /// contacts sit about 8 mm deep under the reference male). Valid 0.002–1 (or `f64::INFINITY`: none).
    pub doubling_depth_m: f64,
    /// Loading-over-unloading asymmetry h; chosen 0.2 (loading 1.5× stiffer than unloading, within
    /// the loops of polyurethane seat foams). Valid 0–0.8.
    pub hysteresis: f64,
    /// Compression rate over which the hysteresis switches (m/s); chosen 0.01. Valid 0.0001–1.
    pub hysteresis_velocity_mps: f64,
}

impl Default for FoamNonlinearity {
    fn default() -> Self {
        FoamNonlinearity { doubling_depth_m: 0.02, hysteresis: 0.2, hysteresis_velocity_mps: 0.01 }
    }
}

impl FoamNonlinearity {
    /// The contact law of these parameters.
    pub fn law(&self) -> super::FoamLaw {
        super::FoamLaw {
            stiffening_per_m2: 1.0 / (self.doubling_depth_m * self.doubling_depth_m),
            hysteresis: self.hysteresis,
            hysteresis_velocity_mps: self.hysteresis_velocity_mps,
        }
    }
}

/// The braced state (seed 000 §3: subjects relaxed or tensed): co-contraction raises every joint
/// controller's stiffness and, more, its damping. Null value: both factors 1 (relaxed).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MuscleTension {
    /// Factor on every joint controller's proportional (and so integral) gain; chosen 2 for tensed
    /// (seed 000 gives no value). Valid 1–10.
    pub stiffness_factor: f64,
    /// Factor on every joint controller's derivative gain; chosen 1.3 for tensed, which keeps the RK4
    /// stability limit above the default 1 ms step with seed 001's values (1.07 ms; the neck's damping
    /// sets it: ×2 needs 0.5 ms); on the default occupant (`builtin:reference_fit`) the limit is
    /// 0.90 ms, so a tensed sweep needs `time_step_s` ≤ 0.9 ms or `integrator = "ros34pw2"`. Valid 1–10.
    pub damping_factor: f64,
}

impl Default for MuscleTension {
    fn default() -> Self {
        MuscleTension { stiffness_factor: 2.0, damping_factor: 1.3 }
    }
}

/// Transport delay in the reflexive share of the postural feedback (docs/design.md §4.2: physiology, not in
/// the seeds): that share of every joint controller's proportional and derivative action acts through a
/// first-order lag of time constant `delay_s` (the Padé (0, 1) approximation of e^(−sT)); the rest stays
/// instantaneous (intrinsic muscle stiffness and damping). Null: `reflex_fraction` 0 (the feature adds
/// nothing).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReflexDelay {
    /// The reflexive share of each controller's gains (0–1); chosen 0.5.
    pub reflex_fraction: f64,
    /// The loop's delay (s); chosen 0.04, within the 20–100 ms latencies of the vestibulocollic and
    /// long-latency stretch reflexes. Valid 0.005–0.2 s.
    pub delay_s: f64,
}

impl Default for ReflexDelay {
    fn default() -> Self {
        ReflexDelay { reflex_fraction: 0.5, delay_s: 0.04 }
    }
}

/// Thixotropy of the postural muscles: a relaxed muscle is stiff for small, slow stretches (its
/// short-range stiffness, Rack & Westbury 1974, J. Physiol. 240:331–350), and movement leaves it less
/// stiff until it rests again (thixotropy: Lakie, Walsh & Wright 1984, J. Physiol. 353:265–285). It is
/// the explanation proposed for the fall of the seated body's resonance with vibration magnitude
/// (Fairley & Griffin 1989: about 6 Hz at 0.25 m/s² to about 4 Hz at 2.0 m/s² r.m.s.; Matsumoto &
/// Griffin 2002: 5.25 Hz at 0.35 to 4.25 Hz at 1.4 m/s²), a fall that voluntary periodic movement
/// reduces (Huang & Griffin 2006). Each postural joint controller of the trunk and legs (not the neck's,
/// nor a hung mass's spring, nor a relaxed arm's) gains a thixotropic element beside it
/// (`JointController::short_range_kp`): its state is the joint's recent movement rate r, a first-order
/// filter of |q̇| with the recovery time, and its torque `−ratio·kp·(q − reference)/(1 + r/r½)`. At rest
/// the joint is (1 + ratio) times stiffer; the more it has been moving, the more the extra stiffness
/// fades, for every frequency at once (the change of modal parameters with magnitude that the
/// literature reports, rather than a distortion of each cycle). The postural joints' integral action
/// holds them at their reference at rest, so the element carries no static load and the equilibrium
/// does not move. The linearised model is the resting (small-amplitude) limit. Null: `stiffness_ratio`
/// 0.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MuscleThixotropy {
    /// The short-range stiffness at rest as a multiple of each controller's kp (1); chosen 1.5
    /// (`builtin:reference_fit_thixotropic`: 7.5 on the spine's axial DOF). Valid 0–10.
    pub stiffness_ratio: f64,
    /// Recent rotation rate at which the short-range stiffness of a revolute joint halves (rad/s);
    /// chosen 0.05. Valid 0.0001–10.
    pub softening_rate_radps: f64,
    /// Recent axial rate at which the spine's short-range stiffness halves (m/s); chosen 0.005. Valid
    /// 0.00001–1.
    pub softening_rate_mps: f64,
    /// Time constant of the recent-rate filter (s): how long the softening outlasts the movement;
    /// chosen 1 (thixotropic stiffness recovers over seconds of rest). Valid 0.05–30.
    pub recovery_s: f64,
}

impl Default for MuscleThixotropy {
    fn default() -> Self {
        MuscleThixotropy {
            stiffness_ratio: 1.5,
            softening_rate_radps: 0.05,
            softening_rate_mps: 0.005,
            recovery_s: 1.0,
        }
    }
}

/// The sacroiliac joint (locked in seed 001 §2.2) unlocked as a spherical joint with PID control.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PelvisMobility {
    /// Proportional gain per rotation (N·m/rad); chosen like the lumbar joints, 400. Valid 10–10,000.
    pub stiffness_nm_per_rad: f64,
    /// Derivative gain (N·m·s/rad); chosen 40. Valid 0–1,000.
    pub damping_nms_per_rad: f64,
}

impl Default for PelvisMobility {
    fn default() -> Self {
        PelvisMobility { stiffness_nm_per_rad: 400.0, damping_nms_per_rad: 40.0 }
    }
}

/// The internal organs as two lumped masses (seed 000 §2.2): a thoracic mass taken out of the upper
/// torso and an abdominal–pelvic mass taken out of the lower torso and pelvis, each tied to its cavity
/// by a 3-D spring-damper (a translational joint with a PD controller and no integral action). Null
/// value: both masses 0 (nothing added).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WobblingViscera {
    /// Thoracic mass (kg), docs/design.md §4.2 about 5; valid 0–8 (of the upper torso's 13.3 kg).
    pub thoracic_mass_kg: f64,
    /// Abdominal and pelvic mass (kg), docs/design.md §4.2 about 10; valid 0–15 (of the lower torso's and
    /// pelvis's 21.6 kg).
    pub abdominal_mass_kg: f64,
    /// Natural frequency of each mass on its spring (Hz); chosen 4.5, inside the 4–8 Hz abdominal mode
    /// reported for seated people (Kitazaki & Griffin 1998 put it near 5 Hz); valid 1–20.
    pub natural_frequency_hz: f64,
    /// Damping ratio of each mass on its spring; chosen 0.3; valid 0–2.
    pub damping_ratio: f64,
    /// The spring-damper between the two masses (seed 000 §2.2: "elastic spring elements between two
    /// wobbling masses connecting the bottom side of thoracic mass and the top side of abdominal/pelvic
    /// mass"), a bonded 3-D element at the midpoint of their centres: its stiffness as a fraction of the
    /// thoracic mass's own spring (seed 000 gives no value; chosen 0.5), its damping at `damping_ratio` on
    /// the pair's reduced mass. 0: no coupling. Valid 0–5.
    pub coupling_ratio: f64,
}

impl Default for WobblingViscera {
    fn default() -> Self {
        WobblingViscera {
            thoracic_mass_kg: 5.0,
            abdominal_mass_kg: 10.0,
            natural_frequency_hz: 4.5,
            damping_ratio: 0.3,
            coupling_ratio: 0.5,
        }
    }
}

/// Each body sensor as a small mass on a soft-tissue spring (seed 001 §3.1: IMUs strapped to head,
/// trunk and pelvis). The sensor channel reads the mass, not the body under it. Null value: mass 0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorMounting {
    /// Sensor and strap mass (kg); chosen 0.05 (an IMU with its strap); valid 0–0.5.
    pub mass_kg: f64,
    /// Natural frequency of the mass on the tissue (Hz); chosen 12, in the 8–20 Hz range of
    /// skin-mounted accelerometers; valid 2–100.
    pub natural_frequency_hz: f64,
    /// Damping ratio; chosen 0.2; valid 0–2.
    pub damping_ratio: f64,
    /// Sensors that are skin-mounted (names of the model's sensors); default the IMU suit's head,
    /// chest and pelvis.
    pub sensors: Vec<String>,
}

impl Default for SensorMounting {
    fn default() -> Self {
        SensorMounting {
            mass_kg: 0.05,
            natural_frequency_hz: 12.0,
            damping_ratio: 0.2,
            sensors: vec!["head".into(), "chest".into(), "pelvis".into()],
        }
    }
}

/// Which features are on, with their parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Features {
    /// The axial degree of freedom at T12 (seed 001: locking it raised the vertical acceleration errors
    /// ×3.8 pelvis, ×2.7 trunk, ×8.8 head). Null: locked.
    pub spine_compression: bool,
    /// Head rotational-velocity feedback to the neck (seed 001 §6). Null: zero gains.
    pub head_in_space: bool,
    /// Shear restraints with a force limit (seed 001 §4.2). Null: stick-slip friction only (§4.1).
    pub seat_shear: bool,
    pub muscle_tension: Option<MuscleTension>,
    pub pelvis_mobility: Option<PelvisMobility>,
    pub wobbling_viscera: Option<WobblingViscera>,
    pub separate_arms: Option<SeparateArms>,
    pub sensor_mounting: Option<SensorMounting>,
    pub foam_nonlinearity: Option<FoamNonlinearity>,
    #[serde(default)]
    pub reflex_delay: Option<ReflexDelay>,
    #[serde(default)]
    pub muscle_thixotropy: Option<MuscleThixotropy>,
}

impl Default for Features {
    /// The reference occupant.
    fn default() -> Self {
        Features {
            spine_compression: true,
            head_in_space: true,
            seat_shear: true,
            muscle_tension: None,
            pelvis_mobility: None,
            wobbling_viscera: None,
            separate_arms: None,
            sensor_mounting: None,
            foam_nonlinearity: None,
            reflex_delay: None,
            muscle_thixotropy: None,
        }
    }
}

/// A feature parameter (`feature.parameter`), its value and its plausible range (inclusive).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParameterRange {
    pub key: &'static str,
    pub value: f64,
    pub min: f64,
    pub max: f64,
}

impl ParameterRange {
    /// Whether the value is finite and inside the range.
    pub fn contains_value(&self) -> bool {
        self.value.is_finite() && self.value >= self.min && self.value <= self.max
    }
}

impl Features {
    /// These features with `value` set at `path` (`feature.parameter`), the feature turned on at its
    /// defaults first if it is off.
    pub fn with_parameter(&self, path: &str, value: f64) -> Result<Features, String> {
        registry::with_parameter(FEATURES, self, path, value)
    }

    /// The reference features changed by a list of names: `muscle_tension` turns a feature on at its
    /// defaults, `no_spine_compression` turns one off.
    pub fn from_names<S: AsRef<str>>(names: &[S]) -> Result<Features, String> {
        Features::default().with_names(names)
    }

    /// These features changed by a list of names (as [`Features::from_names`] changes the reference); a
    /// feature already on keeps its parameters.
    pub fn with_names<S: AsRef<str>>(&self, names: &[S]) -> Result<Features, String> {
        let mut f = self.clone();
        for name in names {
            let name = name.as_ref();
            match name.strip_prefix("no_") {
                Some(rest) => f.set(rest, false)?,
                None if f.enabled().contains(&name) => {}
                None => f.set(name, true)?,
            }
        }
        Ok(f)
    }

    /// Turns one feature on (at its defaults) or off.
    pub fn set(&mut self, feature: &str, on: bool) -> Result<(), String> {
        registry::switch(FEATURES, self, feature, on)
    }

    /// The features that can be switched on (every feature of the registry).
    pub fn built() -> Vec<&'static str> {
        registry::names(FEATURES)
    }

    /// The names of the features that are on.
    pub fn enabled(&self) -> Vec<&'static str> {
        registry::enabled(FEATURES, self)
    }

    /// Every parameter outside its plausible range, each with its key and the range.
    pub fn problems(&self) -> Vec<String> {
        self.parameter_ranges()
            .into_iter()
            .filter(|r| !r.contains_value())
            .map(|r| format!("features.{} = {} is not valid; valid: {}–{}", r.key, r.value, r.min, r.max))
            .collect()
    }

    /// Each parameter of the features that are on, with its value and plausible range.
    pub fn parameter_ranges(&self) -> Vec<ParameterRange> {
        registry::ranges(FEATURES, self)
    }

    /// Edits the joint and body tables: locks or frees joints, and takes the visceral masses out of their
    /// bodies as new bodies; returns the translational joints that hang them (the caller adds them, and
    /// the skin-mounted sensors, whose points it knows).
    pub fn edit_tables(&self, bodies: &mut Vec<BodyRow>, joints: &mut [JointRow]) -> Vec<JointRow> {
        for j in joints.iter_mut() {
            if j.name == "t12" && !self.spine_compression && j.joint_type == JointType::SphericalTranslation {
                j.joint_type = JointType::Spherical;
            }
            if j.name == "sacroiliac" && self.pelvis_mobility.is_some() && j.joint_type == JointType::Locked {
                j.joint_type = JointType::Spherical;
            }
        }
        let mut added = Vec::new();
        if let Some(v) = &self.wobbling_viscera {
            for (name, mass, from) in [
                ("thoracic_viscera", v.thoracic_mass_kg, &["upper_torso_with_arms"][..]),
                ("abdominal_viscera", v.abdominal_mass_kg, &["lower_torso", "pelvis"][..]),
            ] {
                if mass > 0.0 {
                    added.push(take_mass(bodies, name, mass, from, None));
                }
            }
        }
        added
    }
}

/// Takes `mass` out of the bodies `from` (in proportion to their masses, each at its own centre of
/// gravity, so no centre moves) into a new body `name` at the mass-weighted centre (or at `at`, table
/// coordinates in the printed frame), on a translational joint to the first of `from`. The taken bodies
/// keep their inertia per kilogram; the new one gets a solid sphere's of 0.08 m radius (chosen).
pub(crate) fn take_mass(
    bodies: &mut Vec<BodyRow>,
    name: &str,
    mass: f64,
    from: &[&str],
    at: Option<[f64; 3]>,
) -> JointRow {
    let available: f64 = bodies.iter().filter(|b| from.contains(&b.name.as_str())).map(|b| b.mass_kg).sum();
    let mut centre = [0.0; 3];
    for b in bodies.iter_mut().filter(|b| from.contains(&b.name.as_str())) {
        let share = mass * b.mass_kg / available;
        for (c, p) in centre.iter_mut().zip(b.cg_printed_m) {
            *c += share * p / mass;
        }
        let keep = (b.mass_kg - share) / b.mass_kg;
        b.inertia_kgm2 = b.inertia_kgm2.map(|i| i * keep);
        b.products_kgm2 = b.products_kgm2.map(|i| i * keep);
        b.mass_kg -= share;
    }
    let centre = at.unwrap_or(centre);
    let radius_m: f64 = 0.08;
    let i = 0.4 * mass * radius_m * radius_m;
    bodies.push(BodyRow {
        name: name.into(),
        mass_kg: mass,
        inertia_kgm2: [i; 3],
        products_kgm2: [0.0; 3],
        cg_printed_m: centre,
    });
    JointRow {
        name: name.into(),
        parent: from[0].into(),
        child: name.into(),
        joint_type: JointType::Translation,
        position_printed_m: centre,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_turn_features_on_and_off_and_unknown_names_are_refused() {
        let f = Features::from_names(&["muscle_tension", "no_spine_compression"]).unwrap();
        assert!(!f.spine_compression && f.muscle_tension.is_some() && f.head_in_space);
        assert_eq!(f.enabled(), vec!["head_in_space", "seat_shear", "muscle_tension"]);
        let e = Features::from_names(&["wobbly"]).unwrap_err();
        assert!(e.contains("\"wobbly\" is not a feature; valid: spine_compression, head_in_space"), "{e}");
        assert!(Features::from_names(&["separate_arms"]).unwrap().separate_arms.is_some());
        let arms = Features {
            separate_arms: Some(SeparateArms { hand_friction_coefficient: 7.0, ..Default::default() }),
            ..Default::default()
        };
        assert_eq!(
            arms.problems(),
            vec!["features.separate_arms.hand_friction_coefficient = 7 is not valid; valid: 0–5".to_string()]
        );
        let bad = Features {
            muscle_tension: Some(MuscleTension { stiffness_factor: 0.5, damping_factor: 1.3 }),
            ..Default::default()
        };
        assert_eq!(
            bad.problems(),
            vec!["features.muscle_tension.stiffness_factor = 0.5 is not valid; valid: 1–10".to_string()]
        );
    }

    #[test]
    fn taking_a_mass_keeps_total_mass_and_the_first_moment() {
        let mut bodies = super::super::tables::ehm_bodies();
        let before: f64 = bodies.iter().map(|b| b.mass_kg).sum();
        let moment = |bs: &[BodyRow]| -> [f64; 3] {
            std::array::from_fn(|k| bs.iter().map(|b| b.mass_kg * b.cg_printed_m[k]).sum())
        };
        let m0 = moment(&bodies);
        take_mass(&mut bodies, "v", 10.0, &["lower_torso", "pelvis"], None);
        let after: f64 = bodies.iter().map(|b| b.mass_kg).sum();
        assert!((after - before).abs() < 1e-12);
        let m1 = moment(&bodies);
        for k in 0..3 {
            assert!((m0[k] - m1[k]).abs() < 1e-12, "first moment {k}: {} vs {}", m0[k], m1[k]);
        }
    }
}
