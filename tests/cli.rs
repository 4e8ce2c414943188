//! The binary end to end: the first job writes its tables with the promised columns, and bad input is
//! refused with the file and key named and a non-zero exit status.

mod common;
use common::ReplaceOnce;
use polars::prelude::*;
use std::path::Path;
use std::process::Command;

fn ridesweep(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ridesweep")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
}

/// The shipped quickstart sweep's text, to edit into a test's sweep file.
fn quickstart_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/quickstart.toml")).unwrap()
}

/// `ridesweep run SWEEP --out OUT --backend cpu`.
fn run_cpu(sweep: &Path, out: &Path) -> std::process::Output {
    ridesweep(&["run", sweep.to_str().unwrap(), "--out", out.to_str().unwrap(), "--backend", "cpu"])
}

/// Writes `text` as the sweep `name` in `dir` and runs it on the CPU into `dir/out`.
fn run_text(dir: &Path, name: &str, text: &str) -> (std::path::PathBuf, std::process::Output) {
    let sweep = dir.join(name);
    std::fs::write(&sweep, text).unwrap();
    let out = dir.join("out");
    let o = run_cpu(&sweep, &out);
    (out, o)
}

fn read(path: &Path) -> DataFrame {
    ridesweep::output::parquet::read_parquet(path).unwrap()
}

#[test]
fn quickstart_writes_variants_spectra_and_time_histories() {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().to_str().unwrap();
    let o = ridesweep(&["run", "sweeps/quickstart.toml", "--out", dir, "--backend", "cpu"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("backend cpu"), "{stderr}");
    let variants = read(&out.path().join("variants.parquet"));
    for col in ["variant_id", "sex", "stature_m", "mass_kg", "status"] {
        assert!(variants.column(col).is_ok(), "variants.parquet lacks {col}");
    }
    assert_eq!(variants.height(), 3, "F05, M50, M95");
    let sex = variants.column("sex").unwrap().str().unwrap().clone();
    assert_eq!((sex.get(0), sex.get(1), sex.get(2)), (Some("female"), Some("male"), Some("male")));
    let spectra = read(&out.path().join("spectra.parquet"));
    for col in [
        "variant_id",
        "input_axis",
        "sensor",
        "quantity",
        "output_axis",
        "freq_hz",
        "gain",
        "gain_unit",
        "phase_deg",
        "coherence",
    ] {
        assert!(spectra.column(col).is_ok(), "spectra.parquet lacks {col}");
    }
    let sensor_col = spectra.column("sensor").unwrap().str().unwrap().clone();
    let sensors: Vec<String> = (0..sensor_col.len()).filter_map(|i| sensor_col.get(i).map(str::to_string)).collect();
    for s in ["head", "chest", "pelvis", "thigh_left", "thigh_right", "seat_pan"] {
        assert!(sensors.iter().any(|x| x == s), "no {s} rows");
    }
    // The head's vertical time-domain transmissibility in the file peaks in 4–6 Hz.
    let mask = spectra.column("sensor").unwrap().str().unwrap().equal("head")
        & spectra.column("quantity").unwrap().str().unwrap().equal("accel")
        & spectra.column("output_axis").unwrap().str().unwrap().equal("z")
        & spectra.column("method").unwrap().str().unwrap().equal("welch_h1");
    let head = spectra.filter(&mask).unwrap();
    let f = head.column("freq_hz").unwrap().f64().unwrap();
    let g = head.column("gain").unwrap().f64().unwrap();
    let (fp, _) = (0..f.len())
        .map(|i| (f.get(i).unwrap(), g.get(i).unwrap()))
        .fold((0.0, 0.0), |a, (f, g)| if g > a.1 { (f, g) } else { a });
    assert!((4.0..=6.0).contains(&fp), "head peak at {fp} Hz");
    let ts = read(&out.path().join("timeseries/timeseries-000000.parquet"));
    assert!(ts.column("head.accel_z_mps2").is_ok() && ts.column("seat.accel_z_mps2").is_ok());
    assert_eq!(ts.height(), 3 * 70 * 200, "three occupants, 70 s at 200 Hz");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["status_counts"]["ok"], 3);
}

#[test]
fn validate_reports_every_problem_of_a_bad_sweep_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    let text = quickstart_text();
    std::fs::write(
        &path,
        text.replace_once("\"M50\"", "\"M99\"").replace_once("time_step_s = 0.001", "time_step_s = -1.0"),
    )
    .unwrap();
    let o = ridesweep(&["validate", path.to_str().unwrap()]);
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("bad.toml: "), "{stderr}");
    assert!(stderr.contains("population.subjects: \"M99\" is not a known subject; valid: M50"), "{stderr}");
    assert!(stderr.contains("solver.time_step_s = -1 is not valid: need 0.00001 s ≤ time_step_s ≤ 0.01 s"), "{stderr}");
    let ok = ridesweep(&["validate", "sweeps/quickstart.toml"]);
    assert!(ok.status.success());
    assert!(String::from_utf8_lossy(&ok.stdout).contains(
        "valid; 1 excitation(s) × 3 subject(s) × 1 seat(s) × 1 posture(s) × 1 feature set(s) = 3 variant(s)"
    ));
}

#[test]
fn a_time_step_above_the_stability_limit_is_refused_before_running() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("coarse.toml");
    let text = quickstart_text();
    std::fs::write(
        &path,
        text.replace_once("time_step_s = 0.001", "time_step_s = 0.01")
            .replace_once("sample_rate_hz = 200.0", "sample_rate_hz = 100.0"),
    )
    .unwrap();
    let o = ridesweep(&["run", path.to_str().unwrap(), "--out", dir.path().join("o").to_str().unwrap()]);
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("time_step_s = 0.01 s is above the stability limit"), "{stderr}");
    assert!(stderr.contains("set solver.time_step_s"), "{stderr}");
}

