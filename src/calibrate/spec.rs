//! The calibration file (`ridesweep calibrate CALIB.toml`): measured data, the conditions that produced
//! them, the parameters to fit (intrinsic: shared by every condition; extrinsic: one value per
//! condition) with bounds and optional priors, the objective, the optimiser and the protocol. Parsed
//! into raw types that refuse unknown keys, then validated with every problem listed together.

use super::measured::{Measured, MeasuredKind};
use crate::excitation::Excitation;
use crate::math::sampling::UnitRange;
use crate::model::{Posture, Subject};
use serde::Deserialize;
use std::path::Path;

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationSpec {
    pub schema_version: u32,
    pub name: String,
    pub measured: MeasuredSpec,
    pub conditions: Vec<ConditionSpec>,
    pub parameters: Vec<ParameterSpec>,
    pub objective: String,
    pub optimiser: OptimiserSpec,
    /// `joint` (every parameter fitted at once over all conditions) or `two_stage` (seed 000: each
    /// condition fitted alone, then the intrinsic values of the best-fitting condition fixed for all and
    /// only the extrinsic ones fitted per condition).
    #[serde(default = "default_protocol")]
    pub protocol: String,
    /// `linearised` (|H(f)| of the linearised model: fast; transfer functions and steady dwells) or
    /// `nonlinear` (the time-domain solver, a generation's candidates as one batch per condition).
    #[serde(default = "default_evaluation")]
    pub evaluation: String,
    #[serde(default = "default_time_step")]
    pub time_step_s: f64,
    /// The time-domain solver's integrator: `rk4` (default) or `ros34pw2` (L-stable, for steps of a
    /// few ms: `solver::rosenbrock`).
    #[serde(default = "default_integrator")]
    pub integrator: String,
    /// Welch's segment length (s) of time-domain transfer functions; default 4 (0.25 Hz bins).
    #[serde(default = "default_welch_segment")]
    pub welch_segment_s: f64,
    /// Whether to compute each fitted parameter's profile-likelihood 95 % interval (`joint` protocol;
    /// about one refit per step of 1/40 of each range).
    #[serde(default)]
    pub profile: bool,
    /// Model parameters held at these values in every condition and not fitted (a condition's own
    /// `fixed_parameters` override them): part of the occupant fitted, so `calibrated.toml` carries
    /// them beside the fitted values and reproduces that occupant.
    #[serde(default)]
    pub fixed_parameters: std::collections::BTreeMap<String, f64>,
    /// A gap diagnosis's own table (`ridesweep diagnose`, read by `diagnose::spec`); calibration
    /// ignores it, so that a diagnosis file is a calibration file.
    #[serde(default)]
    pub diagnosis: Option<toml::Table>,
}

fn default_welch_segment() -> f64 {
    4.0
}

