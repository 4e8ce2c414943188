//! Measured time series from CSV or Parquet: `time_s` plus any of the six seat axes
//! (`x_mps2`, `y_mps2`, `z_mps2`, `rx_radps2`, `ry_radps2`, `rz_radps2`), checked row by row, and
//! resampled to the solver rate.
//!
//! A file is refused, naming the row and the column, when a value is missing or not finite, when time
//! does not increase, or when the sampling is not uniform (a step more than 1 % off the median step: a
//! gap or a jitter that an evaluation at one sample rate would misread).

use std::path::Path;

/// The accepted acceleration columns, in axis order (0–2 translations, 3–5 rotations).
pub const AXIS_COLUMNS: [&str; 6] = ["x_mps2", "y_mps2", "z_mps2", "rx_radps2", "ry_radps2", "rz_radps2"];
/// Translational columns in g, read as the first three axes (times [`STANDARD_GRAVITY_MPS2`]):
/// accelerometers and spreadsheets often record in g.
pub const G_COLUMNS: [&str; 3] = ["x_g", "y_g", "z_g"];
/// Standard acceleration of gravity (m/s²), ISO 80000-3 (the CGPM's g_n).
pub const STANDARD_GRAVITY_MPS2: f64 = 9.806_65;
/// The time column (s).
pub const TIME_COLUMN: &str = "time_s";
/// Largest tolerated deviation of one time step from the median step (fraction).
pub const STEP_TOLERANCE: f64 = 0.01;

/// A uniformly sampled record of seat-axis accelerations.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeSeries {
    /// Where the record came from (for messages).
    pub source: String,
    pub time_s: Vec<f64>,
    /// (axis index into [`AXIS_COLUMNS`], samples), in the file's column order.
    pub axes: Vec<(usize, Vec<f64>)>,
}

/// Where a row sits in its file, for messages: CSV line numbers count the header as line 1; Parquet
/// rows count from 1.
#[derive(Clone, Copy)]
enum RowNaming {
    CsvLine,
    ParquetRow,
}

impl RowNaming {
    fn name(self, rows: &[usize], i: usize) -> String {
        match self {
            RowNaming::CsvLine => format!("line {}", rows[i]),
            RowNaming::ParquetRow => format!("row {}", rows[i]),
        }
    }
}

