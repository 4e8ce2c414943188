//! The sweep file (TOML): parsed into raw `*Spec` types that refuse unknown keys, then validated with
//! every problem reported together, each naming the file, the key, the value and what would be valid.

use crate::excitation::Excitation;
use crate::model::seat::SeatDesignPoint;
use crate::model::{Posture, Subject};
use crate::solver::batch::Precision;
use serde::Deserialize;
use std::path::Path;

pub const SCHEMA_VERSION: u32 = 1;

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    pub schema_version: u32,
    pub name: String,
    pub population: PopulationSpec,
    pub seat: SeatSpec,
    #[serde(default)]
    pub model: ModelSpec,
    pub excitation: Excitation,
    /// Excitation variants: each table crosses its lists of `[excitation]` fields (`axis`,
    /// `frequency_hz`, `amplitude_g` …) and the tables are concatenated; every resulting excitation runs
    /// the whole population as its own group of batches (a batch shares one seat motion).
    #[serde(default)]
    pub excitation_sweep: Vec<std::collections::BTreeMap<String, Vec<toml::Value>>>,
    pub solver: SolverSpec,
    pub output: OutputSpec,
}

/// `[model]`: the features of the occupant (docs/design.md §4.2). `features` changes the reference occupant
/// (`muscle_tension` on, `no_spine_compression` off); `feature_sets` instead runs every listed set as
/// its own variants (a design variable: relaxed and tensed); a parameter table (`[model.muscle_tension]`)
/// sets that feature's parameters wherever it is on (and, with `features`, turns it on).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    #[serde(default)]
    pub features: Vec<String>,
    pub feature_sets: Option<Vec<Vec<String>>>,
    pub muscle_tension: Option<crate::model::features::MuscleTension>,
    pub pelvis_mobility: Option<crate::model::features::PelvisMobility>,
    pub wobbling_viscera: Option<crate::model::features::WobblingViscera>,
    pub sensor_mounting: Option<crate::model::features::SensorMounting>,
    pub foam_nonlinearity: Option<crate::model::features::FoamNonlinearity>,
    pub separate_arms: Option<crate::model::features::SeparateArms>,
    pub reflex_delay: Option<crate::model::features::ReflexDelay>,
    /// Feature parameters to sweep: `"muscle_tension.stiffness_factor" = [1.0, 1.5, 2.0]` runs the
    /// feature set once per value (every combination, when several parameters are given), turning the
    /// feature on with `features`; with `feature_sets`, the sets that have the feature on run once per
    /// value and the others once.
    #[serde(default)]
    pub sweep: std::collections::BTreeMap<String, Vec<f64>>,
    /// A parameter set file (`model::parameters::ParameterSet`, such as a calibration's
    /// `calibrated.toml`) relative to the sweep file, or a built-in set (`builtin:reference_fit`, the
    /// default when absent; `builtin:seed001`; `builtin:calibrated_seed000`): its shared parameters
    /// apply to every variant (before the seat design's values, which override it).
    pub parameters: Option<String>,
    /// Also apply this condition's (extrinsic) values from the parameter set.
    pub parameters_condition: Option<String>,
}

/// `features` with the parameter tables of `given` (its features that are on) applied: everywhere when
/// `only_where_on` is false, else only to features `features` has on.
fn with_parameter_tables(
    features: &crate::model::Features,
    given: &crate::model::Features,
    only_where_on: bool,
) -> Result<crate::model::Features, String> {
    let mut json = serde_json::to_value(features).map_err(|e| e.to_string())?;
    let tables = serde_json::to_value(given).map_err(|e| e.to_string())?;
    for (feature, table) in tables.as_object().into_iter().flatten().filter(|(_, t)| t.is_object()) {
        if !only_where_on || json.get(feature).is_some_and(|v| !v.is_null()) {
            json[feature] = table.clone();
        }
    }
    serde_json::from_value(json).map_err(|e| e.to_string())
}