fn default_protocol() -> String {
    "joint".into()
}
fn default_evaluation() -> String {
    "linearised".into()
}
fn default_time_step() -> f64 {
    0.001
}
fn default_integrator() -> String {
    "rk4".into()
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasuredSpec {
    /// CSV, relative to the calibration file's folder.
    pub file: String,
    /// `dwell_peaks` (seed 000 Table 4 form) or `transfer_function` (docs/design.md §6 long form).
    pub kind: String,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConditionSpec {
    /// The condition's id in the measured data (seed 000: the case number).
    pub id: String,
    pub excitation: Option<Excitation>,
    #[serde(default = "default_posture")]
    pub posture: String,
    /// `cushion` (default) or `rigid`: what the subject sat on (`model::SeatSurface`).
    #[serde(default)]
    pub surface: Option<String>,
    /// `moving` (default) or `stationary`: where the subject's feet rested (`model::Feet`).
    #[serde(default)]
    pub feet: Option<String>,
    /// A subject name (`M50`, `ansur_M50` …).
    #[serde(default = "default_subject")]
    pub subject: String,
    /// Features on (or off with `no_`) for this condition (`muscle_tension` for tensed).
    #[serde(default)]
    pub features: Vec<String>,
    /// Model parameters held at these values in this condition and not fitted, by the names of
    /// `model::parameters` (`integral_rate_per_s = 0.0`, `"seat.buttock_stiffness_n_per_m" = 40000.0`):
    /// what the study knows about its occupant or seat. Applied after `features`, before the fit's values.
    #[serde(default)]
    pub fixed_parameters: std::collections::BTreeMap<String, f64>,
}

fn default_posture() -> String {
    "erect_high".into()
}
fn default_subject() -> String {
    "M50".into()
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterSpec {
    /// A model parameter name (`calibrate::params`).
    pub name: String,
    /// `intrinsic` or `extrinsic`.
    pub group: String,
    pub min: f64,
    pub max: f64,
    /// `linear` (default) or `log`.
    #[serde(default)]
    pub scale: Option<String>,
    /// A Gaussian prior (mean, standard deviation), in the parameter's unit: adds ((x − mean)/sd)².
    pub prior: Option<[f64; 2]>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimiserSpec {
    /// `cmaes`, `genetic` or `levenberg_marquardt` (least squares: needs `objective = "log_gain"`;
    /// conditions evaluated on the time-domain solver are minimised by CMA-ES).
    pub kind: String,
    /// Candidates per generation (default: CMA-ES 4 + ⌊3 ln d⌋; genetic 50, seed 000's).
    pub population: Option<usize>,
    #[serde(default = "default_generations")]
    pub max_generations: usize,
    /// Stop when the objective falls below this (seed 000: 0.1).
    #[serde(default)]
    pub target: f64,
    /// Stop after this many generations without improvement (seed 000: 5).
    #[serde(default = "default_stall")]
    pub stall_generations: usize,
    #[serde(default = "default_starts")]
    pub starts: usize,
    #[serde(default)]
    pub seed: u64,
}

fn default_generations() -> usize {
    60
}
fn default_stall() -> usize {
    5
}
fn default_starts() -> usize {
    1
}

/// One fitted parameter, validated.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FitParameter {
    pub name: String,
    pub extrinsic: bool,
    /// Its bounds and scale.
    pub range: UnitRange,
    pub prior: Option<[f64; 2]>,
}

impl FitParameter {
    /// The value at `u` ∈ [0, 1] (clamped).
    pub fn value(&self, u: f64) -> f64 {
        self.range.value(u.clamp(0.0, 1.0))
    }

    /// d value / d u at `u`.
    pub fn slope(&self, u: f64) -> f64 {
        self.range.slope(u.clamp(0.0, 1.0))
    }
}

/// One validated condition.
#[derive(Clone, Debug)]
pub struct Condition {
    pub id: String,
    pub excitation: Excitation,
    pub posture: Posture,
    pub subject: Subject,
    pub features: crate::model::Features,
    /// Model parameters held fixed in this condition (name, value), applied before the fit's values.
    pub fixed: Vec<(String, f64)>,
}

impl Condition {
    /// The occupant of this condition with its fixed parameters, then the assignment `values`
    /// (parameter name, value), and the parameters it was assembled from.
    pub fn assembled(
        &self,
        values: &[(String, f64)],
    ) -> Result<(crate::model::Model, crate::model::EhmParameters), String> {
        let mut params = crate::model::EhmParameters { features: self.features.clone(), ..Default::default() };
        let mut posture = self.posture.clone();
        for (name, v) in self.fixed.iter().chain(values) {
            crate::model::parameters::apply(name, *v, &mut params, &mut posture)?;
        }
        let model =
            crate::solver::assemble_levelled(self.subject.clone(), posture, &params).map_err(|e| e.to_string())?;
        Ok((model, params))
    }
}

pub const OBJECTIVES: [&str; 3] = ["seed000", "seed001", "log_gain"];

/// A validated calibration.
#[derive(Clone, Debug)]
pub struct CalibrationPlan {
    pub name: String,
    pub measured: Measured,
    pub conditions: Vec<Condition>,
    pub parameters: Vec<FitParameter>,
    pub objective: String,
    pub optimiser: OptimiserSpec,
    pub two_stage: bool,
    pub nonlinear: bool,
    pub time_step_s: f64,
    /// The time-domain solver's integrator.
    pub integrator: crate::solver::Integrator,
    /// Welch's segment length (s) of time-domain transfer functions.
    pub welch_segment_s: f64,
    /// Whether the report gives profile-likelihood intervals (`joint` protocol).
    pub profile: bool,
    /// The top-level `fixed_parameters` (name, value), written into `calibrated.toml`.
    pub fixed: Vec<(String, f64)>,
}

/// Parses and validates a calibration file; `file` names it in messages and locates relative paths.
pub fn parse_calibration(file: &str, text: &str) -> anyhow::Result<CalibrationPlan> {
    let spec: CalibrationSpec = toml::from_str(text).map_err(|e| {
        crate::excitation::explain_parse_error(file, text, e, |d| {
            let conditions = d.get("conditions").and_then(toml::Value::as_array).cloned().unwrap_or_default();
            conditions
                .iter()
                .enumerate()
                .filter_map(|(i, c)| c.get("excitation").map(|v| (format!("conditions[{i}].excitation"), v.clone())))
                .collect()
        })
    })?;
    let mut problems = Vec::new();
    if spec.schema_version != 1 {
        problems.push(format!("schema_version = {} is not supported; valid: 1", spec.schema_version));
    }
    let folder = Path::new(file).parent().unwrap_or(Path::new(""));
    let measured = resolve_measured(&spec.measured, folder, &mut problems);
    let conditions = resolve_conditions(&spec, measured.as_ref(), &mut problems);
    let parameters = resolve_parameters(&spec.parameters, &mut problems);
    check_settings(&spec, measured.as_ref(), &mut problems);
    // Channels are looked up in the assembled models, once everything they are built from is valid.
    if let Some(m) = &measured
        && problems.is_empty()
    {
        problems.extend(channel_problems(m, &conditions, spec.time_step_s));
    }
    if !problems.is_empty() {
        return Err(crate::input::report(file, text, &problems).into());
    }
    Ok(CalibrationPlan {
        name: spec.name,
        measured: measured.expect("no problems"),
        conditions,
        parameters,
        objective: spec.objective,
        optimiser: spec.optimiser,
        two_stage: spec.protocol == "two_stage",
        nonlinear: spec.evaluation == "nonlinear",
        time_step_s: spec.time_step_s,
        integrator: crate::solver::Integrator::parse(&spec.integrator).expect("no problems"),
        welch_segment_s: spec.welch_segment_s,
        profile: spec.profile,
        fixed: spec.fixed_parameters.iter().map(|(n, v)| (n.clone(), *v)).collect(),
    })
}

/// `[measured]`: the data file (relative to `folder`) read as its kind.
fn resolve_measured(spec: &MeasuredSpec, folder: &Path, problems: &mut Vec<String>) -> Option<Measured> {
    let kind = match spec.kind.as_str() {
        "dwell_peaks" => Some(MeasuredKind::DwellPeaks),
        "transfer_function" => Some(MeasuredKind::TransferFunction),
        other => {
            problems.push(format!("measured.kind = \"{other}\" is not valid; valid: dwell_peaks, transfer_function"));
            None
        }
    };
    kind.and_then(|k| match Measured::load(&folder.join(&spec.file), k) {
        Ok(m) => Some(m),
        Err(e) => {
            problems.push(format!("measured.file: {e}"));
            None
        }
    })
}

/// `[[conditions]]`: each condition's subject, posture, features and excitation, and its measured data.
fn resolve_conditions(
    spec: &CalibrationSpec,
    measured: Option<&Measured>,
    problems: &mut Vec<String>,
) -> Vec<Condition> {
    let ansur = crate::population::AnsurDerived::built_in();
    let shared_fixed = fixed_parameter_problems("fixed_parameters", &spec.fixed_parameters, &spec.parameters, problems);
    let mut conditions = Vec::new();
    for (i, c) in spec.conditions.iter().enumerate() {
        let key = format!("conditions[{i}] (id {})", c.id);
        // Two conditions under one id would each be fitted to both's data.
        if let Some(j) = spec.conditions[..i].iter().position(|o| o.id == c.id) {
            problems.push(format!(
                "{key}.id: \"{}\" is already the id of conditions[{j}]; give every condition its own id",
                c.id
            ));
        }
        let subject = crate::population::named_subject(&ansur, &c.subject);
        if subject.is_none() {
            problems.push(format!(
                "{key}.subject: \"{}\" is not a known subject; valid: M50, ansur_F05 … ansur_M95",
                c.subject
            ));
        }
        let posture = condition_posture(&key, c, problems);
        let features = crate::model::Features::from_names(&c.features)
            .map_err(|e| problems.push(format!("{key}.features: {e}")))
            .ok();
        let excitation = match &c.excitation {
            // An invalid time step is its own problem (check_settings), not the excitations'.
            Some(_) if crate::input::limits::check_time_step("", spec.time_step_s).is_err() => None,
            Some(e) => match e.validate(spec.time_step_s) {
                Ok(()) => Some(e.clone()),
                Err(err) => {
                    problems.push(format!("{key}.excitation.{err}"));
                    None
                }
            },
            None => {
                problems.push(format!("{key}: the condition names no excitation; give excitation = {{ kind = … }}"));
                None
            }
        };
        if let Some(m) = measured
            && !m.condition_ids().contains(&c.id)
        {
            problems.push(format!(
                "{key}: the measured data have no condition \"{}\"; they have {:?}",
                c.id,
                m.condition_ids()
            ));
        }
        let own = fixed_parameter_problems(&key, &c.fixed_parameters, &spec.parameters, problems);
        let fixed: Vec<(String, f64)> =
            shared_fixed.iter().filter(|(n, _)| !c.fixed_parameters.contains_key(n)).cloned().chain(own).collect();
        if let (Some(excitation), Some(posture), Some(subject), Some(features)) =
            (excitation, posture, subject, features)
        {
            conditions.push(Condition { id: c.id.clone(), excitation, posture, subject, features, fixed });
        }
    }
    if spec.conditions.is_empty() {
        problems.push("conditions is empty: give at least one [[conditions]]".into());
    }
    conditions
}

/// Condition `c`'s posture (by name) on its seat surface with its feet; problems are listed under
/// `key`.
fn condition_posture(key: &str, c: &ConditionSpec, problems: &mut Vec<String>) -> Option<Posture> {
    let mut posture = Posture::by_name(&c.posture);
    if posture.is_none() {
        problems.push(format!(
            "{key}.posture: \"{}\" is not valid; valid: {}",
            c.posture,
            Posture::BUILT_IN.join(", ")
        ));
    }
    let surface = crate::input::by_name_or(
        c.surface.as_deref(),
        &format!("{key}.surface"),
        crate::model::SeatSurface::by_name,
        problems,
    );
    let feet =
        crate::input::by_name_or(c.feet.as_deref(), &format!("{key}.feet"), crate::model::Feet::by_name, problems);
    if let Some(p) = posture.as_mut() {
        p.surface = surface.unwrap_or(p.surface);
        p.feet = feet.unwrap_or(p.feet);
    }
    posture
}

/// `fixed_parameters` (name, value) of a condition (`key` its key) or of the whole calibration
/// (`key` = `fixed_parameters`), each a valid model parameter and value and not also one the fit
/// moves; problems are listed under `key`.
fn fixed_parameter_problems(
    key: &str,
    fixed_parameters: &std::collections::BTreeMap<String, f64>,
    fitted: &[ParameterSpec],
    problems: &mut Vec<String>,
) -> Vec<(String, f64)> {
    for (name, value) in fixed_parameters {
        let at = if key == "fixed_parameters" {
            format!("fixed_parameters.\"{name}\"")
        } else {
            format!("{key}.fixed_parameters.\"{name}\"")
        };
        match crate::model::parameters::check_name(name) {
            Err(e) => problems.push(format!("{at}: {e}")),
            Ok(()) => problems.extend(crate::model::parameters::check(&at, name, *value).err()),
        }
        if fitted.iter().any(|p| &p.name == name) {
            problems.push(format!(
                "{at}: the parameter is also in [[parameters]], which fits it; fix it or fit it, not both"
            ));
        }
    }
    fixed_parameters.iter().map(|(n, v)| (n.clone(), *v)).collect()
}

/// `[[parameters]]`: each parameter's name, group, bounds, scale and prior.
fn resolve_parameters(specs: &[ParameterSpec], problems: &mut Vec<String>) -> Vec<FitParameter> {
    let mut parameters = Vec::new();
    for (i, p) in specs.iter().enumerate() {
        let key = format!("parameters[{i}] ({})", p.name);
        // A parameter named twice would be fitted twice, the last value winning.
        if let Some(j) = specs[..i].iter().position(|o| o.name == p.name) {
            problems.push(format!("{key}.name: \"{}\" is already parameters[{j}]; name each parameter once", p.name));
        }
        match crate::model::parameters::check_name(&p.name) {
            Err(e) => problems.push(format!("{key}.name: {e}")),
            // The fit may go anywhere between the bounds: both must be valid values of the parameter.
            Ok(()) => {
                problems.extend([("min", p.min), ("max", p.max)].into_iter().filter_map(|(which, v)| {
                    crate::model::parameters::check(&format!("{key}.{which}"), &p.name, v).err()
                }))
            }
        }
        let extrinsic = match p.group.as_str() {
            "intrinsic" => false,
            "extrinsic" => true,
            other => {
                problems.push(format!("{key}.group = \"{other}\" is not valid; valid: intrinsic, extrinsic"));
                false
            }
        };
        if !(p.min.is_finite() && p.max.is_finite() && p.min < p.max) {
            problems.push(format!(
                "{key}: bounds reversed or not finite (min = {}, max = {}); need min < max",
                p.min, p.max
            ));
        }
        let log = match p.scale.as_deref() {
            None | Some("linear") => false,
            Some("log") if p.min > 0.0 => true,
            Some("log") => {
                problems.push(format!("{key}.scale = \"log\" needs min > 0 (min = {})", p.min));
                true
            }
            Some(other) => {
                problems.push(format!("{key}.scale = \"{other}\" is not valid; valid: linear, log"));
                false
            }
        };
        if let Some([_, sd]) = p.prior
            && (sd.is_nan() || sd <= 0.0)
        {
            problems.push(format!("{key}.prior: the standard deviation must be > 0 (got {sd})"));
        }
        parameters.push(FitParameter {
            name: p.name.clone(),
            extrinsic,
            range: UnitRange { min: p.min, max: p.max, log },
            prior: p.prior,
        });
    }
    if specs.is_empty() {
        problems.push("parameters is empty: give at least one [[parameters]]".into());
    }
    parameters
}

/// The optimisers `[optimiser] kind` names.
pub const OPTIMISERS: [&str; 3] = ["cmaes", "genetic", "levenberg_marquardt"];

/// `[optimiser]`: its kind and sizes.
fn optimiser_problems(optimiser: &OptimiserSpec, problems: &mut Vec<String>) {
    if !OPTIMISERS.contains(&optimiser.kind.as_str()) {
        problems.push(format!(
            "optimiser.kind = \"{}\" is not valid; valid: {}",
            optimiser.kind,
            OPTIMISERS.join(", ")
        ));
    }
    // The optimiser's sizes set the run's length: each is bounded so that a typo cannot run for ever.
    if let Some(p) = optimiser.population
        && !(4..=10_000).contains(&p)
    {
        problems.push(format!("optimiser.population = {p} is not valid; valid: 4–10000 candidates per generation"));
    }
    for (key, value, max) in
        [("optimiser.max_generations", optimiser.max_generations, 100_000), ("optimiser.starts", optimiser.starts, 100)]
    {
        if !(1..=max).contains(&value) {
            problems.push(format!("{key} = {value} is not valid; valid: 1–{max}"));
        }
    }
}

/// The problems of a calibration file's `[[parameters]]` and `[optimiser]` given as tables (as a
/// benchmark file holds them for the diagnosis files it writes), each under its key.
pub fn fit_setting_problems(parameters: &[toml::Table], optimiser: &toml::Table) -> Vec<String> {
    let mut problems = Vec::new();
    let mut specs = Vec::new();
    for (i, t) in parameters.iter().enumerate() {
        match ParameterSpec::deserialize(toml::Value::Table(t.clone())) {
            Ok(p) => specs.push(p),
            Err(e) => problems.push(format!("parameters[{i}]: {}", e.message())),
        }
    }
    if problems.is_empty() {
        resolve_parameters(&specs, &mut problems);
    }
    match OptimiserSpec::deserialize(toml::Value::Table(optimiser.clone())) {
        Ok(o) => optimiser_problems(&o, &mut problems),
        Err(e) => problems.push(format!("optimiser: {}", e.message())),
    }
    problems
}

/// The objective (and the data kind it needs), the optimiser, the protocol, the evaluation and the
/// Welch segment.
fn check_settings(spec: &CalibrationSpec, measured: Option<&Measured>, problems: &mut Vec<String>) {
    if !OBJECTIVES.contains(&spec.objective.as_str()) {
        problems.push(format!("objective = \"{}\" is not valid; valid: {}", spec.objective, OBJECTIVES.join(", ")));
    }
    // log_gain takes either kind of data; seed 000's objective dwell peaks, seed 001's transfer functions.
    let needs = match spec.objective.as_str() {
        "seed000" => Some((MeasuredKind::DwellPeaks, "dwell_peaks")),
        "seed001" => Some((MeasuredKind::TransferFunction, "transfer_function")),
        _ => None,
    };
    if let (Some(m), Some((kind, name))) = (measured, needs)
        && m.kind != kind
    {
        problems.push(format!("objective = \"{}\" needs measured.kind = \"{name}\"", spec.objective));
    }
    optimiser_problems(&spec.optimiser, problems);
    if spec.optimiser.kind == "levenberg_marquardt" && spec.objective != "log_gain" {
        problems.push(format!(
            "optimiser.kind = \"levenberg_marquardt\" minimises a sum of squares: it needs objective = \"log_gain\", \
             not \"{}\" (or use kind = \"cmaes\")",
            spec.objective
        ));
    }
    if !["joint", "two_stage"].contains(&spec.protocol.as_str()) {
        problems.push(format!("protocol = \"{}\" is not valid; valid: joint, two_stage", spec.protocol));
    }
    if !["linearised", "nonlinear"].contains(&spec.evaluation.as_str()) {
        problems.push(format!("evaluation = \"{}\" is not valid; valid: linearised, nonlinear", spec.evaluation));
    }
    if let Err(e) = crate::input::limits::check_time_step("time_step_s", spec.time_step_s) {
        problems.push(e);
    }
    if crate::solver::Integrator::parse(&spec.integrator).is_none() {
        problems.push(format!("integrator = \"{}\" is not valid; valid: rk4, ros34pw2", spec.integrator));
    }
    if !(spec.welch_segment_s.is_finite() && spec.welch_segment_s > 0.0) {
        problems.push(format!("welch_segment_s = {} is not valid; valid: a length > 0 s", spec.welch_segment_s));
    }
}

/// Every measured row whose sensor, quantity and axis its condition's model has no channel for, by
/// line, with what the model has.
fn channel_problems(measured: &Measured, conditions: &[Condition], time_step_s: f64) -> Vec<String> {
    let mut problems = Vec::new();
    for c in conditions {
        let Ok((model, _)) = c.assembled(&[]) else { continue };
        let axis = super::channels::ConditionInput::axis_of(&c.excitation, time_step_s);
        for p in measured.of(&c.id) {
            if super::channels::point_channel(&model, measured.kind, p, axis).is_none() {
                let valid: Vec<String> = crate::solver::channels::spectrum_channels(&model, axis)
                    .iter()
                    .map(|s| format!("{} {} {}", s.sensor, s.quantity, s.output_axis))
                    .collect();
                problems.push(format!(
                    "{}: line {}: sensor \"{}\", quantity \"{}\", output_axis \"{}\" is not a channel of condition {}'s model (input axis {}); valid: {}",
                    measured.source,
                    p.line,
                    p.sensor,
                    p.quantity,
                    p.axis,
                    c.id,
                    crate::solver::INPUT_AXES[axis],
                    valid.join(", ")
                ));
            }
        }
    }
    problems
}
