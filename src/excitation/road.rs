//! Road-induced seat motion: an ISO 8608 road class at a vehicle speed, through a quarter car (the
//! "golden car" of the International Roughness Index) and an optional suspension seat, to the vertical
//! motion of the seat base.
//!
//! ISO 8608:2016 road displacement PSD G_d(n) = G_d(n0)·(n/n0)^−2, n0 = 0.1 cycle/m, with G_d(n0) the
//! geometric mean of each class: A 16, B 64, C 256, D 1024, E 4096, F 16 384, G 65 536, H 262 144
//! (×10⁻⁶ m³). At speed v the temporal PSD is G(f) = G_d(f/v)/v (m²/Hz).

use super::jet::Taper;
use super::motion::SampledMotion;
use super::synth::{grid, synthesize};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use realfft::num_complex::Complex;

/// Reference spatial frequency of ISO 8608 (cycles/m).
pub const ISO8608_N0_CYCLES_PER_M: f64 = 0.1;

/// The golden car (Sayers 1986, the IRI reference quarter car), per unit sprung mass.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuarterCar {
    /// Suspension stiffness over sprung mass k_s/m_s (1/s²); golden car 63.3.
    pub suspension_stiffness_per_kg: f64,
    /// Suspension damping over sprung mass c_s/m_s (1/s); golden car 6.0.
    pub suspension_damping_per_kg: f64,
    /// Tyre stiffness over sprung mass k_t/m_s (1/s²); golden car 653.
    pub tyre_stiffness_per_kg: f64,
    /// Unsprung over sprung mass m_u/m_s; golden car 0.15.
    pub unsprung_mass_ratio: f64,
}

impl Default for QuarterCar {
    fn default() -> Self {
        QuarterCar {
            suspension_stiffness_per_kg: 63.3,
            suspension_damping_per_kg: 6.0,
            tyre_stiffness_per_kg: 653.0,
            unsprung_mass_ratio: 0.15,
        }
    }
}

impl QuarterCar {
    /// Body over road displacement, H(s) = k_t(c s + k_s) / [(μ s² + c s + k_s + k_t)(s² + c s + k_s) − (c s + k_s)²].
    pub fn body_response(&self, frequency_hz: f64) -> Complex<f64> {
        let s = Complex::new(0.0, std::f64::consts::TAU * frequency_hz);
        let (k2, c, k1, mu) = (
            self.suspension_stiffness_per_kg,
            self.suspension_damping_per_kg,
            self.tyre_stiffness_per_kg,
            self.unsprung_mass_ratio,
        );
        let coupling = s * c + k2;
        k1 * coupling / ((s * s * mu + s * c + k2 + k1) * (s * s + s * c + k2) - coupling * coupling)
    }
}

/// A suspension seat as a single degree of freedom (the occupant's feedback on it is neglected).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, expecting = "a table: { natural_hz = …, damping_ratio = … }")]
pub struct SeatSuspension {
    /// Natural frequency (Hz), typically 1–2.
    pub natural_hz: f64,
    /// Damping ratio, typically 0.2–0.5.
    pub damping_ratio: f64,
}

impl SeatSuspension {
    /// Seat over floor displacement, (2ζω s + ω²)/(s² + 2ζω s + ω²).
    pub fn response(&self, frequency_hz: f64) -> Complex<f64> {
        let s = Complex::new(0.0, std::f64::consts::TAU * frequency_hz);
        let w = std::f64::consts::TAU * self.natural_hz;
        let num = s * (2.0 * self.damping_ratio * w) + w * w;
        num / (s * s + num)
    }
}

/// Vertical seat-base motion from driving on an ISO 8608 road.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadExcitation {
    /// ISO 8608 class, "A" (very good) to "H" (very poor).
    pub road_class: String,
    pub speed_mps: f64,
    /// Band of the synthesised road (Hz, temporal).
    #[serde(default = "default_band")]
    pub band_hz: [f64; 2],
    pub settling_s: f64,
    pub phase_in_s: f64,
    pub duration_s: f64,
    pub seed: u64,
    #[serde(default)]
    pub quarter_car: QuarterCar,
    pub seat_suspension: Option<SeatSuspension>,
}

fn default_band() -> [f64; 2] {
    [0.5, 40.0]
}

impl RoadExcitation {
    /// G_d(n0) of the class (m³).
    pub fn class_gd_n0_m3(class: &str) -> Option<f64> {
        let k = "ABCDEFGH".find(class)?;
        (class.len() == 1).then(|| 16e-6 * 4f64.powi(k as i32))
    }

    /// Temporal road displacement PSD at `frequency_hz` (m²/Hz).
    pub fn road_psd_m2_per_hz(&self, frequency_hz: f64) -> f64 {
        let gd = Self::class_gd_n0_m3(&self.road_class).unwrap_or(0.0);
        let n = frequency_hz / self.speed_mps;
        gd * (n / ISO8608_N0_CYCLES_PER_M).powi(-2) / self.speed_mps
    }

    /// Seat base over road displacement.
    pub fn transfer(&self, frequency_hz: f64) -> Complex<f64> {
        let seat = self.seat_suspension.map_or(Complex::new(1.0, 0.0), |s| s.response(frequency_hz));
        self.quarter_car.body_response(frequency_hz) * seat
    }

    pub fn total_duration_s(&self) -> f64 {
        self.settling_s + self.phase_in_s + self.duration_s
    }