/// The step that RK4 refuses runs with the implicit integrator (on the CPU), and the manifest says
/// which integrator ran; a name that is not an integrator lists the valid ones.
#[test]
fn the_implicit_integrator_runs_a_step_beyond_rk4s_limit() {
    let dir = tempfile::tempdir().unwrap();
    let text = quickstart_text();
    let coarse = text
        .replace_once("time_step_s = 0.001", "time_step_s = 0.005\nintegrator = \"ros34pw2\"")
        .replace_once("duration_s = 60.0", "duration_s = 12.0");
    let path = dir.path().join("implicit.toml");
    std::fs::write(&path, &coarse).unwrap();
    let out = dir.path().join("o");
    let o = run_cpu(&path, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["integrator"], "ros34pw2");
    assert_eq!(manifest["status_counts"]["ok"], 3);
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, coarse.replace_once("\"ros34pw2\"", "\"rk5\"")).unwrap();
    let o = ridesweep(&["validate", bad.to_str().unwrap()]);
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("solver.integrator = \"rk5\" is not valid; valid: rk4, ros34pw2"), "{stderr}");
}

#[test]
fn model_show_lists_the_degrees_of_freedom() {
    let o = ridesweep(&["model", "show", "--posture", "rig_david"]);
    assert!(o.status.success());
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("26 degrees of freedom, total mass 75.300 kg"), "{stdout}");
    assert!(stdout.contains("t12.axial"), "{stdout}");
}

/// `model show --json`: the same model as the tables, machine-readable; seed 001's 50th-percentile
/// male weighs 75.3 kg; no Rust debug notation in either form.
#[test]
fn model_show_prints_json_and_tables_without_debug_notation() {
    let o = ridesweep(&["model", "show", "--posture", "rig_david", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["dof_count"], 26);
    assert!((v["total_mass_kg"].as_f64().unwrap() - 75.3).abs() < 1e-9);
    let links = v["links"].as_array().unwrap();
    let mass: f64 = links.iter().map(|l| l["mass_kg"].as_f64().unwrap()).sum();
    assert!((mass - 75.3).abs() < 1e-9, "links carry {mass} kg");
    assert!(v["contacts"].as_array().unwrap().iter().all(|c| c["stiffness_n_per_m"].as_f64().unwrap() > 0.0));
    assert!(v["controllers"][0]["kp_unit"].is_string());
    let text = String::from_utf8_lossy(&ridesweep(&["model", "show"]).stdout).to_string();
    for debug in ["Some(", "Restraint {", "Revolute", "SeatPan", "Friction {"] {
        assert!(!text.contains(debug), "{debug} in {text}");
    }
    assert!(text.contains("seat pan") && text.contains("revolute"), "{text}");
}

#[test]
fn info_lists_adapters_and_says_what_auto_would_pick() {
    let o = ridesweep(&["info"]);
    assert!(o.status.success());
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("--backend auto would run"), "{stdout}");
}

/// `--backend gpu` either finds a real GPU or refuses with what to do instead (a CPU-type adapter such
/// as lavapipe is never taken for one).
#[test]
fn backend_gpu_refuses_a_software_adapter() {
    let dir = tempfile::tempdir().unwrap();
    let o = ridesweep(&["run", "--backend", "gpu", "--out", dir.path().to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    if o.status.success() {
        assert!(stderr.contains("backend gpu: adapter"), "{stderr}");
        assert!(!stderr.contains("(Cpu,"), "a CPU adapter was taken for a GPU: {stderr}");
    } else {
        assert!(
            stderr.contains("it is a CPU (software) adapter") || stderr.contains("no Vulkan adapter found"),
            "{stderr}"
        );
        assert!(stderr.contains("--backend cpu"), "the message says what to try: {stderr}");
    }
}

#[test]
fn population_prints_and_writes_the_expanded_population() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("population.parquet");
    let o = ridesweep(&["population", "populations/ansur_mixed.toml", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.lines().any(|l| l.contains(" ansur_F05 ") && l.contains("female")), "{stdout}");
    let df = read(&out);
    assert_eq!(df.height(), 206);
    // The model's body masses sum to each subject's mass.
    let total: Vec<f64> = (0..df.height())
        .map(|i| {
            df.get_column_names()
                .iter()
                .filter(|n| n.ends_with("_mass_kg") && n.as_str() != "mass_kg")
                .map(|n| df.column(n.as_str()).unwrap().f64().unwrap().get(i).unwrap())
                .sum()
        })
        .collect();
    let mass = df.column("mass_kg").unwrap().f64().unwrap().clone();
    for (i, t) in total.iter().enumerate() {
        let m = mass.get(i).unwrap();
        assert!((t - m).abs() < 1e-9 * m, "row {i}: body masses {t} vs {m}");
    }
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "schema_version = 1\nname = \"x\"\npercentiles = [\"ansur_F05\", \"ansur_X10\"]\n").unwrap();
    let o = ridesweep(&["population", bad.to_str().unwrap()]);
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("percentiles[1]: \"ansur_X10\" is not a percentile label"), "{stderr}");
}

