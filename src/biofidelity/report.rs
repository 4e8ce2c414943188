//! The outputs of `biofidelity`: `biofidelity.json` (everything), `biofidelity.parquet` (one row per
//! curve and frequency), `report.md` (the table of ratings) and one SVG per curve (the model's P5–P95
//! band and mean over the reference's mean and range).

use super::{Biofidelity, CurveResult};
use crate::output::parquet::{ColumnData, write_parquet};
use crate::plot::{Chart, Layer, PALETTE};
use std::fmt::Write;
use std::path::Path;

fn table_rows(b: &Biofidelity) -> Vec<(&CurveResult, usize)> {
    b.curves.iter().flat_map(|c| (0..c.freq_hz.len()).map(move |k| (c, k))).collect()
}

fn write_table(b: &Biofidelity, path: &Path) -> anyhow::Result<()> {
    let rows = table_rows(b);
    let s = |f: &dyn Fn(&CurveResult, usize) -> String| ColumnData::Str(rows.iter().map(|(c, k)| f(c, *k)).collect());
    let x = |f: &dyn Fn(&CurveResult, usize) -> f64| ColumnData::F64(rows.iter().map(|(c, k)| f(c, *k)).collect());
    let nan_none = |v: f64| (!v.is_nan()).then_some(v);
    let o = |f: &dyn Fn(&CurveResult, usize) -> f64| {
        ColumnData::OptF64(rows.iter().map(|(c, k)| nan_none(f(c, *k))).collect())
    };
    write_parquet(
        path,
        vec![
            ("reference", s(&|c, _| c.id.clone())),
            ("quantity", s(&|c, _| c.quantity.clone())),
            ("unit", s(&|c, _| c.unit.clone())),
            ("role", s(&|c, _| c.role.clone())),
            ("freq_hz", x(&|c, k| c.freq_hz[k])),
            ("reference_mean", x(&|c, k| c.reference_mean[k])),
            ("reference_lower", o(&|c, k| c.reference_lower[k])),
            ("reference_upper", o(&|c, k| c.reference_upper[k])),
            ("model_mean", x(&|c, k| c.model_mean[k])),
            ("model_p5", x(&|c, k| c.model_p5[k])),
            ("model_p95", x(&|c, k| c.model_p95[k])),
            ("inside_range", s(&|c, k| c.inside[k].map_or("no range".into(), |b| b.to_string()))),
            ("rating", x(&|c, _| c.rating.overall)),
        ],
    )
}

fn plot(c: &CurveResult, path: &Path) -> anyhow::Result<()> {
    let mut chart = Chart::new(
        &format!("{} ({}, {}, {} m/s²)", c.id, c.posture, c.surface, c.magnitude_mps2_rms),
        "frequency (Hz)",
        &format!("{} ({})", c.quantity, c.unit),
    );
    chart.x_log = true;
    let ranged: Vec<usize> =
        (0..c.freq_hz.len()).filter(|&k| !c.reference_lower[k].is_nan() && !c.reference_upper[k].is_nan()).collect();
    if !ranged.is_empty() {
        chart.layers.push(Layer::Band {
            x: ranged.iter().map(|&k| c.freq_hz[k]).collect(),
            lower: ranged.iter().map(|&k| c.reference_lower[k]).collect(),
            upper: ranged.iter().map(|&k| c.reference_upper[k]).collect(),
            colour: "#999999".into(),
            label: "reference range".into(),
        });
    }
    chart.layers.push(Layer::Band {
        x: c.freq_hz.clone(),
        lower: c.model_p5.clone(),
        upper: c.model_p95.clone(),
        colour: PALETTE[0].into(),
        label: format!("model P5–P95 (n = {})", c.subjects.len()),
    });
    let line = |v: &[f64], colour: &str, label: &str, dashed: bool| Layer::Line {
        points: c.freq_hz.iter().copied().zip(v.iter().copied()).collect(),
        colour: colour.into(),
        label: label.into(),
        dashed,
    };
    chart.layers.push(line(&c.reference_mean, PALETTE[6], "reference mean", true));
    chart.layers.push(line(&c.model_mean, PALETTE[0], "model mean", false));
    chart.write(path)
}

