//! The report's own charts of population bands from the spectra (Welch H1, the time-domain solver):
//! the seat-pan apparent mass by sex, and the head's vertical transmissibility of the variants in ISO
//! 5982:2001's condition (posture `erect_no_backrest` on a rigid seat) beside the standard's idealised
//! curve (`references/iso5982_2001_seated_z_transmissibility.csv`, compiled in).

use super::Figure;
use crate::biofidelity::reference::parse_reference;
use crate::plot::{Chart, Layer, PALETTE, PopulationCurve};
use crate::study::RunTables;
use crate::sweep::batch_tables::SpectraColumns;
use std::collections::{BTreeMap, BTreeSet};

const ISO5982: (&str, &str) = (
    "references/iso5982_2001_seated_z_transmissibility.csv",
    include_str!("../../references/iso5982_2001_seated_z_transmissibility.csv"),
);

/// frequency (mHz) → gains, per group, of the spectra rows `group_of` places in a group.
type Grouped = BTreeMap<String, BTreeMap<i64, Vec<f64>>>;

/// The Welch H1 gains of the rows that `group_of` names a group for, over every spectra table of the run.
fn grouped(run: &RunTables, group_of: &dyn Fn(&SpectraColumns, usize) -> Option<String>) -> anyhow::Result<Grouped> {
    let mut groups = Grouped::new();
    for path in &run.spectra {
        SpectraColumns::scan(path, &mut |sp| {
            for i in (0..sp.len()).filter(|&i| sp.method[i] == "welch_h1") {
                if let (Some(group), Some(f), Some(g)) = (group_of(sp, i), sp.freq_hz[i], sp.gain[i]) {
                    groups.entry(group).or_default().entry((f * 1000.0).round() as i64).or_default().push(g);
                }
            }
            Ok(())
        })?;
    }
    Ok(groups)
}

/// A group's P5–P95 band and P50 on `chart`.
fn push_band(chart: &mut Chart, label: &str, by_mhz: &BTreeMap<i64, Vec<f64>>, colour: &str) {
    let mut curve = PopulationCurve {
        by_mhz,
        colour,
        band_label: format!("{label} P5–P95"),
        line_label: String::new(),
        dashed: false,
        band_from: 2,
    };
    curve.line_label = format!("{label} P50 (n = {})", curve.members());
    chart.push_population(curve);
}

/// The report's band charts the run has: the apparent mass by sex where the run has a vertical
/// excitation, and the ISO 5982 comparison where a variant sits in its condition.
pub fn figures(run: &RunTables) -> anyhow::Result<Vec<Figure>> {
    let sexes: BTreeMap<u64, String> = run.ids.iter().copied().zip(run.variant_str("sex")?).collect();
    let (postures, surfaces) = (run.variant_str("posture")?, run.variant_str("seat_surface")?);
    let in_condition: BTreeSet<u64> = (0..run.ids.len())
        .filter(|&i| postures[i] == "erect_no_backrest" && surfaces[i] == "rigid")
        .map(|i| run.ids[i])
        .collect();
    // One scan of the spectra for both charts: the apparent mass by sex (`am <sex>`) and the head's
    // vertical transmissibility in ISO 5982's condition (`iso`).
    let groups = grouped(run, &|sp, i| {
        let vertical = sp.input_axis[i] == "z" && sp.output_axis[i] == "z";
        if vertical && sp.sensor[i] == "seat_pan" && sp.quantity[i] == "apparent_mass" {
            sexes.get(&sp.variant_id[i]).map(|sex| format!("am {sex}"))
        } else if sp.is_head_transmissibility(i) && vertical && in_condition.contains(&sp.variant_id[i]) {
            Some("iso".to_string())
        } else {
            None
        }
    })?;
    let by_sex: Grouped = groups
        .iter()
        .filter_map(|(g, by_f)| g.strip_prefix("am ").map(|sex| (sex.to_string(), by_f.clone())))
        .collect();
    Ok(groups.get("iso").map(iso5982).transpose()?.into_iter().chain(apparent_mass(&by_sex)).collect())
}

/// The seat pan's vertical apparent mass by sex.
fn apparent_mass(groups: &Grouped) -> Option<Figure> {
    if groups.is_empty() {
        return None;
    }
    let mut chart = Chart::new("Seat-pan apparent mass z/z by sex (Welch H1)", "frequency (Hz)", "apparent mass (kg)");
    chart.x_log = true;
    for (k, (sex, by_f)) in groups.iter().enumerate() {
        push_band(&mut chart, sex, by_f, PALETTE[k % PALETTE.len()]);
    }
    Some(Figure {
        id: "bands__apparent_mass_seat_pan_z_by_sex".into(),
        caption: "The seat pan's vertical apparent mass (force over the seat's acceleration) by sex: each group's P5–P95 band and P50".into(),
        svg: chart.to_svg(),
    })
}

/// The head's vertical transmissibility of the variants in ISO 5982:2001's condition against the
/// standard.
fn iso5982(by_f: &BTreeMap<i64, Vec<f64>>) -> anyhow::Result<Figure> {
    let n = by_f.values().map(Vec::len).max().unwrap_or(0);
    let reference = parse_reference(ISO5982.0, ISO5982.1).map_err(anyhow::Error::msg)?;
    let mut chart = Chart::new(
        "Head transmissibility z/z, rigid seat, no backrest, against ISO 5982:2001",
        "frequency (Hz)",
        "head accel z / seat accel z",
    );
    chart.x_log = true;
    push_band(&mut chart, "model", by_f, PALETTE[0]);
    let ranged: Vec<_> = reference.curve.iter().filter(|c| c.lower.is_finite() && c.upper.is_finite()).collect();
    if !ranged.is_empty() {
        chart.layers.push(Layer::Band {
            x: ranged.iter().map(|c| c.freq_hz).collect(),
            lower: ranged.iter().map(|c| c.lower).collect(),
            upper: ranged.iter().map(|c| c.upper).collect(),
            colour: PALETTE[1].into(),
            label: "ISO 5982:2001 range".into(),
        });
    }
    chart.layers.push(Layer::Line {
        points: reference.curve.iter().map(|c| (c.freq_hz, c.mean)).collect(),
        colour: PALETTE[1].into(),
        label: "ISO 5982:2001 mean".into(),
        dashed: true,
    });
    Ok(Figure {
        id: "bands__iso5982_2001_head_z".into(),
        caption: format!(
            "The {n} variant(s) in ISO 5982:2001's condition (erect_no_backrest, rigid seat) against the standard's idealised seated transmissibility ({}, {})",
            reference.key("venue"),
            reference.key("location")
        ),
        svg: chart.to_svg(),
    })
}
