//! The end-of-run summary: the main metrics over the population (P5, P50, P95, the worst variant, and
//! the median by sex), printed as a table and written as `summary.json`.

use crate::population::percentile;
use std::collections::BTreeMap;

/// The metrics a summary reports, where the run has them (larger is worse for each).
pub const MAIN_METRICS: [&str; 11] = [
    "seat_vibration_total_value_mps2",
    "pelvis_vibration_total_value_mps2",
    "head_aw_z_mps2",
    "head_aw_x_mps2",
    "head_vdv_z_mps175",
    "seat_transmissibility_z_pelvis",
    "seat_transmissibility_x_pelvis",
    "head_fft_peak_z_mps2",
    "head_fft_peak_x_mps2",
    "seat_pan_force_z_dynamic_rms_n",
    "muscle_effort_absolute_work_j",
];

/// One metric over the population.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MetricSummary {
    pub metric: String,
    /// Variants with a value (finished, and the metric defined for the excitation).
    pub count: usize,
    pub p5: f64,
    pub p50: f64,
    pub p95: f64,
    pub worst: f64,
    pub worst_variant: u64,
    pub p50_female: Option<f64>,
    pub p50_male: Option<f64>,
}

/// Summarises the main metrics: `values` maps a metric to one entry per variant (`ids`, `sexes` in the
/// same order; `None` where the variant has no value).
pub fn summarize(ids: &[u64], sexes: &[&str], values: &BTreeMap<String, Vec<Option<f64>>>) -> Vec<MetricSummary> {
    let mut out = Vec::new();
    for name in MAIN_METRICS {
        let Some(values) = values.get(name) else { continue };
        let present: Vec<(usize, f64)> =
            values.iter().enumerate().filter_map(|(i, v)| v.filter(|x| x.is_finite()).map(|x| (i, x))).collect();
        if present.is_empty() {
            continue;
        }
        let all: Vec<f64> = present.iter().map(|p| p.1).collect();
        let (worst_row, worst) =
            present.iter().copied().fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
        let by_sex = |sex: &str| {
            let v: Vec<f64> =
                present.iter().filter(|(i, _)| sexes.get(*i).is_some_and(|s| *s == sex)).map(|p| p.1).collect();
            (!v.is_empty()).then(|| percentile(&v, 50.0))
        };
        out.push(MetricSummary {
            metric: name.to_string(),
            count: all.len(),
            p5: percentile(&all, 5.0),
            p50: percentile(&all, 50.0),
            p95: percentile(&all, 95.0),
            worst,
            worst_variant: ids[worst_row],
            p50_female: by_sex("female"),
            p50_male: by_sex("male"),
        });
    }
    out
}

/// The main metrics' columns of a metrics table (those it has), one entry per row.
pub fn main_metrics(metrics: &polars::prelude::DataFrame) -> BTreeMap<String, Vec<Option<f64>>> {
    MAIN_METRICS
        .iter()
        .filter_map(|name| crate::output::parquet::column_f64(metrics, name).ok().map(|c| (name.to_string(), c)))
        .collect()
}

/// The summary as table lines.
pub fn table(summary: &[MetricSummary]) -> Vec<String> {
    let opt = |v: Option<f64>| v.map_or("–".to_string(), |x| format!("{x:.4}"));
    let mut lines = vec![format!(
        "{:<34} {:>5} {:>10} {:>10} {:>10} {:>10} {:>7} {:>10} {:>10}",
        "metric", "n", "P5", "P50", "P95", "worst", "variant", "P50 women", "P50 men"
    )];
    for s in summary {
        lines.push(format!(
            "{:<34} {:>5} {:>10.4} {:>10.4} {:>10.4} {:>10.4} {:>7} {:>10} {:>10}",
            s.metric,
            s.count,
            s.p5,
            s.p50,
            s.p95,
            s.worst,
            s.worst_variant,
            opt(s.p50_female),
            opt(s.p50_male)
        ));
    }
    lines
}
