//! `ridesweep iso2631 FILE`: the ISO 2631-1 evaluation of a measured acceleration record.

use crate::excitation::measured::{AXIS_COLUMNS, TimeSeries};
use crate::metrics::iso2631::{Point, PointReport, comfort_weighting, evaluate_point};
use std::path::Path;

/// Reads `path`, evaluates every axis it has at `point`, and prints the result (a table, or JSON with
/// the unit in each key).
pub fn run(path: &Path, point: Point, json: bool) -> anyhow::Result<()> {
    let series = TimeSeries::read(path)?;
    for (axis, _) in &series.axes {
        if comfort_weighting(point, *axis).is_none() {
            anyhow::bail!(
                "{}: column {}: ISO 2631-1 gives no comfort weighting for this axis at the {point:?} point; valid there: {}",
                series.source,
                AXIS_COLUMNS[*axis],
                (0..6)
                    .filter(|a| comfort_weighting(point, *a).is_some())
                    .map(|a| AXIS_COLUMNS[a])
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }
    let axes: Vec<(usize, &[f64])> = series.axes.iter().map(|(a, v)| (*a, v.as_slice())).collect();
    let report =
        evaluate_point(point, series.sample_rate_hz(), &axes).map_err(|e| anyhow::anyhow!("{}: {e}", series.source))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report_json(&series, &report))?);
    } else {
        print_report(&series, &report);
    }
    Ok(())
}

/// Translations are in m/s², rotations in rad/s²: the unit part of a key.
fn units(axis: &str) -> (&'static str, &'static str) {
    if axis.starts_with('r') { ("radps2", "radps175") } else { ("mps2", "mps175") }
}

fn report_json(series: &TimeSeries, r: &PointReport) -> serde_json::Value {
    let mut m = serde_json::Map::new();
    m.insert("file".into(), series.source.clone().into());
    m.insert("point".into(), format!("{:?}", r.point).to_lowercase().into());
    m.insert("sample_rate_hz".into(), r.sample_rate_hz.into());
    m.insert("duration_s".into(), series.duration_s().into());
    for a in &r.axes {
        let (u, uv) = units(a.axis);
        let ax = a.axis;
        m.insert(format!("weighting_{ax}"), a.weighting.name().into());
        m.insert(format!("k_{ax}"), a.k.into());
        m.insert(format!("aw_{ax}_{u}"), a.stats.rms.into());
        m.insert(format!("mtvv_{ax}_{u}"), a.stats.mtvv.into());
        m.insert(format!("vdv_{ax}_{uv}"), a.stats.vdv.into());
        m.insert(format!("peak_{ax}_{u}"), a.stats.peak.into());
        m.insert(format!("crest_factor_{ax}"), a.stats.crest_factor.into());
        m.insert(format!("mtvv_ratio_{ax}"), a.stats.mtvv_ratio.into());
        m.insert(format!("vdv_ratio_{ax}"), a.stats.vdv_ratio.into());
        m.insert(format!("additional_methods_advised_{ax}"), a.stats.additional_methods_advised().into());
        if let Some(h) = a.health_aw {
            m.insert(format!("health_aw_{ax}_mps2"), h.into());
        }
    }
    m.insert("vibration_total_value_mps2".into(), r.total_mps2.into());
    m.insert("vdv_total_mps175".into(), r.total_vdv.into());
    m.insert("comfort_class".into(), r.comfort.clone().into());
    if let Some(v) = r.msdv_z {
        m.insert("msdv_z_mps15".into(), v.into());
    }
    if let Some(v) = r.health_aw {
        m.insert("health_aw_governing_mps2".into(), v.into());
    }
    serde_json::Value::Object(m)
}

fn print_report(series: &TimeSeries, r: &PointReport) {
    println!(
        "{}: {:?} point, {:.1} s at {:.1} Hz (ISO 2631-1:1997)",
        series.source,
        r.point,
        series.duration_s(),
        r.sample_rate_hz
    );
    println!(
        "{:>4} {:>3} {:>5} {:>10} {:>10} {:>11} {:>7} {:>10} {:>10}  advised",
        "axis", "W", "k", "a_w", "MTVV", "VDV", "crest", "MTVV/a_w", "VDV ratio"
    );
    for a in &r.axes {
        let s = &a.stats;
        println!(
            "{:>4} {:>3} {:>5.2} {:>10.4} {:>10.4} {:>11.4} {:>7.2} {:>10.2} {:>10.2}  {}",
            a.axis,
            a.weighting.name(),
            a.k,
            s.rms,
            s.mtvv,
            s.vdv,
            s.crest_factor,
            s.mtvv_ratio,
            s.vdv_ratio,
            if s.additional_methods_advised() { "additional methods (§6.3)" } else { "basic method" }
        );
    }
    println!("units: a_w and MTVV in m/s² (rad/s² for rx, ry, rz), VDV in m/s^1.75 (rad/s^1.75)");
    println!("vibration total value {:.4} m/s²: {}", r.total_mps2, r.comfort);
    println!("VDV total {:.4} m/s^1.75", r.total_vdv);
    if let Some(v) = r.msdv_z {
        println!("MSDV_z {v:.4} m/s^1.5 (Wf, §9)");
    }
    if let Some(v) = r.health_aw {
        println!("health: governing a_w {v:.4} m/s² (k = 1.4 for x, y; 1 for z, §7.2.3)");
    }
}
