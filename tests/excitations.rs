//! The excitation library against closed forms, and a sine dwell through the nonlinear occupant against
//! the linearised model.

mod common;

use common::{equilibrium, m50};
use ridesweep::excitation::analytic::STANDARD_GRAVITY_MPS2;
use ridesweep::excitation::{
    Excitation, HarmonicDisplacement, MultiSine, RoadExcitation, SineDwell, SweptSine, VehicleLongitudinal,
};
use ridesweep::metrics::peaks::{FftPeakConfig, first_fft_peak};
use ridesweep::metrics::spectral::{WelchConfig, welch};
use ridesweep::solver::{Dynamics, OutputLayout, Quantity, linearise, run_variant};
use std::f64::consts::TAU;

const H: f64 = 1e-3;

fn sine_dwell(axis: usize, f: f64, g: f64) -> SineDwell {
    SineDwell {
        axis,
        frequency_hz: f,
        amplitude_mps2: None,
        amplitude_g: Some(g),
        amplitude_radps2: None,
        duration_s: 20.0,
        ramp_s: 1.0,
        drop_s: 2.0,
    }
}

#[test]
fn sine_dwell_is_a_sine_of_the_amplitude_over_seed000s_16_s_window() {
    let e = sine_dwell(2, 5.0, 0.2);
    e.validate(H).unwrap();
    let m = e.sample(H);
    assert_eq!((m.analysis_start, m.analysis_end), (2000, 18000));
    let a = m.acceleration(2);
    let amp = 0.2 * STANDARD_GRAVITY_MPS2;
    for i in (m.analysis_start..m.analysis_end).step_by(37) {
        let want = amp * (TAU * 5.0 * i as f64 * H).sin();
        assert!((a[i] - want).abs() < 1e-9 * amp, "sample {i}: {} vs {want}", a[i]);
    }
    // Ramped: it starts and ends at rest.
    assert_eq!(a[0], 0.0);
    assert!(a[a.len() - 1].abs() < 1e-9 && m.axis(2).unwrap().velocity[a.len() - 1].abs() < 1e-9);
    let (f, peak) = first_fft_peak(&a[m.analysis_start..m.analysis_end], 1.0 / H, &FftPeakConfig::default()).unwrap();
    assert_eq!(f, 5.0);
    assert!((peak - amp).abs() < 0.01 * amp);
}

#[test]
fn harmonic_displacement_follows_seed004s_amplitudes() {
    for (axis, f, d) in [(2, 3.0, 0.05), (2, 8.0, 0.01), (0, 2.0, 0.03)] {
        let e = HarmonicDisplacement {
            axis,
            frequency_hz: f,
            displacement_m: None,
            duration_s: 10.0,
            ramp_s: 1.0,
            settle_s: 2.0,
        };
        e.validate(H).unwrap();
        let m = e.sample(H);
        let motion = m.axis(axis).unwrap();
        let window = m.analysis_start..m.analysis_end;
        let peak_d = motion.displacement[window.clone()].iter().fold(0.0f64, |p, v| p.max(v.abs()));
        let peak_a = motion.acceleration[window].iter().fold(0.0f64, |p, v| p.max(v.abs()));
        assert!((peak_d - d).abs() < 1e-4 * d, "axis {axis} {f} Hz: peak displacement {peak_d}");
        let w = TAU * f;
        assert!((peak_a - w * w * d).abs() < 1e-3 * w * w * d, "axis {axis} {f} Hz: peak acceleration {peak_a}");
    }
    let lateral = HarmonicDisplacement {
        axis: 1,
        frequency_hz: 2.0,
        displacement_m: None,
        duration_s: 10.0,
        ramp_s: 1.0,
        settle_s: 2.0,
    };
    assert!(lateral.validate(H).unwrap_err().contains("seed 004 gives amplitudes for the x and z axes only"));
}

