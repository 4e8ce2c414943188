//! Bad input through the binary, one test per class of the hardening review: every case exits non-zero
//! without a panic (exit 101) or an abort, within seconds, and its message names the file, the key or
//! line, the bad value and what would be valid.

mod common;
use common::{ReplaceOnce, short_sweep};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn ridesweep(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ridesweep")).args(args).current_dir(root()).output().unwrap()
}

/// Runs `args`, asserts a clean refusal (exit 1, no panic) whose message holds every one of `want`.
fn refused(args: &[&str], want: &[&str]) {
    let o = ridesweep(args);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{args:?} should be refused cleanly (exit 1); stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    for w in want {
        assert!(stderr.contains(w), "{args:?}: the message lacks {w:?}: {stderr}");
    }
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

fn shipped(name: &str) -> String {
    std::fs::read_to_string(root().join(name)).unwrap()
}

/// Class 1: every size a file sets is bounded before anything of that size is allocated, and the
/// message says what it would cost; a calibration's time step is its own problem, not its excitations'.
#[test]
fn sizes_past_their_bounds_are_refused_before_allocation() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The calibration file reads its measured data relative to itself.
    std::fs::create_dir_all(d.join("data")).unwrap();
    std::fs::copy(
        root().join("sweeps/data/seed000_head_peak_acceleration.csv"),
        d.join("data/seed000_head_peak_acceleration.csv"),
    )
    .unwrap();
    let calibration = shipped("sweeps/calibrate_seed000.toml");
    for step in ["0", "1.0", "nan", "-0.001", "1e-9"] {
        let text = calibration
            .replace_once("evaluation = \"linearised\"", &format!("evaluation = \"linearised\"\ntime_step_s = {step}"));
        let file = write(d, &format!("cal_{step}.toml"), &text);
        refused(&["validate", &file], &["time_step_s = ", "is not valid: need 0.00001 s ≤ time_step_s ≤ 0.01 s"]);
        let o = ridesweep(&["validate", &file]);
        assert!(
            !String::from_utf8_lossy(&o.stderr).contains("frequency_hz"),
            "the step is blamed, not the frequencies"
        );
    }
    let sweep = short_sweep(r#""M50""#, "", "");
    let long = write(d, "long.toml", &sweep.replace_once("duration_s = 4.0", "duration_s = 1e9"));
    refused(&["validate", &long], &["excitation.duration_s", "1.0e12 steps", "the limit is 2e7 steps per variant"]);
    let fine = write(d, "fine.toml", &sweep.replace_once("time_step_s = 0.001", "time_step_s = 1e-9"));
    refused(&["validate", &fine], &["solver.time_step_s = 0.000000001 is not valid"]);
    let population = shipped("populations/ansur_mixed.toml");
    let big = write(d, "big_population.toml", &population.replace_once("count = 200", "count = 1000000000"));
    refused(&["population", &big], &["sample.count = 1000000000 subjects", "the limit is 1000000 subjects"]);
    let through_sweep = write(
        d,
        "big_sweep.toml",
        &shipped("sweeps/population.toml").replace_once("../populations/ansur_mixed.toml", &big),
    );
    refused(&["validate", &through_sweep], &["population.file", "sample.count = 1000000000"]);
    let design = shipped("sweeps/seat_design.toml");
    let levels = write(d, "levels.toml", &design.replace_once("levels = 3", "levels = 10000000000"));
    refused(&["validate", &levels], &["seat.design.levels = 10000000000", "the limit is 1000000 design points"]);
    let grid = design.replace_once("levels = 3", "levels = 100000").replace_once(
        "backrest_angle_deg = { values = [6.0, 12.0, 20.0] }",
        "backrest_angle_deg = { min = 6.0, max = 20.0 }",
    );
    let grid = write(d, "grid.toml", &grid);
    refused(&["validate", &grid], &["seat.design = 10000000000 design points"]);
}

/// A seat design over more variables than the old Sobol table had (8) and a Saltelli study over 9
/// validate, and the Sobol design runs.
#[test]
fn sobol_and_saltelli_designs_take_many_variables() {
    let dir = tempfile::tempdir().unwrap();
    let variables = [
        ("buttock_stiffness_n_per_m", 20000.0, 80000.0),
        ("buttock_damping_n_s_per_m", 50.0, 500.0),
        ("thigh_stiffness_n_per_m", 5000.0, 20000.0),
        ("thigh_damping_n_s_per_m", 10.0, 100.0),
        ("backrest_stiffness_n_per_m", 20000.0, 60000.0),
        ("backrest_damping_n_s_per_m", 50.0, 300.0),
        ("cushion_shear_stiffness_n_per_m", 5000.0, 20000.0),
        ("backrest_angle_deg", 6.0, 20.0),
        ("seat_pan_angle_deg", 0.0, 10.0),
    ];
    let table: String = variables.iter().map(|(n, lo, hi)| format!("{n} = {{ min = {lo}, max = {hi} }}\n")).collect();
    for (design, points) in [("kind = \"sobol\"\npoints = 16", 16), ("kind = \"saltelli\"\nbase_points = 16", 16 * 11)]
    {
        let seat = format!("[seat.design]\n{design}\n[seat.design.variables]\n{table}");
        let file = write(dir.path(), "design.toml", &short_sweep(r#""M50""#, &seat, ""));
        let o = ridesweep(&["validate", &file]);
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(stdout.contains(&format!("= {points} variant(s)")), "{stdout}");
    }
    // The nine-variable Sobol design runs through: 16 seats, every variant simulated.
    let seat = format!("[seat.design]\nkind = \"sobol\"\npoints = 16\n[seat.design.variables]\n{table}");
    let text = short_sweep(r#""M50""#, &seat, "").replace_once("duration_s = 4.0", "duration_s = 2.0");
    let (_, plan) = ridesweep::sweep::spec::parse_sweep("design.toml", &text).unwrap();
    let out = dir.path().join("sobol9");
    let summary = ridesweep::sweep::run_job(&plan, &out, &ridesweep::sweep::RunOptions::cpu(), &mut |_| {}).unwrap();
    assert_eq!((summary.variants, summary.ok), (16, 16));
}

/// Class 2: a parameter set's values get the checks the same keys get anywhere else.
#[test]
fn parameter_set_values_are_checked_as_in_a_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let set = "source = \"hand\"\n[parameters]\n\"feature.muscle_tension.stiffness_factor\" = 0.5\n\"gain.t12.pitch.kp\" = -3.0\n\"seat.buttock_stiffness_n_per_m\" = 10.0\n\"his.pitch\" = nan\n[conditions.a]\n\"gain.hip.pitch.kd\" = inf\n";
    write(dir.path(), "set.toml", set);
    let sweep = short_sweep(r#""M50""#, "", "") + "\n[model]\nparameters = \"set.toml\"\n";
    let file = write(dir.path(), "s.toml", &sweep);
    refused(
        &["validate", &file],
        &[
            "line 3: parameters.\"feature.muscle_tension.stiffness_factor\" = 0.5 is not valid; valid: 1–10",
            "line 4: parameters.\"gain.t12.pitch.kp\" = -3 is not valid; valid: a finite value ≥ 0",
            "line 5: parameters.\"seat.buttock_stiffness_n_per_m\" = 10 is outside the plausible range 1000–200000",
            "line 6: parameters.\"his.pitch\" = NaN is not valid",
            "line 8: conditions.a.\"gain.hip.pitch.kd\" = inf is not valid",
        ],
    );
    // A calibration may not search outside a parameter's valid values either.
    let calibration = shipped("sweeps/calibrate_seed000.toml");
    let start = calibration.find("[[parameters]]").unwrap();
    let first = &calibration[start..];
    let min_line = first.lines().find(|l| l.starts_with("min =")).unwrap();
    let bad = format!("{}{}", &calibration[..start], first.replacen(min_line, "min = 10.0", 1));
    std::fs::create_dir_all(dir.path().join("data")).unwrap();
    std::fs::copy(
        root().join("sweeps/data/seed000_head_peak_acceleration.csv"),
        dir.path().join("data/seed000_head_peak_acceleration.csv"),
    )
    .unwrap();
    let file = write(dir.path(), "cal.toml", &bad);
    refused(
        &["validate", &file],
        &["parameters[0] (seat.buttock_stiffness_n_per_m).min = 10 is outside the plausible range"],
    );
}

/// Class 3: a record too short for ISO 2631-1, or one whose values overflow, is refused, not classified.
#[test]
fn iso2631_refuses_records_it_cannot_evaluate() {
    let dir = tempfile::tempdir().unwrap();
    let two = write(dir.path(), "two.csv", "time_s,z_mps2\n0,0.1\n0.01,0.2\n");
    refused(&["iso2631", &two], &["two.csv", "the record lasts 0.02 s (2 samples at 100 Hz)", "at least 1 s"]);
    let huge: String = std::iter::once("time_s,z_mps2\n".to_string())
        .chain((0..2000).map(|i| format!("{},{:e}\n", i as f64 * 0.005, 1e300 * (i as f64 * 0.1).sin())))
        .collect();
    let huge = write(dir.path(), "huge.csv", &huge);
    let o = ridesweep(&["iso2631", &huge]);
    assert!(!String::from_utf8_lossy(&o.stdout).contains("inf"), "no inf printed");
    refused(&["iso2631", &huge], &["huge.csv", "the weighted values are not finite"]);
}

/// Class 4: a population truncated to nothing is an error, not a run of zero variants.
#[test]
fn a_reversed_truncation_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let reversed = shipped("populations/ansur_mixed.toml")
        .replace_once("truncate = [\"F05\", \"M95\"]", "truncate = [\"M95\", \"F05\"]");
    let file = write(dir.path(), "p.toml", &reversed);
    refused(
        &["population", &file],
        &["sample.truncate = [\"M95\", \"F05\"] keeps no subject", "give the shorter percentile first"],
    );
}

/// Class 5: a finished run whose plots are gone (a kill while they were drawn, or a deletion) gets them
/// back on `--resume`; a finished run missing a table says how to get it back, to `run` and to `study`.
#[test]
fn resume_redoes_missing_plots_and_names_a_missing_table() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write(dir.path(), "s.toml", &short_sweep(r#""M50""#, "", ""));
    let out = dir.path().join("out");
    let out_s = out.to_str().unwrap();
    let o = ridesweep(&["run", &sweep, "--out", out_s, "--backend", "cpu", "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    let outputs: Vec<&str> = manifest["outputs"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    assert!(outputs.contains(&"metrics.parquet") && outputs.iter().any(|o| o.starts_with("plots/")), "{outputs:?}");
    let plots: Vec<String> = outputs.iter().filter(|o| o.starts_with("plots/")).map(|s| s.to_string()).collect();
    std::fs::remove_dir_all(out.join("plots")).unwrap();
    let o = ridesweep(&["run", &sweep, "--out", out_s, "--backend", "cpu", "--resume"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && stderr.contains("were missing: redrawn"), "{stderr}");
    assert!(plots.iter().all(|p| out.join(p).exists()), "every plot is back");
    std::fs::remove_file(out.join("spectra.parquet")).unwrap();
    refused(
        &["run", &sweep, "--out", out_s, "--backend", "cpu", "--resume"],
        &["spectra.parquet is not", "without --resume"],
    );
    std::fs::remove_file(out.join("metrics.parquet")).unwrap();
    refused(
        &["study", "comfort", out_s],
        &["metrics.parquet: ", "a study reads the tables of a finished `ridesweep run`"],
    );
}

/// Class 6: a type error inside an excitation table points at its key; a byte-order mark before a
/// comment, `;` with decimal commas, quoted headers and `.tsv` all read.
#[test]
fn errors_point_at_the_key_and_spreadsheet_files_read() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = short_sweep(r#""M50""#, "", "");
    let line = sweep.lines().position(|l| l.starts_with("rms_mps2")).unwrap() + 1;
    let typed = write(dir.path(), "typed.toml", &sweep.replace_once("rms_mps2 = 1.0", "rms_mps2 = \"loud\""));
    refused(
        &["validate", &typed],
        &[&format!("line {line}: excitation.rms_mps2: invalid type: string \"loud\", expected f64")],
    );
    let samples: Vec<(f64, f64)> = (0..1000).map(|i| (i as f64 / 200.0, (i as f64 * 0.2).sin())).collect();
    let plain: String = samples.iter().map(|(t, z)| format!("{t},{z}\n")).collect();
    let semicolon: String = samples.iter().map(|(t, z)| format!("{t};{z}\n").replace('.', ",")).collect();
    let tab: String = samples.iter().map(|(t, z)| format!("{t}\t{z}\n")).collect();
    let files = [
        write(dir.path(), "plain.csv", &format!("time_s,z_mps2\n{plain}")),
        write(dir.path(), "bom.csv", &format!("\u{feff}# exported\ntime_s,z_mps2\n{plain}")),
        write(dir.path(), "quoted.csv", &format!("\"time_s\",\"z_mps2\"\n{plain}")),
        write(dir.path(), "semicolon.csv", &format!("time_s;z_mps2\n{semicolon}")),
        write(dir.path(), "record.tsv", &format!("time_s\tz_mps2\n{tab}")),
    ];
    let reports: Vec<serde_json::Value> = files
        .iter()
        .map(|f| {
            let o = ridesweep(&["iso2631", f, "--json"]);
            assert!(o.status.success(), "{f}: {}", String::from_utf8_lossy(&o.stderr));
            serde_json::from_slice(&o.stdout).unwrap()
        })
        .collect();
    for r in &reports[1..] {
        assert_eq!(r["aw_z_mps2"], reports[0]["aw_z_mps2"], "{}", r["file"]);
    }
}
