//! The plots people look at, checked for what they draw (the Python suite renders them to pixels);
//! and a Saltelli design over seat variables, model parameters and subject measures, with its study
//! written in SALib's layout.

mod common;
use common::short_sweep;
use ridesweep::output::parquet::{column_f64, read_parquet};
use ridesweep::sweep::spec::parse_sweep;
use std::path::Path;

/// An SVG file's text, checked to be one document.
fn svg(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"), "{}", path.display());
    text
}

/// The bars (white-edged rectangles; the legend's swatches have no edge) of colour `fill` in an SVG text.
fn bars(text: &str, fill: &str) -> usize {
    let fill = format!("fill=\"{fill}\"");
    text.lines().filter(|l| l.starts_with("<rect") && l.contains(&fill) && l.contains(r#"stroke="white""#)).count()
}

/// A run over women and men of three statures draws the head's transmissibility by sex and stature
/// band and the metrics' histograms of both sexes; each renders, with the palette's first two colours.
#[test]
fn the_run_plots_render_with_groups_by_sex_and_stature() {
    let dir = tempfile::tempdir().unwrap();
    let text = short_sweep(r#""ansur_F05", "ansur_F95", "M50", "ansur_M95""#, "", "");
    let (_, plan) = parse_sweep("s.toml", &text).unwrap();
    let out = dir.path().join("r");
    ridesweep::sweep::run_job(&plan, &out, &ridesweep::sweep::RunOptions::cpu(), &mut |_| {}).unwrap();
    let plots = out.join("plots");
    let grouped = svg(&plots.join("transmissibility_head_z_by_group_excitation_0.svg"));
    for group in ["female P0–P5", "female P95–P100", "male P50–P75", "male P95–P100"] {
        assert!(grouped.contains(group), "{group} not in the legend");
    }
    assert_eq!(grouped.matches("<polyline").count(), 4, "one median per group");
    assert!(svg(&plots.join("transmissibility_head_z_excitation_0.svg")).contains("welch_h1 P5–P95"));
    // Both sexes' bars, in the palette's first two colours, on one grid of 20 bins each.
    let histogram = svg(&plots.join("distribution_head_aw_z_mps2.svg"));
    assert_eq!((bars(&histogram, "#0072B2"), bars(&histogram, "#D55E00")), (20, 20));
}

/// Twelve inputs of three kinds in one Saltelli design (seat variables, model parameters by name, a
/// subject measure), run through; the subject's mass reaches the model (its bodies weigh the design
/// value), the study's bar charts render, and its SALib files follow SALib's layout: per base row, A,
/// then AB_1 … AB_d (A with column j from B), then B.
#[test]
fn a_twelve_input_saltelli_study_over_seat_model_and_subject_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let variables = "[seat.design.variables]\n\
        buttock_stiffness_n_per_m = { min = 20000.0, max = 60000.0, scale = \"log\" }\n\
        buttock_damping_n_s_per_m = { min = 100.0, max = 400.0 }\n\
        thigh_stiffness_n_per_m = { min = 8000.0, max = 30000.0 }\n\
        backrest_stiffness_n_per_m = { min = 8000.0, max = 40000.0 }\n\
        backrest_angle_deg = { min = 6.0, max = 20.0 }\n\
        seat_pan_angle_deg = { min = 0.0, max = 12.0 }\n\
        \"his.pitch\" = { min = 0.5, max = 3.0 }\n\
        \"his.roll\" = { min = 0.5, max = 3.0 }\n\
        integral_rate_per_s = { min = 0.2, max = 2.0 }\n\
        \"feature.muscle_tension.stiffness_factor\" = { min = 1.0, max = 3.0 }\n\
        \"subject.mass_kg\" = { min = 60.0, max = 95.0 }\n\
        \"subject.stature_m\" = { min = 1.65, max = 1.90 }\n";
    let seat = format!("[seat.design]\nkind = \"saltelli\"\nbase_points = 16\nseed = 5\n{variables}");
    // The default occupant braced (muscle_tension's stiffness up to 3) holds RK4 to 0.90 ms.
    let text = short_sweep(r#""M50""#, &seat, "")
        .replace("duration_s = 4.0", "duration_s = 2.0")
        .replace("time_step_s = 0.001", "time_step_s = 0.0005");
    let (_, plan) = parse_sweep("s.toml", &text).unwrap();
    assert_eq!(plan.seats.len(), 16 * 14);
    let out = dir.path().join("s");
    ridesweep::sweep::run_job(&plan, &out, &ridesweep::sweep::RunOptions::cpu(), &mut |_| {}).unwrap();
    let v = read_parquet(&out.join("variants.parquet")).unwrap();
    let (mass, design_mass) =
        (column_f64(&v, "mass_kg").unwrap(), column_f64(&v, "seat_design_subject.mass_kg").unwrap());
    for (m, d) in mass.iter().zip(&design_mass) {
        assert!((m.unwrap() - d.unwrap()).abs() < 1e-6, "model mass {m:?} for subject.mass_kg {d:?}");
    }
    let run = ridesweep::study::RunTables::open(&out, false, &mut |_| {}).unwrap();
    let written =
        ridesweep::study::sensitivity_study::sensitivity_study(&run, &["head_aw_z_mps2".to_string()]).unwrap();
    let study = out.join("study_sensitivity");
    assert!(written.contains(&study.join("indices_head_aw_z_mps2.svg")), "{written:?}");
    // Per input a first-order and a total bar, and their intervals as whiskers; the inputs named.
    let chart = svg(&study.join("indices_head_aw_z_mps2.svg"));
    assert_eq!((bars(&chart, "#0072B2"), bars(&chart, "#D55E00")), (12, 12));
    let whiskers = chart.lines().filter(|l| l.starts_with("<path") && l.contains(r##"stroke="#222""##)).count();
    assert_eq!(whiskers, 24);
    assert!(chart.contains("subject.mass_kg") && chart.contains("his.pitch"));
    let problem: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(study.join("salib/problem.json")).unwrap()).unwrap();
    assert_eq!(problem["num_vars"], 12);
    let x: Vec<Vec<f64>> = std::fs::read_to_string(study.join("salib/X.txt"))
        .unwrap()
        .lines()
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(x.len(), 16 * 14);
    for block in x.chunks(14) {
        let (a, b) = (&block[0], &block[13]);
        for (j, ab) in block[1..13].iter().enumerate() {
            for k in 0..12 {
                assert_eq!(ab[k], if k == j { b[k] } else { a[k] }, "AB_{j} column {k}");
            }
        }
    }
    let y = std::fs::read_to_string(study.join("salib/Y.txt")).unwrap();
    assert_eq!(y.lines().count(), 16 * 14);
}

/// A SALib problem file defines a design's variables; one that groups inputs is refused by name.
#[test]
fn a_salib_problem_file_defines_the_design() {
    let dir = tempfile::tempdir().unwrap();
    let problem = r#"{"num_vars": 2, "names": ["buttock_stiffness_n_per_m", "his.pitch"], "bounds": [[20000, 60000], [0.5, 3.0]]}"#;
    std::fs::write(dir.path().join("problem.json"), problem).unwrap();
    let seat = "[seat.design]\nkind = \"saltelli\"\nbase_points = 16\nsalib_problem = \"problem.json\"\n";
    let text = short_sweep(r#""M50""#, seat, "");
    let file = dir.path().join("s.toml");
    let (_, plan) = parse_sweep(file.to_str().unwrap(), &text).unwrap();
    assert_eq!(plan.seats.len(), 16 * 4);
    assert_eq!(
        plan.seats[0].values.iter().map(|(k, _)| k.as_str()).collect::<Vec<_>>(),
        ["buttock_stiffness_n_per_m", "his.pitch"]
    );
    std::fs::write(
        dir.path().join("problem.json"),
        problem.replace("\"bounds\"", "\"groups\": [\"g\", \"g\"], \"bounds\""),
    )
    .unwrap();
    let err = parse_sweep(file.to_str().unwrap(), &text).unwrap_err().to_string();
    assert!(err.contains("problem.json") && err.contains("grouped together"), "{err}");
    let bad = "[seat.design]\nkind = \"saltelli\"\nbase_points = 16\n[seat.design.variables]\n\"his.pich\" = { min = 0.5, max = 3.0 }\n\"subject.age\" = { min = 20.0, max = 60.0 }\n";
    let err = parse_sweep("s.toml", &short_sweep(r#""M50""#, bad, "")).unwrap_err().to_string();
    assert!(err.contains("his.pich") && err.contains("not a model parameter"), "{err}");
    assert!(err.contains("\"age\" is not a subject measure; valid: stature_m, mass_kg, sitting_height_m"), "{err}");
}

/// The design-space map of a seat design under a base excitation colours the designs by the body's
/// response, which differs between them, not by the seat's input (the same at every design): the
/// shipped seat_design sweep's buttock stiffness and damping grid.
#[test]
fn the_design_map_colours_designs_by_a_body_metric_that_differs_between_them() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/seat_design.toml");
    let (_, plan) = ridesweep::sweep::load_sweep(&sweep).unwrap();
    let out = dir.path().join("r");
    ridesweep::sweep::run_job(&plan, &out, &ridesweep::sweep::RunOptions::cpu(), &mut |_| {}).unwrap();
    let map = svg(&out.join("plots/design_space.svg"));
    assert!(!map.contains("seat_vibration_total_value_mps2"), "the seat input coloured the map");
    assert!(map.contains("Design space: population P50 of pelvis_vibration_total_value_mps2"));
    let legend = map.split("P50: ").nth(1).expect("a colour legend");
    let numbers: Vec<f64> = legend.split([' ', '<']).filter_map(|w| w.parse::<f64>().ok()).take(2).collect::<Vec<_>>();
    assert!(numbers.len() == 2 && numbers[1] > numbers[0] * 1.05, "legend {numbers:?}: the designs differ");
}
