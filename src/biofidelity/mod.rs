//! `ridesweep biofidelity [REFERENCE…] --out OUT`: the occupant against the field's reference data of
//! seated humans (`references/`). For each reference the population it describes is run in its
//! condition at its magnitude on the time-domain solver, and the model's mean and spread are scored
//! against the reference's mean and range: the ISO/TS 18571 rating, whether the mean lies inside the
//! range at each frequency, and the peak. Writes `biofidelity.json`, `biofidelity.parquet`,
//! `report.md` and one plot per curve.

pub mod rating;
pub mod reference;
mod report;
pub mod simulate;

use crate::population::percentile;
use rating::Rating;
use reference::Reference;
use serde::Serialize;
use simulate::{OccupantCurve, SimulationSettings};
use std::path::{Path, PathBuf};

/// The frequency step of the uniform grid the ISO/TS 18571 rating is computed on (Hz): the standard
/// rates uniformly sampled signals; a curve's abscissa is its frequency.
pub const RATING_STEP_HZ: f64 = 0.05;

/// One curve's result.
#[derive(Clone, Debug, Serialize)]
pub struct CurveResult {
    pub id: String,
    pub quantity: String,
    pub unit: String,
    /// `train` or `holdout` (empty where the reference has no role).
    pub role: String,
    pub posture: String,
    pub surface: String,
    pub magnitude_mps2_rms: f64,
    pub subjects: Vec<String>,
    /// Occupants whose simulation went unstable (left out of the statistics).
    pub unstable: usize,
    /// The reference's frequencies and, at each, the reference and the model.
    pub freq_hz: Vec<f64>,
    pub reference_mean: Vec<f64>,
    pub reference_lower: Vec<f64>,
    pub reference_upper: Vec<f64>,
    pub model_mean: Vec<f64>,
    pub model_p5: Vec<f64>,
    pub model_p95: Vec<f64>,
    /// Whether the model's mean lies inside the reference's range (None where it gives none).
    pub inside: Vec<Option<bool>>,
    /// The share of frequencies with a range at which the mean is inside it.
    pub inside_fraction: Option<f64>,
    pub rating: Rating,
    /// (frequency in Hz, value) of the largest value.
    pub model_peak: (f64, f64),
    pub reference_peak: (f64, f64),
}

/// The model's peak resonance frequency at each magnitude of a `resonance_frequency_hz` table.
#[derive(Clone, Debug, Serialize)]
pub struct ResonanceResult {
    pub id: String,
    pub magnitude_mps2_rms: Vec<f64>,
    pub reference_hz: Vec<f64>,
    /// The median over the occupants of each one's resonance frequency (the peak of its apparent mass
    /// above 1 Hz, refined by a parabola through the peak bin and its neighbours), as the literature
    /// reports a group's resonance (Hz), per magnitude.
    pub model_hz: Vec<f64>,
    /// The peak frequency of the population's mean apparent mass (Hz), per magnitude: the mean of
    /// occupants whose resonances differ can have a flat top whose highest point jumps between them.
    pub model_mean_curve_hz: Vec<f64>,
    /// The model's peak of the mean vertical apparent mass normalised by its value at 0.5 Hz, per
    /// magnitude.
    pub model_peak_normalised: Vec<f64>,
    /// The fall of the peak frequency from the lowest to the highest magnitude (Hz, positive = falls).
    pub reference_fall_hz: f64,
    pub model_fall_hz: f64,
}

/// One row of a sine-dwell table (seed 000 Table 4): the head's first FFT peak on one axis.
#[derive(Clone, Debug, Serialize)]
pub struct DwellRow {
    pub case: String,
    pub excitation_axis: String,
    pub freq_hz: f64,
    pub amplitude_g: f64,
    /// `R` relaxed or `T` tensed (`muscle_tension` on).
    pub muscle: String,
    pub head_axis: String,
    pub reference_mps2: f64,
    /// The between-subject standard deviation over the mean.
    pub rel_sd: f64,
    /// The model's mean over its occupants.
    pub model_mps2: f64,
}

