//! The plots of a run, written as SVG into `OUT/plots/` from its tables: the head's transmissibility
//! along the excitation axis with the population's P5–P95 band (per excitation with a broadband
//! spectrum), the distribution of each main metric, and, for a seat design over two or more variables,
//! a design-space map of the population median of the first main body metric that differs between designs.

use crate::output::parquet::{column_f64, column_str, column_u64};
use crate::plot::{Chart, Layer, PALETTE, PopulationCurve, histograms};
use crate::population::percentile;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Writes the plots from the run's variants and metrics tables (and its spectra, scanned in slices);
/// returns the files written.
pub fn write_run_plots(
    out_dir: &Path,
    variants: &polars::prelude::DataFrame,
    metrics: &polars::prelude::DataFrame,
) -> anyhow::Result<Vec<PathBuf>> {
    let folder = out_dir.join("plots");
    std::fs::create_dir_all(&folder).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", folder.display()))?;
    let mut written = transmissibility_plots(out_dir, &folder, variants)?;
    let sexes = column_str(variants, "sex")?;
    for name in super::summary::MAIN_METRICS {
        let Ok(values) = column_f64(metrics, name) else { continue };
        let mut chart = Chart::new(&format!("Distribution of {name} over the variants"), name, "variants");
        let groups: Vec<Vec<f64>> = ["female", "male"]
            .iter()
            .map(|sex| values.iter().zip(&sexes).filter(|(_, s)| s == sex).filter_map(|(v, _)| *v).collect())
            .collect();
        let slices: Vec<&[f64]> = groups.iter().map(Vec::as_slice).collect();
        // Both sexes on one grid, so that their bars compare.
        for (k, (sex, bins)) in ["female", "male"].iter().zip(histograms(&slices, 20)).enumerate() {
            if !groups[k].is_empty() {
                chart.layers.push(Layer::Bars {
                    bins,
                    colour: PALETTE[k].into(),
                    label: format!("{sex} (n = {})", groups[k].len()),
                });
            }
        }
        if chart.layers.is_empty() {
            continue;
        }
        let path = folder.join(format!("distribution_{name}.svg"));
        chart.write(&path)?;
        written.push(path);
    }
    if let Some(path) = design_space_map(&folder, variants, metrics)? {
        written.push(path);
    }
    Ok(written)
}

/// Per excitation, the head's transmissibility along the excitation axis: the population's P50 and
/// P5–P95 band per method (Welch H1, linearised), from the spectra scanned in slices.
fn transmissibility_plots(
    out_dir: &Path,
    folder: &Path,
    variants: &polars::prelude::DataFrame,
) -> anyhow::Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let excitation_of: BTreeMap<u64, u64> =
        column_u64(variants, "variant_id")?.into_iter().zip(column_u64(variants, "excitation_id")?).collect();
    let labels = column_str(variants, "excitation")?;
    let label_of: BTreeMap<u64, String> = column_u64(variants, "excitation_id")?.into_iter().zip(labels).collect();
    let group_of = groups_by_sex_and_stature(variants)?;
    let sampled = PlotSample::new(variants.height());
    // excitation → method → frequency (mHz) → gains over the (sampled) variants.
    let mut curves: BTreeMap<u64, BTreeMap<String, BTreeMap<i64, Vec<f64>>>> = BTreeMap::new();
    // excitation → sex and stature band → frequency (mHz) → Welch H1 gains.
    let mut grouped: BTreeMap<u64, BTreeMap<String, BTreeMap<i64, Vec<f64>>>> = BTreeMap::new();
    let mut axis_of: BTreeMap<u64, String> = BTreeMap::new();
    super::batch_tables::SpectraColumns::scan(&out_dir.join("spectra.parquet"), &mut |sp| {
        for i in (0..sp.len()).filter(|&i| sp.is_head_transmissibility(i) && sampled.keeps(sp.variant_id[i])) {
            let (Some(f), Some(g)) = (sp.freq_hz[i], sp.gain[i]) else { continue };
            let e = excitation_of.get(&sp.variant_id[i]).copied().unwrap_or(0);
            axis_of.insert(e, sp.input_axis[i].clone());
            if sp.method[i] == "welch_h1"
                && let Some(group) = group_of.get(&sp.variant_id[i])
            {
                let at_f = grouped.entry(e).or_default().entry(group.clone()).or_default();
                at_f.entry((f * 1000.0).round() as i64).or_default().push(g);
            }
            curves
                .entry(e)
                .or_default()
                .entry(sp.method[i].clone())
                .or_default()
                .entry((f * 1000.0).round() as i64)
                .or_default()
                .push(g);
        }
        Ok(())
    })?;
    for (e, by_method) in &curves {
        let axis = &axis_of[e];
        let mut chart = Chart::new(
            &format!("Head transmissibility, {axis} to {axis} ({})", label_of.get(e).map_or("", |s| s.as_str())),
            "frequency (Hz)",
            &format!("head accel {axis} / seat accel {axis}"),
        );
        chart.x_log = true;
        for (k, (m, by_mhz)) in by_method.iter().enumerate() {
            let mut curve = PopulationCurve {
                by_mhz,
                colour: PALETTE[k % PALETTE.len()],
                band_label: format!("{m} P5–P95"),
                line_label: String::new(),
                dashed: m == "linearised",
                band_from: 2,
            };
            curve.line_label = format!("{m} P50 (n = {}{})", curve.members(), sampled.note());
            chart.push_population(curve);
        }
        let path = folder.join(format!("transmissibility_head_{axis}_excitation_{e}.svg"));
        chart.write(&path)?;
        written.push(path);
        if let Some(groups) = grouped.get(e).filter(|g| g.len() > 1) {
            let path = folder.join(format!("transmissibility_head_{axis}_by_group_excitation_{e}.svg"));
            group_chart(axis, label_of.get(e).map_or("", |s| s.as_str()), groups).write(&path)?;
            written.push(path);
        }
    }
    Ok(written)
}

