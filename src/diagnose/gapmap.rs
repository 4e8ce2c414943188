//! The gap map: for every condition × channel × one-third-octave band (or dwell frequency), the
//! standardised residual of log gain of a fitted model, its implausibility (history matching: |z̄| of
//! the band, > 3 a structural miss), and per channel the signature of the miss (peak frequency shift,
//! peak height ratio, missing or extra peaks, high-frequency asymptote). Each condition is mapped from
//! the fold that held it out (`held_out`), or else from the first fold that fitted it (`fit`).

use super::fit::ModelFit;
use super::separate::axis_words;
use super::spec::DiagnosisPlan;
use super::{Fits, channel_label, input_axes, points_of, z};
use crate::calibrate::measured::MeasuredKind;

/// One cell of the map.
#[derive(Clone, Debug, serde::Serialize)]
pub struct MapRow {
    pub model: String,
    pub fold: String,
    pub role: &'static str,
    pub condition_id: String,
    pub input_axis: String,
    pub sensor: String,
    pub quantity: String,
    pub output_axis: String,
    pub band_lo_hz: f64,
    pub band_centre_hz: f64,
    pub band_hi_hz: f64,
    pub points: usize,
    pub measured_mean: f64,
    pub simulated_mean: f64,
    /// exp(mean log residual) − 1, in per cent (negative: the model is low).
    pub error_pct: f64,
    pub z_mean: f64,
    pub implausibility: f64,
    pub max_abs_z: f64,
    pub structural: bool,
}

/// The signature of a channel's miss.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Signature {
    pub model: String,
    pub condition_id: String,
    pub channel: String,
    pub measured_peak_hz: f64,
    pub simulated_peak_hz: f64,
    /// Simulated peak over measured peak.
    pub peak_ratio: f64,
    pub measured_peaks: usize,
    pub simulated_peaks: usize,
    /// Simulated over measured at the highest frequency.
    pub asymptote_ratio: f64,
    pub words: String,
}

/// The one-third-octave band (IEC 61260 base-10: centre 10^(n/10)) that holds `f_hz`.
pub fn third_octave(f_hz: f64) -> (f64, f64, f64) {
    let n = (10.0 * f_hz.log10()).round();
    let centre = 10f64.powf(n / 10.0);
    (centre / 10f64.powf(0.05), centre, centre * 10f64.powf(0.05))
}

/// A channel's points in one band: its label, the band (low, centre, high in Hz), and per point the
/// measured value, the simulated value and z.
type BandGroup = (String, (f64, f64, f64), Vec<(f64, f64, f64)>);

/// For each condition, the fold it is mapped from and its role.
fn mapping(plan: &DiagnosisPlan) -> Vec<(usize, &'static str)> {
    (0..plan.calibration.conditions.len())
        .map(|c| match plan.folds.iter().position(|f| f.test.contains(&c)) {
            Some(f) => (f, "held_out"),
            None => (plan.folds.iter().position(|f| f.train.contains(&c)).unwrap_or(0), "fit"),
        })
        .collect()
}

/// The map's rows of one model (one fit per fold).
pub fn rows(plan: &DiagnosisPlan, model: &str, fits: &[ModelFit]) -> Vec<MapRow> {
    let threshold = plan.settings.thresholds.implausibility;
    let dwell = plan.calibration.measured.kind == MeasuredKind::DwellPeaks;
    let axes = input_axes(plan);
    let mut out: Vec<MapRow> = Vec::new();
    for (c, (f, role)) in mapping(plan).into_iter().enumerate() {
        let cond = &plan.calibration.conditions[c];
        let mut groups: Vec<BandGroup> = Vec::new();
        for (i, p) in points_of(plan, c).into_iter().enumerate() {
            let band = if dwell { (p.freq_hz, p.freq_hz, p.freq_hz) } else { third_octave(p.freq_hz) };
            let key = channel_label(p);
            let v = fits[f].values[c][i];
            let entry = (p.value, v, z(p, v));
            match groups.iter_mut().find(|g| g.0 == key && g.1 == band) {
                Some(g) => g.2.push(entry),
                None => groups.push((key, band, vec![entry])),
            }
        }
        for (key, (lo, centre, hi), entries) in groups {
            let n = entries.len() as f64;
            let z_mean = entries.iter().map(|e| e.2).sum::<f64>() / n;
            let log_ratio = entries.iter().map(|e| (e.1.max(1e-12) / e.0.max(1e-12)).ln()).sum::<f64>() / n;
            let mut parts = key.splitn(3, ' ');
            out.push(MapRow {
                model: model.to_string(),
                fold: plan.folds[f].name.clone(),
                role,
                condition_id: cond.id.clone(),
                input_axis: crate::solver::INPUT_AXES[axes[c]].to_string(),
                sensor: parts.next().unwrap_or("").to_string(),
                quantity: parts.next().unwrap_or("").to_string(),
                output_axis: parts.next().unwrap_or("").to_string(),
                band_lo_hz: lo,
                band_centre_hz: centre,
                band_hi_hz: hi,
                points: entries.len(),
                measured_mean: entries.iter().map(|e| e.0).sum::<f64>() / n,
                simulated_mean: entries.iter().map(|e| e.1).sum::<f64>() / n,
                error_pct: 100.0 * (log_ratio.exp() - 1.0),
                z_mean,
                implausibility: z_mean.abs(),
                max_abs_z: entries.iter().map(|e| e.2.abs()).fold(0.0, f64::max),
                structural: z_mean.abs() > threshold,
            });
        }
    }
    out
}

