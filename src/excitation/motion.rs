//! A sampled seat motion on any of the six seat axes, and the base-motion samples the solver consumes.

use super::BaseMotion;
use super::jet::Jet;
use crate::math::{Mat3, Vec3};

/// The seat axes by name: x fore, y left, z up (translations, m); roll, pitch, yaw about x, y, z
/// (rotations, rad). Index order is the solver's (`INPUT_AXES`).
pub const AXIS_NAMES: [&str; 6] = ["x", "y", "z", "roll", "pitch", "yaw"];

/// Parses an axis name (`x`, `y`, `z`, `roll`, `pitch`, `yaw`, or `rx`, `ry`, `rz`).
pub fn parse_axis(name: &str) -> Result<usize, String> {
    AXIS_NAMES
        .iter()
        .position(|a| *a == name)
        .or(["rx", "ry", "rz"].iter().position(|a| *a == name).map(|k| k + 3))
        .ok_or_else(|| format!("\"{name}\" is not a seat axis; valid: {}", AXIS_NAMES.join(", ")))
}

/// Reads an axis given by name in a file (serde `deserialize_with`).
pub fn de_axis<'de, D: serde::Deserializer<'de>>(d: D) -> Result<usize, D::Error> {
    let name = <String as serde::Deserialize>::deserialize(d)?;
    parse_axis(&name).map_err(serde::de::Error::custom)
}

/// Writes an axis by name (serde `serialize_with`).
pub fn ser_axis<S: serde::Serializer>(axis: &usize, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(AXIS_NAMES.get(*axis).copied().unwrap_or("?"))
}

/// One axis's displacement (m or rad), velocity and acceleration, sample by sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AxisMotion {
    pub displacement: Vec<f64>,
    pub velocity: Vec<f64>,
    pub acceleration: Vec<f64>,
}

impl AxisMotion {
    /// Samples a displacement formula of time every `time_step_s` over `[0, duration_s]`.
    pub fn from_formula(time_step_s: f64, duration_s: f64, displacement: impl Fn(Jet) -> Jet) -> AxisMotion {
        let n = (duration_s / time_step_s).round() as usize + 1;
        let mut m = AxisMotion::default();
        for i in 0..n {
            let j = displacement(Jet::time(i as f64 * time_step_s));
            m.displacement.push(j.value);
            m.velocity.push(j.d1);
            m.acceleration.push(j.d2);
        }
        m
    }

    /// From sampled acceleration: velocity and displacement by the cumulative trapezoidal rule from rest.
    pub fn from_acceleration(time_step_s: f64, acceleration: Vec<f64>) -> AxisMotion {
        let n = acceleration.len();
        let (mut velocity, mut displacement) = (vec![0.0; n], vec![0.0; n]);
        for i in 1..n {
            velocity[i] = velocity[i - 1] + 0.5 * time_step_s * (acceleration[i - 1] + acceleration[i]);
            displacement[i] = displacement[i - 1] + 0.5 * time_step_s * (velocity[i - 1] + velocity[i]);
        }
        AxisMotion { displacement, velocity, acceleration }
    }

    /// Extends the record to `n` samples: a signal that has ended holds its last displacement, at rest.
    fn pad_to(&mut self, n: usize) {
        let last = self.displacement.last().copied().unwrap_or(0.0);
        self.displacement.resize(n, last);
        self.velocity.resize(n, 0.0);
        self.acceleration.resize(n, 0.0);
    }

    fn add(&mut self, o: &AxisMotion) {
        let n = self.acceleration.len().max(o.acceleration.len());
        self.pad_to(n);
        let mut o = o.clone();
        o.pad_to(n);
        for i in 0..n {
            self.displacement[i] += o.displacement[i];
            self.velocity[i] += o.velocity[i];
            self.acceleration[i] += o.acceleration[i];
        }
    }
}

/// A seat motion sampled at the solver rate.
#[derive(Clone, Debug, PartialEq)]
pub struct SampledMotion {
    pub time_step_s: f64,
    /// The moving axes (index into [`AXIS_NAMES`]) and their motion; axes not listed are still.
    pub axes: Vec<(usize, AxisMotion)>,
    /// First sample of the analysis window (after settling, phase-in or dropped transients).
    pub analysis_start: usize,
    /// One past the window's last sample.
    pub analysis_end: usize,
}