/// Zero crossings of a swept sine follow its frequency law, and its amplitude holds.
#[test]
fn swept_sine_follows_its_law() {
    for logarithmic in [false, true] {
        let e = SweptSine {
            axis: 2,
            start_hz: 1.0,
            end_hz: 16.0,
            amplitude_mps2: Some(1.0),
            amplitude_g: None,
            amplitude_radps2: None,
            duration_s: 40.0,
            ramp_s: 1.0,
            logarithmic,
        };
        e.validate(H).unwrap();
        let m = e.sample(H);
        let a = m.acceleration(2);
        let law = |t: f64| {
            if logarithmic { 1.0 * 16f64.powf(t / 40.0) } else { 1.0 + 15.0 * t / 40.0 }
        };
        let crossings: Vec<f64> = (1..a.len())
            .filter(|&i| a[i - 1] < 0.0 && a[i] >= 0.0)
            .map(|i| (i as f64 - a[i] / (a[i] - a[i - 1])) * H)
            .filter(|t| *t > 2.0 && *t < 38.0)
            .collect();
        for pair in crossings.windows(2) {
            let f = 1.0 / (pair[1] - pair[0]);
            let want = law(0.5 * (pair[0] + pair[1]));
            assert!((f - want).abs() < 0.01 * want, "log={logarithmic}: {f} Hz at {} s vs {want}", pair[0]);
        }
        // Envelope: peaks between crossings within 3 % of the amplitude (the ω̇/ω² terms).
        let peak = a[(5.0 / H) as usize..(35.0 / H) as usize].iter().fold(0.0f64, |p, v| p.max(v.abs()));
        assert!((peak - 1.0).abs() < 0.03, "log={logarithmic}: peak {peak}");
    }
}

#[test]
fn multi_sine_lines_have_their_amplitudes() {
    let e = MultiSine {
        axis: 0,
        frequencies_hz: vec![2.0, 5.0, 9.0],
        amplitudes: vec![0.5, 1.0, 0.25],
        duration_s: 22.0,
        ramp_s: 1.0,
        seed: 4,
    };
    e.validate(H).unwrap();
    let m = e.sample(H);
    let a = m.acceleration(0);
    let window = &a[2000..18000];
    // Amplitude of each line by projection on sin and cos over whole periods.
    for (f, amp) in [(2.0, 0.5), (5.0, 1.0), (9.0, 0.25)] {
        let (mut s, mut c) = (0.0, 0.0);
        for (i, v) in window.iter().enumerate() {
            let t = (i + 2000) as f64 * H;
            s += v * (TAU * f * t).sin();
            c += v * (TAU * f * t).cos();
        }
        let got = 2.0 * (s * s + c * c).sqrt() / window.len() as f64;
        assert!((got - amp).abs() < 1e-3, "{f} Hz: {got} vs {amp}");
    }
}

/// The pull-away reaches 0.861 m/s² and the vehicle speed is the integral: a·(T − onset/2).
#[test]
fn vehicle_pull_away_reaches_its_speed() {
    let e = VehicleLongitudinal { accel_mps2: 0.861, duration_s: 10.0, onset_s: 0.5, settling_s: 1.0 };
    e.validate(H).unwrap();
    let m = e.sample(H);
    let x = m.axis(0).unwrap();
    assert_eq!(x.acceleration[500], 0.0);
    assert!((x.acceleration[5000] - 0.861).abs() < 1e-12);
    let v_end = *x.velocity.last().unwrap();
    assert!((v_end - 0.861 * (10.0 - 0.25)).abs() < 1e-4, "speed {v_end} m/s");
}

/// The seat-base acceleration spectrum is (2πf)⁴·|H(f)|²·G(f): Welch over the record against the closed
/// form, band-averaged.
#[test]
fn road_seat_motion_has_the_quarter_car_spectrum() {
    let road = RoadExcitation {
        road_class: "D".into(),
        speed_mps: 15.0,
        band_hz: [0.5, 30.0],
        settling_s: 0.0,
        phase_in_s: 0.0,
        duration_s: 200.0,
        seed: 11,
        quarter_car: Default::default(),
        seat_suspension: None,
    };
    road.validate(H).unwrap();
    let a = road.sample(H).acceleration(2);
    let (f, p) = welch(&a, 1.0 / H, &WelchConfig::scipy(8192));
    for (lo, hi) in [(0.8, 1.6), (2.0, 4.0), (8.0, 12.0), (15.0, 25.0)] {
        let picks: Vec<usize> = (0..f.len()).filter(|&k| f[k] >= lo && f[k] <= hi).collect();
        let est: f64 = picks.iter().map(|&k| p[k]).sum();
        let want: f64 = picks
            .iter()
            .map(|&k| (TAU * f[k]).powi(4) * road.transfer(f[k]).norm_sqr() * road.road_psd_m2_per_hz(f[k]))
            .sum();
        assert!((est / want - 1.0).abs() < 0.2, "{lo}–{hi} Hz: Welch {est} vs closed form {want}");
    }
}