/// A measured record: 20 s at 500 Hz of a 4 Hz vertical sine of 1 m/s² peak and a 1 Hz fore-aft sine of
/// 0.5 m/s² peak.
fn measured_csv(dir: &Path) -> std::path::PathBuf {
    let mut text = String::from("# a test record\ntime_s,z_mps2,x_mps2\n");
    for i in 0..10_000 {
        let t = i as f64 / 500.0;
        let tau = std::f64::consts::TAU;
        text += &format!("{t:.4},{:.9},{:.9}\n", (tau * 4.0 * t).sin(), 0.5 * (tau * t).sin());
    }
    let path = dir.join("record.csv");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn iso2631_evaluates_a_measured_file_as_json_with_units_in_the_keys() {
    let dir = tempfile::tempdir().unwrap();
    let path = measured_csv(dir.path());
    let o = ridesweep(&["iso2631", path.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // The sines' weighted r.m.s. from the analog weightings: |Wk(4)|/√2 and 0.5·|Wd(1)|/√2, within the
    // start-up transient's share of 20 s.
    let az = v["aw_z_mps2"].as_f64().unwrap();
    let ax = v["aw_x_mps2"].as_f64().unwrap();
    assert!((az - 0.9672 / 2f64.sqrt()).abs() < 0.01 * az, "aw_z {az}");
    assert!((ax - 0.5 * 1.0110 / 2f64.sqrt()).abs() < 0.02 * ax, "aw_x {ax}");
    let total = v["vibration_total_value_mps2"].as_f64().unwrap();
    assert!((total - (az * az + ax * ax).sqrt()).abs() < 1e-12);
    assert_eq!(v["comfort_class"], "fairly uncomfortable");
    for key in ["vdv_z_mps175", "mtvv_z_mps2", "crest_factor_z", "msdv_z_mps15", "health_aw_x_mps2", "weighting_z"] {
        assert!(v.get(key).is_some(), "no {key} in {v}");
    }
}

#[test]
fn iso2631_names_the_row_and_column_of_a_malformed_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = measured_csv(dir.path());
    let text = std::fs::read_to_string(&path).unwrap();
    let bad: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| if i + 1 == 7 { "0.0100,0.2,NaN\n".to_string() } else { format!("{l}\n") })
        .collect();
    std::fs::write(&path, bad).unwrap();
    let o = ridesweep(&["iso2631", path.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(stderr.contains("record.csv: line 7, column x_mps2"), "{stderr}");
    let o = ridesweep(&["iso2631", path.to_str().unwrap(), "--point", "knee"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("valid: seat, backrest, feet"));
}

/// A record of z alone: a 4 Hz sine of `amplitude` (in the column's unit) for 20 s at 500 Hz.
fn z_sine_csv(dir: &Path, name: &str, column: &str, amplitude: f64) -> std::path::PathBuf {
    let mut text = format!("time_s,{column}\n");
    for i in 0..10_000 {
        let t = i as f64 / 500.0;
        text += &format!("{t:.4},{:.9}\n", amplitude * (std::f64::consts::TAU * 4.0 * t).sin());
    }
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Daily exposure by the Directive's formulas (Annex B.1): a 4 Hz z sine of 1 m/s² amplitude has
/// a_w = |Wk(4)|/√2 = 0.684 m/s² (the analog weighting), so 2 h give A(8) = a_w·(2/8)^½ = 0.342, below
/// the action value and the caution zone; two such operations of 2 h and 6 h make a_w·(8/8)^½ with
/// the second at twice the amplitude: A(8) = a_w·((2 + 4·6)/8)^½.
#[test]
fn iso2631_computes_the_daily_exposure_of_one_record_and_of_a_day() {
    let dir = tempfile::tempdir().unwrap();
    let one = z_sine_csv(dir.path(), "one.csv", "z_mps2", 1.0);
    let two = z_sine_csv(dir.path(), "two.csv", "z_mps2", 2.0);
    let aw = 0.9672 / 2f64.sqrt();
    let o = ridesweep(&["iso2631", one.to_str().unwrap(), "--exposure-h", "2", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let a8 = v["a8_mps2"].as_f64().unwrap();
    assert!((a8 - aw / 2.0).abs() < 0.01 * a8, "A(8) {a8}");
    assert_eq!(v["a8_axis"], "z");
    assert_eq!(v["directive_a8"], "below_action_value");
    assert_eq!(v["caution_zone_rms"], "below");
    let points = v["exposure_points"].as_f64().unwrap();
    assert!((points - 100.0 * (a8 / 0.5).powi(2)).abs() < 1e-9);
    let o = ridesweep(&["iso2631", one.to_str().unwrap(), two.to_str().unwrap(), "--exposure-h", "2,6", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["files"].as_array().unwrap().len(), 2);
    let day = v["day"]["a8_mps2"].as_f64().unwrap();
    assert!((day - aw * (26.0f64 / 8.0).sqrt()).abs() < 0.01 * day, "day A(8) {day}");
    assert_eq!(v["day"]["exposure_h"], 8.0);
    assert_eq!(v["day"]["directive_a8"], "above_limit_value");
    assert_eq!(v["day"]["caution_zone_rms"], "above");
}

/// A record in g reads as the same record in m/s², and `--unit g` prints every translational value
/// divided by g_n = 9.80665 m/s².
#[test]
fn iso2631_reads_and_prints_g() {
    let dir = tempfile::tempdir().unwrap();
    let si = z_sine_csv(dir.path(), "si.csv", "z_mps2", 1.0);
    let g = z_sine_csv(dir.path(), "g.csv", "z_g", 1.0 / 9.80665);
    let json = |args: &[&str]| -> serde_json::Value {
        let o = ridesweep(args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let a = json(&["iso2631", si.to_str().unwrap(), "--json"]);
    let b = json(&["iso2631", g.to_str().unwrap(), "--json"]);
    let (aw_a, aw_b) = (a["aw_z_mps2"].as_f64().unwrap(), b["aw_z_mps2"].as_f64().unwrap());
    assert!((aw_a - aw_b).abs() < 1e-7 * aw_a, "{aw_a} {aw_b}");
    let c = json(&["iso2631", si.to_str().unwrap(), "--json", "--unit", "g", "--exposure-h", "4"]);
    assert!((c["aw_z_g"].as_f64().unwrap() - aw_a / 9.80665).abs() < 1e-12);
    assert!((c["vdv_z_gs025"].as_f64().unwrap() - a["vdv_z_mps175"].as_f64().unwrap() / 9.80665).abs() < 1e-12);
    assert!(c.get("a8_g").is_some() && c.get("aw_z_mps2").is_none(), "{c}");
}

/// Several files print one row each; a bad one is named after the good ones are printed, and the
/// exit is a failure; exposure lists of the wrong length, or off the seat, are refused.
#[test]
fn iso2631_tables_several_files_and_names_a_bad_one() {
    let dir = tempfile::tempdir().unwrap();
    let one = z_sine_csv(dir.path(), "one.csv", "z_mps2", 1.0);
    let two = z_sine_csv(dir.path(), "two.csv", "z_mps2", 2.0);
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "time_s,z_mps2\n0,1\n0.01,2\n").unwrap();
    let paths = [one.to_str().unwrap(), two.to_str().unwrap(), bad.to_str().unwrap()];
    let o = ridesweep(&["iso2631", paths[0], paths[1], paths[2], "--exposure-h", "4"]);
    let (stdout, stderr) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(!o.status.success());
    assert_eq!(stdout.lines().filter(|l| l.contains("one.csv") || l.contains("two.csv")).count(), 2, "{stdout}");
    assert!(stdout.contains("A(8)") && stdout.contains("below action"), "{stdout}");
    assert!(stderr.contains("bad.csv") && stderr.contains("at least 1 s"), "{stderr}");
    let o = ridesweep(&["iso2631", paths[0], paths[1], "--exposure-h", "1,2,3"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("3 values for 2 files"));
    let o = ridesweep(&["iso2631", paths[0], "--exposure-h", "2", "--point", "backrest"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("seat surface"));
    let o = ridesweep(&["iso2631", paths[0], "--exposure-h", "30"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("at most 24 hours"));
}

/// A task of a Slurm job array runs its own shard (`--shard auto`, and without the flag); `shards`
/// tells which are done and prints the sbatch line for the rest.
#[test]
fn slurm_array_tasks_run_their_shards_and_shards_lists_what_is_left() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sharded");
    let sweep = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/quickstart.toml");
    let task = |id: &str, shard: Option<&str>| {
        let mut args =
            vec!["--quiet", "run", sweep.to_str().unwrap(), "--out", out.to_str().unwrap(), "--backend", "cpu"];
        if let Some(s) = shard {
            args.extend(["--shard", s]);
        }
        Command::new(env!("CARGO_BIN_EXE_ridesweep"))
            .args(&args)
            .env("SLURM_ARRAY_TASK_ID", id)
            .env("SLURM_ARRAY_TASK_MIN", "1")
            .env("SLURM_ARRAY_TASK_MAX", "3")
            .env("SLURM_ARRAY_TASK_COUNT", "3")
            .output()
            .unwrap()
    };
    let o = task("2", Some("auto"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("shard-2-of-3/manifest.json").exists());
    let o = task("3", None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("shard-3-of-3/manifest.json").exists());
    let o = ridesweep(&["shards", out.to_str().unwrap(), "--sweep", "sweeps/quickstart.toml"]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("shard 1/3: missing") && stdout.contains("shard 2/3: done"), "{stdout}");
    assert!(stdout.contains("sbatch --array=1 scripts/ridesweep.sbatch sweeps/quickstart.toml"), "{stdout}");
    let o = ridesweep(&["run", sweep.to_str().unwrap(), "--out", out.to_str().unwrap(), "--shard", "auto"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a task of a Slurm job array"));
    // An adapter asked for and not there is an error that lists the adapters, not a silent fallback.
    let fresh = dir.path().join("adapter");
    let o = ridesweep(&["--adapter", "9", "run", "--out", fresh.to_str().unwrap(), "--backend", "auto"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && stderr.contains("--adapter 9: no adapter 9;"), "{stderr}");
}

#[test]
fn every_shipped_sweep_file_validates() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps");
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let o = ridesweep(&["validate", path.to_str().unwrap()]);
            assert!(o.status.success(), "{}: {}", path.display(), String::from_utf8_lossy(&o.stderr));
            checked += 1;
        }
    }
    assert!(checked >= 9, "{checked} sweep files");
    // A population file is recognised as one, and a bad one reports its problem by key.
    let o = ridesweep(&["validate", "populations/ansur_mixed.toml"]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && stdout.contains("valid population; 206 subject(s)"),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("pop.toml");
    std::fs::write(&bad, "schema_version = 1\nname = \"p\"\npercentiles = [\"ansur_M150\"]\n").unwrap();
    let o = ridesweep(&["validate", bad.to_str().unwrap()]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("percentiles[0]"));
}

/// Seed 000's sine dwell writes the comfort measures and the first FFT peaks; the seat's a_w is the
/// dwell's closed form A·|Wk(5 Hz)|/√2 (the seat pan moves with the seat base).
#[test]
fn sine_dwell_sweep_writes_metrics_and_effort() {
    let out = tempfile::tempdir().unwrap();
    let o = ridesweep(&[
        "run",
        "sweeps/sine_dwell_seed000.toml",
        "--out",
        out.path().to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m = read(&out.path().join("metrics.parquet"));
    assert_eq!(m.height(), 2);
    let get = |c: &str| m.column(c).unwrap_or_else(|_| panic!("no {c}")).f64().unwrap().get(0).unwrap();
    let want = 0.2 * 9.80665 * 1.039 / 2f64.sqrt();
    assert!((get("seat_aw_z_mps2") - want).abs() < 0.01 * want, "seat a_w {}", get("seat_aw_z_mps2"));
    assert_eq!(get("head_fft_peak_z_hz"), 5.0);
    assert!(get("head_fft_peak_z_mps2") > 1.962);
    assert!(get("muscle_effort_absolute_work_j") > 0.0);
    let effort = read(&out.path().join("effort.parquet"));
    assert!(effort.height() > 20, "{} effort rows", effort.height());
    assert_eq!(read(&out.path().join("spectra.parquet")).height(), 0, "a single-frequency dwell has no spectra");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["iso2631_valid_to_hz"], 100.0);
    assert_eq!(manifest["excitation"]["kind"], "sine_dwell");
    // summary.json: over the two variants P50 is their mean and the worst their maximum.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("summary.json")).unwrap()).unwrap();
    let head = summary.as_array().unwrap().iter().find(|m| m["metric"] == "head_fft_peak_z_mps2").unwrap();
    let col = m.column("head_fft_peak_z_mps2").unwrap().f64().unwrap().clone();
    let (a, b) = (col.get(0).unwrap(), col.get(1).unwrap());
    assert!((head["p50"].as_f64().unwrap() - 0.5 * (a + b)).abs() < 1e-12);
    assert_eq!(head["worst"].as_f64().unwrap(), a.max(b));
    assert_eq!(head["count"], 2);
}

/// Seed 001 Eq. 1's rotational gains under fore-aft random vibration: head pitch angular acceleration
/// per seat acceleration from the time histories (Welch H1 of angular velocity, times jω) agrees with the
/// linearised model's where the coherence is high. At 0.2 m/s² the seat's shear restraints hold (at
/// 1 m/s² fore-aft they slip, coherence drops below 0.6 and the gains part: the nonlinear model).
#[test]
fn fore_aft_run_reports_head_pitch_gains_that_match_the_linearised_model() {
    let dir = tempfile::tempdir().unwrap();
    let text = quickstart_text()
        .replace_once("axis = \"z\"", "axis = \"x\"")
        .replace_once("band_hz = [0.5, 20.0]", "band_hz = [0.2, 12.0]")
        .replace_once("rms_mps2 = 1.0", "rms_mps2 = 0.2")
        .replace_once("timeseries = true", "timeseries = false");
    let (out, o) = run_text(dir.path(), "fore_aft.toml", &text);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let spectra = read(&out.join("spectra.parquet"));
    let pick = |method: &str| {
        let mask = spectra.column("sensor").unwrap().str().unwrap().equal("head")
            & spectra.column("quantity").unwrap().str().unwrap().equal("ang_accel")
            & spectra.column("output_axis").unwrap().str().unwrap().equal("pitch")
            & spectra.column("method").unwrap().str().unwrap().equal(method);
        spectra.filter(&mask).unwrap()
    };
    let (welch, linear) = (pick("welch_h1"), pick("linearised"));
    assert_eq!(welch.height(), linear.height());
    let col =
        |df: &DataFrame, c: &str| -> Vec<f64> { df.column(c).unwrap().f64().unwrap().into_no_null_iter().collect() };
    let (f, gw, coh, gl) =
        (col(&welch, "freq_hz"), col(&welch, "gain"), col(&welch, "coherence"), col(&linear, "gain"));
    let mut checked = 0;
    for i in 0..f.len() {
        if (1.0..=8.0).contains(&f[i]) && coh[i] > 0.95 {
            assert!(
                (gw[i] - gl[i]).abs() < 0.1 * gl[i],
                "{} Hz: Welch {} vs linearised {} (rad/s² per m/s²)",
                f[i],
                gw[i],
                gl[i]
            );
            checked += 1;
        }
    }
    assert!(checked > 20, "only {checked} frequencies with coherence > 0.95");
}

#[test]
fn model_show_prints_any_feature_set_and_refuses_unknown_features() {
    let o =
        ridesweep(&["model", "show", "--features", "wobbling_viscera,no_spine_compression", "--subject", "ansur_F05"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("features on: head_in_space, seat_shear, wobbling_viscera"), "{out}");
    assert!(
        out.contains("31 degrees of freedom") && out.contains("thoracic_viscera.z") && !out.contains("t12.axial"),
        "{out}"
    );
    assert!(out.contains("subject ansur_F05"), "{out}");
    let o = ridesweep(&["model", "show", "--features", "wobbly"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("\"wobbly\" is not a feature; valid: spine_compression"));
}

/// `feature_sets` makes features a design variable: relaxed and tensed run as two variants, named in
/// variants.parquet.
#[test]
fn a_sweep_runs_every_feature_set() {
    let out = tempfile::tempdir().unwrap();
    let o =
        ridesweep(&["run", "sweeps/relaxed_tensed.toml", "--out", out.path().to_str().unwrap(), "--backend", "cpu"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = read(&out.path().join("variants.parquet"));
    let col = v.column("features").unwrap().str().unwrap().clone();
    let features: Vec<&str> = (0..col.len()).filter_map(|i| col.get(i)).collect();
    assert_eq!(
        features,
        vec!["spine_compression,head_in_space,seat_shear", "spine_compression,head_in_space,seat_shear,muscle_tension"]
    );
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/relaxed_tensed.toml")).unwrap();
    let bad = text
        .replace_once("[[], [\"muscle_tension\"]]", "[[], [\"tensed\"]]")
        .replace_once("stiffness_factor = 2.0", "stiffness_factor = 20.0");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, bad).unwrap();
    let o = ridesweep(&["validate", path.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("model.feature_sets[1]: \"tensed\" is not a feature"), "{err}");
    assert!(err.contains("model.muscle_tension.stiffness_factor = 20 is not valid; valid: 1–10"), "{err}");
}

/// docs/design.md §9: shards (N = 1, 3, 7) of a 4-variant sweep, concatenated, equal the unsharded run row for
/// row (variants and metrics; an empty shard writes empty tables); a bad `--shard` is refused.
#[test]
fn sharded_runs_concatenate_to_the_unsharded_run() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/postures.toml"))
        .unwrap()
        .replace_once("duration_s = 60.0", "duration_s = 4.0")
        .replace_once("settling_s = 5.0", "settling_s = 0.0")
        .replace_once("phase_in_s = 5.0", "phase_in_s = 1.0")
        .replace_once("welch_segment_s = 10.24", "welch_segment_s = 2.0");
    let sweep = dir.path().join("s.toml");
    std::fs::write(&sweep, text).unwrap();
    let run = |out: &Path, shard: Option<String>| {
        let mut args = vec![
            "run".to_string(),
            sweep.to_str().unwrap().into(),
            "--out".into(),
            out.to_str().unwrap().into(),
            "--backend".into(),
            "cpu".into(),
        ];
        if let Some(s) = shard {
            args.extend(["--shard".to_string(), s]);
        }
        let o = ridesweep(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let whole = dir.path().join("whole");
    run(&whole, None);
    for table in ["variants.parquet", "metrics.parquet"] {
        let reference = read(&whole.join(table));
        assert_eq!(reference.height(), 4);
        for n in [1usize, 3, 7] {
            let out = dir.path().join(format!("n{n}"));
            if table == "variants.parquet" {
                for i in 1..=n {
                    run(&out, Some(format!("{i}/{n}")));
                }
            }
            let parts: Vec<DataFrame> = (1..=n)
                .map(|i| read(&out.join(format!("shard-{i}-of-{n}")).join(table)))
                .filter(|d| d.height() > 0)
                .collect();
            let mut joined = parts[0].clone();
            for p in &parts[1..] {
                joined.vstack_mut(p).unwrap();
            }
            assert_eq!(joined.height(), reference.height(), "{table}, N = {n}");
            for name in reference.get_column_names() {
                let (a, b) = (reference.column(name).unwrap(), joined.column(name).unwrap());
                assert!(a.equals_missing(b), "{table}, N = {n}: column {name} differs");
            }
        }
    }
    let o = ridesweep(&["run", sweep.to_str().unwrap(), "--shard", "4/3", "--backend", "cpu"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("give I/N with 1 ≤ I ≤ N"));
}

/// A population file turns features on for its subjects, on top of the sweep's; a bad name is refused
/// with its line.
#[test]
fn a_population_file_turns_features_on_for_its_subjects() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("tensed.toml"),
        "schema_version = 1\nname = \"tensed\"\nfeatures = [\"muscle_tension\"]\npercentiles = [\"ansur_M50\"]\n",
    )
    .unwrap();
    let text = quickstart_text()
        .replace_once(
            "subjects = [\"ansur_F05\", \"M50\", \"ansur_M95\"]",
            "subjects = [\"M50\"]\nfile = \"tensed.toml\"",
        )
        .replace_once("duration_s = 60.0", "duration_s = 3.0")
        .replace_once("welch_segment_s = 10.24", "welch_segment_s = 2.0")
        // The default occupant tensed holds RK4 to 0.90 ms (0.5 ms: 200 Hz divides the solver rate).
        .replace_once("time_step_s = 0.001", "time_step_s = 0.0005");
    let sweep = dir.path().join("s.toml");
    std::fs::write(&sweep, &text).unwrap();
    let out = dir.path().join("out");
    let o = run_cpu(&sweep, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = read(&out.join("variants.parquet"));
    let col = v.column("features").unwrap().str().unwrap().clone();
    // The default occupant has the wobbling viscera and the muscles' thixotropy on
    // (builtin:reference_fit_thixotropic).
    let own = "spine_compression,head_in_space,seat_shear,wobbling_viscera";
    assert_eq!(col.get(0), Some(format!("{own},muscle_thixotropy").as_str()), "the sweep's own subject");
    assert_eq!(col.get(1), Some(format!("{own},muscle_tension,muscle_thixotropy").as_str()), "the file's subject");
    std::fs::write(
        dir.path().join("tensed.toml"),
        "schema_version = 1\nname = \"tensed\"\nfeatures = [\"tense\"]\npercentiles = [\"ansur_M50\"]\n",
    )
    .unwrap();
    let o = ridesweep(&["validate", sweep.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("line 3: features: \"tense\" is not a feature"), "{err}");
}

/// A reader that closes the pipe early ends the command quietly, never with a panic (exit 101); a
/// population written with `--out` is on disk even so.
#[test]
fn a_closed_pipe_ends_a_command_quietly_and_files_are_written_first() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ridesweep"))
        .args(["population", "populations/ansur_mixed.toml"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The read end is closed before the table is printed: every line goes to a closed pipe.
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.code() != Some(101) && !stderr.contains("panicked"), "{:?}: {stderr}", o.status);
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("p.parquet");
    let script = format!("\"$0\" population populations/ansur_mixed.toml --out {} | head -n 1", file.to_str().unwrap());
    let o = Command::new("sh")
        .args(["-c", &script, env!("CARGO_BIN_EXE_ridesweep")])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains("stature_m"));
    assert_eq!(read(&file).height(), 206, "F05…M95 and 200 sampled");
}

/// `--threads N` sets the worker threads of any command; 0 is refused with the valid range.
/// `--quiet` leaves standard error empty but for errors.
#[test]
fn threads_and_quiet_are_options_of_every_command() {
    let o = ridesweep(&["--threads", "1", "validate", "sweeps/quickstart.toml"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("p.parquet");
    let o = ridesweep(&["population", "populations/ansur_mixed.toml", "--out", file.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success() && o.stderr.is_empty(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(file.exists() && !o.stdout.is_empty());
    let o = ridesweep(&["info", "--threads", "0"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--threads") && stderr.contains("1..=4096"), "{stderr}");
}

/// `export --mjcf` writes the variant as a MuJoCo model (one joint per DOF, a keyframe at its
/// equilibrium), names what it drops, and refuses a variant the sweep lacks.
#[test]
fn a_variant_exports_as_a_mujoco_model() {
    let dir = tempfile::tempdir().unwrap();
    let xml = dir.path().join("occupant.xml");
    let o = ridesweep(&["export", "sweeps/quickstart.toml", "--variant", "1", "--mjcf", xml.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&xml).unwrap();
    assert!(text.starts_with("<mujoco model=\"quickstart variant 1 (M50)\">"), "{}", &text[..80]);
    // Seed 001's 26 DOF and the default occupant's two visceral masses on three slides each.
    assert_eq!(text.matches("<joint ").count(), 26 + 6);
    assert!(text.contains("<key name=\"equilibrium\" qpos=\""));
    assert!(String::from_utf8_lossy(&o.stderr).contains("warning: head_in_space"));
    let o = ridesweep(&["export", "sweeps/quickstart.toml", "--variant", "3", "--mjcf", xml.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("--variant 3: the sweep has variants 0–2"));
}

/// A case score as `gapbench` writes it (`case_score.json`), for a scored case of a stopped run.
fn case_score(case: &str, family: &str, truth: &str, verdict: &str, rank: Option<usize>, wall_s: f64) -> String {
    serde_json::json!({
        "case": case, "family": family, "holdout": "axis", "strength": 1.0, "noise": 0.0,
        "truth": truth, "truth_parameters_json": "{}", "verdict": verdict,
        "named": if verdict == "explained" { truth } else { "" }, "top": [truth],
        "rank_of_truth": rank, "detectable": rank.map(|_| true), "closure": 0.9, "oracle_closure": 1.0,
        "covered": 1, "coverable": 1, "wall_s": wall_s, "evaluations": 1000,
    })
    .to_string()
}

#[test]
fn gapbench_score_only_scores_a_stopped_run_without_diagnosing_the_rest() {
    let out = tempfile::tempdir().unwrap();
    let scored = [
        ("case-000", case_score("case-000", "null", "none", "no_gap", None, 60.0)),
        ("case-001", case_score("case-001", "leave_one_out", "spine_compression", "explained", Some(1), 90.0)),
    ];
    for (id, json) in &scored {
        std::fs::create_dir_all(out.path().join("cases").join(id)).unwrap();
        std::fs::write(out.path().join("cases").join(id).join("case_score.json"), json).unwrap();
    }
    let dir = out.path().to_str().unwrap();
    let o = ridesweep(&["gapbench", "sweeps/gapbench_smoke.toml", "--out", dir, "--score-only"]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("2 cases (of 6: a partial run"), "{stdout}");
    let scores: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("scores.json")).unwrap()).unwrap();
    assert_eq!(scores["cases"], 2);
    assert_eq!(scores["benchmark_cases"], 6);
    assert_eq!(scores["top1"]["successes"], 1);
    assert_eq!(scores["top1"]["n"], 1);
    assert_eq!(scores["false_positive_rate"]["n"], 1);
    assert_eq!(scores["false_positive_rate"]["successes"], 0);
    assert_eq!(scores["diagnosis_wall_s"], 150.0);
    let case_dirs = std::fs::read_dir(out.path().join("cases")).unwrap().count();
    assert_eq!(case_dirs, 2, "--score-only must not measure or diagnose the unscored cases");
    let o = ridesweep(&["gapbench", "sweeps/gapbench_smoke.toml", "--out", dir, "--shard", "3/2"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && stderr.contains("3/2"), "{stderr}");
}

/// The tests' short sweep (`common::short_sweep`: M50, 4 s, 2 s Welch segments) written into `dir` as `name`.
fn short_sweep(dir: &Path, name: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, common::short_sweep(r#""M50""#, "", "")).unwrap();
    path
}

/// A second run into the folder of a finished run is refused, naming the run and the ways on; with
/// `--force` it clears the earlier run's files (a stale time history planted beside them goes too). The
/// main metrics' table is a result: on stdout, also under `--quiet`, and the log on stderr.
#[test]
fn another_run_in_the_output_folder_is_refused_unless_forced_and_results_go_to_stdout() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = short_sweep(dir.path(), "s.toml");
    let out = dir.path().join("out");
    let (s, o) = (sweep.to_str().unwrap(), out.to_str().unwrap());
    let first = ridesweep(&["run", s, "--out", o, "--backend", "cpu"]);
    let (stdout, stderr) = (String::from_utf8_lossy(&first.stdout), String::from_utf8_lossy(&first.stderr));
    assert!(first.status.success(), "{stderr}");
    assert!(stdout.contains("the main metrics over the variants"), "stdout: {stdout}");
    assert!(!stderr.contains("the main metrics"), "the table is not log: {stderr}");

    let again = ridesweep(&["run", s, "--out", o, "--backend", "cpu"]);
    let why = String::from_utf8_lossy(&again.stderr);
    assert!(!again.status.success());
    assert!(why.contains("holds another run (a finished run (manifest.json))") && why.contains("--force"), "{why}");

    let stale = out.join("timeseries").join("stale.parquet");
    std::fs::create_dir_all(stale.parent().unwrap()).unwrap();
    std::fs::write(&stale, b"not this run's").unwrap();
    let forced = ridesweep(&["--quiet", "run", s, "--out", o, "--backend", "cpu", "--force"]);
    assert!(forced.status.success(), "{}", String::from_utf8_lossy(&forced.stderr));
    assert!(!stale.exists(), "the forced run left the earlier run's file");
    assert!(String::from_utf8_lossy(&forced.stdout).contains("the main metrics over the variants"));
    assert!(forced.stderr.is_empty(), "--quiet: {}", String::from_utf8_lossy(&forced.stderr));
    assert!(out.join("manifest.json").exists());
    // --json: the same summary as summary.json, on stdout.
    let json = ridesweep(&["-q", "run", s, "-o", o, "--backend", "cpu", "--force", "--json"]);
    let printed: serde_json::Value = serde_json::from_slice(&json.stdout).expect("JSON on stdout");
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(printed, written);
}

/// A run in which every variant went unstable (8 g at 5 Hz on a cushion that stiffens a hundredfold at
/// 2 cm: the contact outruns RK4's 1 ms step) exits non-zero with the reason and the first failure,
/// its tables written; `--allow-unstable` accepts it.
#[test]
fn a_run_with_every_variant_unstable_fails_with_the_reason_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let text = quickstart_text()
        .replace_once(r#"subjects = ["ansur_F05", "M50", "ansur_M95"]"#, r#"subjects = ["M50"]"#)
        .replace_once(
            r#"parameters = "builtin:reference_fit_thixotropic""#,
            "parameters = \"builtin:reference_fit_thixotropic\"\nfeatures = [\"foam_nonlinearity\"]\n\n[model.foam_nonlinearity]\ndoubling_depth_m = 0.002",
        )
        .replace_once(r#"kind = "random_wideband""#, r#"kind = "sine_dwell""#)
        .replace_once("band_hz = [0.5, 20.0]\n", "frequency_hz = 5.0\n")
        .replace_once("rms_mps2 = 1.0\n", "amplitude_g = 8.0\n")
        .replace_once("settling_s = 5.0\nphase_in_s = 5.0\nduration_s = 60.0\nseed = 2026\n", "duration_s = 6.0\nramp_s = 1.0\ndrop_s = 1.0\n")
        .replace_once("welch_segment_s = 10.24", "welch_segment_s = 2.0")
        .replace_once("timeseries = true", "timeseries = false");
    let (out, o) = run_text(dir.path(), "violent.toml", &text);
    let why = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{why}");
    assert!(why.contains("every one of the 1 variant(s) went unstable (the first, variant 0, at "), "{why}");
    assert!(why.contains("--allow-unstable"), "{why}");
    let status =
        read(&out.join("variants.parquet")).column("status").unwrap().str().unwrap().get(0).map(str::to_string);
    assert_eq!(status.as_deref(), Some("unstable"));
    let o = ridesweep(&[
        "run",
        dir.path().join("violent.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--force",
        "--allow-unstable",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// `init diagnose --from LAB.csv` writes a diagnosis file that validates: seed 000's dwell peaks give
/// their five relaxed cases as sine dwells (the tensed one left out, with the reason), ISO 5982's two
/// bands two conditions on a rigid seat without a backrest; an existing file is never overwritten.
#[test]
fn init_diagnose_writes_a_diagnosis_file_that_validates() {
    let dir = tempfile::tempdir().unwrap();
    for (data, conditions) in [("seed000_head_peak_acceleration.csv", 5), ("iso5982_bands_measured.csv", 2)] {
        let out = dir.path().join(format!("{data}.toml"));
        let from = format!("sweeps/data/{data}");
        let o = ridesweep(&["init", "diagnose", "--from", &from, "-o", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let o = ridesweep(&["validate", out.to_str().unwrap()]);
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            stdout.contains(&format!("valid diagnosis; {conditions} condition(s)")),
            "{stdout}{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let text = std::fs::read_to_string(&out).unwrap();
        if conditions == 5 {
            assert!(
                text.contains("frequency_hz = 10, amplitude_g = 0.2") && text.contains("Case 6 (tensed) is left out")
            );
        } else {
            assert!(text.contains(r#"surface = "rigid""#) && text.contains("band_hz = [0.5, 20.0]"));
        }
        let again = ridesweep(&["init", "diagnose", "--from", &from, "-o", out.to_str().unwrap()]);
        assert!(!again.status.success() && String::from_utf8_lossy(&again.stderr).contains("init never overwrites"));
    }
}

/// `compare LAB.csv OUT`: ISO 5982's seat-to-head transmissibility (40 points) over a run of one
/// occupant; at 5 Hz, a bin of the run's 2 s Welch segments, the model's P5, P50 and P95 are that
/// occupant's own gain read from spectra.parquet; the chart is drawn and a measured channel the run
/// lacks is refused by line.
#[test]
fn compare_puts_measured_curves_over_the_runs_population() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = short_sweep(dir.path(), "s.toml");
    let out = dir.path().join("out");
    assert!(run_cpu(&sweep, &out).status.success());
    let o = ridesweep(&["compare", "sweeps/data/reference_fit_measured.csv", out.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.contains("iso5982_z: head accel z: ") && stdout.contains(" of 40 measured points inside"),
        "{stdout}"
    );
    let spectra = read(&out.join("spectra.parquet"));
    let s = |c: &str| spectra.column(c).unwrap().str().unwrap().clone();
    let (sensor, quantity, axis, method) = (s("sensor"), s("quantity"), s("output_axis"), s("method"));
    let (freq, gain) =
        (spectra.column("freq_hz").unwrap().f64().unwrap(), spectra.column("gain").unwrap().f64().unwrap());
    let at_5hz = (0..spectra.height())
        .find(|&i| {
            sensor.get(i) == Some("head")
                && quantity.get(i) == Some("accel")
                && axis.get(i) == Some("z")
                && method.get(i) == Some("welch_h1")
                && (freq.get(i).unwrap() - 5.0).abs() < 1e-9
        })
        .map(|i| gain.get(i).unwrap())
        .expect("a 5 Hz bin");
    let table = read(&out.join("compare/compare.parquet"));
    assert_eq!(table.height(), 40);
    let f = table.column("freq_hz").unwrap().f64().unwrap();
    let k = (0..40).find(|&i| (f.get(i).unwrap() - 5.0).abs() < 1e-9).unwrap();
    for q in ["model_p5", "model_p50", "model_p95"] {
        let v = table.column(q).unwrap().f64().unwrap().get(k).unwrap();
        assert!((v - at_5hz).abs() <= 1e-12 * at_5hz, "{q} = {v} against the run's {at_5hz}");
    }
    assert!(out.join("compare/compare_iso5982_z_head_accel_z.svg").exists());
    let lab = dir.path().join("lab.csv");
    std::fs::write(
        &lab,
        "condition_id,sensor,quantity,output_axis,freq_hz,gain,spread\nc,thigh_left,apparent_mass,z,5,1.0,0.1\n",
    )
    .unwrap();
    let o = ridesweep(&["compare", lab.to_str().unwrap(), out.to_str().unwrap()]);
    let why = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && why.contains("line 2: the run in") && why.contains("thigh_left apparent_mass z"),
        "{why}"
    );
}

/// `completions bash` prints a completion script that knows the commands and their flags.
#[test]
fn completions_know_the_commands() {
    let o = ridesweep(&["completions", "bash"]);
    let script = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    for word in ["_ridesweep", "compare", "diagnose", "--allow-unstable", "--force"] {
        assert!(script.contains(word), "{word} not in the bash completions");
    }
    assert!(!ridesweep(&["completions", "tcsh"]).status.success());
}

/// `diagnose --seeds 2` runs the diagnosis with the file's optimiser seed and the next, each into its
/// own folder, and reports how often the verdict and the top three agree (`stability.json`); zero seeds
/// are refused. (The reference diagnosis with three candidates and Laplace intervals.)
#[test]
fn a_diagnosis_rerun_over_seeds_reports_its_stability() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d");
    let root = common::repo_root();
    let measured = root.join("sweeps/data/iso5982_bands_measured.csv");
    let text = std::fs::read_to_string(root.join("sweeps/diagnose_reference.toml"))
        .unwrap()
        .replace_once("file = \"data/iso5982_bands_measured.csv\"", &format!("file = {:?}", measured.to_str().unwrap()))
        .replace_once(
            "discrepancy = 0.05",
            "discrepancy = 0.05\nintervals = \"laplace\"\ncandidates = [\"wobbling_viscera\", \"no_seat_shear\", \"sensor_mounting\"]",
        );
    let file = dir.path().join("diagnose.toml");
    std::fs::write(&file, text).unwrap();
    let o = ridesweep(&["diagnose", file.to_str().unwrap(), "--seeds", "2", "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains(" of 2 seeds"), "{stdout}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("stability.json")).unwrap()).unwrap();
    let runs = s["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    let first = runs[0]["seed"].as_u64().unwrap();
    assert_eq!(runs[1]["seed"].as_u64().unwrap(), first + 1);
    for r in runs {
        assert!(out.join(format!("seed_{}", r["seed"])).join("diagnosis.json").exists());
        assert_eq!(r["top3"].as_array().unwrap().len(), 3);
    }
    let count = s["verdict_count"].as_u64().unwrap();
    assert!((1..=2).contains(&count));
    let o = ridesweep(&["diagnose", "sweeps/diagnose_reference.toml", "--seeds", "0"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--seeds"), "{}", String::from_utf8_lossy(&o.stderr));
}
