//! The benchmark file (`ridesweep gapbench BENCH.toml`): which scenario families to generate, how many
//! seeds, effect strengths and subjects, the conditions' records, the base parameters the diagnosis
//! fits, its optimiser and its `[diagnosis]` settings. Unknown keys are refused; every problem is
//! listed with its key and line.

use serde::Deserialize;

/// The scenario families (issue: null, leave one out, pairs, out of library, parameter only, sensor
/// artefact).
pub const FAMILIES: [&str; 6] =
    ["null", "leave_one_out", "pairs", "out_of_library", "parameter_only", "sensor_artefact"];

/// The condition hold-outs a case can be crossed with.
pub const HOLDOUTS: [&str; 3] = ["axis", "amplitude", "posture"];

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BenchSpec {
    pub schema_version: u32,
    pub name: String,
    #[serde(default)]
    pub seed: u64,
    /// Families to generate (default all).
    #[serde(default = "all_families")]
    pub families: Vec<String>,
    /// Cases per family and effect (different draws of subjects, parameters and records).
    #[serde(default = "two")]
    pub seeds: usize,
    /// Effect strengths: 0 the effect's null value, 1 about its default's size. Valid 0.05–3.
    #[serde(default = "default_strengths")]
    pub strengths: Vec<f64>,
    /// The effects withheld in leave-one-out cases (default every library feature).
    pub effects: Option<Vec<String>>,
    /// Hold-outs crossed with the cases, in turn (`axis`, `amplitude`, `posture`).
    #[serde(default = "all_holdouts")]
    pub holdouts: Vec<String>,
    /// Pair cases (two effects withheld) per seed.
    #[serde(default = "two")]
    pub pairs: usize,
    /// Subjects per case (ANSUR II men sampled within `stature_band`). Valid 2–100.
    #[serde(default = "default_subjects")]
    pub subjects: usize,
    /// The stature band as two percentile subjects.
    #[serde(default = "default_band")]
    pub stature_band: [String; 2],
    /// Analysis length of each random-wideband record (s). Valid 8–600.
    #[serde(default = "default_record")]
    pub record_s: f64,
    /// Welch segment (s) of the transfer-function estimates. Valid 1–record_s/4.
    #[serde(default = "default_segment")]
    pub welch_segment_s: f64,
    /// Sensor-noise levels of the noise family: white noise added to every recorded output (the
    /// accelerations and the seat-pan force) before Welch, its r.m.s. this multiple of the channel's
    /// own r.m.s. over the analysis window (1: signal-to-noise ratio 1, coherence about ½ where the
    /// response spectrum is flat). At each level the null case and every leave-one-out effect at
    /// strength 1 run once more (first seed), after every noise-free case, so power can be read against
    /// noise. Default none. Valid 0.01–3.
    #[serde(default)]
    pub noise_levels: Vec<f64>,
    /// Parameters the diagnosis fits (as a calibration file's `[[parameters]]`), perturbed in the null
    /// and parameter-only cases.
    pub parameters: Vec<toml::Table>,
    /// The diagnosis's optimiser (a calibration file's `[optimiser]`).
    pub optimiser: toml::Table,
    /// The diagnosis's time-domain step and integrator (a calibration file's `time_step_s` and
    /// `integrator`; default its defaults). The truth data are the f64 RK4 solver's at 1 ms whatever
    /// these say.
    pub time_step_s: Option<f64>,
    pub integrator: Option<String>,
    /// Extra `[diagnosis]` settings of every case (candidates, thresholds, discrepancy …).
    #[serde(default)]
    pub diagnosis: toml::Table,
}

fn all_families() -> Vec<String> {
    FAMILIES.iter().map(|s| s.to_string()).collect()
}
fn all_holdouts() -> Vec<String> {
    HOLDOUTS.iter().map(|s| s.to_string()).collect()
}
fn two() -> usize {
    2
}
fn default_strengths() -> Vec<f64> {
    vec![0.5, 1.0]
}
fn default_subjects() -> usize {
    8
}
fn default_band() -> [String; 2] {
    ["M30".into(), "M70".into()]
}
fn default_record() -> f64 {
    40.0
}
fn default_segment() -> f64 {
    4.0
}

