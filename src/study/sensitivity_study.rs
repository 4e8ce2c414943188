//! Monte-Carlo sensitivity of a run over its seat design (`ridesweep study sensitivity OUT`): Morris
//! screening (μ*, μ, σ) for a `morris` design, Sobol first-order and total indices with bootstrap 95 %
//! intervals for a `saltelli` design (`math::sensitivity`), per metric and per octave band of the
//! head's transmissibility along the excitation axis.
//!
//! The model output at a design point is the population mean of the metric over the subjects seated
//! on it (every subject with a crossed design; its one subject with a joint design). The design is
//! rebuilt from the manifest and checked against the seat values in `variants.parquet`, so indices are
//! never matched to the wrong rows.

use super::run_tables::RunTables;
use crate::math::sensitivity::{MorrisDesign, SaltelliDesign};
use crate::output::parquet::{ColumnData, column_f64, write_parquet};
use crate::plot::{Chart, Layer, PALETTE};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Octave bands of the transmissibility (Hz).
pub const OCTAVE_BANDS_HZ: [(f64, f64); 6] =
    [(0.5, 1.0), (1.0, 2.0), (2.0, 4.0), (4.0, 8.0), (8.0, 16.0), (16.0, 32.0)];

/// The statistics columns of `sensitivity.parquet`: Morris' (null for Sobol rows), then Sobol's.
const COLUMNS: [&str; 9] = [
    "mu_star",
    "mu",
    "sigma",
    "first_order",
    "first_order_ci_low",
    "first_order_ci_high",
    "total",
    "total_ci_low",
    "total_ci_high",
];

/// Bootstrap resamples for the Sobol intervals.
const RESAMPLES: usize = 500;

/// Runs the study over `metrics` (default: the main metrics the run has); returns the files.
pub fn sensitivity_study(run: &RunTables, metrics: &[String]) -> anyhow::Result<Vec<PathBuf>> {
    let design = RunDesign::of(run)?;
    let rows_of = rows_per_point(run, &design)?;
    let mean_at = |column: &[Option<f64>]| -> Vec<f64> {
        rows_of
            .values()
            .map(|rows| {
                let v: Vec<f64> = rows.iter().filter_map(|&i| column[i]).collect();
                if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 }
            })
            .collect()
    };
    // Outputs: the metrics, then the transmissibility bands.
    let names: Vec<String> = if metrics.is_empty() {
        crate::sweep::summary::MAIN_METRICS
            .iter()
            .filter(|m| column_f64(&run.metrics, m).is_ok_and(|c| c.iter().any(Option::is_some)))
            .map(|m| m.to_string())
            .collect()
    } else {
        metrics.to_vec()
    };
    let mut outputs: Vec<(String, String, Vec<f64>)> = Vec::new();
    for m in &names {
        outputs.push((m.clone(), "all".into(), mean_at(&run.metric(m)?)));
    }
    for ((lo, hi), column) in head_band_means(run)? {
        outputs.push(("head_transmissibility".into(), format!("{lo}–{hi} Hz"), mean_at(&column)));
    }
    let rows = index_rows(&design, &outputs)?;
    let mut written = write_study(run, &design, rows)?;
    written.extend(write_salib(run, &design, &outputs)?);
    Ok(written)
}

/// The study as SALib reads it, in `salib/`: `problem.json`, the inputs `X.txt` (one row per design
/// point, in SALib's Saltelli order for a saltelli design) and the outputs `Y.txt` (a column per
/// output named in `outputs.txt`), so that `SALib.analyze.sobol.analyze(problem, Y[:, k],
/// calc_second_order=False)` or `morris.analyze(problem, X, Y[:, k])` recomputes the indices
/// (`scripts/salib_check.py` does, in CI).
fn write_salib(
    run: &RunTables,
    design: &RunDesign,
    outputs: &[(String, String, Vec<f64>)],
) -> anyhow::Result<Vec<PathBuf>> {
    use crate::output::atomic::write_atomically;
    let dir = run.study_dir("sensitivity")?.join("salib");
    std::fs::create_dir_all(&dir).map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
    let order: Vec<usize> = match &design.saltelli {
        Some(s) => crate::sweep::salib::saltelli_order(s.dims, s.base),
        None => (0..design.unit.len()).collect(),
    };
    let finite: Vec<&(String, String, Vec<f64>)> =
        outputs.iter().filter(|(_, _, y)| y.iter().all(|v| v.is_finite())).collect();
    let line = |values: Vec<f64>| values.iter().map(|v| format!("{v:.17e}")).collect::<Vec<_>>().join(" ");
    let x: Vec<String> = order
        .iter()
        .map(|&p| line(design.ranges.iter().zip(&design.unit[p]).map(|(r, u)| r.value(*u)).collect()))
        .collect();
    let y: Vec<String> = order.iter().map(|&p| line(finite.iter().map(|o| o.2[p]).collect())).collect();
    let names: Vec<String> =
        finite.iter().map(|(m, b, _)| if b == "all" { m.clone() } else { format!("{m} {b}") }).collect();
    let problem = crate::sweep::salib::problem_json(&design.variables, &design.ranges);
    let files = [
        ("problem.json", serde_json::to_string_pretty(&problem)?),
        ("X.txt", x.join("\n") + "\n"),
        ("Y.txt", y.join("\n") + "\n"),
        ("outputs.txt", names.join("\n") + "\n"),
    ];
    let mut written = Vec::new();
    for (name, text) in files {
        let path = dir.join(name);
        write_atomically(&path, text.as_bytes())?;
        written.push(path);
    }
    Ok(written)
}