/// The model against a table of sine-dwell head peaks.
#[derive(Clone, Debug, Serialize)]
pub struct DwellResult {
    pub id: String,
    pub rows: Vec<DwellRow>,
    /// The share of rows within one between-subject standard deviation of the measured mean.
    pub within_one_sd: f64,
    /// The median of |ln(model / measured)| over the rows.
    pub median_abs_log_ratio: f64,
}

/// Everything `biofidelity` found.
#[derive(Clone, Debug, Serialize)]
pub struct Biofidelity {
    pub parameters: String,
    pub curves: Vec<CurveResult>,
    pub resonances: Vec<ResonanceResult>,
    pub dwells: Vec<DwellResult>,
    /// References read but not scored, with why (a table of peaks the command does not simulate).
    pub skipped: Vec<(String, String)>,
    pub wall_s: f64,
}

/// The references named, or every file of `references/` when none is.
pub fn load_references(paths: &[PathBuf]) -> anyhow::Result<Vec<Reference>> {
    let files = if paths.is_empty() {
        reference::reference_files(Path::new("references"))
            .map_err(|e| anyhow::anyhow!("{e} (run from the repository root, or name the reference files)"))?
    } else {
        let mut files = Vec::new();
        for p in paths {
            if p.is_dir() {
                files.extend(reference::reference_files(p).map_err(anyhow::Error::msg)?)
            } else {
                files.push(p.clone())
            }
        }
        files
    };
    let mut problems = Vec::new();
    let mut out = Vec::new();
    for f in &files {
        match reference::read_reference(f) {
            Ok(r) => out.push(r),
            Err(e) => problems.push(e),
        }
    }
    if !problems.is_empty() {
        anyhow::bail!("{}", problems.join("\n"));
    }
    if out.is_empty() {
        anyhow::bail!("no reference files found; name *.csv files in the format of references/README.md");
    }
    Ok(out)
}

/// The mean and the 5th and 95th percentiles over the occupants at each of `freqs`.
fn population_stats(curves: &[OccupantCurve], freqs: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut stats = (Vec::new(), Vec::new(), Vec::new());
    for &f in freqs {
        let v: Vec<f64> = curves.iter().map(|c| c.at(f)).collect();
        stats.0.push(v.iter().sum::<f64>() / v.len().max(1) as f64);
        stats.1.push(crate::population::percentile(&v, 5.0));
        stats.2.push(crate::population::percentile(&v, 95.0));
    }
    stats
}

/// The (frequency, value) of the largest of `values`.
fn peak(freqs: &[f64], values: &[f64]) -> (f64, f64) {
    freqs
        .iter()
        .zip(values)
        .fold((f64::NAN, f64::NEG_INFINITY), |best, (&f, &v)| if v > best.1 { (f, v) } else { best })
}

/// `values` at `freqs` resampled on the uniform rating grid over [`freqs[0]`, last].
pub fn on_grid(freqs: &[f64], values: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (lo, hi) = (freqs[0], *freqs.last().expect("a curve"));
    let n = ((hi - lo) / RATING_STEP_HZ).round() as usize + 1;
    let x: Vec<f64> = (0..n).map(|k| lo + k as f64 * RATING_STEP_HZ).collect();
    let y = x.iter().map(|&f| simulate::interpolate(freqs, values, f)).collect();
    (x, y)
}

