//! `ridesweep compare LAB.csv OUT`: a measured transfer function (mean and between-subject spread)
//! over a finished run's population: the model's P5, P50 and P95 at each measured frequency, whether
//! the measured mean lies inside the model's P5–P95 band, and a chart per measured curve.

use crate::calibrate::measured::{Measured, MeasuredKind};
use crate::output::parquet::{ColumnData, write_parquet};
use crate::plot::{Chart, Layer, PALETTE};
use crate::population::percentile;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One measured curve: its condition and the spectra channel it reads.
type Curve = (String, String, String, String);
/// A spectra channel: sensor, quantity, output axis.
type Channel = (String, String, String);
/// Per channel, each frequency bin (Hz) with its P5, P50 and P95 over the run's variants.
type Bands = BTreeMap<Channel, Vec<(f64, [f64; 3])>>;

/// One measured point beside the run's population at its frequency.
#[derive(Clone, Debug, PartialEq)]
pub struct ComparedPoint {
    pub condition_id: String,
    pub sensor: String,
    pub quantity: String,
    pub output_axis: String,
    pub freq_hz: f64,
    pub measured: f64,
    pub spread: f64,
    /// The run's P5, P50 and P95 over its variants, interpolated linearly between its two nearest bins.
    pub model: [f64; 3],
}

/// What `compare` found, and where it wrote it.
pub struct Comparison {
    pub points: Vec<ComparedPoint>,
    pub files: Vec<PathBuf>,
}

impl Comparison {
    /// A line per measured curve: its points inside the model's P5–P95 band and the r.m.s. of
    /// ln(P50 / measured).
    pub fn lines(&self) -> Vec<String> {
        by_curve(&self.points)
            .iter()
            .map(|((c, s, q, a), pts)| {
                let inside = pts.iter().filter(|p| p.model[0] <= p.measured && p.measured <= p.model[2]).count();
                let rms = (pts.iter().map(|p| (p.model[1] / p.measured).ln().powi(2)).sum::<f64>() / pts.len() as f64).sqrt();
                format!(
                    "{c}: {s} {q} {a}: {inside} of {} measured points inside the model's P5–P95; r.m.s. ln(P50/measured) {rms:.3}",
                    pts.len()
                )
            })
            .collect()
    }
}

/// The points grouped by measured curve, in the order of their keys.
fn by_curve(points: &[ComparedPoint]) -> BTreeMap<Curve, Vec<&ComparedPoint>> {
    let mut out: BTreeMap<Curve, Vec<&ComparedPoint>> = BTreeMap::new();
    for p in points {
        let key = (p.condition_id.clone(), p.sensor.clone(), p.quantity.clone(), p.output_axis.clone());
        out.entry(key).or_default().push(p);
    }
    out
}

/// Compares the transfer functions of `lab` with the run in `run` (its `spectra.parquet`, estimates of
/// `method`: `welch_h1` or `linearised`), writing `compare/compare.parquet` and a chart per curve.
pub fn compare(lab: &Path, run: &Path, method: &str) -> anyhow::Result<Comparison> {
    let measured = Measured::load(lab, MeasuredKind::TransferFunction).map_err(anyhow::Error::msg)?;
    let bands = population_bands(&run.join("spectra.parquet"), &measured, method)?;
    let mut points = Vec::new();
    for p in &measured.points {
        let channel = (p.sensor.clone(), p.quantity.clone(), p.axis.clone());
        let Some(by_f) = bands.get(&channel) else {
            anyhow::bail!(
                "{}: line {}: the run in {} has no {method} spectrum of {} {} {}; its spectra.parquet names its channels (sensor, quantity, output_axis)",
                measured.source,
                p.line,
                run.display(),
                channel.0,
                channel.1,
                channel.2
            );
        };
        points.push(ComparedPoint {
            condition_id: p.condition_id.clone(),
            sensor: channel.0,
            quantity: channel.1,
            output_axis: channel.2,
            freq_hz: p.freq_hz,
            measured: p.value,
            spread: p.spread,
            model: interpolate(by_f, p.freq_hz),
        });
    }
    let folder = run.join("compare");
    std::fs::create_dir_all(&folder).map_err(|e| anyhow::anyhow!("{}: {e}", folder.display()))?;
    let mut files = vec![folder.join("compare.parquet")];
    write_table(&files[0], &points)?;
    files.extend(write_charts(&folder, &points)?);
    Ok(Comparison { points, files })
}