impl TimeSeries {
    /// Reads a `.csv`, `.tsv` or `.parquet` file (delimited text as `input::table` reads it).
    pub fn read(path: &Path) -> anyhow::Result<TimeSeries> {
        let source = path.display().to_string();
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("csv" | "tsv" | "txt") => {
                let table = crate::input::table::Table::read(path).map_err(anyhow::Error::msg)?;
                Self::from_table(&table).map_err(anyhow::Error::msg)
            }
            Some("parquet") => Self::read_parquet(&source, path),
            _ => {
                anyhow::bail!("{source}: unknown file type; valid: .csv, .tsv or .parquet with a {TIME_COLUMN} column")
            }
        }
    }

    /// Parses CSV text with a header row; lines starting with `#` are comments.
    pub fn parse_csv(source: &str, text: &str) -> Result<TimeSeries, String> {
        Self::from_table(&crate::input::table::Table::parse(source, text, false)?)
    }

    fn from_table(table: &crate::input::table::Table) -> Result<TimeSeries, String> {
        let mut columns: Vec<Vec<f64>> = vec![Vec::with_capacity(table.rows.len()); table.header.len()];
        for row in &table.rows {
            for (c, column) in columns.iter_mut().enumerate() {
                column.push(table.number(row, c)?);
            }
        }
        let rows: Vec<usize> = table.rows.iter().map(|r| r.line).collect();
        Self::assemble(&table.source, &table.header, columns, &rows, RowNaming::CsvLine)
    }

    fn read_parquet(source: &str, path: &Path) -> anyhow::Result<TimeSeries> {
        let frame = crate::input::parquet::read_parquet(path)?;
        let mut names = Vec::new();
        let mut columns = Vec::new();
        for column in frame.columns() {
            let name = column.name().to_string();
            let cast = column.cast(&polars::prelude::DataType::Float64).map_err(|e| {
                anyhow::anyhow!("{source}: column {name} is of type {}, not numeric: {e}", column.dtype())
            })?;
            let values = cast.f64().map_err(|e| anyhow::anyhow!("{source}: column {name}: {e}"))?;
            columns.push(values.iter().map(|v| v.unwrap_or(f64::NAN)).collect());
            names.push(name);
        }
        let rows: Vec<usize> = (1..=frame.height()).collect();
        Self::assemble(source, &names, columns, &rows, RowNaming::ParquetRow).map_err(anyhow::Error::msg)
    }

    fn assemble(
        source: &str,
        names: &[String],
        mut columns: Vec<Vec<f64>>,
        rows: &[usize],
        naming: RowNaming,
    ) -> Result<TimeSeries, String> {
        let valid = || format!("{TIME_COLUMN}, {}, or {} in g", AXIS_COLUMNS.join(", "), G_COLUMNS.join(", "));
        let mut time_index = None;
        let mut axes = Vec::new();
        for (c, name) in names.iter().enumerate() {
            if name == TIME_COLUMN {
                time_index = Some(c);
            } else if let Some(axis) = AXIS_COLUMNS.iter().position(|a| a == name) {
                if axes.iter().any(|(a, _)| *a == axis) {
                    return Err(format!("{source}: column {name} appears twice (or with its axis in g)"));
                }
                axes.push((axis, c));
            } else if let Some(axis) = G_COLUMNS.iter().position(|a| a == name) {
                if axes.iter().any(|(a, _)| *a == axis) {
                    return Err(format!("{source}: column {name}: its axis is given twice (in g and in m/s²)"));
                }
                columns[c].iter_mut().for_each(|v| *v *= STANDARD_GRAVITY_MPS2);
                axes.push((axis, c));
            } else {
                return Err(format!("{source}: column \"{name}\" is not known; valid: {}", valid()));
            }
        }
        let time_index =
            time_index.ok_or_else(|| format!("{source}: no {TIME_COLUMN} column; the header needs {}", valid()))?;
        if axes.is_empty() {
            return Err(format!("{source}: no acceleration column; valid: {}", valid()));
        }
        if rows.len() < 2 {
            return Err(format!("{source}: {} data row(s); a record needs at least 2", rows.len()));
        }
        for (c, name) in names.iter().enumerate() {
            if let Some(i) = columns[c].iter().position(|v| !v.is_finite()) {
                return Err(format!(
                    "{source}: {}, column {name}: the value is missing or not finite",
                    naming.name(rows, i)
                ));
            }
        }
        let time = std::mem::take(&mut columns[time_index]);
        if let Some(i) = (1..time.len()).find(|&i| time[i] <= time[i - 1]) {
            return Err(format!(
                "{source}: {}, column {TIME_COLUMN}: time {} s does not increase (previous {} s); valid: strictly increasing",
                naming.name(rows, i),
                time[i],
                time[i - 1]
            ));
        }
        let mut steps: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
        steps.sort_by(f64::total_cmp);
        let median = steps[steps.len() / 2];
        if let Some(i) = (1..time.len()).find(|&i| ((time[i] - time[i - 1]) - median).abs() > STEP_TOLERANCE * median) {
            return Err(format!(
                "{source}: {}, column {TIME_COLUMN}: a step of {:.6} s where the record steps by {median:.6} s (a gap or jitter over 1 %); valid: uniform sampling",
                naming.name(rows, i),
                time[i] - time[i - 1]
            ));
        }
        let axes = axes.into_iter().map(|(axis, c)| (axis, std::mem::take(&mut columns[c]))).collect();
        Ok(TimeSeries { source: source.to_string(), time_s: time, axes })
    }

    /// The record's sample rate from its mean step (Hz).
    pub fn sample_rate_hz(&self) -> f64 {
        let n = self.time_s.len();
        (n - 1) as f64 / (self.time_s[n - 1] - self.time_s[0])
    }

    pub fn duration_s(&self) -> f64 {
        self.time_s[self.time_s.len() - 1] - self.time_s[0]
    }

    /// The samples of one axis, if the file has it.
    pub fn axis(&self, axis: usize) -> Option<&[f64]> {
        self.axes.iter().find(|(a, _)| *a == axis).map(|(_, v)| v.as_slice())
    }

    /// Resamples every axis to `rate_hz`, starting at the record's first time. When the new rate is
    /// lower, a 4th-order Butterworth low-pass at 0.4 × the new rate, run forward and backward (zero
    /// phase, 8th-order attenuation: −48 dB per octave), removes what would alias; then cubic
    /// (Catmull–Rom) interpolation reads the signal at the new instants.
    pub fn resample(&self, rate_hz: f64) -> TimeSeries {
        let source_rate = self.sample_rate_hz();
        let n_out = (self.duration_s() * rate_hz).floor() as usize + 1;
        let t0 = self.time_s[0];
        let axes = self
            .axes
            .iter()
            .map(|(axis, x)| {
                let filtered = if rate_hz < source_rate {
                    zero_phase_butterworth4(x, 0.4 * rate_hz, source_rate)
                } else {
                    x.clone()
                };
                let y = (0..n_out).map(|i| catmull_rom(&filtered, i as f64 / rate_hz * source_rate)).collect();
                (*axis, y)
            })
            .collect();
        TimeSeries { source: self.source.clone(), time_s: (0..n_out).map(|i| t0 + i as f64 / rate_hz).collect(), axes }
    }
}