    pub fn validate(&self, time_step_s: f64) -> Result<(), String> {
        if Self::class_gd_n0_m3(&self.road_class).is_none() {
            return Err(format!(
                "road_class = \"{}\" is not an ISO 8608 class; valid: A, B, C, D, E, F, G, H",
                self.road_class
            ));
        }
        if !(self.speed_mps.is_finite() && self.speed_mps > 0.0 && self.speed_mps <= 100.0) {
            return Err(format!("speed_mps = {} is not valid: need 0 < v ≤ 100 m/s", self.speed_mps));
        }
        let [lo, hi] = self.band_hz;
        if !(lo > 0.0 && lo < hi && hi < 0.5 / time_step_s) {
            return Err(format!("band_hz = [{lo}, {hi}] is not valid: need 0 < low < high < {} Hz", 0.5 / time_step_s));
        }
        let q = &self.quarter_car;
        if [q.suspension_stiffness_per_kg, q.suspension_damping_per_kg, q.tyre_stiffness_per_kg, q.unsprung_mass_ratio]
            .iter()
            .any(|v| !(v.is_finite() && *v > 0.0))
        {
            return Err("quarter_car: every parameter must be a finite value > 0".to_string());
        }
        if let Some(s) = self.seat_suspension
            && !(s.natural_hz > 0.0 && s.damping_ratio > 0.0 && s.natural_hz.is_finite() && s.damping_ratio.is_finite())
        {
            return Err("seat_suspension: natural_hz and damping_ratio must be finite values > 0".to_string());
        }
        super::check_durations(&[
            ("settling_s", self.settling_s, false),
            ("phase_in_s", self.phase_in_s, false),
            ("duration_s", self.duration_s, true),
        ])
    }

    /// Road lines of peak displacement √(2 G(f) Δf) with seeded random phases (m), on the record's grid.
    pub fn road_lines(&self, time_step_s: f64) -> Vec<Complex<f64>> {
        let (df, bins) = grid(time_step_s, self.total_duration_s());
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        (0..bins)
            .map(|k| {
                let f = k as f64 * df;
                let phase = rng.random::<f64>() * std::f64::consts::TAU;
                if k == 0 || k == bins - 1 || f < self.band_hz[0] || f > self.band_hz[1] {
                    Complex::new(0.0, 0.0)
                } else {
                    Complex::from_polar((2.0 * self.road_psd_m2_per_hz(f) * df).sqrt(), phase)
                }
            })
            .collect()
    }

    pub fn sample(&self, time_step_s: f64) -> SampledMotion {
        let total = self.total_duration_s();
        let (df, _) = grid(time_step_s, total);
        let lines: Vec<Complex<f64>> = self
            .road_lines(time_step_s)
            .iter()
            .enumerate()
            .map(|(k, z)| {
                let f = k as f64 * df;
                let w = std::f64::consts::TAU * f;
                // Acceleration of the seat base: −ω²·H(f)·Z_road.
                -(w * w) * self.transfer(f) * z
            })
            .collect();
        let taper = Taper { start_s: self.settling_s, rise_s: self.phase_in_s, end_s: total, fall_s: 0.0 };
        let m = synthesize(time_step_s, total, &lines, &taper);
        let n = m.acceleration.len();
        let start = ((self.settling_s + self.phase_in_s) / time_step_s).round() as usize;
        SampledMotion::single(time_step_s, 2, m, start.min(n - 1), n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn road() -> RoadExcitation {
        RoadExcitation {
            road_class: "C".into(),
            speed_mps: 20.0,
            band_hz: [0.5, 40.0],
            settling_s: 0.0,
            phase_in_s: 0.0,
            duration_s: 100.0,
            seed: 3,
            quarter_car: QuarterCar::default(),
            seat_suspension: None,
        }
    }

    /// The synthesised road's variance is ∫G(f)df = G_d(n0)·n0²·v·(1/f1 − 1/f2) (ISO 8608, w = 2), the
    /// lines at f1 … f2 spaced Δf being the midpoint rule over [f1 − Δf/2, f2 + Δf/2].
    #[test]
    fn road_variance_matches_the_class_integral() {
        let r = road();
        let lines = r.road_lines(1e-3);
        let variance: f64 = lines.iter().map(|z| z.norm_sqr() / 2.0).sum();
        let gd = RoadExcitation::class_gd_n0_m3("C").unwrap();
        let half = 0.5 / r.total_duration_s();
        let want = gd * ISO8608_N0_CYCLES_PER_M.powi(2) * r.speed_mps * (1.0 / (0.5 - half) - 1.0 / (40.0 + half));
        assert!((variance - want).abs() < 0.002 * want, "{variance} vs {want}");
        assert_eq!(RoadExcitation::class_gd_n0_m3("A"), Some(16e-6));
        assert_eq!(RoadExcitation::class_gd_n0_m3("H"), Some(16e-6 * 4f64.powi(7)));
        assert!(RoadExcitation::class_gd_n0_m3("I").is_none());
    }

    /// The quarter car passes the road at low frequency, peaks near the body mode √(k_s/m_s)/2π·√(k_t/(k_s+k_t))
    /// ≈ 1.2 Hz, and isolates above the wheel-hop mode.
    #[test]
    fn quarter_car_shape() {
        let q = QuarterCar::default();
        assert!((q.body_response(1e-4).norm() - 1.0).abs() < 1e-6);
        let peak = (1..400)
            .map(|i| i as f64 * 0.01)
            .max_by(|a, b| q.body_response(*a).norm().total_cmp(&q.body_response(*b).norm()))
            .unwrap();
        let body_mode = (63.3f64 * 653.0 / (63.3 + 653.0)).sqrt() / std::f64::consts::TAU;
        assert!((peak - body_mode).abs() < 0.15, "peak at {peak} Hz vs body mode {body_mode} Hz");
        assert!(q.body_response(30.0).norm() < 0.05);
    }
}