/// A validated benchmark.
#[derive(Clone, Debug)]
pub struct Bench {
    pub spec: BenchSpec,
    pub effects: Vec<String>,
}

/// The number under `key` of a `[[parameters]]` table (TOML writes it as a float or an integer).
pub(super) fn number(t: &toml::Table, key: &str) -> Option<f64> {
    t.get(key).and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
}

/// The `[[parameters]]` tables as a calibration file takes them: without `reference`, which only the
/// benchmark reads.
pub(super) fn fitted_parameters(parameters: &[toml::Table]) -> Vec<toml::Table> {
    parameters
        .iter()
        .map(|p| {
            let mut p = p.clone();
            p.remove("reference");
            p
        })
        .collect()
}

/// Each `[[parameters]]` table's `reference`: a number inside its `min`–`max`, the value the null and
/// parameter-only cases perturb.
fn reference_problems(parameters: &[toml::Table]) -> Vec<String> {
    let mut problems = Vec::new();
    for (i, t) in parameters.iter().enumerate() {
        let (min, max) = (number(t, "min"), number(t, "max"));
        match (number(t, "reference"), min, max) {
            (None, _, _) => problems.push(format!(
                "parameters[{i}].reference: missing or not a number; give the model's own value, which the null and parameter-only cases perturb"
            )),
            // Reversed or missing bounds are the parameter's own problem, reported with it.
            (Some(r), Some(lo), Some(hi)) if lo < hi && !(r.is_finite() && r >= lo && r <= hi) => problems.push(format!(
                "parameters[{i}].reference = {r} is not valid; valid: a number within min–max ({lo}–{hi})"
            )),
            _ => {}
        }
    }
    problems
}