/// The run's seat design, rebuilt from its manifest.
struct RunDesign {
    kind: String,
    variables: Vec<String>,
    seed: u64,
    /// The design's points in the unit hypercube, and their mapping onto each variable's range.
    unit: Vec<Vec<f64>>,
    ranges: Vec<crate::math::sampling::UnitRange>,
    morris: Option<MorrisDesign>,
    saltelli: Option<SaltelliDesign>,
}

impl RunDesign {
    /// The design of `run`'s manifest; a run without a morris or saltelli design is refused.
    fn of(run: &RunTables) -> anyhow::Result<RunDesign> {
        let design = &run.manifest["seat_design"];
        let kind = design["kind"].as_str().unwrap_or("");
        if kind != "morris" && kind != "saltelli" {
            anyhow::bail!(
                "{}: a sensitivity study needs a run whose [seat.design] kind is morris or saltelli (this run's is {})",
                run.dir.display(),
                if kind.is_empty() { "none".to_string() } else { format!("\"{kind}\"") }
            );
        }
        let variables: Vec<String> = design["variables"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|v| v.as_str().map(str::to_string))
            .collect();
        let d = variables.len();
        let seed = design["seed"].as_u64().unwrap_or(0);
        let ranges = serde_json::from_value(design["ranges"].clone())?;
        let (unit, morris, saltelli) = match kind {
            "morris" => {
                let m = MorrisDesign::new(
                    d,
                    design["trajectories"].as_u64().unwrap_or(10) as usize,
                    design["levels"].as_u64().unwrap_or(4) as usize,
                    seed,
                )
                .map_err(anyhow::Error::msg)?;
                (m.points(), Some(m), None)
            }
            _ => {
                let s = SaltelliDesign::new(d, design["base_points"].as_u64().unwrap_or(0) as usize, seed)
                    .map_err(anyhow::Error::msg)?;
                (s.points.clone(), None, Some(s))
            }
        };
        Ok(RunDesign { kind: kind.to_string(), variables, seed, unit, ranges, morris, saltelli })
    }
}

/// The variants.parquet rows of each design point, checked against the design: the run's seats must be
/// the design's, so indices are never matched to the wrong rows.
fn rows_per_point(run: &RunTables, design: &RunDesign) -> anyhow::Result<BTreeMap<u64, Vec<usize>>> {
    let (kind, unit) = (&design.kind, &design.unit);
    let point = run.variant_u64("design_point")?;
    let mut rows_of: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
    for (i, p) in point.iter().enumerate() {
        rows_of.entry(*p).or_default().push(i);
    }
    if rows_of.len() != unit.len() || rows_of.keys().copied().ne(0..unit.len() as u64) {
        anyhow::bail!(
            "{}: the run has {} design points, the {kind} design {}; study a whole run (all shards merged)",
            run.dir.display(),
            rows_of.len(),
            unit.len()
        );
    }
    for (k, v) in design.variables.iter().enumerate() {
        let column = run.variant_f64(&crate::model::seat::seat_column(v))?;
        for (p, rows) in &rows_of {
            let expected = design.ranges[k].value(unit[*p as usize][k]);
            let found = column[rows[0]].unwrap_or(f64::NAN);
            if (found - expected).abs() > 1e-9 * expected.abs().max(1.0) {
                anyhow::bail!("{}: design point {p} has {v} = {found}, the design says {expected}", run.dir.display());
            }
        }
    }
    Ok(rows_of)
}