/// A measured seat motion as an excitation: the file's axes, resampled to the solver rate. Rotations are
/// integrated (trapezoidal, from rest) to the rates and angles the solver needs.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasuredExcitation {
    /// CSV or Parquet file, relative to the sweep file's folder.
    pub file: String,
    /// Rest before the record starts (s), so the occupant is settled when it begins.
    #[serde(default)]
    pub settling_s: f64,
    /// The record, once read (by [`MeasuredExcitation::load`]).
    #[serde(skip)]
    pub record: Option<TimeSeries>,
}

impl MeasuredExcitation {
    /// Reads the file (relative to `base_dir`).
    pub fn load(&mut self, base_dir: &Path) -> anyhow::Result<()> {
        self.record = Some(TimeSeries::read(&base_dir.join(&self.file))?);
        Ok(())
    }

    pub fn validate(&self, time_step_s: f64) -> Result<(), String> {
        let record = self.record.as_ref().ok_or_else(|| format!("file = \"{}\" was not read", self.file))?;
        if record.sample_rate_hz() * time_step_s < 0.999 {
            // Upsampling is allowed (the solver rate is usually the higher one); say what it means.
            let nyquist = 0.5 * record.sample_rate_hz();
            if nyquist < 20.0 {
                return Err(format!(
                    "{}: sampled at {:.1} Hz, so it holds nothing above {nyquist:.1} Hz; record at ≥ 40 Hz",
                    record.source,
                    record.sample_rate_hz()
                ));
            }
        }
        super::check_durations(&[("settling_s", self.settling_s, false)])
    }

    pub fn total_duration_s(&self) -> f64 {
        self.settling_s + self.record.as_ref().map_or(0.0, TimeSeries::duration_s)
    }

    pub fn sample(&self, time_step_s: f64) -> super::SampledMotion {
        let record = self.record.as_ref().expect("validated: the record was read").resample(1.0 / time_step_s);
        let lead = (self.settling_s / time_step_s).round() as usize;
        let mut motion: Option<super::SampledMotion> = None;
        for (axis, samples) in &record.axes {
            let mut accel = vec![0.0; lead];
            accel.extend(samples);
            let m = super::AxisMotion::from_acceleration(time_step_s, accel);
            let n = m.acceleration.len();
            let one = super::SampledMotion::single(time_step_s, *axis, m, lead, n);
            motion = Some(match motion {
                None => one,
                Some(acc) => acc.superpose(&one),
            });
        }
        motion.expect("a record has at least one axis")
    }
}

