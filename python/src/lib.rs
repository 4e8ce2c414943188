//! The `ridesweep._ridesweep` extension module: thin wrappers over the library. An input file that
//! does not validate raises `ValidationError` (a `ValueError` with `.file` and `.problems`, one line
//! per problem), a bad argument `ValueError`, anything else `RuntimeError`, each with the command
//! line's text.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use ridesweep::input::InputProblems;
use ridesweep::sweep::progress::CONTROL;

pyo3::create_exception!(
    _ridesweep,
    ValidationError,
    PyValueError,
    "An input file that does not validate: `.file` and `.problems` (one line per problem)."
);

fn error(e: anyhow::Error) -> PyErr {
    let text = format!("{e:#}");
    match e.chain().find_map(|c| c.downcast_ref::<InputProblems>()) {
        Some(p) => Python::attach(|py| {
            let err = ValidationError::new_err(text);
            let value = err.value(py);
            let set = value.setattr("problems", p.problems.clone()).and_then(|_| value.setattr("file", p.file.clone()));
            set.err().unwrap_or(err)
        }),
        None => PyRuntimeError::new_err(text),
    }
}

/// What `ridesweep validate` says of an input file's text read as the file `name` (which need not
/// exist: its folder resolves the files the text names); raises `ValidationError`.
#[pyfunction]
fn validate_text(name: &str, text: &str) -> PyResult<String> {
    ridesweep::cli::validate_text(name, text).map_err(error)
}

/// A sweep's tables given as JSON (a Python dict through `json.dumps`) written as TOML by the `toml`
/// crate that reads sweep files, so that `Sweep.from_dict` gives the text a file would hold.
#[pyfunction]
fn toml_text(json: &str) -> PyResult<String> {
    let value: serde_json::Value =
        serde_json::from_str(json).map_err(|e| PyValueError::new_err(format!("a sweep's tables: {e}")))?;
    let table = toml::Table::try_from(value).map_err(|e| {
        PyValueError::new_err(format!(
            "a sweep's tables cannot be TOML: {e}; valid: str, int, float, bool, and lists and dicts of them (no None)"
        ))
    })?;
    toml::to_string(&table).map_err(|e| PyValueError::new_err(format!("a sweep's tables cannot be TOML: {e}")))
}

/// Runs a sweep given as text, read as the file `name`, into `out` (as `ridesweep run`).
#[pyfunction]
#[pyo3(signature = (name, text, out, backend="cpu", resume=false, force=false, allow_unstable=false))]
#[allow(clippy::too_many_arguments)]
fn run_text(
    py: Python<'_>,
    name: String,
    text: String,
    out: std::path::PathBuf,
    backend: &str,
    resume: bool,
    force: bool,
    allow_unstable: bool,
) -> PyResult<()> {
    let backend = match backend {
        "cpu" => ridesweep::solver::backend::Backend::Cpu,
        "gpu" => ridesweep::solver::backend::Backend::Gpu,
        "auto" => ridesweep::solver::backend::Backend::Auto,
        other => return Err(PyValueError::new_err(format!("backend = \"{other}\": valid: cpu, gpu, auto"))),
    };
    let options = ridesweep::sweep::RunOptions { backend, resume, ..ridesweep::sweep::RunOptions::cpu() };
    let flags = ridesweep::cli::RunFlags { force, allow_unstable, json: false, print: false };
    py.detach(|| ridesweep::cli::run_text(&name, &text, &out, &options, flags)).map_err(error)
}

/// (variants done, variants in the run) of the run in progress or the latest one.
#[pyfunction]
fn run_counts() -> (usize, usize) {
    CONTROL.counts()
}

/// Asks the run in progress to stop before its next batch (its finished batches are kept).
#[pyfunction]
fn request_stop() {
    CONTROL.request_stop()
}

/// Clears the counts and any stop request before a run.
#[pyfunction]
fn reset_control() {
    CONTROL.reset()
}