/// An octave band (Hz) and a value per variant (none where the variant has no bin in the band).
type BandColumn = ((f64, f64), Vec<Option<f64>>);

/// Per octave band with data, each variant's mean Welch H1 gain of the head along the excitation axis,
/// in one pass over the spectra.
fn head_band_means(run: &RunTables) -> anyhow::Result<Vec<BandColumn>> {
    let row_of: BTreeMap<u64, usize> = run.ids.iter().enumerate().map(|(i, id)| (*id, i)).collect();
    let mut sums = vec![vec![(0.0, 0usize); run.ids.len()]; OCTAVE_BANDS_HZ.len()];
    for spectra in &run.spectra {
        crate::sweep::batch_tables::SpectraColumns::scan(spectra, &mut |sp| {
            for i in 0..sp.len() {
                if !(sp.is_head_transmissibility(i) && sp.method[i] == "welch_h1") {
                    continue;
                }
                let (Some(f), Some(g), Some(&r)) = (sp.freq_hz[i], sp.gain[i], row_of.get(&sp.variant_id[i])) else {
                    continue;
                };
                if let Some(b) = OCTAVE_BANDS_HZ.iter().position(|(lo, hi)| f >= *lo && f < *hi) {
                    sums[b][r].0 += g;
                    sums[b][r].1 += 1;
                }
            }
            Ok(())
        })?;
    }
    Ok(OCTAVE_BANDS_HZ
        .iter()
        .zip(&sums)
        .filter(|(_, sums)| sums.iter().any(|s| s.1 > 0))
        .map(|(band, sums)| (*band, sums.iter().map(|(s, n)| (*n > 0).then(|| s / *n as f64)).collect()))
        .collect())
}

/// The study's rows: per output and input, Morris' or Sobol's statistics (`COLUMNS`), and per output
/// the bar heights of the chart (μ* or S_T per input).
struct IndexRows {
    metric: Vec<String>,
    band: Vec<String>,
    input: Vec<String>,
    method: Vec<String>,
    values: Vec<[Option<f64>; 9]>,
    chart: Vec<(String, Vec<f64>)>,
}

/// The indices of every output whose values are all finite.
fn index_rows(design: &RunDesign, outputs: &[(String, String, Vec<f64>)]) -> anyhow::Result<IndexRows> {
    let mut out =
        IndexRows { metric: vec![], band: vec![], input: vec![], method: vec![], values: vec![], chart: vec![] };
    for (metric, band, y) in outputs {
        if y.iter().any(|v| !v.is_finite()) {
            continue;
        }
        let mut rows: Vec<(usize, &str, [Option<f64>; 9], f64)> = Vec::new();
        if let Some(m) = &design.morris {
            for e in m.effects(y).map_err(anyhow::Error::msg)? {
                let v = [Some(e.mu_star), Some(e.mu), Some(e.sigma), None, None, None, None, None, None];
                rows.push((e.input, "morris", v, e.mu_star));
            }
        }
        if let Some(s) = &design.saltelli {
            for e in s.indices(y, RESAMPLES, design.seed ^ 0x5eed).map_err(anyhow::Error::msg)? {
                let v = [e.first, e.first_ci[0], e.first_ci[1], e.total, e.total_ci[0], e.total_ci[1]].map(Some);
                rows.push((e.input, "sobol", [None, None, None, v[0], v[1], v[2], v[3], v[4], v[5]], e.total));
            }
        }
        for (input, method, v, _) in &rows {
            out.metric.push(metric.clone());
            out.band.push(band.clone());
            out.input.push(design.variables[*input].clone());
            out.method.push(method.to_string());
            out.values.push(*v);
        }
        let label = if band == "all" { metric.clone() } else { format!("{metric} {band}") };
        out.chart.push((label, rows.iter().map(|r| r.3).collect()));
    }
    Ok(out)
}