/// Catmull–Rom interpolation of `x` at fractional index `u` (clamped at the ends).
fn catmull_rom(x: &[f64], u: f64) -> f64 {
    let n = x.len() as isize;
    let i = u.floor() as isize;
    let t = u - i as f64;
    let at = |k: isize| x[k.clamp(0, n - 1) as usize];
    let (p0, p1, p2, p3) = (at(i - 1), at(i), at(i + 1), at(i + 2));
    0.5 * (2.0 * p1
        + (-p0 + p2) * t
        + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t * t
        + (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * t * t * t)
}

/// A 4th-order Butterworth low-pass (two bilinear biquads, prewarped at the cut-off), forward then
/// backward.
fn zero_phase_butterworth4(x: &[f64], cutoff_hz: f64, rate_hz: f64) -> Vec<f64> {
    let k = (std::f64::consts::PI * cutoff_hz / rate_hz).tan();
    let sections: Vec<[f64; 5]> = [0.541_196_100_146_197, 1.306_562_964_876_376_6]
        .iter()
        .map(|&c| {
            // H(s) = 1/(s² + c s + 1) at s = (1 − z⁻¹)/(k(1 + z⁻¹)).
            let a0 = 1.0 + c * k + k * k;
            [k * k / a0, 2.0 * k * k / a0, k * k / a0, 2.0 * (k * k - 1.0) / a0, (1.0 - c * k + k * k) / a0]
        })
        .collect();
    let run = |input: &mut Vec<f64>| {
        for s in &sections {
            // Start from the steady state of the first sample, so a constant offset leaves no transient.
            let x0 = input[0];
            let (mut x1, mut x2, mut y1, mut y2) = (x0, x0, x0, x0);
            for v in input.iter_mut() {
                let y = s[0] * *v + s[1] * x1 + s[2] * x2 - s[3] * y1 - s[4] * y2;
                (x2, x1, y2, y1) = (x1, *v, y1, y);
                *v = y;
            }
        }
    };
    let mut y = x.to_vec();
    run(&mut y);
    y.reverse();
    run(&mut y);
    y.reverse();
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    fn csv() -> String {
        let mut s = String::from("time_s,z_mps2,x_mps2\n");
        for i in 0..1000 {
            let t = i as f64 / 500.0;
            s += &format!("{t},{},{}\n", (std::f64::consts::TAU * 3.0 * t).sin(), 0.5);
        }
        s
    }

    #[test]
    fn reads_a_good_file() {
        let ts = TimeSeries::parse_csv("a.csv", &csv()).unwrap();
        assert_eq!(ts.axes.len(), 2);
        assert!((ts.sample_rate_hz() - 500.0).abs() < 1e-9);
        assert_eq!(ts.axis(0).unwrap()[3], 0.5);
    }

    #[test]
    fn names_the_line_and_column_of_a_bad_value() {
        let with_line = |n: usize, line: &str| -> String {
            csv()
                .lines()
                .enumerate()
                .map(|(i, l)| if i + 1 == n { format!("{line}\n") } else { format!("{l}\n") })
                .collect()
        };
        let text = with_line(8, "0.012,0.1,nan");
        let e = TimeSeries::parse_csv("a.csv", &text).unwrap_err();
        assert!(e.contains("line 8, column x_mps2"), "{e}");
        let text = with_line(4, "0.002,0.1,0.5");
        let e = TimeSeries::parse_csv("a.csv", &text).unwrap_err();
        assert!(e.contains("line 4, column time_s") && e.contains("does not increase"), "{e}");
        let e = TimeSeries::parse_csv("a.csv", &csv().replace("x_mps2", "q_mps2")).unwrap_err();
        assert!(e.contains("\"q_mps2\" is not known"), "{e}");
        let text: String = csv().lines().enumerate().filter(|(i, _)| *i != 50).map(|(_, l)| format!("{l}\n")).collect();
        let e = TimeSeries::parse_csv("a.csv", &text).unwrap_err();
        assert!(e.contains("line 51, column time_s") && e.contains("gap"), "{e}");
        let e = TimeSeries::parse_csv("a.csv", &with_line(2, "0,0,abc")).unwrap_err();
        assert!(e.contains("line 2, column x_mps2: \"abc\" is not a number"), "{e}");
    }

    #[test]
    fn resampling_keeps_a_band_limited_sine_and_removes_what_would_alias() {
        let fs = 2000.0;
        let text: String = std::iter::once("time_s,z_mps2\n".to_string())
            .chain((0..8000).map(|i| {
                let t = i as f64 / fs;
                let tau = std::f64::consts::TAU;
                format!("{t},{}\n", (tau * 5.0 * t).sin() + (tau * 450.0 * t).sin())
            }))
            .collect();
        let ts = TimeSeries::parse_csv("s.csv", &text).unwrap().resample(200.0);
        let z = ts.axis(2).unwrap();
        for (i, v) in z.iter().enumerate().skip(100).take(500) {
            let want = (std::f64::consts::TAU * 5.0 * ts.time_s[i]).sin();
            assert!((v - want).abs() < 0.01, "sample {i}: {v} vs {want}");
        }
    }
}
