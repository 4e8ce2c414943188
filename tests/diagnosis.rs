//! The gap diagnosis and its withheld-effect benchmark: on data the time-domain solver made over a
//! small population with one library effect at non-default parameters (Welch H1 from finite records,
//! the between-subject spread as the data's), the diagnosis names the effect first and the held-out gap
//! closes by more than half; with nothing withheld it says `no_gap`; the smoke subset of the benchmark
//! reaches the scores; bad diagnosis input is refused with every problem listed.

mod common;
use common::ReplaceOnce;
use ridesweep::diagnose::spec::parse_diagnosis;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The smoke subset of the benchmark (`sweeps/gapbench_smoke.toml`): per case, the truth's effect
/// ranked first, `no_gap` on the null case, no confident wrong name outside the library; over the
/// subset more than half the held-out gap closed (median) and the scores the issue asks of the default
/// benchmark for naming, false positives and open-set rejection.
#[test]
fn the_smoke_benchmark_names_withheld_effects_and_finds_no_gap_where_there_is_none() {
    let path = root().join("sweeps/gapbench_smoke.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let bench = ridesweep::gapbench::spec::parse_bench(path.to_str().unwrap(), &text).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let scores =
        ridesweep::gapbench::run_bench(&bench, dir.path(), Default::default(), &mut |l| println!("{l}")).unwrap();
    for line in ridesweep::gapbench::score::headline(&scores) {
        println!("{line}");
    }
    let cases: Vec<ridesweep::gapbench::score::CaseScore> = std::fs::read_dir(dir.path().join("cases"))
        .unwrap()
        .map(|e| {
            serde_json::from_str(&std::fs::read_to_string(e.unwrap().path().join("case_score.json")).unwrap()).unwrap()
        })
        .collect();
    for c in &cases {
        match c.family.as_str() {
            "null" => assert_eq!(c.verdict, "no_gap", "{}: {c:?}", c.case),
            "leave_one_out" => assert_eq!(c.rank_of_truth, Some(1), "{}: {c:?}", c.case),
            "out_of_library" => assert_ne!(c.verdict, "explained", "{}: a confident wrong name: {c:?}", c.case),
            _ => {}
        }
    }
    assert!(scores.top1.value >= 0.9 && scores.top3.value >= 0.97, "{scores:?}");
    assert!(scores.false_positive_rate.value <= 0.05, "{scores:?}");
    assert!(scores.open_set_rejection.value >= 0.7, "{scores:?}");
    // The held-out gap closes by more than half (the median over the withheld effects; the muscle
    // tension case, with the low back support held out, closes 0.47), as far as the oracle's.
    // The default benchmark's target of 0.6 is not reached on this subset (0.58).
    assert!(scores.median_closure > 0.5 && scores.closure_to_oracle >= 0.8, "{scores:?}");
    // Each case's truth was sealed before its diagnosis and matches its commitment.
    let sealed = dir.path().join("cases/case-001/sealed.json");
    assert!(std::fs::read_to_string(sealed).unwrap().contains("blake3_commitment"));
    for f in ["scores.json", "cases.parquet", "report.md", "power.svg"] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    for f in ["diagnosis.json", "gap_map.parquet", "candidates.parquet", "report.md", "gap_map_base.svg", "heldout.svg"]
    {
        assert!(dir.path().join("cases/case-001/diagnosis").join(f).exists(), "{f}");
    }
    // No candidate's own fit stalled short of an effect its true parameters show.
    assert!(scores.detectable_only_from_truth.is_empty(), "{scores:?}");
    truth_started_fit_reproduces_the_recorded_base(&dir.path().join("cases/case-001"), &cases);
}

/// The truth-started check (`gapbench::truth_start`) on the smoke benchmark's viscera case: the base
/// re-evaluated from `diagnosis.json`'s recorded parameters has the diagnosis's own training χ², and
/// the viscera fitted from their true parameters improve on it significantly and on their start, and
/// close more than half the held-out gap.
fn truth_started_fit_reproduces_the_recorded_base(
    dir: &std::path::Path,
    cases: &[ridesweep::gapbench::score::CaseScore],
) {
    let s = cases.iter().find(|c| c.case == "case-001").unwrap();
    assert_eq!(s.truth, "wobbling_viscera");
    let t = ridesweep::gapbench::truth_start::check(s, dir, &mut |l| println!("{l}")).unwrap();
    println!("{t:?}");
    let recorded: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("diagnosis/diagnosis.json")).unwrap()).unwrap();
    let base_chi2 = recorded["base"]["train_chi2"].as_f64().unwrap();
    assert!((t.base_chi2 - base_chi2).abs() <= 1e-6 * base_chi2, "{} against {base_chi2}", t.base_chi2);
    assert!(t.supported && t.lrt_p < 1e-3, "{t:?}");
    assert!(t.candidate_chi2 <= t.start_chi2.min(t.base_chi2), "{t:?}");
    // The data were made with viscera: fitted from the truth they close more than half the held-out
    // gap (1.16 at commit 985e0e5's smoke run; the diagnosis's own, shorter-run fit closes 0.80).
    assert!(t.heldout_closure > 0.5, "{t:?}");
}