/// The variants whose curves the transmissibility plots hold: all of a run of up to
/// [`PlotSample::MAX_VARIANTS`], else a deterministic sample of about that many (by a hash of the
/// variant id), so that drawing a run of 10⁶ variants holds 2·10⁴ curves, not 10⁶. Percentiles of a
/// 2·10⁴ sample are within ±0.3 percentile points (binomial, 95 %) at P5 and P95.
struct PlotSample {
    /// Kept where the id's hash is below this (all kept at `u64::MAX`).
    threshold: u64,
    variants: usize,
}

impl PlotSample {
    const MAX_VARIANTS: usize = 20_000;

    fn new(variants: usize) -> PlotSample {
        let fraction = (Self::MAX_VARIANTS as f64 / variants.max(1) as f64).min(1.0);
        let threshold = if fraction >= 1.0 { u64::MAX } else { (fraction * u64::MAX as f64) as u64 };
        PlotSample { threshold, variants }
    }

    fn keeps(&self, variant_id: u64) -> bool {
        self.threshold == u64::MAX || splitmix64(variant_id) < self.threshold
    }

    /// What the legend adds where the curves are a sample.
    fn note(&self) -> String {
        if self.threshold == u64::MAX { String::new() } else { format!(", a sample of {} variants", self.variants) }
    }
}

/// SplitMix64's finaliser (Steele, Lea & Flood 2014): a well-mixed hash of an id.
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e3779b97f4a7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
    z ^ (z >> 31)
}

/// Each variant's group: its sex and ANSUR II stature percentile band (`female P5–P25`), as the
/// comfort study bands them.
fn groups_by_sex_and_stature(variants: &polars::prelude::DataFrame) -> anyhow::Result<BTreeMap<u64, String>> {
    use crate::population::percentile::{band_label, stature_percentile};
    let ids = column_u64(variants, "variant_id")?;
    let sexes = column_str(variants, "sex")?;
    let statures = column_f64(variants, "stature_m")?;
    Ok(ids
        .into_iter()
        .zip(sexes.iter().zip(&statures))
        .map(|(id, (sex, h))| (id, format!("{sex} {}", band_label(stature_percentile(sex, h.unwrap_or(f64::NAN))))))
        .collect())
}

/// The Welch H1 head transmissibility's median per sex and stature band, with the P5–P95 band of the
/// groups of several variants; a colour per stature band, females solid, males dashed.
fn group_chart(axis: &str, label: &str, groups: &BTreeMap<String, BTreeMap<i64, Vec<f64>>>) -> Chart {
    let mut chart = Chart::new(
        &format!("Head transmissibility {axis} to {axis} by sex and stature band ({label})"),
        "frequency (Hz)",
        &format!("head accel {axis} / seat accel {axis}"),
    );
    chart.x_log = true;
    use crate::population::percentile::{BANDS, band_name};
    let band_of = |group: &str| BANDS.iter().position(|b| group.ends_with(&band_name(*b))).unwrap_or(0);
    // The legend in stature order within each sex (as text, P5–P25 would sort after P50–P75).
    let mut ordered: Vec<(&String, &BTreeMap<i64, Vec<f64>>)> = groups.iter().collect();
    ordered.sort_by_key(|(group, _)| (group.starts_with("male"), band_of(group)));
    for (group, by_mhz) in ordered {
        // A colour per stature band, the same for both sexes (told apart by the dashes).
        let band = band_of(group);
        let mut curve = PopulationCurve {
            by_mhz,
            colour: PALETTE[band % PALETTE.len()],
            band_label: String::new(),
            line_label: String::new(),
            dashed: group.starts_with("male"),
            band_from: 3,
        };
        curve.line_label = format!("{group} (n = {})", curve.members());
        chart.push_population(curve);
    }
    chart
}