/// Head vertical FFT first peak (m/s²), the linearised prediction amplitude·|H(5 Hz)|, and the total
/// travel of the contacts' shear anchors (m: how far they slipped), for a 5 Hz vertical sine dwell of
/// `g` on the nonlinear M50.
fn dwell_head_peak(g: f64) -> (f64, f64, f64) {
    let model = m50("erect_high");
    let eq = equilibrium(&model);
    let m = Excitation::SineDwell(sine_dwell(2, 5.0, g)).sample(H);
    let base = m.base_motion(model.gravity_mps2);
    let decimation = 2;
    let rec = run_variant(Dynamics::<f64>::new(&model), &eq, &model.nominal_q, &base, H, decimation);
    let ch = OutputLayout::new(&model).find("head", Quantity::Accel, 2).unwrap();
    let (start, end) = (m.analysis_start / decimation, m.analysis_end / decimation);
    let head: Vec<f64> = rec.frames[start..end].iter().map(|f| f[ch]).collect();
    let (f, peak) = first_fft_peak(&head, 1.0 / (H * decimation as f64), &FftPeakConfig::default()).unwrap();
    assert_eq!(f, 5.0);
    let linear = linearise(&model, &eq).frequency_response(&[5.0], 2, &[ch])[0][0].norm();
    let slip: f64 = rec
        .final_state
        .anchors
        .iter()
        .zip(&eq.anchors)
        .map(|(a, b)| (0..3).map(|k| (a.0[k] - b.0[k]).abs()).sum::<f64>())
        .sum();
    (peak, g * STANDARD_GRAVITY_MPS2 * linear, slip)
}

/// Seed 000's sine dwell through the nonlinear M50, against the linearised model (an independent path:
/// eigen-free frequency response of A, B, C, D). At 0.05 g nothing slips and the two agree within
/// 0.5 %; at 0.2 g (seed 000 case 3) the seat's shear restraints slip and the head response softens
/// below the linear prediction.
#[test]
fn sine_dwell_head_peak_matches_the_linearised_response_until_the_contacts_slip() {
    let (peak, linear, slip) = dwell_head_peak(0.05);
    assert!(slip == 0.0, "anchors moved {slip} m at 0.05 g");
    assert!((peak - linear).abs() < 0.005 * linear, "0.05 g: head peak {peak} m/s² vs linear {linear} m/s²");
    let (peak, linear, slip) = dwell_head_peak(0.2);
    assert!(slip > 1e-3 && peak < 0.95 * linear, "0.2 g: head peak {peak} vs linear {linear}, slip {slip} m");
}

#[test]
fn bad_excitations_are_refused_with_the_key_named() {
    let toml_err = |text: &str| -> String {
        match toml::from_str::<Excitation>(text) {
            Err(e) => e.to_string(),
            Ok(e) => e.validate(H).unwrap_err(),
        }
    };
    let both =
        toml_err("kind = \"sine_dwell\"\naxis = \"z\"\nfrequency_hz = 5.0\namplitude_g = 0.2\namplitude_mps2 = 2.0");
    assert!(both.contains("exactly one of") && both.contains("amplitude_mps2, amplitude_g"), "{both}");
    let axis = toml_err("kind = \"sine_dwell\"\naxis = \"up\"\nfrequency_hz = 5.0\namplitude_g = 0.2");
    assert!(axis.contains("\"up\" is not a seat axis; valid: x, y, z, roll, pitch, yaw"), "{axis}");
    let rot = toml_err("kind = \"sine_dwell\"\naxis = \"pitch\"\nfrequency_hz = 5.0\namplitude_g = 0.2");
    assert!(rot.contains("amplitude_g does not suit a rotational"), "{rot}");
    let fast = toml_err("kind = \"sine_dwell\"\naxis = \"x\"\nfrequency_hz = 500.0\namplitude_g = 0.2");
    assert!(fast.contains("frequency_hz = 500 is not valid"), "{fast}");
    let road = toml_err(
        "kind = \"road\"\nroad_class = \"Z\"\nspeed_mps = 20.0\nsettling_s = 0.0\nphase_in_s = 1.0\nduration_s = 10.0\nseed = 1",
    );
    assert!(road.contains("road_class = \"Z\" is not an ISO 8608 class; valid: A, B"), "{road}");
    let unknown = toml_err("kind = \"sine_dwell\"\naxis = \"x\"\nfrequency_hz = 5.0\namplitude_g = 0.2\ncolour = 1");
    assert!(unknown.contains("colour"), "{unknown}");
    let kind = toml_err("kind = \"earthquake\"");
    assert!(kind.contains("earthquake") && kind.contains("sine_dwell"), "{kind}");
}