/// Per spectra channel the measured file reads: each frequency bin's P5, P50 and P95 over the variants.
fn population_bands(spectra: &Path, measured: &Measured, method: &str) -> anyhow::Result<Bands> {
    let wanted: std::collections::BTreeSet<Channel> =
        measured.points.iter().map(|p| (p.sensor.clone(), p.quantity.clone(), p.axis.clone())).collect();
    let mut gains: BTreeMap<Channel, BTreeMap<i64, Vec<f64>>> = BTreeMap::new();
    crate::sweep::batch_tables::SpectraColumns::scan(spectra, &mut |sp| {
        for i in 0..sp.len() {
            let channel = (sp.sensor[i].clone(), sp.quantity[i].clone(), sp.output_axis[i].clone());
            if sp.method[i] != method || !wanted.contains(&channel) {
                continue;
            }
            if let (Some(f), Some(g)) = (sp.freq_hz[i], sp.gain[i]) {
                gains.entry(channel).or_default().entry((f * 1e6).round() as i64).or_default().push(g);
            }
        }
        Ok(())
    })?;
    Ok(gains
        .into_iter()
        .map(|(channel, by_f)| {
            let bins = by_f
                .into_iter()
                .map(|(f, g)| (f as f64 / 1e6, [percentile(&g, 5.0), percentile(&g, 50.0), percentile(&g, 95.0)]))
                .collect();
            (channel, bins)
        })
        .collect())
}

/// The percentiles at `f_hz`, linear between the two nearest bins (the end bin's outside them).
fn interpolate(bins: &[(f64, [f64; 3])], f_hz: f64) -> [f64; 3] {
    let k = bins.partition_point(|(f, _)| *f < f_hz);
    if k == 0 || k == bins.len() {
        return bins[k.min(bins.len() - 1)].1;
    }
    let ((f0, a), (f1, b)) = (bins[k - 1], bins[k]);
    let t = (f_hz - f0) / (f1 - f0);
    std::array::from_fn(|q| a[q] + t * (b[q] - a[q]))
}

fn write_table(path: &Path, points: &[ComparedPoint]) -> anyhow::Result<()> {
    let s = |f: &dyn Fn(&ComparedPoint) -> String| ColumnData::Str(points.iter().map(f).collect());
    let x = |f: &dyn Fn(&ComparedPoint) -> f64| ColumnData::F64(points.iter().map(f).collect());
    write_parquet(
        path,
        vec![
            ("condition_id", s(&|p| p.condition_id.clone())),
            ("sensor", s(&|p| p.sensor.clone())),
            ("quantity", s(&|p| p.quantity.clone())),
            ("output_axis", s(&|p| p.output_axis.clone())),
            ("freq_hz", x(&|p| p.freq_hz)),
            ("measured", x(&|p| p.measured)),
            ("spread", x(&|p| p.spread)),
            ("model_p5", x(&|p| p.model[0])),
            ("model_p50", x(&|p| p.model[1])),
            ("model_p95", x(&|p| p.model[2])),
        ],
    )
}

/// One chart per measured curve: the model's P5–P95 band and P50, the measured mean ± one spread.
fn write_charts(folder: &Path, points: &[ComparedPoint]) -> anyhow::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for ((c, s, q, a), pts) in by_curve(points) {
        let mut chart =
            Chart::new(&format!("{c}: {s} {q} {a}, measured and the run's population"), "frequency (Hz)", "gain");
        chart.x_log = true;
        let x: Vec<f64> = pts.iter().map(|p| p.freq_hz).collect();
        let band = |q: usize| pts.iter().map(|p| p.model[q]).collect::<Vec<f64>>();
        chart.layers.push(Layer::Band {
            x: x.clone(),
            lower: band(0),
            upper: band(2),
            colour: PALETTE[0].into(),
            label: "model P5–P95".into(),
        });
        chart.layers.push(Layer::Line {
            points: x.iter().copied().zip(band(1)).collect(),
            colour: PALETTE[0].into(),
            label: "model P50".into(),
            dashed: false,
        });
        chart.layers.push(Layer::Whiskers {
            intervals: pts.iter().map(|p| (p.freq_hz, p.measured - p.spread, p.measured + p.spread)).collect(),
            colour: PALETTE[1].into(),
            label: "measured ± 1 SD".into(),
        });
        chart.layers.push(Layer::Scatter {
            points: pts.iter().map(|p| (p.freq_hz, p.measured)).collect(),
            values: None,
            colour: PALETTE[1].into(),
            label: "measured mean".into(),
        });
        let name: String = format!("{c}_{s}_{q}_{a}")
            .chars()
            .map(|ch| if ch.is_ascii_alphanumeric() || ch == '_' { ch } else { '-' })
            .collect();
        let path = folder.join(format!("compare_{name}.svg"));
        chart.write(&path)?;
        files.push(path);
    }
    Ok(files)
}