/// The design points (first two seat variables) and the population median of a metric at each.
type PointMedians = (Vec<(f64, f64)>, Vec<f64>);

/// The population median of the first main body metric that differs between the designs (else the
/// first the run has; never the seat's input), at each design point, over the first two seat design
/// variables.
fn design_space_map(
    folder: &Path,
    variants: &polars::prelude::DataFrame,
    metrics: &polars::prelude::DataFrame,
) -> anyhow::Result<Option<PathBuf>> {
    let seat_columns: Vec<String> = variants
        .get_column_names()
        .iter()
        .map(|s| s.to_string())
        .filter(|s| s.starts_with(crate::model::seat::SEAT_COLUMN_PREFIX))
        .collect();
    if seat_columns.len() < 2 {
        return Ok(None);
    }
    let point = column_u64(variants, "design_point")?;
    let (a, b) = (column_f64(variants, &seat_columns[0])?, column_f64(variants, &seat_columns[1])?);
    let medians_of = |metric: &str| -> anyhow::Result<PointMedians> {
        let values = column_f64(metrics, metric)?;
        let mut by_point: BTreeMap<u64, ((f64, f64), Vec<f64>)> = BTreeMap::new();
        for i in 0..point.len() {
            let entry =
                by_point.entry(point[i]).or_insert(((a[i].unwrap_or(f64::NAN), b[i].unwrap_or(f64::NAN)), vec![]));
            if let Some(v) = values[i] {
                entry.1.push(v);
            }
        }
        Ok(by_point.values().filter(|(_, v)| !v.is_empty()).map(|(xy, v)| (*xy, percentile(v, 50.0))).unzip())
    };
    // The body's response, never the seat's input (the same at every design under a base excitation),
    // and a metric that differs between the designs where one does.
    let body: Vec<&str> = super::summary::MAIN_METRICS
        .iter()
        .copied()
        .filter(|m| *m != "seat_vibration_total_value_mps2" && column_f64(metrics, m).is_ok())
        .collect();
    let mut chosen = None;
    for metric in &body {
        let (points, medians) = medians_of(metric)?;
        let (lo, hi) = medians.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(*v), h.max(*v)));
        let varies = hi - lo > 1e-9 * hi.abs().max(lo.abs());
        if chosen.is_none() || varies {
            chosen = Some((*metric, points, medians));
        }
        if varies {
            break;
        }
    }
    let Some((metric, points, medians)) = chosen else { return Ok(None) };
    let name = |c: &str| c.trim_start_matches(crate::model::seat::SEAT_COLUMN_PREFIX).to_string();
    let mut chart = Chart::new(
        &format!("Design space: population P50 of {metric}"),
        &name(&seat_columns[0]),
        &name(&seat_columns[1]),
    );
    chart.layers.push(Layer::Scatter { points, values: Some(medians), colour: PALETTE[0].into(), label: "P50".into() });
    let path = folder.join("design_space.svg");
    chart.write(&path)?;
    Ok(Some(path))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The legend runs in stature order within each sex, women first (as text, `P50–P75` sorts
    /// before `P5–P25`).
    #[test]
    fn the_group_legend_is_in_stature_order() {
        let curve: BTreeMap<i64, Vec<f64>> = [(1000, vec![1.0]), (2000, vec![1.2])].into_iter().collect();
        let groups: BTreeMap<String, BTreeMap<i64, Vec<f64>>> =
            ["male P5–P25", "female P50–P75", "female P5–P25", "male P0–P5", "female P95–P100"]
                .iter()
                .map(|g| (g.to_string(), curve.clone()))
                .collect();
        let labels: Vec<String> = group_chart("z", "x", &groups)
            .layers
            .iter()
            .filter_map(|l| match l {
                Layer::Line { label, .. } => Some(label.split(" (").next().unwrap().to_string()),
                _ => None,
            })
            .collect();
        assert_eq!(labels, ["female P5–P25", "female P50–P75", "female P95–P100", "male P0–P5", "male P5–P25"]);
    }

    #[test]
    fn plots_of_a_large_run_hold_a_bounded_sample() {
        let small = PlotSample::new(500);
        assert!((0..500).all(|id| small.keeps(id)) && small.note().is_empty());
        let large = PlotSample::new(1_000_000);
        let kept = (0..1_000_000u64).filter(|&id| large.keeps(id)).count();
        // Binomial: 20,000 ± 4σ (σ ≈ 140): the hash spreads consecutive ids evenly.
        assert!((19_440..=20_560).contains(&kept), "{kept} kept");
        assert!(large.note().contains("a sample of 1000000 variants"));
    }
}
