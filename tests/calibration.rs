//! Calibration: parameters recovered from data the model made itself (within their reported
//! uncertainty), seed 000's protocol against the paper's own Table 6, and bad input refused with every
//! problem listed.

mod common;
use common::ReplaceOnce;
use ridesweep::calibrate::calibrate;
use ridesweep::calibrate::spec::parse_calibration;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    common::repo_root()
}

/// The truth of the synthetic test and where each lies in its range.
const TRUTH: [(&str, f64, f64, f64); 3] = [
    ("seat.buttock_stiffness_n_per_m", 52_000.0, 20_000.0, 100_000.0),
    ("gain.t12.pitch.kp", 650.0, 200.0, 2000.0),
    ("gain.lower_neck.pitch.kp", 900.0, 300.0, 3000.0),
];

fn synthetic_calibration(dir: &Path, noise: f64) -> String {
    // The model's own head and pelvis transmissibilities (vertical input) at the truth.
    let condition = ridesweep::calibrate::spec::Condition {
        id: "z".into(),
        excitation: toml::from_str(
            "kind = \"random_wideband\"\naxis = \"z\"\nband_hz = [0.5, 20.0]\nrms_mps2 = 1.0\nsettling_s = 0.0\nphase_in_s = 1.0\nduration_s = 10.0\nseed = 1",
        )
        .unwrap(),
        posture: ridesweep::model::Posture::erect_high(),
        subject: ridesweep::model::Subject::ehm_m50(),
        features: Default::default(),
        fixed: vec![],
    };
    let truth: Vec<(String, f64)> = TRUTH.iter().map(|(n, v, _, _)| (n.to_string(), *v)).collect();
    let mut params = ridesweep::model::EhmParameters::default();
    let mut posture = condition.posture.clone();
    for (n, v) in &truth {
        ridesweep::model::parameters::apply(n, *v, &mut params, &mut posture).unwrap();
    }
    let model = ridesweep::model::assemble_ehm(condition.subject.clone(), posture, &params).unwrap();
    let eq = ridesweep::solver::solve_equilibrium(&model).unwrap();
    let linear = ridesweep::solver::linearise(&model, &eq.state);
    let freqs: Vec<f64> = (0..40).map(|i| 1.0 + 0.25 * i as f64).collect();
    let layout = ridesweep::solver::OutputLayout::new(&model);
    let mut csv = String::from("condition_id,sensor,quantity,output_axis,freq_hz,gain,spread\n");
    use rand::SeedableRng;
    use rand_distr::Distribution;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    for (sensor, axis, k) in [("head", "z", 2), ("head", "x", 0), ("pelvis", "z", 2)] {
        let name = sensor;
        let ch = layout.find(name, ridesweep::solver::Quantity::Accel, k).unwrap();
        let h = linear.frequency_response(&freqs, 2, &[ch]);
        for (f, row) in freqs.iter().zip(&h) {
            let e: f64 = rand_distr::StandardNormal.sample(&mut rng);
            let g = row[0].norm() * (1.0 + noise * e);
            csv.push_str(&format!("z,{sensor},accel,{axis},{f},{g},{}\n", noise.max(1e-3) * g));
        }
    }
    std::fs::write(dir.join("synthetic.csv"), csv).unwrap();
    let parameters: String = TRUTH
        .iter()
        .map(|(n, _, lo, hi)| {
            format!(
                "[[parameters]]\nname = \"{n}\"\ngroup = \"intrinsic\"\nmin = {lo}\nmax = {hi}\nscale = \"log\"\n\n"
            )
        })
        .collect();
    calibration_text("synthetic.csv", "log_gain", &parameters)
}

/// A measured file of one point (condition z, head vertical at 2 Hz, gain 1.1) with `spread`.
fn one_point_csv(dir: &Path, name: &str, spread: f64) {
    let csv =
        format!("condition_id,sensor,quantity,output_axis,freq_hz,gain,spread\nz,head,accel,z,2.0,1.1,{spread}\n");
    std::fs::write(dir.join(name), csv).unwrap();
}

fn calibration_text(csv: &str, objective: &str, parameters: &str) -> String {
    format!(
        r#"schema_version = 1
name = "synthetic"
objective = "{objective}"
protocol = "joint"
evaluation = "linearised"

[measured]
file = "{csv}"
kind = "transfer_function"

[optimiser]
kind = "cmaes"
max_generations = 150
target = 0.0
stall_generations = 20
seed = 5

[[conditions]]
id = "z"
excitation = {{ kind = "random_wideband", axis = "z", band_hz = [0.5, 20.0], rms_mps2 = 1.0, settling_s = 0.0, phase_in_s = 1.0, duration_s = 10.0, seed = 1 }}

{parameters}"#
    )
}