impl SampledMotion {
    /// Why the motion is not one a seated person meets: a translational acceleration that is not
    /// finite, or a peak beyond `input::limits::MAX_SEAT_ACCEL_MPS2` (100 g), naming the axis, the peak
    /// and its time.
    pub fn check_peak_acceleration(&self) -> Result<(), String> {
        let limit = crate::input::limits::MAX_SEAT_ACCEL_MPS2;
        for (axis, m) in self.axes.iter().filter(|(axis, _)| *axis < 3) {
            let beyond = m.acceleration.iter().position(|a| !a.is_finite());
            let peak =
                (0..m.acceleration.len()).max_by(|&i, &j| m.acceleration[i].abs().total_cmp(&m.acceleration[j].abs()));
            if let Some(i) = beyond.or(peak.filter(|&i| m.acceleration[i].abs() > limit)) {
                let a = m.acceleration[i];
                return Err(format!(
                    "{} acceleration: |a| = {:.4e} m/s² ({:.0} g) at {:.3} s is not valid; valid: at most 100 g ({limit:.0} m/s²) — check the record's unit",
                    AXIS_NAMES[*axis],
                    a.abs(),
                    a.abs() / 9.80665,
                    i as f64 * self.time_step_s
                ));
            }
        }
        Ok(())
    }

    pub fn single(
        time_step_s: f64,
        axis: usize,
        motion: AxisMotion,
        analysis_start: usize,
        analysis_end: usize,
    ) -> Self {
        SampledMotion { time_step_s, axes: vec![(axis, motion)], analysis_start, analysis_end }
    }