impl ModelSpec {
    /// The feature sets the sweep runs, or the problems (each naming its key).
    pub fn feature_sets(&self) -> Result<Vec<crate::model::Features>, Vec<String>> {
        let lists: Vec<(String, &Vec<String>)> = match &self.feature_sets {
            Some(sets) => sets.iter().enumerate().map(|(i, s)| (format!("model.feature_sets[{i}]"), s)).collect(),
            None => vec![("model.features".to_string(), &self.features)],
        };
        let mut problems = Vec::new();
        if self.feature_sets.is_some() && !self.features.is_empty() {
            problems.push("model.features and model.feature_sets: give one of them".to_string());
        }
        let given = crate::model::Features {
            muscle_tension: self.muscle_tension,
            pelvis_mobility: self.pelvis_mobility,
            wobbling_viscera: self.wobbling_viscera,
            sensor_mounting: self.sensor_mounting.clone(),
            foam_nonlinearity: self.foam_nonlinearity,
            separate_arms: self.separate_arms,
            reflex_delay: self.reflex_delay,
            ..Default::default()
        };
        let mut out = Vec::new();
        for (key, names) in lists {
            match crate::model::Features::from_names(names) {
                Ok(f) => {
                    // In a list of sets a parameter table applies where its feature is on; a single
                    // `features` list is turned on by it.
                    match with_parameter_tables(&f, &given, self.feature_sets.is_some()) {
                        Ok(f) => out.push(f),
                        Err(e) => problems.push(format!("{key}: {e}")),
                    }
                }
                Err(e) => problems.push(format!("{key}: {e}")),
            }
        }
        for (path, values) in &self.sweep {
            if values.is_empty() {
                problems.push(format!("model.sweep.\"{path}\": give at least one value"));
                continue;
            }
            let feature = path.split_once('.').map_or(path.as_str(), |(f, _)| f);
            let sets_mode = self.feature_sets.is_some();
            if sets_mode && !out.iter().any(|f| f.enabled().contains(&feature)) {
                problems.push(format!("model.sweep.\"{path}\": no feature set has {feature} on"));
                continue;
            }
            let mut expanded = Vec::new();
            for f in &out {
                if sets_mode && !f.enabled().contains(&feature) {
                    expanded.push(f.clone());
                    continue;
                }
                for v in values {
                    match f.with_parameter(path, *v) {
                        Ok(g) => {
                            problems
                                .extend(g.problems().into_iter().map(|p| p.replacen("features.", "model.sweep.", 1)));
                            expanded.push(g);
                        }
                        Err(e) => problems.push(format!("model.sweep.\"{path}\": {e}")),
                    }
                }
            }
            out = expanded;
        }
        let mut seen = std::collections::HashSet::new();
        problems.retain(|p| seen.insert(p.clone()));
        problems.extend(given.problems().into_iter().map(|p| p.replacen("features.", "model.", 1)));
        if problems.is_empty() { Ok(out) } else { Err(problems) }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PopulationSpec {
    /// Named subjects: `M50` (seed 001's 50th-percentile male) or `ansur_F05` … `ansur_M95`.
    #[serde(default)]
    pub subjects: Vec<String>,
    /// A population file (`populations/*.toml`), relative to the sweep file's folder.
    pub file: Option<String>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeatSpec {
    /// Built-in postures: erect_high, erect_low, slouched_high, rig_david, erect_no_backrest,
    /// erect_vertical_backrest.
    pub postures: Vec<String>,
    /// `cushion` (default: the pads of seed 004, cushion and tissue lumped) or `rigid` (a rigid flat
    /// seat and backrest: the body's tissue alone), for every posture.
    pub surface: Option<String>,
    /// `moving` (default: a footrest that moves with the seat) or `stationary` (a floor that stays
    /// still while the seat moves: `model::Feet`), for every posture.
    pub feet: Option<String>,
    /// Seat design variables fixed for every variant (`model::seat::SEAT_VARIABLES`).
    #[serde(default)]
    pub values: std::collections::BTreeMap<String, f64>,
    /// A design over seat variables (grid, latin_hypercube, sobol, morris, saltelli).
    pub design: Option<super::design::DesignSpec>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSpec {
    pub time_step_s: f64,
    /// `rk4` (default; the step bounded by its stability limit) or `ros34pw2` (linearly implicit
    /// Rosenbrock-W, the step set by accuracy; CPU only).
    pub integrator: Option<String>,
    /// `f32` or `f64`.
    pub precision: String,
    /// Variants per batch (default: as many as keep one batch's recordings within 256 MiB, at most
    /// 1024). Results do not depend on it; memory and the granularity of `--resume` do.
    pub batch_variants: Option<usize>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Rate of the recorded time histories (Hz); must divide the solver rate.
    pub sample_rate_hz: f64,
    /// Welch segment length for the spectra (s).
    pub welch_segment_s: f64,
    /// Whether to write the time histories (`timeseries/`, one file per batch).
    pub timeseries: bool,
    /// Only these variants' time histories (implies `timeseries`).
    pub timeseries_variants: Option<Vec<u64>>,
    /// Which rows `spectra.parquet` keeps (every one by default: about 220 kB per variant).
    #[serde(default)]
    pub spectra: SpectraSelection,
}

/// `[output.spectra]`: the sensors, methods and number of frequency bins `spectra.parquet` keeps.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct SpectraSelection {
    /// Sensors to keep (`solver::channels::SPECTRUM_SENSORS` and the surfaces `seat_pan`, `backrest`);
    /// all when absent.
    pub sensors: Option<Vec<String>>,
    /// Methods to keep (`welch_h1`, `linearised`); both when absent.
    pub methods: Option<Vec<String>>,
    /// At most this many frequency bins per curve, the ones nearest to log-spaced frequencies over the
    /// band (2–100,000); every Welch bin in the band when absent.
    pub bins: Option<usize>,
}

/// The methods of `spectra.parquet`.
pub const SPECTRA_METHODS: [&str; 2] = ["welch_h1", "linearised"];

impl SpectraSelection {
    /// Every problem of the selection, by key.
    fn problems(&self) -> Vec<String> {
        let sensors: Vec<&str> =
            crate::solver::channels::SPECTRUM_SENSORS.iter().copied().chain(["seat_pan", "backrest"]).collect();
        let mut problems = Vec::new();
        for (key, given, valid) in
            [("sensors", &self.sensors, sensors.as_slice()), ("methods", &self.methods, SPECTRA_METHODS.as_slice())]
        {
            let Some(given) = given else { continue };
            if given.is_empty() {
                problems.push(format!(
                    "output.spectra.{key} = [] keeps nothing; valid: one or more of {}",
                    valid.join(", ")
                ));
            }
            for (i, g) in given.iter().enumerate().filter(|(_, g)| !valid.contains(&g.as_str())) {
                problems.push(format!("output.spectra.{key}[{i}] = \"{g}\" is not valid; valid: {}", valid.join(", ")));
            }
        }
        if let Some(b) = self.bins
            && !(2..=100_000).contains(&b)
        {
            problems.push(format!("output.spectra.bins = {b} is not valid; valid: 2–100000"));
        }
        problems
    }

    pub fn keeps_sensor(&self, sensor: &str) -> bool {
        self.sensors.as_ref().is_none_or(|s| s.iter().any(|x| x == sensor))
    }

    pub fn keeps_method(&self, method: &str) -> bool {
        self.methods.as_ref().is_none_or(|m| m.iter().any(|x| x == method))
    }

    /// Of `freqs_hz` (ascending), the indices kept: all, or at most `bins` nearest to log-spaced
    /// frequencies from the first to the last.
    pub fn kept_bins(&self, freqs_hz: &[f64]) -> Vec<usize> {
        let n = freqs_hz.len();
        let Some(bins) = self.bins.filter(|b| *b < n) else { return (0..n).collect() };
        let (lo, hi) = (freqs_hz[0].max(f64::MIN_POSITIVE), freqs_hz[n - 1]);
        let mut kept: Vec<usize> = (0..bins)
            .map(|j| {
                let f = lo * (hi / lo).powf(j as f64 / (bins - 1) as f64);
                let at = freqs_hz.partition_point(|x| *x < f).min(n - 1);
                if at > 0 && (f - freqs_hz[at - 1]).abs() < (freqs_hz[at] - f).abs() { at - 1 } else { at }
            })
            .collect();
        kept.dedup();
        kept
    }
}

/// A validated sweep: what the job runs.
#[derive(Clone, Debug)]
pub struct SweepPlan {
    pub name: String,
    pub subjects: Vec<Subject>,
    pub postures: Vec<Posture>,
    /// The feature sets; every subject × posture runs with each.
    pub feature_sets: Vec<crate::model::Features>,
    /// The seats: the design's points with the fixed values, or the one reference seat.
    pub seats: Vec<SeatDesignPoint>,
    pub design: Option<super::design::SeatDesign>,
    /// The excitations with their labels; the first is `[excitation]` itself when nothing is swept.
    pub excitations: Vec<(String, Excitation)>,
    pub time_step_s: f64,
    pub integrator: crate::solver::Integrator,
    pub precision: Precision,
    pub decimation: usize,
    pub welch_segment_len: usize,
    /// The rows `spectra.parquet` keeps.
    pub spectra: SpectraSelection,
    /// Which variants' time histories to write: none, all, or the listed ids.
    pub timeseries: TimeseriesSelection,
    pub batch_variants: Option<usize>,
    /// A parameter set applied to every variant, and the condition whose values it adds.
    pub parameter_set: Option<(crate::model::parameters::ParameterSet, Option<String>)>,
    /// The files the sweep read, hashed, and the binary that read them.
    pub inputs: super::inputs::RunInputs,
}

/// Which variants' time histories are written.
#[derive(Clone, Debug, PartialEq)]
pub enum TimeseriesSelection {
    None,
    All,
    Variants(Vec<u64>),
}

impl TimeseriesSelection {
    pub fn includes(&self, id: u64) -> bool {
        match self {
            TimeseriesSelection::None => false,
            TimeseriesSelection::All => true,
            TimeseriesSelection::Variants(ids) => ids.contains(&id),
        }
    }
}

impl SweepPlan {
    /// The longest excitation (s).
    pub fn max_duration_s(&self) -> f64 {
        self.excitations.iter().map(|(_, e)| e.total_duration_s()).fold(0.0, f64::max)
    }
}

/// The excitations of `[excitation]` and `[[excitation_sweep]]`, labelled by their swept fields.
fn expand_excitations(
    base: &Excitation,
    sweep: &[std::collections::BTreeMap<String, Vec<toml::Value>>],
) -> Result<Vec<(String, Excitation)>, Vec<String>> {
    let kind = serde_json::to_value(base).ok().and_then(|v| v["kind"].as_str().map(str::to_string)).unwrap_or_default();
    if sweep.is_empty() {
        return Ok(vec![(kind, base.clone())]);
    }
    let json = serde_json::to_value(base).map_err(|e| vec![e.to_string()])?;
    let mut problems = Vec::new();
    let mut out = Vec::new();
    for (t, table) in sweep.iter().enumerate() {
        let mut combos: Vec<(String, serde_json::Value)> = vec![(kind.clone(), json.clone())];
        for (key, values) in table {
            if key == "kind" {
                problems.push(format!("excitation_sweep[{t}].kind: the kind is not swept; give another sweep file"));
                continue;
            }
            if values.is_empty() {
                problems.push(format!("excitation_sweep[{t}].{key}: give at least one value"));
            }
            let mut next = Vec::new();
            for (label, j) in &combos {
                for v in values {
                    let mut j = j.clone();
                    let value = serde_json::to_value(v).map_err(|e| vec![e.to_string()])?;
                    j[key.as_str()] = value.clone();
                    let shown = match &value {
                        serde_json::Value::String(s) => s.clone(),
                        other => other.to_string(),
                    };
                    next.push((format!("{label} {key}={shown}"), j));
                }
            }
            combos = next;
        }
        for (label, j) in combos {
            match serde_json::from_value::<Excitation>(j) {
                Ok(e) => out.push((label, e)),
                Err(e) => problems.push(format!("excitation_sweep[{t}]: {e}")),
            }
        }
    }
    problems.dedup();
    if problems.is_empty() { Ok(out) } else { Err(problems) }
}

/// Reads, parses and validates a sweep file; also returns its text (the manifest hashes it).
pub fn load_sweep(path: &Path) -> anyhow::Result<(String, SweepPlan)> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow::anyhow!("{}: cannot read the sweep file: {e}", path.display()))?;
    let (_, plan) = parse_sweep(&path.display().to_string(), &text)?;
    Ok((text, plan))
}

/// Parses and validates sweep TOML; `file` names the source in messages.
pub fn parse_sweep(file: &str, text: &str) -> anyhow::Result<(SweepSpec, SweepPlan)> {
    let spec: SweepSpec = toml::from_str(text).map_err(|e| {
        crate::excitation::explain_parse_error(file, text, e, |d| {
            d.get("excitation").map(|v| ("excitation".to_string(), v.clone())).into_iter().collect()
        })
    })?;
    let mut problems = Vec::new();
    if spec.schema_version != SCHEMA_VERSION {
        problems.push(format!("schema_version = {} is not supported; valid: {SCHEMA_VERSION}", spec.schema_version));
    }
    let folder = Path::new(file).parent().unwrap_or(Path::new(""));
    let subjects = resolve_population(&spec.population, folder, &mut problems);
    let postures = resolve_postures(&spec.seat, &mut problems);
    if subjects.is_empty() && problems.is_empty() {
        problems.push("population.subjects is empty; name at least one subject (M50, ansur_F05 …)".into());
    }
    if postures.is_empty() && problems.is_empty() {
        problems.push("seat.postures is empty; name at least one posture".into());
    }
    let (h, integrator, precision) = resolve_solver(&spec.solver, &mut problems);
    let feature_sets = spec.model.feature_sets().unwrap_or_else(|p| {
        problems.extend(p);
        vec![]
    });
    let excitations = resolve_excitations(&spec, folder, h, &mut problems);
    let (seats, design) = resolve_seats(&spec.seat, subjects.len(), folder, &mut problems);
    let parameter_set = resolve_parameter_set(&spec.model, folder, &mut problems);
    if spec.solver.batch_variants == Some(0) {
        problems.push("solver.batch_variants = 0 is not valid: give at least 1 (or leave it out)".into());
    }
    let (decimation, welch_segment_len) = resolve_output(&spec.output, h, &excitations, &mut problems);
    problems.extend(spec.output.spectra.problems());
    if problems.is_empty() {
        let joint = design.as_ref().is_some_and(|d| d.pairing == super::design::Pairing::Joint);
        let seats_per_subject = if joint { 1 } else { seats.len() };
        let variants = crate::input::limits::product([
            excitations.len(),
            subjects.len(),
            seats_per_subject,
            postures.len(),
            feature_sets.len(),
        ]);
        check_variant_count(&spec, variants, &mut problems);
    }
    let inputs = input_files(file, text, &spec, &excitations, folder);
    if !problems.is_empty() {
        anyhow::bail!("{}", crate::input::report(file, text, &problems));
    }
    let plan = SweepPlan {
        name: spec.name.clone(),
        subjects,
        postures,
        feature_sets,
        seats,
        design,
        excitations,
        time_step_s: h,
        integrator,
        precision,
        decimation,
        welch_segment_len,
        spectra: spec.output.spectra.clone(),
        timeseries: match (&spec.output.timeseries_variants, spec.output.timeseries) {
            (Some(ids), _) => TimeseriesSelection::Variants(ids.clone()),
            (None, true) => TimeseriesSelection::All,
            (None, false) => TimeseriesSelection::None,
        },
        batch_variants: spec.solver.batch_variants,
        parameter_set,
        inputs,
    };
    Ok((spec, plan))
}

/// The files the sweep `file` (with `text`) reads, hashed: itself, its population file, parameter set,
/// SALib problem and measured records (relative to `folder`).
fn input_files(
    file: &str,
    text: &str,
    spec: &SweepSpec,
    excitations: &[(String, crate::excitation::Excitation)],
    folder: &Path,
) -> super::inputs::RunInputs {
    use super::inputs::{InputFile, blake3_hex, excitation_files, hash_file};
    let mut files =
        vec![InputFile { role: "sweep".into(), path: file.to_string(), blake3: blake3_hex(text.as_bytes()) }];
    let named = [
        ("population.file", spec.population.file.as_ref()),
        ("model.parameters", spec.model.parameters.as_ref()),
        ("seat.design.salib_problem", spec.seat.design.as_ref().and_then(|d| d.salib_problem.as_ref())),
    ];
    for (role, name) in named {
        files.extend(name.and_then(|n| hash_file(role, &folder.join(n))));
    }
    for (label, excitation) in excitations {
        for (k, path) in excitation_files(excitation, folder).iter().enumerate() {
            files.extend(hash_file(&format!("excitation {label}: file {k}"), path));
        }
    }
    super::inputs::RunInputs::new(files)
}

/// Bytes of one expanded variant in the plan (its subject, seat, features and key), about: sizes the
/// message of a sweep past `input::limits::MAX_VARIANTS`.
const VARIANT_PLAN_BYTES: f64 = 1000.0;

/// A sweep that expands to no variant, or asks for the time histories of variants it does not have,
/// would run and write nothing; one past `input::limits::MAX_VARIANTS` would not fit: each refused,
/// saying why.
fn check_variant_count(spec: &SweepSpec, variants: f64, problems: &mut Vec<String>) {
    if let Err(e) = crate::input::limits::check_count(
        "the sweep's variants (excitations × subjects × seats × postures × feature sets)",
        variants,
        crate::input::limits::MAX_VARIANTS,
        "variants",
        VARIANT_PLAN_BYTES,
    ) {
        problems.push(e);
        return;
    }
    let variants = variants as usize;
    if variants == 0 {
        let empty = if spec.model.feature_sets.as_ref().is_some_and(|f| f.is_empty()) {
            "model.feature_sets = [] lists no feature set; give at least one ([] inside it is the reference model)"
        } else {
            "no excitation, subject, seat, posture or feature set"
        };
        problems.push(format!("the sweep has no variants to run: {empty}"));
    }
    if let Some(ids) = &spec.output.timeseries_variants {
        for id in ids.iter().filter(|id| **id as usize >= variants) {
            problems.push(format!(
                "output.timeseries_variants: variant {id} does not exist; the sweep has {variants} variant(s) (ids 0–{})",
                variants.saturating_sub(1)
            ));
        }
    }
}

/// `[population]`: the named subjects, then those of the population file (relative to `folder`).
fn resolve_population(population: &PopulationSpec, folder: &Path, problems: &mut Vec<String>) -> Vec<Subject> {
    let ansur = crate::population::AnsurDerived::built_in();
    let mut subjects: Vec<Subject> = population
        .subjects
        .iter()
        .filter_map(|s| match crate::population::named_subject(&ansur, s) {
            Some(subject) => Some(subject),
            None => {
                problems.push(format!(
                    "population.subjects: \"{s}\" is not a known subject; valid: M50 (seed 001's model), or ansur_F05, ansur_M95 … (an ANSUR II percentile, 01–99)"
                ));
                None
            }
        })
        .collect();
    if let Some(name) = &population.file {
        let path = folder.join(name);
        match std::fs::read_to_string(&path) {
            Ok(text) => match crate::population::load_population(&path.display().to_string(), &text) {
                Ok(more) => subjects.extend(more),
                Err(e) => problems.push(format!("population.file: {e}")),
            },
            Err(e) => problems.push(format!("population.file = \"{name}\": cannot read {}: {e}", path.display())),
        }
    }
    subjects
}

/// The value named `name` under `key`, if given and valid (a bad name is a problem, and `None`).
fn by_name_or<T>(
    name: Option<&str>,
    key: &str,
    by_name: fn(&str) -> Result<T, String>,
    problems: &mut Vec<String>,
) -> Option<T> {
    by_name(name?).map_err(|e| problems.push(format!("{key}: {e}"))).ok()
}

/// `seat.postures`, by name, on `seat.surface` with the feet as `seat.feet` says.
fn resolve_postures(seat: &SeatSpec, problems: &mut Vec<String>) -> Vec<Posture> {
    let surface = by_name_or(seat.surface.as_deref(), "seat.surface", crate::model::SeatSurface::by_name, problems)
        .unwrap_or(crate::model::SeatSurface::Cushion);
    let feet = by_name_or(seat.feet.as_deref(), "seat.feet", crate::model::Feet::by_name, problems)
        .unwrap_or(crate::model::Feet::Moving);
    seat.postures
        .iter()
        .filter_map(|p| {
            Posture::by_name(p).map(|posture| Posture { surface, feet, ..posture }).or_else(|| {
                problems.push(format!(
                    "seat.postures: \"{p}\" is not a known posture; valid: {}",
                    Posture::BUILT_IN.join(", ")
                ));
                None
            })
        })
        .collect()
}

/// `[solver]`: the time step (s), the integrator and the precision.
fn resolve_solver(solver: &SolverSpec, problems: &mut Vec<String>) -> (f64, crate::solver::Integrator, Precision) {
    let h = solver.time_step_s;
    if let Err(e) = crate::input::limits::check_time_step("solver.time_step_s", h) {
        problems.push(e);
    }
    let precision = match solver.precision.as_str() {
        "f32" => Precision::F32,
        "f64" => Precision::F64,
        other => {
            problems.push(format!("solver.precision = \"{other}\" is not valid; valid: f32, f64"));
            Precision::F64
        }
    };
    let integrator = match solver.integrator.as_deref() {
        None => crate::solver::Integrator::Rk4,
        Some(name) => crate::solver::Integrator::parse(name).unwrap_or_else(|| {
            problems.push(format!("solver.integrator = \"{name}\" is not valid; valid: rk4, ros34pw2"));
            crate::solver::Integrator::Rk4
        }),
    };
    (h, integrator, precision)
}

/// `[excitation]` and `[[excitation_sweep]]`: each excitation labelled, its files loaded (relative to
/// `folder`) and validated at time step `h`.
fn resolve_excitations(
    spec: &SweepSpec,
    folder: &Path,
    h: f64,
    problems: &mut Vec<String>,
) -> Vec<(String, Excitation)> {
    let excitations = expand_excitations(&spec.excitation, &spec.excitation_sweep).unwrap_or_else(|p| {
        problems.extend(p);
        vec![]
    });
    let mut loaded = Vec::new();
    for (label, mut excitation) in excitations {
        let key =
            if spec.excitation_sweep.is_empty() { "excitation".to_string() } else { format!("excitation ({label})") };
        match excitation.load(folder) {
            Err(e) => problems.push(format!("{key}: {e}")),
            Ok(()) => {
                if crate::input::limits::check_time_step("", h).is_ok()
                    && let Err(e) = excitation.validate(h)
                {
                    problems.push(if spec.excitation_sweep.is_empty() {
                        format!("excitation.{e}")
                    } else {
                        format!("{key}: {e}")
                    });
                }
            }
        }
        loaded.push((label, excitation));
    }
    loaded
}

/// `[seat.values]` and `[seat.design]`: the seats (design points with the fixed values added) and the
/// design; a joint design needs as many points as there are `subjects`.
/// `[seat.design]` with its variables read from `salib_problem` when it names one.
fn with_salib_problem(d: &super::design::DesignSpec, folder: &Path) -> Result<super::design::DesignSpec, String> {
    let Some(file) = &d.salib_problem else { return Ok(d.clone()) };
    if !d.variables.is_empty() {
        return Err("seat.design: give variables or salib_problem, not both".into());
    }
    let variables =
        super::salib::read_problem(&folder.join(file)).map_err(|e| format!("seat.design.salib_problem: {e}"))?;
    Ok(super::design::DesignSpec { variables, ..d.clone() })
}

fn resolve_seats(
    seat: &SeatSpec,
    subjects: usize,
    folder: &Path,
    problems: &mut Vec<String>,
) -> (Vec<SeatDesignPoint>, Option<super::design::SeatDesign>) {
    let fixed = super::design::fixed_values(&seat.values).unwrap_or_else(|p| {
        problems.extend(p);
        vec![]
    });
    let spec = seat.design.as_ref().and_then(|d| with_salib_problem(d, folder).map_err(|e| problems.push(e)).ok());
    let design = spec.as_ref().and_then(|d| super::design::expand_design(d).map_err(|p| problems.extend(p)).ok());
    let seats: Vec<SeatDesignPoint> = match &design {
        Some(d) => d
            .points
            .iter()
            .map(|p| {
                let mut point = p.clone();
                point.values.extend(fixed.iter().filter(|(k, _)| !d.variables.contains(k)).cloned());
                point
            })
            .collect(),
        None => vec![SeatDesignPoint { index: 0, values: fixed.clone() }],
    };
    if let Some(d) = &design
        && d.pairing == super::design::Pairing::Joint
        && d.points.len() != subjects
        && problems.is_empty()
    {
        problems.push(format!(
            "seat.design.pairing = \"joint\" pairs subject i with design point i: the design has {} points and the population {} subjects; give as many of each, or pairing = \"crossed\"",
            d.points.len(),
            subjects
        ));
    }
    (seats, design)
}

/// The parameter set of a sweep that names none: the default occupant, refitted to the field's
/// reference data (`sweeps/data/reference_fit.toml`).
pub const DEFAULT_PARAMETERS: &str = "builtin:reference_fit";

/// `model.parameters` (a parameter set file relative to `folder`, [`DEFAULT_PARAMETERS`] when absent)
/// and `model.parameters_condition`.
fn resolve_parameter_set(
    model: &ModelSpec,
    folder: &Path,
    problems: &mut Vec<String>,
) -> Option<(crate::model::parameters::ParameterSet, Option<String>)> {
    if model.parameters.is_none() && model.parameters_condition.is_some() {
        problems.push("model.parameters_condition: give model.parameters (the parameter set file) too".into());
        return None;
    }
    let name = model.parameters.as_deref().unwrap_or(DEFAULT_PARAMETERS);
    let path = folder.join(name);
    match crate::model::parameters::ParameterSet::load(&path) {
        Ok(set) => {
            if let Some(c) = &model.parameters_condition
                && !set.conditions.contains_key(c)
            {
                problems.push(format!(
                    "model.parameters_condition = \"{c}\": {} has no such condition; it has {:?}",
                    path.display(),
                    set.conditions.keys().collect::<Vec<_>>()
                ));
            }
            Some((set, model.parameters_condition.clone()))
        }
        Err(e) => {
            problems.push(format!("model.parameters: {e}"));
            None
        }
    }
}

/// `[output]`: the recording's decimation of the solver rate `1/h`, and the Welch segment (samples),
/// which must fit the shortest of `excitations`.
fn resolve_output(
    output: &OutputSpec,
    h: f64,
    excitations: &[(String, Excitation)],
    problems: &mut Vec<String>,
) -> (usize, usize) {
    let shortest_s = excitations.iter().map(|(_, e)| e.total_duration_s()).fold(f64::INFINITY, f64::min);
    let rate = output.sample_rate_hz;
    let decimation = if h > 0.0 && rate > 0.0 { (1.0 / (h * rate)).round() as usize } else { 0 };
    if decimation == 0 || ((decimation as f64) * h * rate - 1.0).abs() > 1e-9 {
        problems.push(format!(
            "output.sample_rate_hz = {rate} is not valid: it must divide the solver rate {} Hz (for example {} Hz)",
            1.0 / h,
            1.0 / (h * 5.0)
        ));
    }
    let welch_segment_len = (output.welch_segment_s * rate).round() as usize;
    if welch_segment_len < 16 || output.welch_segment_s > shortest_s {
        problems.push(format!(
            "output.welch_segment_s = {} is not valid: need at least 16 samples and at most the excitation's {} s",
            output.welch_segment_s, shortest_s
        ));
    }
    (decimation, welch_segment_len)
}

#[cfg(test)]
mod tests {
    use super::*;