/// Data made by the model from known parameters with 3 % noise: calibration recovers each within
/// three of its reported (Laplace) standard deviations, and the standard deviations are small; with
/// CMA-ES and with least squares (Levenberg–Marquardt), the latter in under a fifth of the model
/// evaluations.
#[test]
fn calibration_recovers_known_parameters_within_their_uncertainty() {
    let cmaes = recovers_known_parameters("cmaes");
    let least_squares = recovers_known_parameters("levenberg_marquardt");
    println!("model evaluations: CMA-ES {cmaes}, Levenberg–Marquardt {least_squares}");
    assert!(least_squares * 5 < cmaes, "{least_squares} against {cmaes}");
}

/// The recovery check with optimiser `kind`; returns the model evaluations.
fn recovers_known_parameters(kind: &str) -> u64 {
    let dir = tempfile::tempdir().unwrap();
    let text = synthetic_calibration(dir.path(), 0.03).replace_once("kind = \"cmaes\"", &format!("kind = \"{kind}\""));
    let file = dir.path().join("synthetic.toml");
    std::fs::write(&file, &text).unwrap();
    let plan = parse_calibration(file.to_str().unwrap(), &text).unwrap();
    let out = dir.path().join("out");
    let report = calibrate(&plan, &out, &mut |_| {}).unwrap();
    for (name, truth, _, _) in TRUTH {
        let v = report.parameters.iter().find(|p| p.name == name).unwrap();
        println!("{kind}: {name}: {:.1} ± {:.1} (truth {truth})", v.value, v.sd);
        assert!(v.sd.is_finite() && v.sd < 0.5 * truth, "{name}: sd {}", v.sd);
        assert!((v.value - truth).abs() < 3.0 * v.sd, "{name}: {} ± {} vs {truth}", v.value, v.sd);
        assert!(!v.at_bound);
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("calibration.json")).unwrap()).unwrap();
    assert_eq!(json["conditions"][0]["condition_id"], "z");
    assert!(json["conditions"][0]["objective"].as_f64().unwrap() < 2.0, "χ²/n of 3 % noise ≈ 1");
    // The calibrated set loads, and sets what was fitted.
    let set = ridesweep::model::parameters::ParameterSet::load(&out.join("calibrated.toml")).unwrap();
    assert_eq!(set.parameters.len(), 3);
    let fit = ridesweep::output::parquet::read_parquet(&out.join("fit.parquet")).unwrap();
    assert_eq!(fit.height(), 120);
    assert!(out.join("report.md").exists() && out.join("fit.svg").exists());
    json["evaluations"].as_u64().unwrap()
}

