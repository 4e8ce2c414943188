//! ANSUR II (US Army Anthropometric Survey, 2012) public files: stature, body mass and sitting height
//! per subject, and the statistics a population is sampled from — the mean and covariance of
//! (stature, ln mass, sitting height), the log making mass log-normal (its right skew).
//!
//! Units in the raw files: millimetres, and `weightkg` in tenths of a kilogram (855 = 85.5 kg); the male
//! file is Latin-1 encoded. See `data/README.md`.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// One surveyed subject in SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnsurSubject {
    pub stature_m: f64,
    pub mass_kg: f64,
    pub sitting_height_m: f64,
}

/// Reads an ANSUR II file (`ANSUR_II_MALE_Public.csv` or `ANSUR_II_FEMALE_Public.csv`); rows with a
/// missing or non-positive value are refused with the file, line and column.
pub fn read_ansur(path: &Path) -> anyhow::Result<Vec<AnsurSubject>> {
    // The survey files are Latin-1; the reader takes bytes that are not UTF-8 as Latin-1.
    let table = crate::input::table::Table::read(path).map_err(anyhow::Error::msg)?;
    let column =
        |name: &str| table.column(name).map_err(|e| anyhow::anyhow!("{e} (need stature, weightkg, sittingheight)"));
    let (stature, weight, sitting) = (column("stature")?, column("weightkg")?, column("sittingheight")?);
    let mut out = Vec::new();
    for row in &table.rows {
        let get = |k: usize, name: &str| -> anyhow::Result<f64> {
            table.number(row, k).ok().filter(|v| v.is_finite() && *v > 0.0).ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: line {}, column {name}: missing or not a positive number",
                    path.display(),
                    row.line
                )
            })
        };
        out.push(AnsurSubject {
            stature_m: get(stature, "stature")? / 1000.0,
            mass_kg: get(weight, "weightkg")? / 10.0,
            sitting_height_m: get(sitting, "sittingheight")? / 1000.0,
        });
    }
    Ok(out)
}

pub use crate::math::sampling::percentile;

/// Mean and covariance of (stature m, ln mass, sitting height m), and the sample size.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyStatistics {
    pub subjects: usize,
    /// Means of stature (m), ln(mass / kg) and sitting height (m).
    pub mean: [f64; 3],
    /// Covariance (unbiased, n − 1) in the same order.
    pub covariance: [[f64; 3]; 3],
}

impl BodyStatistics {
    pub fn from_subjects(subjects: &[AnsurSubject]) -> BodyStatistics {
        let rows: Vec<[f64; 3]> = subjects.iter().map(|s| [s.stature_m, s.mass_kg.ln(), s.sitting_height_m]).collect();
        let n = rows.len() as f64;
        let mean: [f64; 3] = std::array::from_fn(|k| rows.iter().map(|r| r[k]).sum::<f64>() / n);
        let covariance = std::array::from_fn(|i| {
            std::array::from_fn(|j| rows.iter().map(|r| (r[i] - mean[i]) * (r[j] - mean[j])).sum::<f64>() / (n - 1.0))
        });
        BodyStatistics { subjects: rows.len(), mean, covariance }
    }
}