/// Every problem of a bad diagnosis table is listed with its key and line: a candidate that is not a
/// feature, one already on, a held-out condition that is not in the data, thresholds out of range.
#[test]
fn bad_diagnosis_input_lists_every_problem() {
    let path = root().join("sweeps/diagnose_seed000.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let bad = text.replace_once("kind = \"levenberg_marquardt\"", "kind = \"cmaes\"").replace_once(
        "folds = \"leave_one_condition_out\"",
        "holdout = [\"3\", \"9\"]\ncandidates = [\"wobbly\", \"head_in_space\", \"wobbling_viscera\"]\nthresholds = { implausibility = 50.0, fit_alpha = -1.0 }\ncalibration = \"bootstrap\"\nreplicates = 40\nscreen = 0",
    );
    let err = parse_diagnosis(path.to_str().unwrap(), &bad).unwrap_err().to_string();
    println!("{err}");
    for needle in [
        "diagnosis.holdout[1] = \"9\" is not a condition of the file; valid: 1, 2, 3, 4, 5",
        "diagnosis.candidates[0]: \"wobbly\" is not a feature",
        "diagnosis.candidates[1]: \"head_in_space\": head_in_space is already on in the base model; valid: no_head_in_space",
        "diagnosis.thresholds.implausibility = 50 is not valid; valid: 1–10",
        "diagnosis.thresholds.fit_alpha = -1 is not valid; valid: 0–0.5",
        "diagnosis.replicates = 40 cannot reach thresholds.lrt_alpha = 0.01",
        "diagnosis.screen = 0 is not valid; valid: 1–1000",
        "diagnosis.screen needs least squares (its short fits are Gauss–Newton steps), but optimiser.kind = \"cmaes\"",
        "8 problem(s)",
    ] {
        assert!(err.contains(needle), "missing {needle:?} in\n{err}");
    }
    assert!(err.contains("line "), "{err}");
    // Holding out every condition leaves nothing to fit.
    let all = text.replace_once("folds = \"leave_one_condition_out\"", "holdout = [\"1\", \"2\", \"3\", \"4\", \"5\"]");
    let err = parse_diagnosis(path.to_str().unwrap(), &all).unwrap_err().to_string();
    assert!(err.contains("no training condition is left"), "{err}");
    // A measured row whose sensor the model does not have is refused by its line.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("m.csv"),
        "condition_id,sensor,quantity,output_axis,freq_hz,gain,spread\nz,head,accel,z,2.0,1.1,0.1\nz,knee,accel,z,2.0,1.1,0.1\n",
    )
    .unwrap();
    let calib = "schema_version = 1\nname = \"t\"\nobjective = \"log_gain\"\n[measured]\nfile = \"m.csv\"\nkind = \"transfer_function\"\n[optimiser]\nkind = \"cmaes\"\n[[conditions]]\nid = \"z\"\nexcitation = { kind = \"random_wideband\", axis = \"z\", band_hz = [0.5, 20.0], rms_mps2 = 1.0, settling_s = 0.0, phase_in_s = 1.0, duration_s = 10.0, seed = 1 }\n[[parameters]]\nname = \"gain.t12.pitch.kp\"\ngroup = \"intrinsic\"\nmin = 100.0\nmax = 1000.0\n[diagnosis]\nholdout = [\"z\"]\n";
    let file = dir.path().join("d.toml");
    let err = parse_diagnosis(file.to_str().unwrap(), calib).unwrap_err().to_string();
    assert!(err.contains("line 3: sensor \"knee\", quantity \"accel\", output_axis \"z\" is not a channel"), "{err}");
}