/// Seed 000's two-stage protocol on its Table 4 data (the shipped `sweeps/calibrate_seed000.toml`):
/// the decisive stage reaches a lower objective than the paper's own Table 6 on every one of the six
/// cases (`data/reference/seed000_published_fit.csv`).
#[test]
fn the_seed000_protocol_beats_the_papers_decisive_fit_on_every_case() {
    let path = root().join("sweeps/calibrate_seed000.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let plan = parse_calibration(path.to_str().unwrap(), &text).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let report = calibrate(&plan, dir.path(), &mut |_| {}).unwrap();
    let published = std::fs::read_to_string(root().join("data/reference/seed000_published_fit.csv")).unwrap();
    let mut checked = 0;
    for line in published.lines().filter(|l| l.starts_with("decisive,")) {
        let f: Vec<&str> = line.split(',').collect();
        let (case, paper): (&str, f64) = (f[1], f[5].parse().unwrap());
        let ours = report.conditions.iter().find(|c| c.condition_id == case).unwrap();
        println!("case {case}: objective {:.4} (paper {paper})", ours.objective);
        assert!(ours.objective < paper, "case {case}: {} is not below the paper's {paper}", ours.objective);
        checked += 1;
    }
    assert_eq!(checked, 6);
    println!("{} model evaluations in {} generations, {:.1} s", report.evaluations, report.generations, report.wall_s);
}

/// Every problem of a bad calibration file is listed: a parameter not in the model, bounds reversed,
/// measured data without spread, a condition that names no excitation.
#[test]
fn bad_calibration_input_lists_every_problem() {
    let dir = tempfile::tempdir().unwrap();
    one_point_csv(dir.path(), "nospread.csv", 0.0);
    let params = "[[parameters]]\nname = \"gain.spleen.pitch.kp\"\ngroup = \"intrinsic\"\nmin = 1.0\nmax = 2.0\n\n[[parameters]]\nname = \"seat.buttock_stiffness_n_per_m\"\ngroup = \"intrinsic\"\nmin = 90000.0\nmax = 20000.0\n";
    let mut text = calibration_text("nospread.csv", "log_gain", params);
    text = text.replace_once(
        "[[conditions]]\nid = \"z\"\nexcitation",
        "[[conditions]]\nid = \"w\"\n\n[[conditions]]\nid = \"z\"\nexcitation",
    );
    let file = dir.path().join("bad.toml");
    let err = parse_calibration(file.to_str().unwrap(), &text).unwrap_err().to_string();
    for needle in [
        "\"gain.spleen.pitch.kp\" is not a model parameter",
        "bounds reversed",
        "need a spread > 0",
        "names no excitation",
    ] {
        assert!(err.contains(needle), "missing {needle:?} in\n{err}");
    }
    // Least squares needs a sum-of-squares objective; the integrator is one of the solver's.
    let text = calibration_text("nospread.csv", "seed001", params)
        .replace_once("kind = \"cmaes\"", "kind = \"levenberg_marquardt\"")
        .replace_once("evaluation = \"linearised\"", "evaluation = \"linearised\"\nintegrator = \"euler\"");
    let err = parse_calibration(file.to_str().unwrap(), &text).unwrap_err().to_string();
    for needle in ["it needs objective = \"log_gain\", not \"seed001\"", "integrator = \"euler\" is not valid"] {
        assert!(err.contains(needle), "missing {needle:?} in\n{err}");
    }
}

/// The two evaluations agree where the model is linear: seed 000 case 3 (vertical 5 Hz dwell) at
/// 0.05 g, the reference occupant's forehead peaks from the nonlinear solver's first FFT peak against
/// |H(5 Hz)|·A of the linearised model, within 1 % of the vertical value.
#[test]
fn nonlinear_and_linearised_evaluations_agree_at_small_amplitude() {
    let path = root().join("sweeps/calibrate_seed000.toml");
    let text = std::fs::read_to_string(&path).unwrap().replace_once(
        "axis = \"z\", frequency_hz = 5.0, amplitude_g = 0.2,",
        "axis = \"z\", frequency_hz = 5.0, amplitude_g = 0.05,",
    );
    let plan = parse_calibration(path.to_str().unwrap(), &text).unwrap();
    let c = plan.conditions.iter().find(|c| c.id == "3").unwrap();
    let points: Vec<&ridesweep::calibrate::measured::Point> = plan.measured.of("3");
    let input = ridesweep::calibrate::channels::ConditionInput::of(&c.excitation, plan.time_step_s);
    let linear = ridesweep::calibrate::evaluate::simulate_linear(&plan, c, &input, &[], &points).unwrap();
    let runner = ridesweep::solver::backend::Runner::Cpu;
    let nonlinear = ridesweep::calibrate::evaluate::simulate_nonlinear(&plan, &runner, c, &[vec![]], &points)
        .pop()
        .unwrap()
        .unwrap();
    let z = points.iter().position(|p| p.axis == "z").unwrap();
    println!("linearised {:?}, nonlinear {:?}", linear.values, nonlinear.values);
    for ((p, lin), non) in points.iter().zip(&linear.values).zip(&nonlinear.values) {
        assert!((lin - non).abs() < 0.01 * linear.values[z], "{}: linearised {lin} vs nonlinear {non}", p.axis);
    }
}

/// Two conditions under one id (one fitted to the other's data) and a parameter named twice (the last
/// value winning) are refused, each naming the earlier entry.
#[test]
fn duplicate_condition_ids_and_parameter_names_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    one_point_csv(dir.path(), "tf.csv", 0.1);
    let params = "[[parameters]]\nname = \"seat.buttock_stiffness_n_per_m\"\ngroup = \"intrinsic\"\nmin = 10000.0\nmax = 90000.0\n\n[[parameters]]\nname = \"seat.buttock_stiffness_n_per_m\"\ngroup = \"intrinsic\"\nmin = 20000.0\nmax = 50000.0\n";
    let text = calibration_text("tf.csv", "log_gain", params).replace_once(
        "[[conditions]]\nid = \"z\"\nexcitation",
        "[[conditions]]\nid = \"z\"\nexcitation = { kind = \"random_wideband\", axis = \"z\", band_hz = [0.5, 20.0], rms_mps2 = 0.5, settling_s = 0.0, phase_in_s = 1.0, duration_s = 10.0, seed = 2 }\n\n[[conditions]]\nid = \"z\"\nexcitation",
    );
    let file = dir.path().join("dup.toml");
    let err = parse_calibration(file.to_str().unwrap(), &text).unwrap_err().to_string();
    assert!(err.contains("conditions[1] (id z).id: \"z\" is already the id of conditions[0]"), "{err}");
    assert!(
        err.contains("parameters[1] (seat.buttock_stiffness_n_per_m).name: \"seat.buttock_stiffness_n_per_m\" is already parameters[0]"),
        "{err}"
    );
}