    /// Samples in the record (`duration / step + 1`).
    pub fn len(&self) -> usize {
        self.axes.iter().map(|(_, m)| m.acceleration.len()).max().unwrap_or(0)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn duration_s(&self) -> f64 {
        self.len().saturating_sub(1) as f64 * self.time_step_s
    }

    pub fn axis(&self, axis: usize) -> Option<&AxisMotion> {
        self.axes.iter().find(|(a, _)| *a == axis).map(|(_, m)| m)
    }

    /// The axis with the largest r.m.s. acceleration (the input the spectra are referred to).
    pub fn dominant_axis(&self) -> usize {
        let rms = |m: &AxisMotion| m.acceleration.iter().map(|v| v * v).sum::<f64>();
        self.axes.iter().max_by(|a, b| rms(&a.1).total_cmp(&rms(&b.1))).map_or(2, |(a, _)| *a)
    }

    /// The sum of two motions (same step): axes add, the analysis window is where both are in theirs.
    pub fn superpose(mut self, other: &SampledMotion) -> SampledMotion {
        for (axis, m) in &other.axes {
            match self.axes.iter_mut().find(|(a, _)| a == axis) {
                Some((_, mine)) => mine.add(m),
                None => self.axes.push((*axis, m.clone())),
            }
        }
        let n = self.len();
        self.axes.iter_mut().for_each(|(_, m)| m.pad_to(n));
        self.analysis_start = self.analysis_start.max(other.analysis_start);
        self.analysis_end = self.analysis_end.min(other.analysis_end).max(self.analysis_start);
        self
    }

    /// Acceleration of one axis (zeros when it is still).
    pub fn acceleration(&self, axis: usize) -> Vec<f64> {
        self.axis(axis).map_or_else(|| vec![0.0; self.len()], |m| m.acceleration.clone())
    }

    /// The base-motion samples the solver consumes, with gravity `g_mps2`. Translations are along the
    /// seat's own axes (as seat-mounted accelerometers read them), and a stationary floor moves relative
    /// to the seat by the translation reversed (`BaseMotion::floor_offset_m`); rotations compose as
    /// R = Rz(yaw)·Ry(pitch)·Rx(roll), so gravity in seat axes is Rᵀ(0, 0, −g), and the angular
    /// velocity and acceleration in seat axes follow from the Cardan rates.
    pub fn base_motion(&self, g_mps2: f64) -> Vec<BaseMotion<f64>> {
        let n = self.len();
        let get = |axis: usize, which: usize, i: usize| -> f64 {
            self.axis(axis)
                .map_or(0.0, |m| [&m.displacement, &m.velocity, &m.acceleration][which].get(i).copied().unwrap_or(0.0))
        };
        (0..n)
            .map(|i| {
                let mut b = BaseMotion::at_rest(g_mps2);
                for k in 0..3 {
                    b.accel_mps2.0[k] = get(k, 2, i);
                    b.floor_offset_m.0[k] = -get(k, 0, i);
                    b.floor_velocity_mps.0[k] = -get(k, 1, i);
                }
                let [phi, theta, psi] = [get(3, 0, i), get(4, 0, i), get(5, 0, i)];
                let [dphi, dtheta, dpsi] = [get(3, 1, i), get(4, 1, i), get(5, 1, i)];
                let [ddphi, ddtheta, ddpsi] = [get(3, 2, i), get(4, 2, i), get(5, 2, i)];
                let (sf, cf) = phi.sin_cos();
                let (st, ct) = theta.sin_cos();
                b.ang_vel_radps = Vec3([dphi - dpsi * st, dtheta * cf + dpsi * ct * sf, -dtheta * sf + dpsi * ct * cf]);
                b.ang_acc_radps2 = Vec3([
                    ddphi - ddpsi * st - dpsi * dtheta * ct,
                    ddtheta * cf - dtheta * dphi * sf + ddpsi * ct * sf - dpsi * dtheta * st * sf
                        + dpsi * dphi * ct * cf,
                    -ddtheta * sf - dtheta * dphi * cf + ddpsi * ct * cf
                        - dpsi * dtheta * st * cf
                        - dpsi * dphi * ct * sf,
                ]);
                if phi != 0.0 || theta != 0.0 || psi != 0.0 {
                    let r = Mat3::rotation(Vec3([0.0, 0.0, 1.0]), psi)
                        .mul_mat(&Mat3::rotation(Vec3([0.0, 1.0, 0.0]), theta))
                        .mul_mat(&Mat3::rotation(Vec3([1.0, 0.0, 0.0]), phi));
                    b.gravity_mps2 = r.tr_mul_vec(Vec3([0.0, 0.0, -g_mps2]));
                }
                b
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sine dwell of 150 g (a record in the wrong unit) is refused at validation, naming the axis, the
    /// peak and the bound; 50 g passes (the sine's peak: A = amplitude_g · 9.80665 m/s²).
    #[test]
    fn an_excitation_beyond_100_g_is_refused_by_axis() {
        let dwell = |g: f64| {
            let text = format!(
                "kind = \"sine_dwell\"\naxis = \"z\"\nfrequency_hz = 5.0\namplitude_g = {g}\nduration_s = 4.0\nramp_s = 1.0\ndrop_s = 1.0\n"
            );
            crate::excitation::Excitation::from_toml(&toml::from_str(&text).unwrap()).unwrap()
        };
        assert_eq!(dwell(50.0).validate(1e-3), Ok(()));
        let err = dwell(150.0).validate(1e-3).unwrap_err();
        assert!(err.starts_with("z acceleration: |a| = 1.4710e3 m/s² (150 g)"), "{err}");
        assert!(err.contains("valid: at most 100 g (981 m/s²)"), "{err}");
    }

    /// A pure pitch tilts gravity forward by sin θ and spins about y.
    #[test]
    fn a_pitch_tilts_gravity_and_spins_about_y() {
        let m = AxisMotion::from_formula(0.01, 1.0, |t| t.scale(0.1));
        let motion = SampledMotion::single(0.01, 4, m, 0, 101);
        let b = &motion.base_motion(9.81)[100];
        assert!((b.gravity_mps2.0[0] - 9.81 * 0.1f64.sin()).abs() < 1e-12, "{:?}", b.gravity_mps2);
        assert!((b.ang_vel_radps.0[1] - 0.1).abs() < 1e-12);
        assert_eq!(b.ang_vel_radps.0[0], 0.0);
    }

    /// Roll and yaw together: the angular velocity in seat axes has the Cardan cross terms, and its
    /// finite difference is the angular acceleration.
    #[test]
    fn combined_rotations_are_consistent() {
        let dt = 1e-4;
        let roll = AxisMotion::from_formula(dt, 1.0, |t| t.scale(3.0).sin().scale(0.2));
        let yaw = AxisMotion::from_formula(dt, 1.0, |t| t.scale(2.0).cos().scale(0.3));
        let pitch = AxisMotion::from_formula(dt, 1.0, |t| (t * t).scale(0.1));
        let motion = SampledMotion::single(dt, 3, roll, 0, 10_001)
            .superpose(&SampledMotion::single(dt, 5, yaw, 0, 10_001))
            .superpose(&SampledMotion::single(dt, 4, pitch, 0, 10_001));
        let b = motion.base_motion(9.81);
        for i in [1000, 5000, 9000] {
            for k in 0..3 {
                let fd = (b[i + 1].ang_vel_radps.0[k] - b[i - 1].ang_vel_radps.0[k]) / (2.0 * dt);
                assert!(
                    (fd - b[i].ang_acc_radps2.0[k]).abs() < 1e-5,
                    "sample {i} axis {k}: {fd} vs {}",
                    b[i].ang_acc_radps2.0[k]
                );
            }
        }
    }
}
