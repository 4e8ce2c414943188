//! Seat design-space exploration (`ridesweep study design OUT`): per design point, the population's
//! P50 and P95 of chosen metrics; the Pareto front (both minimised, on P95) between two conflicting
//! metrics — by default the vibration total value on the occupant's side of the cushion against the
//! head's; and the best design per sex and stature percentile band.

use super::comfort::{band_label, stature_percentile};
use super::run_tables::RunTables;
use crate::output::parquet::{ColumnData, write_parquet};
use crate::plot::{Chart, Layer, PALETTE};
use crate::population::percentile;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub const DEFAULT_METRICS: [&str; 2] = ["pelvis_vibration_total_value_mps2", "head_vibration_total_value_mps2"];

/// Indices of the non-dominated points (both coordinates minimised): no other point is at least as
/// good in both and better in one.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    (0..points.len())
        .filter(|&i| {
            let (a, b) = points[i];
            a.is_finite() && b.is_finite() && !points.iter().any(|&(c, d)| c <= a && d <= b && (c < a || d < b))
        })
        .collect()
}

/// Runs the study on `metrics` (two, conflicting; default [`DEFAULT_METRICS`]); returns the files.
pub fn design_study(run: &RunTables, metrics: &[String]) -> anyhow::Result<Vec<PathBuf>> {
    let metrics: Vec<String> =
        if metrics.is_empty() { DEFAULT_METRICS.iter().map(|s| s.to_string()).collect() } else { metrics.to_vec() };
    if metrics.len() != 2 {
        anyhow::bail!(
            "--metrics: give two metrics to trade off (for example {}), got {}",
            DEFAULT_METRICS.join(","),
            metrics.len()
        );
    }
    let data = DesignData::read(run, metrics)?;
    let dir = run.study_dir("design")?;
    let (path, pareto) = design_points(&data, &dir)?;
    let mut written = vec![path];
    let path = dir.join("pareto.svg");
    pareto_chart(&data.metrics, &pareto.pairs, &pareto.front).write(&path)?;
    written.push(path);
    written.push(best_by_band(&data, &dir)?);
    Ok(written)
}

/// A run's design points with the rows seated on each, the two metrics, the seat values and each
/// variant's sex and stature band.
struct DesignData {
    metrics: Vec<String>,
    variables: Vec<String>,
    columns: Vec<Vec<Option<f64>>>,
    seat_values: Vec<Vec<Option<f64>>>,
    /// `sex P5–P25` per variant.
    bands: Vec<String>,
    rows_of: BTreeMap<u64, Vec<usize>>,
    points: Vec<u64>,
}

impl DesignData {
    fn read(run: &RunTables, metrics: Vec<String>) -> anyhow::Result<DesignData> {
        let variables = run.seat_variables();
        if variables.is_empty() {
            anyhow::bail!(
                "{}: the run has no seat design variables; give the sweep a [seat.design] (or [seat.values])",
                run.dir.display()
            );
        }
        let point = run.variant_u64("design_point")?;
        let columns: Vec<Vec<Option<f64>>> = metrics.iter().map(|m| run.metric(m)).collect::<anyhow::Result<_>>()?;
        let seat_values: Vec<Vec<Option<f64>>> = variables
            .iter()
            .map(|v| run.variant_f64(&crate::model::seat::seat_column(v)))
            .collect::<anyhow::Result<_>>()?;
        let sexes = run.variant_str("sex")?;
        let statures = run.variant_f64("stature_m")?;
        let bands: Vec<String> = sexes
            .iter()
            .zip(&statures)
            .map(|(s, h)| format!("{s} {}", band_label(stature_percentile(s, h.unwrap_or(f64::NAN)))))
            .collect();
        let mut rows_of: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
        for (i, p) in point.iter().enumerate() {
            rows_of.entry(*p).or_default().push(i);
        }
        let points: Vec<u64> = rows_of.keys().copied().collect();
        Ok(DesignData { metrics, variables, columns, seat_values, bands, rows_of, points })
    }

    /// The `q`-th percentile of metric `m` over `rows` (NaN when none has a value).
    fn stat(&self, m: usize, rows: &[usize], q: f64) -> f64 {
        let v: Vec<f64> = rows.iter().filter_map(|&i| self.columns[m][i]).collect();
        if v.is_empty() { f64::NAN } else { percentile(&v, q) }
    }

    /// Design point `p`'s value of seat variable `k`.
    fn seat_value(&self, k: usize, p: u64) -> Option<f64> {
        self.seat_values[k][self.rows_of[&p][0]]
    }
}

/// Each design point's population P95 of the two metrics, and the indices of the non-dominated ones.
struct ParetoFront {
    pairs: Vec<(f64, f64)>,
    front: Vec<usize>,
}