fn markdown(b: &Biofidelity) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Biofidelity\n\nParameters: {}. {:.0} s.\n", b.parameters, b.wall_s);
    let _ = writeln!(
        s,
        "| reference | role | condition | n | corridor | phase | magnitude | slope | rating | grade | mean inside range | peak model (Hz, value) | peak reference |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for c in &b.curves {
        let r = &c.rating;
        let _ = writeln!(
            s,
            "| {} | {} | {}, {}, {} m/s² | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {} | {:.2}, {:.3} | {:.2}, {:.3} |",
            c.id,
            if c.role.is_empty() { "–" } else { &c.role },
            c.posture,
            c.surface,
            c.magnitude_mps2_rms,
            c.subjects.len(),
            r.corridor,
            r.phase,
            r.magnitude,
            r.slope,
            r.overall,
            r.grade,
            c.inside_fraction.map_or("no range given".into(), |f| format!("{:.0} %", 100.0 * f)),
            c.model_peak.0,
            c.model_peak.1,
            c.reference_peak.0,
            c.reference_peak.1,
        );
    }
    resonance_table(&mut s, b);
    dwell_tables(&mut s, b);
    for (id, why) in &b.skipped {
        let _ = writeln!(s, "\n- {id}: {why}");
    }
    s
}

/// The resonance tables' rows (peak frequencies per magnitude), if any.
fn resonance_table(s: &mut String, b: &Biofidelity) {
    if !b.resonances.is_empty() {
        let _ = writeln!(
            s,
            "\n| reference | magnitudes (m/s²) | reference peak (Hz) | model peak (Hz) | model peak of normalised apparent mass | fall reference / model (Hz) |\n|---|---|---|---|---|---|"
        );
        for r in &b.resonances {
            let list = |v: &[f64]| v.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join(", ");
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {:.2} / {:.2} |",
                r.id,
                list(&r.magnitude_mps2_rms),
                list(&r.reference_hz),
                list(&r.model_hz),
                list(&r.model_peak_normalised),
                r.reference_fall_hz,
                r.model_fall_hz
            );
        }
    }
}

/// One table per sine-dwell reference: each row's measured and model head peaks.
fn dwell_tables(s: &mut String, b: &Biofidelity) {
    for d in &b.dwells {
        let _ = writeln!(
            s,
            "\n{}: {:.0} % of the rows within one between-subject standard deviation; median |ln(model/measured)| {:.2}\n\n| case | excitation | muscle | head axis | measured (m/s²) | rel. sd | model (m/s²) |\n|---|---|---|---|---|---|---|",
            d.id,
            100.0 * d.within_one_sd,
            d.median_abs_log_ratio
        );
        for r in &d.rows {
            let _ = writeln!(
                s,
                "| {} | {} {} Hz {} g | {} | {} | {:.3} | {:.2} | {:.3} |",
                r.case,
                r.excitation_axis,
                r.freq_hz,
                r.amplitude_g,
                r.muscle,
                r.head_axis,
                r.reference_mps2,
                r.rel_sd,
                r.model_mps2
            );
        }
    }
}

/// The ratings' inputs and scores in the form `scripts/iso18571_check.py` reads (`{"cases": [{name, x,
/// reference, model, expected}]}`), so that an independent implementation can check every score.
fn rating_cases(b: &Biofidelity) -> serde_json::Value {
    let cases: Vec<serde_json::Value> = b
        .curves
        .iter()
        .map(|c| {
            let (x, reference) = super::on_grid(&c.freq_hz, &c.reference_mean);
            let (_, model) = super::on_grid(&c.freq_hz, &c.model_mean);
            let r = &c.rating;
            serde_json::json!({
                "name": c.id,
                "x": x,
                "reference": reference,
                "model": model,
                "expected": {"corridor": r.corridor, "phase": r.phase, "magnitude": r.magnitude, "slope": r.slope, "overall": r.overall},
            })
        })
        .collect();
    serde_json::json!({ "cases": cases })
}

/// Writes every output of `b` into `out`.
pub fn write_outputs(b: &Biofidelity, out: &Path) -> anyhow::Result<()> {
    let json = serde_json::to_string_pretty(b)?;
    crate::output::atomic::write_atomically(&out.join("biofidelity.json"), json.as_bytes())?;
    write_table(b, &out.join("biofidelity.parquet"))?;
    let cases = serde_json::to_string(&rating_cases(b))?;
    crate::output::atomic::write_atomically(&out.join("rating_cases.json"), cases.as_bytes())?;
    crate::output::atomic::write_atomically(&out.join("report.md"), markdown(b).as_bytes())?;
    let plots = out.join("plots");
    std::fs::create_dir_all(&plots)?;
    for c in &b.curves {
        plot(c, &plots.join(format!("{}.svg", c.id)))?;
    }
    Ok(())
}
