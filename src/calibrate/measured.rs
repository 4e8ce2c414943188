//! Measured data for calibration (docs/design.md §6), CSV with `#` comment lines:
//!
//! - `dwell_peaks`: seed 000 Table 4's form — `case, excitation_axis, frequency_hz, amplitude_g,
//!   muscle, head_axis, head_peak_acc_mps2, rel_sd` (the first FFT peak of head acceleration and its
//!   between-subject relative standard deviation);
//! - `transfer_function`: `condition_id, sensor, quantity, output_axis, freq_hz, gain, spread` (spread:
//!   the between-subject standard deviation of the gain, same unit).
//!
//! Every value must come with its spread; a file without one is refused (the fit and the parameter
//! uncertainty weigh each point by it).

use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeasuredKind {
    DwellPeaks,
    TransferFunction,
}

/// One measured value.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub condition_id: String,
    pub sensor: String,
    pub quantity: String,
    /// The response axis (x, y, z).
    pub axis: String,
    /// The frequency of the point (Hz): a transfer function's bin, or the dwell's frequency.
    pub freq_hz: f64,
    /// The measured value: a gain, or a peak acceleration (m/s²).
    pub value: f64,
    /// Its spread (same unit).
    pub spread: f64,
    /// The line of the file it was read from (1-based; 0 for points made in code).
    pub line: usize,
}

#[derive(Clone, Debug)]
pub struct Measured {
    pub kind: MeasuredKind,
    pub source: String,
    pub points: Vec<Point>,
}

/// One data line of a measured file: its fields by column name.
struct Row<'a> {
    file: &'a str,
    /// 1-based line number.
    line: usize,
    fields: &'a [&'a str],
    col: &'a dyn Fn(&str) -> usize,
    /// Numbers written with a decimal comma (a `;`-separated file).
    decimal_comma: bool,
}

impl Row<'_> {
    fn text(&self, n: &str) -> &str {
        self.fields.get((self.col)(n)).copied().unwrap_or("")
    }

    /// Column `n` as a finite number, or a problem naming the line and column (NaN then).
    fn number(&self, n: &str, problems: &mut Vec<String>) -> f64 {
        match crate::input::table::parse_number(self.text(n), self.decimal_comma) {
            Some(v) if v.is_finite() => v,
            _ => {
                problems.push(format!(
                    "{}: line {}, column {n}: \"{}\" is not a finite number",
                    self.file,
                    self.line,
                    self.text(n)
                ));
                f64::NAN
            }
        }
    }

    /// The line's point: a dwell's head peak (spread = rel_sd × value) or a transfer-function bin.
    fn point(&self, kind: MeasuredKind, problems: &mut Vec<String>) -> Point {
        match kind {
            MeasuredKind::DwellPeaks => {
                let value = self.number("head_peak_acc_mps2", problems);
                let rel = self.number("rel_sd", problems);
                Point {
                    condition_id: self.text("case").to_string(),
                    sensor: "head".into(),
                    quantity: "peak_accel".into(),
                    axis: self.text(axis_column(kind)).to_string(),
                    freq_hz: self.number("frequency_hz", problems),
                    value,
                    spread: rel * value,
                    line: self.line,
                }
            }
            MeasuredKind::TransferFunction => Point {
                condition_id: self.text("condition_id").to_string(),
                sensor: self.text("sensor").to_string(),
                quantity: self.text("quantity").to_string(),
                axis: self.text(axis_column(kind)).to_string(),
                freq_hz: self.number("freq_hz", problems),
                value: self.number("gain", problems),
                spread: self.number("spread", problems),
                line: self.line,
            },
        }
    }

    /// A spread > 0 and an axis of the kind.
    fn check(&self, point: &Point, kind: MeasuredKind, problems: &mut Vec<String>) {
        if !(point.value.is_finite() && point.value > 0.0) {
            let column = if kind == MeasuredKind::DwellPeaks { "head_peak_acc_mps2" } else { "gain" };
            problems.push(format!(
                "{}: line {}, column {column}: {} is not valid — no measurement gives it; valid: a finite value > 0",
                self.file, self.line, point.value
            ));
        }
        if point.spread.is_finite() && point.spread <= 0.0 {
            problems.push(format!(
                "{}: line {}: the spread is {} — measured data need a spread > 0 (the between-subject standard deviation)",
                self.file, self.line, point.spread
            ));
        }
        let axes: &[&str] = match kind {
            MeasuredKind::DwellPeaks => &["x", "y", "z"],
            MeasuredKind::TransferFunction => &["x", "y", "z", "roll", "pitch", "yaw"],
        };
        if !axes.contains(&point.axis.as_str()) {
            problems.push(format!(
                "{}: line {}, column {}: axis \"{}\" is not valid; valid: {}",
                self.file,
                self.line,
                axis_column(kind),
                point.axis,
                axes.join(", ")
            ));
        }
    }
}

