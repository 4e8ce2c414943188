//! Sweeps as a product: runs killed and resumed, seat design variables and designs, excitation sweeps,
//! the rerun recording, the plots and the three studies.

mod common;
use common::ReplaceOnce;
use common::short_sweep;
use ridesweep::output::parquet::{column_f64, column_str, column_u64, read_parquet};
use ridesweep::sweep::spec::parse_sweep;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn sweep_text(name: &str) -> String {
    std::fs::read_to_string(root().join("sweeps").join(name)).unwrap()
}

fn run_bin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ridesweep")).args(args).current_dir(root()).output().unwrap()
}

fn assert_same_tables(a: &Path, b: &Path, tables: &[&str]) {
    for table in tables {
        let (x, y) = (read_parquet(&a.join(table)).unwrap(), read_parquet(&b.join(table)).unwrap());
        assert_eq!(x.height(), y.height(), "{table}: rows");
        assert_eq!(x.get_column_names(), y.get_column_names(), "{table}: columns");
        for name in x.get_column_names() {
            assert!(x.column(name).unwrap().equals_missing(y.column(name).unwrap()), "{table}: column {name} differs");
        }
    }
}

/// A run killed after its first batch and resumed equals an uninterrupted one, row for row, and the
/// resumed run ran only the batches that were missing.
#[test]
fn a_killed_run_resumes_without_losing_or_duplicating_rows() {
    let dir = tempfile::tempdir().unwrap();
    let text = short_sweep(r#""ansur_F05", "M50", "ansur_M50", "ansur_M95""#, "", "batch_variants = 1");
    let sweep = dir.path().join("s.toml");
    std::fs::write(&sweep, &text).unwrap();
    let (whole, killed) = (dir.path().join("whole"), dir.path().join("killed"));
    let o = run_bin(&["run", sweep.to_str().unwrap(), "--out", whole.to_str().unwrap(), "--backend", "cpu", "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Killed (aborted) right after its second batch of four.
    let o = Command::new(env!("CARGO_BIN_EXE_ridesweep"))
        .args(["run", sweep.to_str().unwrap(), "--out", killed.to_str().unwrap(), "--backend", "cpu", "--quiet"])
        .env("RIDESWEEP_ABORT_AFTER_BATCHES", "2")
        .current_dir(root())
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(killed.join(".parts/batch-000001.done").exists() && !killed.join(".parts/batch-000002.done").exists());
    assert!(!killed.join("manifest.json").exists(), "killed before the end: no manifest yet");
    let o =
        run_bin(&["run", sweep.to_str().unwrap(), "--out", killed.to_str().unwrap(), "--backend", "cpu", "--resume"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("resuming: 2 variant(s) already done"), "{stderr}");
    assert_same_tables(&whole, &killed, &["variants.parquet", "metrics.parquet", "effort.parquet", "spectra.parquet"]);
    assert!(!killed.join(".parts").exists());
    // Resuming a finished run changes nothing; resuming it with an edited sweep file is refused, naming it.
    let o =
        run_bin(&["run", sweep.to_str().unwrap(), "--out", killed.to_str().unwrap(), "--backend", "cpu", "--resume"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("already complete"));
    std::fs::write(&sweep, format!("{text}\n# edited\n")).unwrap();
    let o =
        run_bin(&["run", sweep.to_str().unwrap(), "--out", killed.to_str().unwrap(), "--backend", "cpu", "--resume"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && stderr.contains("s.toml (sweep) changed since the finished run"), "{stderr}");
}

/// Results do not depend on the batch size (bit-identical on the CPU).
#[test]
fn batch_size_does_not_change_results() {
    let dir = tempfile::tempdir().unwrap();
    let run = |batch: usize| {
        let text = short_sweep(r#""ansur_F05", "M50", "ansur_M95""#, "", &format!("batch_variants = {batch}"));
        let (_, plan) = parse_sweep("s.toml", &text).unwrap();
        let out = dir.path().join(format!("b{batch}"));
        ridesweep::sweep::run_job(&plan, &out, &ridesweep::sweep::RunOptions::cpu(), &mut |_| {}).unwrap();
        out
    };
    let (one, three) = (run(1), run(3));
    assert_same_tables(&one, &three, &["metrics.parquet", "spectra.parquet"]);
}

/// The design variables reach the model: a grid over seat-pan stiffness and backrest angle sets the
/// M50's contact stiffness and the backrest normal (cos θ, 0, sin θ) exactly, and whatever the
/// stiffness the seat, backrest and floor carry the occupant's weight (static equilibrium).
#[test]
fn seat_design_variables_set_the_contacts_and_keep_the_weight_carried() {
    let text = short_sweep(
        r#""M50""#,
        "[seat.design]\nkind = \"grid\"\n[seat.design.variables]\nbuttock_stiffness_n_per_m = { values = [20000.0, 60000.0] }\nbackrest_angle_deg = { values = [6.0, 20.0] }\n",
        "",
    );
    let (_, plan) = parse_sweep("s.toml", &text).unwrap();
    let keys = ridesweep::sweep::variant::expand(&plan);
    assert_eq!(keys.len(), 4);
    for (id, key) in keys.iter().enumerate() {
        let v = ridesweep::sweep::variant::build_variant(&plan, id as u64, *key).unwrap();
        let get = |name: &str| v.seat.values.iter().find(|(k, _)| k == name).unwrap().1;
        let (k, angle) = (get("buttock_stiffness_n_per_m"), get("backrest_angle_deg"));
        let buttock = v.model.contacts.iter().find(|c| c.name.contains("buttock")).unwrap();
        assert_eq!(buttock.stiffness_n_per_m, k, "M50's scaling factors are 1");
        let back = v.model.contacts.iter().find(|c| c.name.contains("back_low")).unwrap();
        let (s, c) = angle.to_radians().sin_cos();
        assert!((back.normal[0] - c).abs() < 1e-12 && (back.normal[2] - s).abs() < 1e-12, "{:?}", back.normal);
        let weight = v.model.total_mass_kg() * v.model.gravity_mps2;
        let mut stepper = ridesweep::solver::Stepper::new(ridesweep::solver::Dynamics::<f64>::new(&v.model));
        let mut state = v.initial.clone();
        stepper.evaluate(&mut state, &ridesweep::solver::BaseMotion::at_rest(v.model.gravity_mps2));
        let carried: f64 = stepper.ws.contact_force.iter().map(|f| f.0[2]).sum();
        assert!((carried - weight).abs() < 1e-6 * weight, "carried {carried} N of {weight} N");
    }
}

/// `[[excitation_sweep]]` expands seed 000's test matrix: 18 excitations × relaxed/tensed = 36 cases,
/// each its own excitation with the swept fields in its label.
#[test]
fn the_seed000_matrix_has_36_cases() {
    let (_, plan) = parse_sweep("seed000_test_matrix.toml", &sweep_text("seed000_test_matrix.toml")).unwrap();
    assert_eq!(plan.excitations.len(), 18);
    assert_eq!(ridesweep::sweep::variant::expand(&plan).len(), 36);
    let labels: Vec<&str> = plan.excitations.iter().map(|(l, _)| l.as_str()).collect();
    assert!(labels.contains(&"sine_dwell amplitude_g=0.1 axis=x frequency_hz=3.0"), "{labels:?}");
    let three_hz: Vec<&&str> = labels.iter().filter(|l| l.contains("frequency_hz=3.0")).collect();
    assert!(three_hz.iter().all(|l| l.contains("amplitude_g=0.1") || l.contains("amplitude_g=0.2")));
    let bad = sweep_text("seed000_test_matrix.toml").replace_once(
        "axis = [\"x\", \"y\", \"z\"]\nfrequency_hz = [3.0]",
        "axis = [\"x\", \"w\"]\nfrequency_hz = [3.0]",
    );
    let err = parse_sweep("m.toml", &bad).unwrap_err().to_string();
    assert!(err.contains("excitation_sweep[0]") && err.contains("\"w\""), "{err}");
}

/// A sweep file with design errors is refused with every problem and its line, and nothing is run.
#[test]
fn design_errors_are_listed_with_their_lines() {
    let text = short_sweep(
        r#""M50""#,
        "[seat.design]\nkind = \"lattice\"\n[seat.design.variables]\ncushion_colour = { min = 0.0, max = 1.0 }\nbackrest_angle_deg = { min = 30.0, max = 10.0 }\n",
        "",
    );
    let err = parse_sweep("d.toml", &text).unwrap_err().to_string();
    for needle in [
        "seat.design.kind = \"lattice\" is not valid",
        "\"cushion_colour\" is not a seat design variable",
        "min = 30 must be below max = 10",
    ] {
        assert!(err.contains(needle), "missing {needle:?}:\n{err}");
    }
    assert!(err.contains("line "), "{err}");
    let joint = short_sweep(
        r#""M50", "ansur_F05""#,
        "[seat.design]\nkind = \"sobol\"\npoints = 3\npairing = \"joint\"\n[seat.design.variables]\nbackrest_angle_deg = { min = 6.0, max = 20.0 }\n",
        "",
    );
    let err = parse_sweep("j.toml", &joint).unwrap_err().to_string();
    assert!(err.contains("the design has 3 points and the population 2 subjects"), "{err}");
}

/// Morris screening over a run: the upper backrest pads' height is inert when the posture has only
/// the low pads (erect_low), so its μ* is exactly 0 and it ranks last; the seat-pan stiffness is not.
#[test]
fn sensitivity_study_ranks_an_inert_seat_variable_last() {
    let dir = tempfile::tempdir().unwrap();
    let text = short_sweep(
        r#""M50""#,
        "[seat.design]\nkind = \"morris\"\ntrajectories = 3\nlevels = 4\nseed = 3\n[seat.design.variables]\nbuttock_stiffness_n_per_m = { min = 20000.0, max = 60000.0 }\nback_support_height_m = { min = -0.1, max = 0.1 }\n",
        "",
    )
    .replace_once("postures = [\"erect_high\"]", "postures = [\"erect_low\"]");
    let (_, plan) = parse_sweep("s.toml", &text).unwrap();
    let out = dir.path().join("morris");
    ridesweep::sweep::run_job(&plan, &out, &ridesweep::sweep::RunOptions::cpu(), &mut |_| {}).unwrap();
    let run = ridesweep::study::RunTables::open(&out, false, &mut |_| {}).unwrap();
    ridesweep::study::sensitivity_study::sensitivity_study(&run, &["head_aw_z_mps2".to_string()]).unwrap();
    let s = read_parquet(&out.join("study_sensitivity/sensitivity.parquet")).unwrap();
    let (metric, input, mu_star) =
        (column_str(&s, "metric").unwrap(), column_str(&s, "input").unwrap(), column_f64(&s, "mu_star").unwrap());
    let get = |name: &str| {
        (0..s.height())
            .find(|&i| metric[i] == "head_aw_z_mps2" && input[i] == name)
            .map(|i| mu_star[i].unwrap())
            .unwrap()
    };
    assert_eq!(get("back_support_height_m"), 0.0);
    assert!(get("buttock_stiffness_n_per_m") > 1e-3, "{}", get("buttock_stiffness_n_per_m"));
    // Band rows exist for the transmissibility.
    assert!(column_str(&s, "frequency_band").unwrap().iter().any(|b| b == "4–8 Hz"));
    // The design study runs on the same run (a Morris design is a set of seats like any other).
    let design = ridesweep::study::design_space::design_study(&run, &[]).unwrap();
    assert!(design.iter().any(|p| p.ends_with("pareto.svg")));
}

/// The comfort study's shares are the fractions of variants at or above each ISO 2631-1 reaction, and
/// its bands place ANSUR II's 5th-percentile woman in P0–P5 (just below the boundary) or P5–P25.
#[test]
fn comfort_study_counts_the_population_above_each_class() {
    let dir = tempfile::tempdir().unwrap();
    let text = short_sweep(r#""ansur_F05", "ansur_F50", "M50", "ansur_M95""#, "", "");
    let (_, plan) = parse_sweep("s.toml", &text).unwrap();
    let out = dir.path().join("comfort");
    ridesweep::sweep::run_job(&plan, &out, &ridesweep::sweep::RunOptions::cpu(), &mut |_| {}).unwrap();
    let run = ridesweep::study::RunTables::open(&out, false, &mut |_| {}).unwrap();
    ridesweep::study::comfort::comfort_study(&run, Some("head_aw_z_mps2")).unwrap();
    let values: Vec<f64> = run.metric("head_aw_z_mps2").unwrap().into_iter().flatten().collect();
    let c = read_parquet(&out.join("study_comfort/comfort_classes.parquet")).unwrap();
    let (sex, lower, share) = (
        column_str(&c, "sex").unwrap(),
        column_f64(&c, "lower_bound_mps2").unwrap(),
        column_f64(&c, "share_at_or_above").unwrap(),
    );
    for i in (0..c.height()).filter(|&i| sex[i] == "all") {
        let expected = values.iter().filter(|v| **v >= lower[i].unwrap()).count() as f64 / values.len() as f64;
        assert_eq!(share[i].unwrap(), expected);
    }
    let p = ridesweep::study::comfort::stature_percentile("female", plan.subjects[0].stature_m);
    assert!((p - 5.0).abs() < 1e-6, "ANSUR F05 sits at the 5th percentile: {p}");
    let d = read_parquet(&out.join("study_comfort/distribution.parquet")).unwrap();
    assert_eq!(column_u64(&d, "variants").unwrap()[0], 4, "the first row is the whole population");
    assert!(out.join("study_comfort/worst_off.parquet").exists());
}

/// The run writes its plots, and a rerun recording of chosen variants that rerun can open.
#[cfg(feature = "rerun")]
#[test]
fn a_run_writes_plots_and_a_rerun_recording() {
    let dir = tempfile::tempdir().unwrap();
    let text = short_sweep(r#""ansur_F05", "M50""#, "", "");
    let (_, plan) = parse_sweep("s.toml", &text).unwrap();
    let out = dir.path().join("r");
    let rrd = dir.path().join("r.rrd");
    let mut options = ridesweep::sweep::RunOptions::cpu();
    options.rerun = Some(ridesweep::sweep::rerun::RerunTarget::File(rrd.clone()));
    options.rerun_variants = vec![1];
    ridesweep::sweep::run_job(&plan, &out, &options, &mut |_| {}).unwrap();
    let svg = std::fs::read_to_string(out.join("plots/transmissibility_head_z_excitation_0.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("welch_h1 P5–P95"));
    assert!(out.join("plots/distribution_head_aw_z_mps2.svg").exists());
    let bytes = std::fs::read(&rrd).unwrap();
    assert!(
        bytes.len() > 10_000 && bytes.starts_with(b"RRF2"),
        "{} bytes, starts {:?}",
        bytes.len(),
        &bytes[..4.min(bytes.len())]
    );
    let v = read_parquet(&out.join("variants.parquet")).unwrap();
    assert_eq!(column_u64(&v, "variant_id").unwrap(), vec![0, 1]);
    assert_eq!(column_str(&v, "excitation").unwrap(), vec!["random_wideband"; 2]);
}

/// A sweep that would run and write nothing is refused, saying why: no feature set (zero variants),
/// and time histories asked of variants the sweep does not have.
#[test]
fn a_sweep_that_would_do_nothing_is_refused() {
    let empty = short_sweep(r#""M50""#, "", "") + "\n[model]\nfeature_sets = []\n";
    let err = parse_sweep("s.toml", &empty).unwrap_err().to_string();
    assert!(err.contains("the sweep has no variants to run: model.feature_sets = []"), "{err}");
    let missing = short_sweep(r#""M50", "ansur_F05""#, "", "") + "timeseries_variants = [1, 5]\n";
    let err = parse_sweep("s.toml", &missing).unwrap_err().to_string();
    assert!(
        err.contains("output.timeseries_variants: variant 5 does not exist; the sweep has 2 variant(s) (ids 0–1)"),
        "{err}"
    );
    assert!(!err.contains("variant 1 does not exist"), "{err}");
}

/// `[output.spectra]` keeps only the chosen sensors, methods and at most `bins` log-spaced bins, each
/// kept row equal to the same row of the full table; every row names its gain's unit; a bad selection
/// is refused by key.
#[test]
fn the_spectra_table_can_be_limited_and_names_its_units() {
    use ridesweep::output::parquet::column_f64;
    let dir = tempfile::tempdir().unwrap();
    let base = short_sweep(r#""M50""#, "", "");
    let limited =
        base.clone() + "\n[output.spectra]\nsensors = [\"head\", \"seat_pan\"]\nmethods = [\"welch_h1\"]\nbins = 12\n";
    let (full, small) = (dir.path().join("full"), dir.path().join("small"));
    for (text, out) in [(&base, &full), (&limited, &small)] {
        let sweep = dir.path().join("s.toml");
        std::fs::write(&sweep, text).unwrap();
        let o =
            run_bin(&["run", sweep.to_str().unwrap(), "--out", out.to_str().unwrap(), "--backend", "cpu", "--quiet"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let (a, b) =
        (read_parquet(&full.join("spectra.parquet")).unwrap(), read_parquet(&small.join("spectra.parquet")).unwrap());
    let key = |t: &polars::prelude::DataFrame, i: usize| {
        let s = |c: &str| column_str(t, c).unwrap()[i].clone();
        (
            s("sensor"),
            s("quantity"),
            s("output_axis"),
            s("method"),
            (column_f64(t, "freq_hz").unwrap()[i].unwrap() * 1e6).round() as i64,
        )
    };
    let full_rows: std::collections::HashMap<_, (Option<f64>, String)> = (0..a.height())
        .map(|i| (key(&a, i), (column_f64(&a, "gain").unwrap()[i], column_str(&a, "gain_unit").unwrap()[i].clone())))
        .collect();
    assert!(b.height() > 0 && b.height() < a.height() / 10, "{} of {} rows", b.height(), a.height());
    let mut per_curve: std::collections::HashMap<(String, String, String), usize> = Default::default();
    for i in 0..b.height() {
        let k = key(&b, i);
        assert!(["head", "seat_pan"].contains(&k.0.as_str()) && k.3 == "welch_h1", "{k:?}");
        *per_curve.entry((k.0.clone(), k.1.clone(), k.2.clone())).or_default() += 1;
        let (gain, unit) = &full_rows[&k];
        assert_eq!(column_f64(&b, "gain").unwrap()[i], *gain, "{k:?}");
        let want = if k.1 == "apparent_mass" {
            "kg"
        } else if k.1 == "ang_accel" {
            "rad/m"
        } else {
            "1"
        };
        assert_eq!((unit.as_str(), column_str(&b, "gain_unit").unwrap()[i].as_str()), (want, want), "{k:?}");
    }
    assert!(per_curve.values().all(|n| (8..=12).contains(n)), "{per_curve:?}");
    let bad = base + "\n[output.spectra]\nsensors = [\"knee\"]\nbins = 1\n";
    let err = parse_sweep("s.toml", &bad).unwrap_err().to_string();
    assert!(
        err.contains("output.spectra.sensors[0] = \"knee\" is not valid") && err.contains("output.spectra.bins = 1"),
        "{err}"
    );
}
