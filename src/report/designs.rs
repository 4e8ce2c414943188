//! Per seat design: the occupant-side vibration total value at P5, P50 and P95 of the population with
//! its ISO 2631-1 Annex C comfort reaction, and SEAT (the pelvis's a_w over the seat's) per axis.

use crate::metrics::iso2631::comfort_class;
use crate::population::percentile;
use crate::study::RunTables;
use std::collections::BTreeMap;

/// The occupant's side of the cushion (the seat input is the same for every design under a base
/// excitation, so it would rate no design against another).
pub const COMFORT_METRIC: &str = "pelvis_vibration_total_value_mps2";

/// One design's row.
pub struct DesignRow {
    pub design_point: u64,
    /// The design's seat variables (name, value), as `variants.parquet` gives them.
    pub variables: Vec<(String, f64)>,
    pub variants: usize,
    /// P5, P50 and P95 of [`COMFORT_METRIC`] (m/s²) over the design's stable variants.
    pub comfort_mps2: Option<[f64; 3]>,
    pub comfort_class: [String; 3],
    /// The population median of SEAT per axis that the run has (x, y, z), as a fraction.
    pub seat: Vec<(String, f64)>,
}

/// The rows, one per design point, in design order.
pub fn design_rows(run: &RunTables) -> anyhow::Result<Vec<DesignRow>> {
    let points = run.variant_u64("design_point")?;
    let variables: Vec<(String, Vec<Option<f64>>)> = run
        .seat_variables()
        .into_iter()
        .map(|v| {
            let values = run.variant_f64(&crate::model::seat::seat_column(&v))?;
            Ok((v, values))
        })
        .collect::<anyhow::Result<_>>()?;
    let comfort = run.metric(COMFORT_METRIC).ok();
    let seat: Vec<(String, Vec<Option<f64>>)> = ["x", "y", "z"]
        .iter()
        .filter_map(|a| run.metric(&format!("seat_transmissibility_{a}_pelvis")).ok().map(|v| (a.to_string(), v)))
        .collect();
    let mut rows_of: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
    for (i, p) in points.iter().enumerate() {
        rows_of.entry(*p).or_default().push(i);
    }
    Ok(rows_of
        .into_iter()
        .map(|(design_point, rows)| {
            let pick = |column: &[Option<f64>]| -> Vec<f64> {
                rows.iter().filter_map(|&i| column[i]).filter(|v| v.is_finite()).collect()
            };
            let comfort_mps2 = comfort
                .as_deref()
                .map(pick)
                .filter(|v| !v.is_empty())
                .map(|v| [percentile(&v, 5.0), percentile(&v, 50.0), percentile(&v, 95.0)]);
            DesignRow {
                design_point,
                variables: variables.iter().filter_map(|(n, v)| v[rows[0]].map(|x| (n.clone(), x))).collect(),
                variants: rows.len(),
                comfort_class: comfort_mps2.map_or_else(Default::default, |c| c.map(comfort_class)),
                comfort_mps2,
                seat: seat
                    .iter()
                    .filter_map(|(a, v)| {
                        let v = pick(v);
                        (!v.is_empty()).then(|| (a.clone(), percentile(&v, 50.0)))
                    })
                    .collect(),
            }
        })
        .collect())
}