/// Scores the model's curves of one reference.
pub fn score_curve(r: &Reference, magnitude: f64, curves: &[OccupantCurve], unstable: usize) -> CurveResult {
    let freqs: Vec<f64> = r.curve.iter().map(|p| p.freq_hz).collect();
    let reference_mean: Vec<f64> = r.curve.iter().map(|p| p.mean).collect();
    let (model_mean, model_p5, model_p95) = population_stats(curves, &freqs);
    let inside: Vec<Option<bool>> = r
        .curve
        .iter()
        .zip(&model_mean)
        .map(|(p, m)| (!p.lower.is_nan() && !p.upper.is_nan()).then_some(*m >= p.lower && *m <= p.upper))
        .collect();
    let ranged: Vec<bool> = inside.iter().flatten().copied().collect();
    let inside_fraction =
        (!ranged.is_empty()).then(|| ranged.iter().filter(|b| **b).count() as f64 / ranged.len() as f64);
    let (_, grid_reference) = on_grid(&freqs, &reference_mean);
    let (_, grid_model) = on_grid(&freqs, &model_mean);
    let (posture, surface) = simulate::condition_of(r);
    CurveResult {
        id: r.id().to_string(),
        quantity: r.key("quantity").to_string(),
        unit: r.key("unit").to_string(),
        role: r.key("role").to_string(),
        posture: posture.into(),
        surface: surface.into(),
        magnitude_mps2_rms: magnitude,
        subjects: curves.iter().map(|c| c.subject.clone()).collect(),
        unstable,
        reference_lower: r.curve.iter().map(|p| p.lower).collect(),
        reference_upper: r.curve.iter().map(|p| p.upper).collect(),
        inside,
        inside_fraction,
        rating: rating::rate(&grid_reference, &grid_model),
        model_peak: peak(&freqs, &model_mean),
        reference_peak: peak(&freqs, &reference_mean),
        freq_hz: freqs,
        reference_mean,
        model_mean,
        model_p5,
        model_p95,
    }
}