/// The column that holds a point's axis: the head's measured axis of a dwell-peak table, the output
/// axis of a transfer-function table.
fn axis_column(kind: MeasuredKind) -> &'static str {
    match kind {
        MeasuredKind::DwellPeaks => "head_axis",
        MeasuredKind::TransferFunction => "output_axis",
    }
}

impl Measured {
    /// Reads a `.csv` or `.tsv` file (as `input::table` reads delimited text).
    pub fn load(path: &Path, kind: MeasuredKind) -> Result<Measured, String> {
        Self::from_table(&crate::input::table::Table::read(path)?, kind)
    }

    /// Parses CSV text; problems name the line and column.
    pub fn parse(file: &str, text: &str, kind: MeasuredKind) -> Result<Measured, String> {
        Self::from_table(&crate::input::table::Table::parse(file, text, false)?, kind)
    }

    fn from_table(table: &crate::input::table::Table, kind: MeasuredKind) -> Result<Measured, String> {
        let file = table.source.as_str();
        let names: Vec<&str> = table.header.iter().map(String::as_str).collect();
        let wanted: &[&str] = match kind {
            MeasuredKind::DwellPeaks => &[
                "case",
                "excitation_axis",
                "frequency_hz",
                "amplitude_g",
                "muscle",
                "head_axis",
                "head_peak_acc_mps2",
                "rel_sd",
            ],
            MeasuredKind::TransferFunction => {
                &["condition_id", "sensor", "quantity", "output_axis", "freq_hz", "gain", "spread"]
            }
        };
        let missing: Vec<&&str> = wanted.iter().filter(|w| !names.contains(w)).collect();
        if !missing.is_empty() {
            return Err(format!(
                "{file}: the header lacks {missing:?}; a {} file has the columns {}",
                if kind == MeasuredKind::DwellPeaks { "dwell_peaks" } else { "transfer_function" },
                wanted.join(", ")
            ));
        }
        let col = |n: &str| names.iter().position(|c| *c == n).expect("checked");
        let mut points = Vec::new();
        let mut problems = Vec::new();
        for r in &table.rows {
            let fields: Vec<&str> = r.cells.iter().map(String::as_str).collect();
            let row = Row { file, line: r.line, fields: &fields, col: &col, decimal_comma: table.decimal_comma };
            let point = row.point(kind, &mut problems);
            row.check(&point, kind, &mut problems);
            points.push(point);
        }
        if points.is_empty() {
            problems.push(format!("{file}: no data rows"));
        }
        if problems.is_empty() {
            Ok(Measured { kind, source: file.to_string(), points })
        } else {
            Err(problems.join("; "))
        }
    }

    /// The condition ids in order of first appearance.
    pub fn condition_ids(&self) -> Vec<String> {
        let mut ids: Vec<String> = Vec::new();
        for p in &self.points {
            if !ids.contains(&p.condition_id) {
                ids.push(p.condition_id.clone());
            }
        }
        ids
    }

    /// The points of one condition.
    pub fn of(&self, condition: &str) -> Vec<&Point> {
        self.points.iter().filter(|p| p.condition_id == condition).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dwell_peaks_read_and_a_missing_spread_is_refused() {
        let good = "# c\ncase,excitation_axis,frequency_hz,amplitude_g,muscle,head_axis,head_peak_acc_mps2,rel_sd\n1,x,5,0.2,R,x,0.985,0.24\n";
        let m = Measured::parse("t.csv", good, MeasuredKind::DwellPeaks).unwrap();
        assert_eq!(m.points[0].spread, 0.985 * 0.24);
        let bad = good.replace("0.985,0.24", "0.985,0");
        let err = Measured::parse("t.csv", &bad, MeasuredKind::DwellPeaks).unwrap_err();
        assert!(err.contains("line 3") && err.contains("need a spread > 0"), "{err}");
        let zero = good.replace("0.985,0.24", "0,0.24");
        let err = Measured::parse("t.csv", &zero, MeasuredKind::DwellPeaks).unwrap_err();
        assert!(err.contains("line 3, column head_peak_acc_mps2: 0 is not valid"), "{err}");
        let err = Measured::parse("t.csv", "condition_id,gain\n", MeasuredKind::TransferFunction).unwrap_err();
        assert!(err.contains("the header lacks"), "{err}");
    }

    #[test]
    fn a_bad_output_axis_names_its_line_and_column() {
        let text = "condition_id,sensor,quantity,output_axis,freq_hz,gain,spread\nz_hi,head,accel,q,2,1.1,0.1\n";
        let err = Measured::parse("t.csv", text, MeasuredKind::TransferFunction).unwrap_err();
        assert!(err.contains("line 2, column output_axis: axis \"q\" is not valid; valid: x, y, z, roll"), "{err}");
    }
}
