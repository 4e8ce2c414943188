//! `ridesweep report OUT`: one self-contained page (no script, nothing fetched) with every chart of the
//! run and its studies, and per design the comfort reaction at P5, P50 and P95 and SEAT, held to the
//! run's own tables and to ISO 2631-1 Annex C.2.3's bands written out here. `.ci/run` renders the page
//! in headless chromium (`scripts/report_check.py`: zero console errors, every chart drawn).

mod common;
use common::{ReplaceOnce, short_sweep};
use ridesweep::output::parquet::{column_f64, column_u64, read_parquet};
use std::path::Path;
use std::process::Command;

fn ridesweep(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ridesweep")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
}

fn run(dir: &Path, text: &str) -> std::path::PathBuf {
    let sweep = dir.join("s.toml");
    std::fs::write(&sweep, text).unwrap();
    let out = dir.join("out");
    let o = ridesweep(&["-q", "run", sweep.to_str().unwrap(), "--out", out.to_str().unwrap(), "--backend", "cpu"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

/// The report's page, written by the command, which prints its path on stdout.
fn report(out: &Path) -> String {
    let o = ridesweep(&["report", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let path = String::from_utf8_lossy(&o.stdout).trim().to_string();
    assert_eq!(Path::new(&path), out.join("report.html"));
    std::fs::read_to_string(&path).unwrap()
}

/// ISO 2631-1:1997 Annex C.2.3's likely reactions (m/s², overlapping), as the standard lists them.
fn annex_c(total_mps2: f64) -> Vec<&'static str> {
    [
        (0.0, 0.315, "not uncomfortable"),
        (0.315, 0.63, "a little uncomfortable"),
        (0.5, 1.0, "fairly uncomfortable"),
        (0.8, 1.6, "uncomfortable"),
        (1.25, 2.5, "very uncomfortable"),
        (2.0, f64::INFINITY, "extremely uncomfortable"),
    ]
    .into_iter()
    .filter(|(lo, hi, _)| total_mps2 >= *lo && total_mps2 < *hi)
    .map(|b| b.2)
    .collect()
}

/// The median by sorting (the report interpolates numpy's way; at odd counts both are the middle value).
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn a_design_run_reports_every_chart_and_each_designs_comfort_and_seat() {
    let dir = tempfile::tempdir().unwrap();
    let design = "[seat.design]\nkind = \"grid\"\nlevels = 2\n[seat.design.variables]\nbuttock_stiffness_n_per_m = { values = [20000.0, 80000.0] }\n";
    let text = short_sweep(r#""ansur_F05", "M50", "ansur_M95""#, design, "");
    let out = run(dir.path(), &text);
    // The run keeps the sweep it read, and the page shows it.
    assert_eq!(std::fs::read_to_string(out.join("sweep.toml")).unwrap(), text);
    let page = report(&out);
    assert!(page.contains("buttock_stiffness_n_per_m = { values = [20000.0, 80000.0] }"));
    // Self-contained: no script, and no address but the SVG namespace.
    assert!(!page.contains("<script"), "the page runs no script");
    let addresses = page.matches("http://").count() + page.matches("https://").count();
    assert_eq!(addresses, page.matches("http://www.w3.org/2000/svg").count(), "nothing is fetched");
    // Every chart of the run is a figure, and the report's own apparent-mass bands.
    for svg in std::fs::read_dir(out.join("plots")).unwrap() {
        let stem = svg.unwrap().path().file_stem().unwrap().to_string_lossy().into_owned();
        assert!(page.contains(&format!("id=\"plots__{stem}\"")), "{stem} missing");
    }
    assert!(page.contains("id=\"bands__apparent_mass_seat_pan_z_by_sex\""));
    assert!(!page.contains("bands__iso5982"), "no variant is in ISO 5982's condition");
    // Per design, the P50 of the occupant-side total value and its reaction, from the run's tables.
    let variants = read_parquet(&out.join("variants.parquet")).unwrap();
    let metrics = read_parquet(&out.join("metrics.parquet")).unwrap();
    let points = column_u64(&variants, "design_point").unwrap();
    let totals = column_f64(&metrics, "pelvis_vibration_total_value_mps2").unwrap();
    let seat = column_f64(&metrics, "seat_transmissibility_z_pelvis").unwrap();
    let mut p50s = vec![];
    for point in 0..2u64 {
        let pick = |c: &[Option<f64>]| (0..points.len()).filter(|&i| points[i] == point).filter_map(|i| c[i]).collect();
        let p50 = median(pick(&totals));
        let row = page.lines().find(|l| l.starts_with(&format!("<tr><td>{point}</td>"))).expect("a row per design");
        assert!(row.contains(&format!("<td>{p50:.3}</td>")), "design {point}: P50 {p50:.3} not in {row}");
        let reaction = annex_c(p50).join(" to ");
        assert!(row.contains(&reaction), "design {point}: {reaction} not in {row}");
        assert!(row.contains(&format!("<td>{:.1} %</td>", median(pick(&seat)) * 100.0)), "{row}");
        p50s.push(p50);
    }
    assert!((p50s[0] - p50s[1]).abs() > 1e-3, "the designs differ at the occupant's side: {p50s:?}");
    // A design study's charts join the page when it is made again.
    let o = ridesweep(&["study", "design", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = report(&out);
    assert!(page.contains("id=\"study_design__"), "the design study's charts");
    let manifest = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    let revision =
        serde_json::from_str::<serde_json::Value>(&manifest).unwrap()["git_revision"].as_str().unwrap().to_string();
    assert!(page.contains(&revision), "the manifest is in the page");
}

#[test]
fn a_run_in_iso_5982s_condition_is_drawn_against_the_standard() {
    let dir = tempfile::tempdir().unwrap();
    let text = short_sweep(r#""M50""#, "surface = \"rigid\"", "")
        .replace_once(r#"postures = ["erect_high"]"#, r#"postures = ["erect_no_backrest"]"#)
        .replace_once("time_step_s = 0.001", "time_step_s = 0.0005");
    let out = run(dir.path(), &text);
    let page = report(&out);
    assert!(page.contains("id=\"bands__iso5982_2001_head_z\""));
    assert!(page.contains("ISO 5982:2001 mean"));
}

#[test]
fn a_folder_without_a_finished_run_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let o = ridesweep(&["report", dir.path().to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("manifest.json") && err.contains("finished"), "{err}");
}