/// A cell in words: "head accel x, 3.2–4.0 Hz, under fore-aft input (condition c2, held out): 38 %
/// low, implausibility 6.1".
pub fn words(r: &MapRow) -> String {
    let axis = crate::solver::INPUT_AXES.iter().position(|a| *a == r.input_axis).unwrap_or(2);
    let band = if r.band_lo_hz == r.band_hi_hz {
        format!("{:.3} Hz", r.band_centre_hz)
    } else {
        format!("{:.2}–{:.2} Hz", r.band_lo_hz, r.band_hi_hz)
    };
    format!(
        "{} {} {}, {band}, under {} input (condition {}, {}): {:.0} % {}, implausibility {:.1}",
        r.sensor,
        r.quantity,
        r.output_axis,
        axis_words(axis),
        r.condition_id,
        r.role.replace('_', " "),
        r.error_pct.abs(),
        if r.error_pct < 0.0 { "low" } else { "high" },
        r.implausibility
    )
}

/// The base model's `n` largest misses in words, largest first.
pub fn largest_misses(plan: &DiagnosisPlan, fits: &Fits, n: usize) -> Vec<String> {
    let mut rows = rows(plan, "base", &fits.base);
    rows.sort_by(|a, b| b.implausibility.total_cmp(&a.implausibility));
    rows.iter().take(n).map(words).collect()
}

/// Local maxima standing out by 10 % over the lower of their neighbourhoods' minima.
fn peaks(values: &[f64]) -> Vec<usize> {
    (1..values.len().saturating_sub(1))
        .filter(|&i| values[i] >= values[i - 1] && values[i] > values[i + 1])
        .filter(|&i| {
            let left = values[..i].iter().copied().fold(f64::INFINITY, f64::min);
            let right = values[i + 1..].iter().copied().fold(f64::INFINITY, f64::min);
            values[i] > 1.1 * left.max(right)
        })
        .collect()
}

/// The signature of every channel with at least six points, for one model.
pub fn signatures(plan: &DiagnosisPlan, model: &str, fits: &[ModelFit]) -> Vec<Signature> {
    let mut out = Vec::new();
    for (c, (f, _)) in mapping(plan).into_iter().enumerate() {
        let pts = points_of(plan, c);
        let mut channels: Vec<String> = pts.iter().map(|p| channel_label(p)).collect();
        channels.dedup();
        for ch in channels {
            let mut series: Vec<(f64, f64, f64)> = pts
                .iter()
                .enumerate()
                .filter(|(_, p)| channel_label(p) == ch)
                .map(|(i, p)| (p.freq_hz, p.value, fits[f].values[c][i]))
                .collect();
            if series.len() < 6 || series.iter().any(|s| !s.2.is_finite()) {
                continue;
            }
            series.sort_by(|a, b| a.0.total_cmp(&b.0));
            let m: Vec<f64> = series.iter().map(|s| s.1).collect();
            let s: Vec<f64> = series.iter().map(|s| s.2).collect();
            let argmax = |v: &[f64]| (0..v.len()).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap_or(0);
            let (im, is) = (argmax(&m), argmax(&s));
            let sig = Signature {
                model: model.to_string(),
                condition_id: plan.calibration.conditions[c].id.clone(),
                channel: ch.clone(),
                measured_peak_hz: series[im].0,
                simulated_peak_hz: series[is].0,
                peak_ratio: s[is] / m[im],
                measured_peaks: peaks(&m).len(),
                simulated_peaks: peaks(&s).len(),
                asymptote_ratio: s[s.len() - 1] / m[m.len() - 1],
                words: String::new(),
            };
            out.push(Signature { words: signature_words(&sig), ..sig });
        }
    }
    out
}

fn signature_words(s: &Signature) -> String {
    let mut parts = vec![format!(
        "peak at {:.2} Hz against {:.2} Hz measured ({:+.0} %), {:.0} % of its height",
        s.simulated_peak_hz,
        s.measured_peak_hz,
        100.0 * (s.simulated_peak_hz / s.measured_peak_hz - 1.0),
        100.0 * s.peak_ratio
    )];
    if s.simulated_peaks < s.measured_peaks {
        parts.push(format!("{} peak(s) missing", s.measured_peaks - s.simulated_peaks));
    } else if s.simulated_peaks > s.measured_peaks {
        parts.push(format!("{} extra peak(s)", s.simulated_peaks - s.measured_peaks));
    }
    if (s.asymptote_ratio.ln()).abs() > 0.2 {
        parts.push(format!("high-frequency asymptote {:.0} % of the measured", 100.0 * s.asymptote_ratio));
    }
    format!("condition {}, {}: {}", s.condition_id, s.channel, parts.join("; "))
}