/// Parses and validates a benchmark file.
pub fn parse_bench(file: &str, text: &str) -> anyhow::Result<Bench> {
    let spec: BenchSpec = toml::from_str(text).map_err(|e| crate::input::toml_error(file, e))?;
    let mut problems = Vec::new();
    if spec.schema_version != 1 {
        problems.push(format!("schema_version = {} is not supported; valid: 1", spec.schema_version));
    }
    for (i, f) in spec.families.iter().enumerate() {
        if !FAMILIES.contains(&f.as_str()) {
            problems.push(format!("families[{i}] = \"{f}\" is not valid; valid: {}", FAMILIES.join(", ")));
        }
    }
    for (i, h) in spec.holdouts.iter().enumerate() {
        if !HOLDOUTS.contains(&h.as_str()) {
            problems.push(format!("holdouts[{i}] = \"{h}\" is not valid; valid: {}", HOLDOUTS.join(", ")));
        }
    }
    if spec.holdouts.is_empty() {
        problems.push("holdouts is empty; valid: one or more of axis, amplitude, posture".into());
    }
    for (i, s) in spec.strengths.iter().enumerate() {
        if !(s.is_finite() && (0.05..=3.0).contains(s)) {
            problems.push(format!("strengths[{i}] = {s} is not valid; valid: 0.05–3"));
        }
    }
    let effects =
        spec.effects.clone().unwrap_or_else(|| super::effects::library().iter().map(|s| s.to_string()).collect());
    // The default pool leaves the opt-in features out; a spec may still name any feature.
    let valid = crate::model::features::Features::built();
    for (i, e) in effects.iter().enumerate() {
        if !valid.contains(&e.as_str()) {
            problems.push(format!("effects[{i}] = \"{e}\" is not valid; valid: {}", valid.join(", ")));
        }
    }
    if !(2..=100).contains(&spec.subjects) {
        problems.push(format!("subjects = {} is not valid; valid: 2–100", spec.subjects));
    }
    if !(spec.record_s.is_finite() && (8.0..=600.0).contains(&spec.record_s)) {
        problems.push(format!("record_s = {} is not valid; valid: 8–600", spec.record_s));
    }
    if !(spec.welch_segment_s.is_finite() && spec.welch_segment_s >= 1.0 && spec.welch_segment_s <= spec.record_s / 4.0)
    {
        problems.push(format!(
            "welch_segment_s = {} is not valid; valid: 1–{} (a quarter of record_s)",
            spec.welch_segment_s,
            spec.record_s / 4.0
        ));
    }
    for (i, n) in spec.noise_levels.iter().enumerate() {
        if !(n.is_finite() && (0.01..=3.0).contains(n)) {
            problems
                .push(format!("noise_levels[{i}] = {n} is not valid; valid: 0.01–3 (noise r.m.s. over the signal's)"));
        }
    }
    if spec.seeds == 0 || spec.seeds > 1000 {
        problems.push(format!("seeds = {} is not valid; valid: 1–1000", spec.seeds));
    }
    if spec.pairs > 1000 {
        problems.push(format!("pairs = {} is not valid; valid: 0–1000 pair cases per seed", spec.pairs));
    }
    if spec.strengths.is_empty() {
        problems.push("strengths is empty; valid: one or more effect strengths of 0.05–3".into());
    }
    if spec.parameters.is_empty() {
        problems.push("parameters is empty; give the base parameters the diagnosis fits ([[parameters]])".into());
    }
    problems.extend(reference_problems(&spec.parameters));
    problems
        .extend(crate::calibrate::spec::fit_setting_problems(&fitted_parameters(&spec.parameters), &spec.optimiser));
    problems.extend(crate::diagnose::spec::setting_problems(&spec.diagnosis));
    if let Some(dt) = spec.time_step_s
        && let Err(e) = crate::input::limits::check_time_step("time_step_s", dt)
    {
        problems.push(e.to_string());
    }
    if let Some(i) = spec.integrator.as_deref().filter(|i| crate::solver::Integrator::parse(i).is_none()) {
        problems.push(format!("integrator = \"{i}\" is not valid; valid: rk4, ros34pw2"));
    }
    let ansur = crate::population::AnsurDerived::built_in();
    for (i, b) in spec.stature_band.iter().enumerate() {
        if crate::population::named_subject(&ansur, &format!("ansur_{b}")).is_none() {
            problems.push(format!("stature_band[{i}] = \"{b}\" is not valid; valid: a percentile subject like M30"));
        }
    }
    if !problems.is_empty() {
        return Err(crate::input::report(file, text, &problems).into());
    }
    Ok(Bench { spec, effects })
}

#[cfg(test)]
mod tests {
    /// A benchmark's inputs that only its diagnosis files would have read are refused when the
    /// benchmark is read, each by its key, before any case is measured (these made `validate` and
    /// the case generation panic: bounds reversed, no strengths).
    #[test]
    fn bad_fit_settings_and_empty_strengths_are_refused_by_their_key() {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/gapbench.toml")).unwrap();
        let bad = text
            .replacen("strengths = [0.5, 1.0]", "strengths = []", 1)
            .replacen("max = 150000.0", "max = 0.0", 1)
            .replacen("reference = 140.0", "reference = 5000.0", 1)
            .replacen("kind = \"cmaes\"", "kind = \"nelder_mead\"", 1)
            .replacen("discrepancy = 0.03", "discrepancy = 5.0", 1)
            .replacen("welch_segment_s = 4.0", "welch_segment_s = 4.0\ntime_step_s = 0.5\nintegrator = \"euler\"", 1);
        let err = super::parse_bench("gapbench.toml", &bad).unwrap_err().to_string();
        for expected in [
            "strengths is empty",
            "parameters[0] (seat.buttock_stiffness_n_per_m): bounds reversed",
            "parameters[1].reference = 5000 is not valid; valid: a number within min–max (20–2000)",
            "optimiser.kind = \"nelder_mead\" is not valid",
            "diagnosis.discrepancy = 5 is not valid",
            "time_step_s = 0.5 is not valid",
            "integrator = \"euler\" is not valid; valid: rk4, ros34pw2",
        ] {
            assert!(err.contains(expected), "{expected:?} not in {err}");
        }
    }
}