/// A condition's fixed parameters reach the occupant it assembles (the integral action off: every
/// controller's integral gain 0, as `EhmParameters` with `integral_rate_per_s = 0` assembles it) and
/// separate it from the same condition without them; a name that is no model parameter, a value out
/// of its range, and a parameter both fixed and fitted are refused under the condition's key.
#[test]
fn fixed_parameters_reach_the_condition_and_bad_ones_are_named() {
    let dir = tempfile::tempdir().unwrap();
    one_point_csv(dir.path(), "tf.csv", 0.1);
    let params = "[[parameters]]\nname = \"seat.buttock_stiffness_n_per_m\"\ngroup = \"intrinsic\"\nmin = 10000.0\nmax = 90000.0\n";
    let file = dir.path().join("fixed.toml");
    let fixed = |table: &str| {
        calibration_text("tf.csv", "log_gain", params)
            .replace_once("seed = 1 }\n", &format!("seed = 1 }}\nfixed_parameters = {{ {table} }}\n"))
    };
    let plan = parse_calibration(file.to_str().unwrap(), &fixed("integral_rate_per_s = 0.0")).unwrap();
    let plain = parse_calibration(file.to_str().unwrap(), &calibration_text("tf.csv", "log_gain", params)).unwrap();
    let (model, used) = plan.conditions[0].assembled(&[]).unwrap();
    assert_eq!(used.integral_rate_per_s, 0.0);
    let direct = ridesweep::model::assemble_ehm(
        ridesweep::model::Subject::ehm_m50(),
        ridesweep::model::Posture::erect_high(),
        &ridesweep::model::EhmParameters { integral_rate_per_s: 0.0, ..Default::default() },
    )
    .unwrap();
    assert_eq!(format!("{:?}", model.controllers), format!("{:?}", direct.controllers));
    assert!(model.controllers.iter().all(|c| c.ki == 0.0));
    let (with_integral, _) = plain.conditions[0].assembled(&[]).unwrap();
    assert!(with_integral.controllers.iter().any(|c| c.ki > 0.0));
    assert!(!ridesweep::calibrate::evaluate::same_occupant(&plan.conditions[0], &plain.conditions[0]));

    let err = parse_calibration(
        file.to_str().unwrap(),
        &fixed("integral_rate = 0.0, integral_rate_per_s = -1.0, \"seat.buttock_stiffness_n_per_m\" = 40000.0"),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains(
            "conditions[0] (id z).fixed_parameters.\"integral_rate\": \"integral_rate\" is not a model parameter"
        ),
        "{err}"
    );
    assert!(err.contains("integral_rate_per_s\" = -1 is not valid"), "{err}");
    assert!(err.contains("is also in [[parameters]], which fits it"), "{err}");
}

/// Profile-likelihood intervals (`profile = true`) on the same synthetic data: every parameter is
/// identified, the truth lies inside its 95 % interval, and, the problem being nearly linear in its
/// log parameters, each interval's half-width is close to the asymptotic 1.96 Laplace standard
/// deviations (within a factor of two).
#[test]
fn profile_intervals_cover_the_truth_and_match_the_asymptotic_width() {
    let dir = tempfile::tempdir().unwrap();
    let text = synthetic_calibration(dir.path(), 0.03).replacen(
        "schema_version = 1\n",
        "schema_version = 1\nprofile = true\n",
        1,
    );
    let file = dir.path().join("synthetic.toml");
    std::fs::write(&file, &text).unwrap();
    let plan = parse_calibration(file.to_str().unwrap(), &text).unwrap();
    let report = calibrate(&plan, &dir.path().join("out"), &mut |_| {}).unwrap();
    for (name, truth, _, _) in TRUTH {
        let v = report.parameters.iter().find(|p| p.name == name).unwrap();
        assert_eq!(v.identified, Some(true), "{name}");
        let (lo, hi) = (v.profile_lower.unwrap(), v.profile_upper.unwrap());
        println!("{name}: {:.1} in {lo:.1}–{hi:.1}, Laplace ± {:.1} (truth {truth})", v.value, 1.96 * v.sd);
        assert!(lo < truth && truth < hi, "{name}: truth {truth} outside {lo}–{hi}");
        let half = 0.5 * (hi - lo);
        assert!(
            half > 0.5 * 1.96 * v.sd && half < 2.0 * 1.96 * v.sd,
            "{name}: half-width {half} against 1.96·{}",
            v.sd
        );
    }
}