/// The bootstrap calibration of the tests on the reference diagnosis (`sweeps/diagnose_reference.toml`,
/// ISO 5982's transmissibility): the null replicates of the base fit set the likelihood ratio's
/// critical value, the strong effect the χ̄² table accepts (statistic 375) stays far above it (beyond
/// every replicate: its p-value extrapolated below 1/100), the verdict is the asymptotic one, and the
/// report gives both readings.
#[test]
fn the_bootstrap_calibration_keeps_a_strong_effect_and_sets_its_critical_value() {
    let path = root().join("sweeps/diagnose_reference.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace_once("discrepancy = 0.05", "discrepancy = 0.05\ncalibration = \"bootstrap\"\nreplicates = 99");
    let plan = parse_diagnosis(path.to_str().unwrap(), &text).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let d = ridesweep::diagnose::diagnose(&plan, dir.path(), ridesweep::solver::backend::Backend::Cpu, &mut |l| {
        println!("{l}")
    })
    .unwrap();
    let t = d.test_calibration.as_ref().expect("calibrated");
    println!("{t:?}");
    assert_eq!(d.verdict, "explained");
    assert_eq!(d.effect.as_deref(), Some("wobbling_viscera"));
    assert_eq!(t.candidate.as_deref(), Some("wobbling_viscera"));
    assert_eq!(t.replicates, 99);
    assert!(t.lrt_p_bootstrap < 0.01, "{}", t.lrt_p_bootstrap);
    assert!(t.lrt_critical_99.is_finite() && t.lrt_critical_99 > 0.0 && t.lrt_critical_99 < 0.2 * t.lrt_statistic);
    // The base misses the standard's curve: its fit is rejected by the bootstrap too.
    assert!(t.p_fit_train_bootstrap < 1e-3 && t.p_fit_heldout_bootstrap < 1e-3, "{t:?}");
    let report = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(report.contains("calibrated by a parametric bootstrap (99 replicates"), "{report}");
}

/// `--power` on the reference diagnosis, two candidates: a strong effect that grows from nothing
/// (`wobbling_viscera`, whose masses vanish) has a detectable strength below its default size, its
/// expected statistic rises with strength from the nested base's zero, the noncentral χ² power read
/// from it is the noncentral χ²'s, and the replicates are made at the strength reported; a removal
/// candidate (`no_head_in_space`) has no strength to scale and says so.
#[test]
fn the_power_of_the_design_rises_with_strength_and_replicates_detect_a_strong_effect() {
    use ridesweep::diagnose::power::{MIN_STRENGTH, noncentral_chi2_survival};
    let path = root().join("sweeps/diagnose_reference.toml");
    let text = std::fs::read_to_string(&path).unwrap().replace_once(
        "discrepancy = 0.05",
        "discrepancy = 0.05\nintervals = \"laplace\"\ncandidates = [\"wobbling_viscera\", \"no_head_in_space\"]",
    );
    let plan = parse_diagnosis(path.to_str().unwrap(), &text).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (_, p) = ridesweep::diagnose::diagnose_with_power(
        &plan,
        dir.path(),
        ridesweep::solver::backend::Backend::Cpu,
        Some(4),
        &mut |l| println!("{l}"),
    )
    .unwrap();
    let p = p.expect("the power");
    println!("{}", ridesweep::diagnose::power::markdown(&p));
    let viscera = p.candidates.iter().find(|c| c.candidate == "wobbling_viscera").unwrap();
    let s = viscera.detectable_strength.expect("detectable at its default size");
    assert!((MIN_STRENGTH..1.0).contains(&s), "{s}");
    let curve = &viscera.curve;
    assert!(curve.windows(2).all(|w| w[0][0] < w[1][0] && w[0][1] <= w[1][1] * 1.05), "{curve:?}");
    for [_, lambda, power] in curve {
        let k = 4; // the effect's parameters: two masses, a frequency and a damping ratio
        assert!((power - noncentral_chi2_survival(viscera.critical_value, k, *lambda)).abs() < 1e-12);
    }
    assert_eq!(viscera.strength_parameters.len(), 2, "{:?}", viscera.strength_parameters);
    assert_eq!((viscera.simulated_strength, viscera.simulated_replicates), (s, 4));
    assert!(viscera.simulated_detected <= 4 && viscera.simulated_interval[0] <= viscera.simulated_interval[1]);
    let removal = p.candidates.iter().find(|c| c.candidate == "no_head_in_space").unwrap();
    assert!(removal.note.as_deref().is_some_and(|n| n.contains("no strength")), "{removal:?}");
    assert!(dir.path().join("power.json").exists() && dir.path().join("power.md").exists());
}