/// Runs a command line (`["ridesweep", "run", …]`) in this process, as the binary would; raises
/// `RuntimeError` with its error text.
#[pyfunction]
fn cli(py: Python<'_>, args: Vec<String>) -> PyResult<()> {
    py.detach(|| ridesweep::cli::run_args(args)).map_err(error)
}

/// The ISO 2631-1 evaluation of one record as a JSON text (the keys of `ridesweep iso2631 --json`):
/// `axes` maps an axis (x, y, z, rx, ry, rz) to its samples at `rate_hz` as little-endian f64 bytes
/// (a numpy array's or `array('d')`'s buffer: one copy, not one conversion per element).
#[pyfunction]
#[pyo3(signature = (axes, rate_hz, point, exposure_h=None, unit="mps2"))]
fn iso2631_json(
    axes: Vec<(String, pyo3::pybacked::PyBackedBytes)>,
    rate_hz: f64,
    point: &str,
    exposure_h: Option<f64>,
    unit: &str,
) -> PyResult<String> {
    use ridesweep::metrics::iso2631::{AXES, Point};
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(PyValueError::new_err(format!("rate_hz = {rate_hz}: valid: a sample rate above 0 Hz")));
    }
    let point: Point = point.parse().map_err(|e: String| PyValueError::new_err(format!("point: {e}")))?;
    let unit = match unit {
        "mps2" => ridesweep::cli::Unit::Mps2,
        "g" => ridesweep::cli::Unit::G,
        other => return Err(PyValueError::new_err(format!("unit = \"{other}\": valid: mps2, g"))),
    };
    let mut series_axes = Vec::new();
    for (name, bytes) in axes {
        let index = AXES.iter().position(|a| *a == name).ok_or_else(|| {
            PyValueError::new_err(format!("axis \"{name}\" is not known; valid: {}", AXES.join(", ")))
        })?;
        if bytes.len() % 8 != 0 {
            return Err(PyValueError::new_err(format!(
                "axis {name}: {} bytes is not a whole number of f64",
                bytes.len()
            )));
        }
        let samples: Vec<f64> =
            bytes.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect();
        series_axes.push((index, samples));
    }
    let n = series_axes.first().map_or(0, |(_, s)| s.len());
    if n < 2 {
        return Err(PyValueError::new_err(format!("{n} samples: a record needs at least 2 (and 1 s of them)")));
    }
    let series = ridesweep::excitation::measured::TimeSeries {
        source: "samples".into(),
        time_s: (0..n).map(|i| i as f64 / rate_hz).collect(),
        axes: series_axes,
    };
    let value = ridesweep::cli::evaluate_json(series, point, exposure_h, unit).map_err(error)?;
    Ok(value.to_string())
}

/// Expands a population file into the Parquet table `out`; returns the number of subjects.
#[pyfunction]
fn write_population(py: Python<'_>, path: std::path::PathBuf, out: std::path::PathBuf) -> PyResult<usize> {
    py.detach(|| ridesweep::cli::write_population(&path, &out)).map_err(error)
}

/// The assembled model as the JSON text of `ridesweep model show --json`.
#[pyfunction]
#[pyo3(signature = (subject="M50", posture="erect_high", features=Vec::new()))]
fn model_json(subject: &str, posture: &str, features: Vec<String>) -> PyResult<String> {
    ridesweep::cli::model_json(posture, &features, subject).map(|v| v.to_string()).map_err(error)
}

#[pymodule]
fn _ridesweep(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(cli, m)?)?;
    m.add_function(wrap_pyfunction!(validate_text, m)?)?;
    m.add_function(wrap_pyfunction!(run_text, m)?)?;
    m.add_function(wrap_pyfunction!(toml_text, m)?)?;
    m.add_function(wrap_pyfunction!(run_counts, m)?)?;
    m.add_function(wrap_pyfunction!(request_stop, m)?)?;
    m.add_function(wrap_pyfunction!(reset_control, m)?)?;
    m.add("ValidationError", m.py().get_type::<ValidationError>())?;
    m.add_function(wrap_pyfunction!(iso2631_json, m)?)?;
    m.add_function(wrap_pyfunction!(write_population, m)?)?;
    m.add_function(wrap_pyfunction!(model_json, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