/// The model's resonance (peak) frequency of the vertical apparent mass at each magnitude of a
/// `resonance_frequency_hz` table (columns `magnitude_mps2_rms`, `freq_hz`).
fn resonances(
    r: &Reference,
    settings: &SimulationSettings,
    out: &Path,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<ResonanceResult> {
    let table = r.table.as_ref().expect("a peaks file has a table");
    let (m, f) = (
        table.column("magnitude_mps2_rms").map_err(anyhow::Error::msg)?,
        table.column("freq_hz").map_err(anyhow::Error::msg)?,
    );
    let mut result = ResonanceResult {
        id: r.id().into(),
        magnitude_mps2_rms: vec![],
        reference_hz: vec![],
        model_hz: vec![],
        model_mean_curve_hz: vec![],
        model_peak_normalised: vec![],
        reference_fall_hz: 0.0,
        model_fall_hz: 0.0,
    };
    let mut curve_reference = r.clone();
    curve_reference.header.insert("quantity".into(), "apparent_mass_z_kg".into());
    for row in &table.rows {
        let magnitude = table.number(row, m).map_err(anyhow::Error::msg)?;
        let (curves, _) = simulate::simulate(
            &curve_reference,
            magnitude,
            settings,
            &out.join(format!("{}_{magnitude}", r.id())),
            log,
        )?;
        let freqs: Vec<f64> = (0..=390).map(|k| 0.5 + 0.05 * k as f64).collect();
        let (mean, _, _) = population_stats(&curves, &freqs);
        // The resonance is looked for above 1 Hz (below it the apparent mass is the static mass).
        let above = freqs.iter().position(|f| *f >= 1.0).unwrap_or(0);
        let (f_peak, m_peak) = peak(&freqs[above..], &mean[above..]);
        result.magnitude_mps2_rms.push(magnitude);
        result.reference_hz.push(table.number(row, f).map_err(anyhow::Error::msg)?);
        let individual: Vec<f64> = curves.iter().filter_map(resonance_hz).collect();
        result.model_hz.push(if individual.is_empty() { f64::NAN } else { percentile(&individual, 50.0) });
        result.model_mean_curve_hz.push(f_peak);
        result.model_peak_normalised.push(m_peak / mean[0]);
    }
    let fall = |v: &[f64]| v.first().zip(v.last()).map_or(0.0, |(a, b)| a - b);
    result.reference_fall_hz = fall(&result.reference_hz);
    result.model_fall_hz = fall(&result.model_hz);
    Ok(result)
}

/// One occupant's resonance frequency (Hz): the highest point of its apparent mass above 1 Hz, between
/// the neighbouring bins by the vertex of the parabola through the three; None for a curve with no
/// interior peak there.
fn resonance_hz(c: &OccupantCurve) -> Option<f64> {
    let (f, v) = (&c.freq_hz, &c.value);
    let first = f.iter().position(|x| *x >= 1.0)?;
    let k = (first..v.len()).filter(|&i| v[i].is_finite()).max_by(|&a, &b| v[a].total_cmp(&v[b]))?;
    if k == 0 || k + 1 >= v.len() {
        return None;
    }
    let (h, y0, y1, y2) = ((f[k + 1] - f[k - 1]) / 2.0, v[k - 1], v[k], v[k + 1]);
    let curvature = y0 - 2.0 * y1 + y2;
    let shift = if curvature < 0.0 { (0.5 * (y0 - y2) / curvature).clamp(-0.5, 0.5) } else { 0.0 };
    Some(f[k] + shift * h)
}

/// The model's mean head peak per sine-dwell case of `r` (columns `case`, `excitation_axis`, `freq_hz`,
/// `amplitude_g`, `muscle`, `head_axis`, `value`, `rel_sd`): one run per case, its occupants' first FFT
/// peaks of head acceleration (`metrics.parquet`).
fn dwells(
    r: &Reference,
    settings: &SimulationSettings,
    out: &Path,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<DwellResult> {
    use crate::output::parquet::{column_f64, column_str, read_parquet};
    let table = r.table.as_ref().expect("a peaks file has a table");
    let col = |name: &str| table.column(name).map_err(anyhow::Error::msg);
    let (case, axis, freq, amp, muscle, head, value, sd) = (
        col("case")?,
        col("excitation_axis")?,
        col("freq_hz")?,
        col("amplitude_g")?,
        col("muscle")?,
        col("head_axis")?,
        col("value")?,
        col("rel_sd")?,
    );
    let number = |row: &crate::input::table::TableRow, c: usize| table.number(row, c).map_err(anyhow::Error::msg);
    let mut rows = Vec::new();
    let mut peaks: std::collections::BTreeMap<String, polars::prelude::DataFrame> = std::collections::BTreeMap::new();
    for row in &table.rows {
        let id = row.cells[case].clone();
        if !peaks.contains_key(&id) {
            let features: &[&str] = if row.cells[muscle] == "T" { &["muscle_tension"] } else { &[] };
            let text = simulate::dwell_sweep_text(
                r,
                &row.cells[axis],
                number(row, freq)?,
                number(row, amp)?,
                features,
                settings,
            );
            let folder = out.join(format!("{}_case_{id}", r.id()));
            simulate::run_sweep(
                &text,
                &format!("biofidelity sweep of {} case {id}", r.source),
                &folder,
                settings,
                log,
            )?;
            peaks.insert(id.clone(), read_parquet(&folder.join("metrics.parquet"))?);
        }
        let metrics = &peaks[&id];
        let status = column_str(metrics, "status")?;
        let values = column_f64(metrics, &format!("head_fft_peak_{}_mps2", row.cells[head]))?;
        let ok: Vec<f64> = values.iter().zip(&status).filter(|(_, s)| *s == "ok").filter_map(|(v, _)| *v).collect();
        rows.push(DwellRow {
            case: id,
            excitation_axis: row.cells[axis].clone(),
            freq_hz: number(row, freq)?,
            amplitude_g: number(row, amp)?,
            muscle: row.cells[muscle].clone(),
            head_axis: row.cells[head].clone(),
            reference_mps2: number(row, value)?,
            rel_sd: number(row, sd)?,
            model_mps2: if ok.is_empty() { f64::NAN } else { ok.iter().sum::<f64>() / ok.len() as f64 },
        });
    }
    let within = rows.iter().filter(|d| (d.model_mps2 - d.reference_mps2).abs() <= d.rel_sd * d.reference_mps2).count();
    let mut logs: Vec<f64> =
        rows.iter().map(|d| (d.model_mps2 / d.reference_mps2).ln().abs()).filter(|x| x.is_finite()).collect();
    logs.sort_by(f64::total_cmp);
    Ok(DwellResult {
        id: r.id().into(),
        within_one_sd: within as f64 / rows.len().max(1) as f64,
        median_abs_log_ratio: logs.get(logs.len() / 2).copied().unwrap_or(f64::NAN),
        rows,
    })
}

/// Runs every reference and writes the outputs into `out`.
pub fn biofidelity(
    references: &[Reference],
    settings: &SimulationSettings,
    out: &Path,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<Biofidelity> {
    let started = std::time::Instant::now();
    std::fs::create_dir_all(out)
        .map_err(|e| anyhow::anyhow!("{}: cannot create the output folder: {e}", out.display()))?;
    let runs = out.join("runs");
    let mut result = Biofidelity {
        parameters: settings.parameters.clone().unwrap_or_else(|| "reference occupant (seed 001 values)".into()),
        curves: vec![],
        resonances: vec![],
        dwells: vec![],
        skipped: vec![],
        wall_s: 0.0,
    };
    for r in references {
        let quantity = r.key("quantity");
        if r.is_curve() && simulate::channel_of(quantity).is_some() {
            let magnitude = r.run_magnitude_mps2();
            log(&format!(
                "{}: {} subjects, {:?}, {magnitude} m/s²",
                r.id(),
                simulate::subjects_of(r).len(),
                simulate::condition_of(r)
            ));
            let (curves, unstable) = simulate::simulate(r, magnitude, settings, &runs.join(r.id()), log)?;
            if curves.is_empty() {
                let why = format!(
                    "no occupant gave a spectrum ({unstable} unstable; a record shorter than a 10.24 s Welch segment gives none)"
                );
                result.skipped.push((r.id().into(), why));
                continue;
            }
            result.curves.push(score_curve(r, magnitude, &curves, unstable));
        } else if quantity == "head_peak_acc_mps2" && r.table.is_some() {
            result.dwells.push(dwells(r, settings, &runs, log)?);
        } else if quantity == "resonance_frequency_hz"
            && r.table.as_ref().is_some_and(|t| t.column("magnitude_mps2_rms").is_ok())
        {
            result.resonances.push(resonances(r, settings, &runs, log)?);
        } else {
            result.skipped.push((
                r.id().into(),
                format!("a {} table of {quantity}: read and checked, not simulated by this command", r.key("kind")),
            ));
        }
    }
    result.wall_s = started.elapsed().as_secs_f64();
    report::write_outputs(&result, out)?;
    Ok(result)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A base-driven single-degree-of-freedom apparent mass |1 + 2iζr| / |1 − r² + 2iζr| peaks at
    /// r = √(√(1 + 8ζ²) − 1) / (2ζ) (the closed form of its maximum); sampled at Welch-like 0.1 Hz
    /// bins, the parabola's vertex finds it to well within a bin.
    #[test]
    fn an_occupants_resonance_is_the_sdof_closed_form_between_bins() {
        let (fn_hz, zeta) = (5.17, 0.35);
        let freq_hz: Vec<f64> = (0..200).map(|k| 0.1 * k as f64).collect();
        let value = freq_hz
            .iter()
            .map(|f| {
                let r = f / fn_hz;
                ((1.0 + (2.0 * zeta * r).powi(2)) / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2))).sqrt()
            })
            .collect();
        let c = OccupantCurve { subject: "x".into(), mass_kg: 1.0, freq_hz, value };
        let exact = fn_hz * ((1.0 + 8.0 * zeta * zeta).sqrt() - 1.0).sqrt() / (2.0 * zeta);
        let found = resonance_hz(&c).unwrap();
        assert!((found - exact).abs() < 0.01, "{found} Hz against {exact} Hz");
        // The group's resonance is the median of the occupants' (of an even count, the middle two's mean).
        assert_eq!(percentile(&[3.0, 1.0, 2.0, 10.0], 50.0), 2.5);
    }
}