/// `design_points.parquet`: per design point its seat values, the metrics' population P50 and P95,
/// and whether it is on the Pareto front of the P95s; returns the path, the P95 pairs and the front.
fn design_points(data: &DesignData, dir: &Path) -> anyhow::Result<(PathBuf, ParetoFront)> {
    let points = &data.points;
    let mut table: Vec<(String, ColumnData)> = vec![("design_point".into(), ColumnData::U64(points.clone()))];
    for (k, v) in data.variables.iter().enumerate() {
        table.push((
            crate::model::seat::seat_column(v),
            ColumnData::OptF64(points.iter().map(|p| data.seat_value(k, *p)).collect()),
        ));
    }
    table.push(("variants".into(), ColumnData::U64(points.iter().map(|p| data.rows_of[p].len() as u64).collect())));
    let mut p95 = vec![vec![]; 2];
    for (m, name) in data.metrics.iter().enumerate() {
        table.push((
            format!("{name}_p50"),
            ColumnData::F64(points.iter().map(|p| data.stat(m, &data.rows_of[p], 50.0)).collect()),
        ));
        p95[m] = points.iter().map(|p| data.stat(m, &data.rows_of[p], 95.0)).collect::<Vec<f64>>();
        table.push((format!("{name}_p95"), ColumnData::F64(p95[m].clone())));
    }
    let pairs: Vec<(f64, f64)> = p95[0].iter().copied().zip(p95[1].iter().copied()).collect();
    let front = pareto_front(&pairs);
    table.push((
        "on_pareto_front".into(),
        ColumnData::Str(
            (0..points.len()).map(|i| if front.contains(&i) { "yes".into() } else { "no".into() }).collect(),
        ),
    ));
    let path = dir.join("design_points.parquet");
    write_parquet(&path, table)?;
    Ok((path, ParetoFront { pairs, front }))
}

/// The design points' population P95s with the non-dominated ones joined.
fn pareto_chart(metrics: &[String], pairs: &[(f64, f64)], front: &[usize]) -> Chart {
    let mut chart = Chart::new(
        "Pareto front over the seat designs (population P95)",
        &format!("{} P95", metrics[0]),
        &format!("{} P95", metrics[1]),
    );
    chart.layers.push(Layer::Scatter {
        points: pairs.to_vec(),
        values: None,
        colour: "#999999".into(),
        label: "design points".into(),
    });
    let mut on_front: Vec<(f64, f64)> = front.iter().map(|&i| pairs[i]).collect();
    on_front.sort_by(|a, b| a.0.partial_cmp(&b.0).expect("finite"));
    chart.layers.push(Layer::Line {
        points: on_front.clone(),
        colour: PALETTE[1].into(),
        label: "Pareto front".into(),
        dashed: false,
    });
    chart.layers.push(Layer::Scatter {
        points: on_front,
        values: None,
        colour: PALETTE[1].into(),
        label: "non-dominated".into(),
    });
    chart
}

/// `best_by_band.parquet`: the best design (lowest P50 of the first metric) per sex and stature band.
fn best_by_band(data: &DesignData, dir: &Path) -> anyhow::Result<PathBuf> {
    let mut band_names: Vec<String> = data.bands.clone();
    band_names.sort();
    band_names.dedup();
    let (mut b_name, mut b_point, mut b_value, mut b_n) = (vec![], vec![], vec![], vec![]);
    for band in &band_names {
        let mut best = (f64::INFINITY, 0u64, 0u64);
        for p in &data.points {
            let rows: Vec<usize> = data.rows_of[p].iter().copied().filter(|&i| &data.bands[i] == band).collect();
            let v = data.stat(0, &rows, 50.0);
            if v < best.0 {
                best = (v, *p, rows.len() as u64);
            }
        }
        if best.0.is_finite() {
            b_name.push(band.clone());
            b_point.push(best.1);
            b_value.push(best.0);
            b_n.push(best.2);
        }
    }
    let mut table: Vec<(String, ColumnData)> = vec![
        ("band".into(), ColumnData::Str(b_name)),
        ("best_design_point".into(), ColumnData::U64(b_point.clone())),
        (format!("{}_p50", data.metrics[0]), ColumnData::F64(b_value)),
        ("variants_in_band".into(), ColumnData::U64(b_n)),
    ];
    for (k, v) in data.variables.iter().enumerate() {
        table.push((
            crate::model::seat::seat_column(v),
            ColumnData::OptF64(b_point.iter().map(|p| data.seat_value(k, *p)).collect()),
        ));
    }
    let path = dir.join("best_by_band.parquet");
    write_parquet(&path, table)?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pareto_front_keeps_only_non_dominated_points() {
        let pts = [(1.0, 5.0), (2.0, 2.0), (3.0, 3.0), (5.0, 1.0), (2.0, 2.0), (4.0, 1.0)];
        // (3,3) is dominated by (2,2); (5,1) by (4,1); the two (2,2) tie and both stay.
        assert_eq!(pareto_front(&pts), vec![0, 1, 4, 5]);
    }
}
