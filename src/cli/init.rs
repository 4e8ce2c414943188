//! `ridesweep init diagnose --from LAB.csv`: a diagnosis file for a measured file, one condition per
//! condition id in it, for the user to complete with what the lab ran (docs/measured-data.md).

use crate::calibrate::measured::{Measured, MeasuredKind};
use crate::input::table::Table;
use std::fmt::Write as _;
use std::path::Path;

/// Writes the diagnosis file `out` for the measured file `from` (its kind read from its header);
/// returns the line to print.
pub fn init_diagnose(from: &Path, out: &Path) -> anyhow::Result<String> {
    if out.exists() {
        anyhow::bail!("{}: exists; name another --out (init never overwrites a file)", out.display());
    }
    let table = Table::read(from).map_err(anyhow::Error::msg)?;
    let kind = if table.header.iter().any(|c| c == "head_peak_acc_mps2") {
        MeasuredKind::DwellPeaks
    } else {
        MeasuredKind::TransferFunction
    };
    let measured = Measured::load(from, kind).map_err(anyhow::Error::msg)?;
    let text = diagnosis_text(from, out, &table, &measured)?;
    std::fs::write(out, text).map_err(|e| anyhow::anyhow!("{}: cannot write: {e}", out.display()))?;
    Ok(format!(
        "wrote {}: {} condition(s) from {}; set each condition's subject, posture, seat and excitation to what the lab ran, then run `ridesweep validate {}`",
        out.display(),
        measured.condition_ids().len(),
        from.display(),
        out.display()
    ))
}

/// The measured file as the diagnosis file names it: relative to the diagnosis file's folder where
/// they share one, else absolute.
fn measured_path(from: &Path, out: &Path) -> String {
    let folder = |p: &Path| p.parent().filter(|f| !f.as_os_str().is_empty()).unwrap_or(Path::new(".")).canonicalize();
    match (from.canonicalize(), folder(out)) {
        (Ok(file), Ok(dir)) => match file.strip_prefix(&dir) {
            Ok(rel) => rel.display().to_string(),
            Err(_) => file.display().to_string(),
        },
        _ => from.display().to_string(),
    }
}

fn diagnosis_text(from: &Path, out: &Path, table: &Table, measured: &Measured) -> anyhow::Result<String> {
    let dwell = measured.kind == MeasuredKind::DwellPeaks;
    let name = out.file_stem().map_or("lab".into(), |s| s.to_string_lossy().to_string());
    let mut s = String::new();
    writeln!(s, "# A diagnosis of the model against {} (written by `ridesweep init diagnose`).", from.display())?;
    writeln!(s, "# Edit each condition to what the lab ran; the keys are documented in docs/measured-data.md.")?;
    writeln!(s, "schema_version = 1\nname = {}", toml_string(&name))?;
    writeln!(s, "objective = \"log_gain\"\nprotocol = \"joint\"\nevaluation = \"linearised\"\n")?;
    writeln!(s, "[measured]\nfile = {}", toml_string(&measured_path(from, out)))?;
    writeln!(s, "kind = \"{}\"\n", if dwell { "dwell_peaks" } else { "transfer_function" })?;
    writeln!(
        s,
        "[optimiser]\nkind = \"cmaes\"\nmax_generations = 150\nstall_generations = 20\nstarts = 1\nseed = 2026\n"
    )?;
    writeln!(s, "[diagnosis]\nfolds = \"leave_one_condition_out\"")?;
    writeln!(s, "# The number of subjects behind each mean and spread (the spread of a mean is spread/√subjects).")?;
    writeln!(s, "subjects = 10\ndiscrepancy = 0.05\n")?;
    for id in measured.condition_ids() {
        if dwell && dwell_cell(table, &id, "muscle") == "T" {
            writeln!(
                s,
                "# Case {id} (tensed) is left out: a diagnosis compares effects on one base model; diagnose it on its own.\n"
            )?;
            continue;
        }
        s.push_str(&condition_text(&id, table, measured)?);
    }
    let (name, min, max) = if dwell {
        ("seat.buttock_stiffness_n_per_m", 10_000.0, 150_000.0)
    } else {
        ("tissue.buttock.stiffness_n_per_m", 10_000.0, 2_000_000.0)
    };
    writeln!(s, "# The base model's parameters to fit (model::parameters names them), with their ranges.")?;
    writeln!(
        s,
        "[[parameters]]\nname = \"{name}\"\ngroup = \"intrinsic\"\nmin = {min:.1}\nmax = {max:.1}\nscale = \"log\""
    )?;
    Ok(s)
}

/// Column `name` of the first row of dwell case `id` ("" where there is none).
fn dwell_cell(table: &Table, id: &str, name: &str) -> String {
    let col = |n: &str| table.header.iter().position(|c| c == n);
    let row = table.rows.iter().find(|r| col("case").and_then(|k| r.cells.get(k)).is_some_and(|c| c == id));
    row.and_then(|r| col(name).and_then(|k| r.cells.get(k))).cloned().unwrap_or_default()
}

/// One `[[conditions]]` entry: a dwell's excitation as its row gives it; a transfer function's a 1 m/s²
/// r.m.s. random vertical input (or along the apparent mass's axis) over the file's frequencies, on a
/// rigid seat without a backrest, for the user to edit.
fn condition_text(id: &str, table: &Table, measured: &Measured) -> anyhow::Result<String> {
    let mut s = format!("[[conditions]]\nid = {}\n", toml_string(id));
    if measured.kind == MeasuredKind::DwellPeaks {
        let cell = |n: &str| dwell_cell(table, id, n);
        writeln!(s, "subject = \"ansur_M50\"\nposture = \"erect_high\"")?;
        writeln!(
            s,
            "excitation = {{ kind = \"sine_dwell\", axis = {}, frequency_hz = {}, amplitude_g = {}, duration_s = 20.0, ramp_s = 1.0, drop_s = 2.0 }}\n",
            toml_string(&cell("excitation_axis")),
            cell("frequency_hz"),
            cell("amplitude_g")
        )?;
        return Ok(s);
    }
    let axis = measured.of(id).iter().find(|p| p.quantity == "apparent_mass").map_or("z", |p| p.axis.as_str());
    let (lo, hi) =
        measured.points.iter().fold((f64::INFINITY, 0.0f64), |(l, h), p| (l.min(p.freq_hz), h.max(p.freq_hz)));
    let band = [lo.max(0.5), hi.clamp(lo.max(0.5) + 1.0, 80.0)];
    writeln!(s, "subject = \"M50\"\nposture = \"erect_no_backrest\"\nsurface = \"rigid\"")?;
    writeln!(
        s,
        "excitation = {{ kind = \"random_wideband\", axis = \"{axis}\", band_hz = [{:?}, {:?}], rms_mps2 = 1.0, settling_s = 5.0, phase_in_s = 5.0, duration_s = 60.0, seed = 2026 }}\n",
        band[0], band[1]
    )?;
    Ok(s)
}

/// `text` as a TOML basic string.
fn toml_string(text: &str) -> String {
    toml::Value::String(text.to_string()).to_string()
}