/// Per metric (the whole-signal outputs, not the bands), the indices of each input as bars: Sobol
/// first-order and total indices with their bootstrap 95 % intervals as whiskers, or Morris μ* and σ.
fn bar_charts(design: &RunDesign, rows: &IndexRows) -> Vec<(String, Chart)> {
    let mut charts = Vec::new();
    let metrics: Vec<&String> =
        rows.metric.iter().zip(&rows.band).filter(|(_, b)| *b == "all").map(|(m, _)| m).collect();
    let mut seen = std::collections::BTreeSet::new();
    for metric in metrics.into_iter().filter(|m| seen.insert(m.as_str())) {
        let of = |input: usize| {
            (0..rows.metric.len())
                .find(|&r| {
                    &rows.metric[r] == metric && rows.band[r] == "all" && rows.input[r] == design.variables[input]
                })
                .map(|r| rows.values[r])
        };
        let sobol = design.saltelli.is_some();
        let (a, b, title) = if sobol {
            ("first-order S_i", "total S_Ti", "Sobol indices with bootstrap 95 % intervals")
        } else {
            ("μ*", "σ", "Morris elementary effects")
        };
        let mut chart = Chart::new(&format!("{metric}: {title}"), "", if sobol { "index" } else { "effect" });
        chart.x_categories = design.variables.clone();
        let (mut first, mut second, mut w1, mut w2) = (vec![], vec![], vec![], vec![]);
        for i in 0..design.variables.len() {
            let Some(v) = of(i) else { continue };
            let x = i as f64;
            let (p, q) = if sobol { (v[3], v[6]) } else { (v[0], v[2]) };
            first.push((x - 0.38, x - 0.02, p.unwrap_or(f64::NAN)));
            second.push((x + 0.02, x + 0.38, q.unwrap_or(f64::NAN)));
            if sobol {
                w1.push((x - 0.2, v[4].unwrap_or(f64::NAN), v[5].unwrap_or(f64::NAN)));
                w2.push((x + 0.2, v[7].unwrap_or(f64::NAN), v[8].unwrap_or(f64::NAN)));
            }
        }
        chart.layers.push(Layer::Bars { bins: first, colour: PALETTE[0].into(), label: a.into() });
        chart.layers.push(Layer::Bars { bins: second, colour: PALETTE[1].into(), label: b.into() });
        if sobol {
            chart.layers.push(Layer::Whiskers { intervals: w1, colour: "#222".into(), label: "95 % interval".into() });
            chart.layers.push(Layer::Whiskers { intervals: w2, colour: "#222".into(), label: String::new() });
        }
        charts.push((metric.clone(), chart));
    }
    charts
}

/// Writes `sensitivity.parquet`, its chart and the chart's legend (`outputs.tsv`).
fn write_study(run: &RunTables, design: &RunDesign, rows: IndexRows) -> anyhow::Result<Vec<PathBuf>> {
    let dir = run.study_dir("sensitivity")?;
    let bars = bar_charts(design, &rows);
    let mut table: Vec<(String, ColumnData)> = vec![
        ("metric".into(), ColumnData::Str(rows.metric)),
        ("frequency_band".into(), ColumnData::Str(rows.band)),
        ("input".into(), ColumnData::Str(rows.input)),
        ("method".into(), ColumnData::Str(rows.method)),
    ];
    for (k, name) in COLUMNS.iter().enumerate() {
        table.push((name.to_string(), ColumnData::OptF64(rows.values.iter().map(|v| v[k]).collect())));
    }
    let path = dir.join("sensitivity.parquet");
    write_parquet(&path, table)?;
    let mut written = vec![path];
    for (metric, chart) in bars {
        let path = dir.join(format!("indices_{metric}.svg"));
        chart.write(&path)?;
        written.push(path);
    }
    // One chart: per input, its μ* (Morris, normalised per output) or S_T (Sobol) over the outputs.
    let morris = design.morris.is_some();
    let measure = if morris { "μ* / max μ*" } else { "total index S_T" };
    let mut chart = Chart::new(
        &format!("Sensitivity of each output to the design variables ({})", design.kind),
        "output (index, see sensitivity.parquet)",
        measure,
    );
    for (k, v) in design.variables.iter().enumerate() {
        let points: Vec<(f64, f64)> = rows
            .chart
            .iter()
            .enumerate()
            .map(|(j, (_, bars))| {
                let scale = if morris { bars.iter().copied().fold(0.0, f64::max).max(1e-300) } else { 1.0 };
                (j as f64, bars[k] / scale)
            })
            .collect();
        chart.layers.push(Layer::Line {
            points,
            colour: PALETTE[k % PALETTE.len()].into(),
            label: v.clone(),
            dashed: false,
        });
    }
    let path = dir.join("sensitivity.svg");
    chart.write(&path)?;
    written.push(path);
    let legend: Vec<String> = rows.chart.iter().enumerate().map(|(j, (name, _))| format!("{j}\t{name}")).collect();
    crate::output::atomic::write_atomically(
        &dir.join("outputs.tsv"),
        format!("index\toutput\n{}\n", legend.join("\n")).as_bytes(),
    )?;
    Ok(written)
}