    const QUICKSTART: &str = include_str!("../../sweeps/quickstart.toml");

    /// The quickstart without its `[model]` table (the tests add their own).
    fn good() -> String {
        let start = QUICKSTART.find("[model]").expect("the quickstart has a [model] table");
        let end = QUICKSTART.find("[excitation]").expect("and an [excitation]");
        format!("{}{}", &QUICKSTART[..start], &QUICKSTART[end..])
    }

    #[test]
    fn the_quickstart_file_parses() {
        let (_, plan) = parse_sweep("quickstart.toml", QUICKSTART).unwrap();
        assert_eq!(plan.decimation, 5);
        assert_eq!(plan.excitations[0].1.sample(1e-3).dominant_axis(), 2);
    }

    #[test]
    fn feature_parameters_are_swept_and_bad_ones_refused() {
        let with = |table: &str| {
            good().replace(
                "[excitation]",
                &format!(
                    "[model]\nfeature_sets = [[\"muscle_tension\"], [\"muscle_tension\", \"no_head_in_space\"], []]\n\n[model.sweep]\n{table}\n\n[excitation]"
                ),
            )
        };
        let (_, plan) = parse_sweep("q.toml", &with("\"muscle_tension.stiffness_factor\" = [1.0, 1.5, 2.0]")).unwrap();
        // The sets with muscle tension on run once per value, the relaxed set once.
        assert_eq!(plan.feature_sets.len(), 7);
        let factors: Vec<f64> =
            plan.feature_sets[..6].iter().map(|f| f.muscle_tension.unwrap().stiffness_factor).collect();
        assert_eq!(factors, vec![1.0, 1.5, 2.0, 1.0, 1.5, 2.0]);
        assert!(!plan.feature_sets[3].head_in_space);
        assert!(plan.feature_sets[6].muscle_tension.is_none());
        let err = parse_sweep("q.toml", &with("\"separate_arms.shoulder_stiffness_nm_per_rad\" = [10.0]"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("no feature set has separate_arms on"), "{err}");
        let err = parse_sweep("q.toml", &with("\"muscle_tension.stiffnes\" = [1.0]")).unwrap_err().to_string();
        assert!(
            err.contains("\"stiffnes\" is not a parameter of muscle_tension; valid:")
                && err.contains("stiffness_factor"),
            "{err}"
        );
        let err = parse_sweep("q.toml", &with("\"muscle_tension.stiffness_factor\" = [0.5]")).unwrap_err().to_string();
        assert!(err.contains("model.sweep.muscle_tension.stiffness_factor = 0.5 is not valid; valid: 1–10"), "{err}");
        assert!(err.contains("1 problem(s)"), "the same problem once, not once per set: {err}");
    }

    /// A parameter table turns its feature on for a `features` list (foam included), and applies only
    /// where its feature is on in `feature_sets`.
    #[test]
    fn parameter_tables_set_their_features() {
        let with = |model: &str| good().replace("[excitation]", &format!("[model]\n{model}\n\n[excitation]"));
        let (_, plan) = parse_sweep("q.toml", &with("[model.foam_nonlinearity]\nhysteresis = 0.3")).unwrap();
        assert_eq!(plan.feature_sets[0].foam_nonlinearity.unwrap().hysteresis, 0.3);
        let sets = with("feature_sets = [[], [\"foam_nonlinearity\"]]\n[model.foam_nonlinearity]\nhysteresis = 0.3");
        let (_, plan) = parse_sweep("q.toml", &sets).unwrap();
        assert!(plan.feature_sets[0].foam_nonlinearity.is_none());
        assert_eq!(plan.feature_sets[1].foam_nonlinearity.unwrap().hysteresis, 0.3);
    }

    #[test]
    fn unknown_keys_are_refused_with_the_key_named() {
        let bad = good().replace("timeseries = true", "timeseries = true\ncolour = \"red\"");
        let err = parse_sweep("q.toml", &bad).unwrap_err().to_string();
        assert!(err.starts_with("q.toml:") && err.contains("unknown field `colour`"), "{err}");
    }

    #[test]
    fn the_feet_are_named_and_a_bad_name_lists_the_valid_ones() {
        let ok = good().replace("postures = [\"erect_high\"]", "postures = [\"erect_high\"]\nfeet = \"stationary\"");
        let (_, plan) = parse_sweep("q.toml", &ok).unwrap();
        assert_eq!(plan.postures[0].feet, crate::model::Feet::Stationary);
        let err = parse_sweep("q.toml", &ok.replace("\"stationary\"", "\"floating\"")).unwrap_err().to_string();
        assert!(
            err.contains("seat.feet: \"floating\" is not a place for the feet; valid: moving, stationary"),
            "{err}"
        );
    }

    #[test]
    fn every_semantic_problem_is_reported_at_once() {
        let bad =
            good().replace("\"erect_high\"", "\"lounging\"").replace("precision = \"f64\"", "precision = \"f16\"");
        let err = parse_sweep("q.toml", &bad).unwrap_err().to_string();
        assert!(err.contains("2 problem(s)"), "{err}");
        assert!(err.contains("seat.postures: \"lounging\" is not a known posture; valid: erect_high"), "{err}");
        assert!(err.contains("solver.precision = \"f16\" is not valid; valid: f32, f64"), "{err}");
        let line = |key: &str| bad.lines().position(|l| l.starts_with(key)).unwrap() + 1;
        let (postures, precision) = (line("postures ="), line("precision ="));
        assert!(err.contains(&format!("line {postures}: seat.postures")), "{err}");
        assert!(err.contains(&format!("line {precision}: solver.precision")), "{err}");
    }
}