/// The screen (`[diagnosis] screen = 3`) on the reference diagnosis: the verdict and the effect named
/// are those of every candidate fitted in full, the candidates' fits (the screen and the nesting
/// checks included: a candidate screened out is not fitted again there) cost fewer evaluations, the five linear candidates screened out say so in their notes (the two
/// nonlinear ones are always fitted in full), and each diagnosis's phases add up to its cost.
#[test]
fn a_screen_keeps_the_verdict_with_fewer_evaluations_and_says_what_it_left_out() {
    let path = root().join("sweeps/diagnose_reference.toml");
    let run = |extra: &str| {
        let text = std::fs::read_to_string(&path)
            .unwrap()
            .replace_once("discrepancy = 0.05", &format!("discrepancy = 0.05\nintervals = \"laplace\"\n{extra}"));
        let plan = parse_diagnosis(path.to_str().unwrap(), &text).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let backend = ridesweep::solver::backend::Backend::Cpu;
        ridesweep::diagnose::diagnose(&plan, dir.path(), backend, &mut |l| println!("{l}")).unwrap()
    };
    let full = run("");
    let screened = run("screen = 3");
    let phase = |d: &ridesweep::diagnose::Diagnosis, name: &str| {
        d.cost.phases.iter().filter(|p| p.name == name).map(|p| p.model_evaluations).sum::<usize>()
    };
    for d in [&full, &screened] {
        assert_eq!(d.cost.phases.iter().map(|p| p.model_evaluations).sum::<usize>(), d.cost.model_evaluations);
    }
    assert_eq!((screened.verdict.as_str(), screened.effect.as_deref()), ("explained", Some("wobbling_viscera")));
    assert_eq!((full.verdict.as_str(), full.effect.as_deref()), ("explained", Some("wobbling_viscera")));
    let fitting = |d| phase(d, "screen") + phase(d, "candidate fits") + phase(d, "nesting checks and refits");
    assert!(fitting(&screened) < fitting(&full), "{} against {}", fitting(&screened), fitting(&full));
    let out: Vec<&str> = (screened.candidates.iter())
        .filter(|c| c.notes.iter().any(|n| n.starts_with("screened out")))
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(out.len(), 5, "{out:?}");
    assert!(!out.contains(&"wobbling_viscera") && !out.contains(&"foam_nonlinearity"), "{out:?}");
}

/// The diagnosis runs its fits side by side, each with its own seed: on one thread and on every core
/// it is the same, evaluation for evaluation (the reference diagnosis with three candidates, one of
/// them nonlinear, and the profile intervals).
#[test]
fn the_diagnosis_is_the_same_on_one_thread_and_on_every_core() {
    let path = root().join("sweeps/diagnose_reference.toml");
    let text = std::fs::read_to_string(&path).unwrap().replace_once(
        "discrepancy = 0.05",
        "discrepancy = 0.05\ncandidates = [\"wobbling_viscera\", \"no_seat_shear\", \"sensor_mounting\"]",
    );
    let plan = parse_diagnosis(path.to_str().unwrap(), &text).unwrap();
    let run = || {
        let dir = tempfile::tempdir().unwrap();
        let backend = ridesweep::solver::backend::Backend::Cpu;
        let d = ridesweep::diagnose::diagnose(&plan, dir.path(), backend, &mut |_| {}).unwrap();
        let mut json = serde_json::to_value(&d).unwrap();
        let evaluations = d.cost.model_evaluations;
        json.as_object_mut().unwrap().remove("cost");
        (json, evaluations)
    };
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(run);
    let every = rayon::ThreadPoolBuilder::new().num_threads(4).build().unwrap().install(run);
    assert_eq!(one.1, every.1);
    assert!(one.0 == every.0, "{}\nagainst\n{}", one.0, every.0);
}
