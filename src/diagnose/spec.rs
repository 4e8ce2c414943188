//! The diagnosis file: a calibration file (`calibrate::spec`) plus a `[diagnosis]` table that says
//! which conditions are held out (or how to fold them), which candidate effects to try, how the
//! measured spread is read, and the decision thresholds. Every problem is listed with its key and line.

use super::candidates::{Candidate, CandidateParameter};
use crate::calibrate::spec::{CalibrationPlan, parse_calibration};
use serde::Deserialize;
use std::collections::BTreeMap;

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiagnosisSpec {
    /// Condition ids kept out of every fit and used only to measure.
    pub holdout: Option<Vec<String>>,
    /// `"leave_one_condition_out"`, or named groups of condition ids each held out in turn.
    pub folds: Option<FoldsSpec>,
    /// Candidate effects by feature name (`wobbling_viscera`, `no_head_in_space`,
    /// `sensor_mounting:head`); default every feature turned the other way.
    pub candidates: Option<Vec<String>>,
    /// Bounds overriding a candidate parameter's (`"wobbling_viscera.natural_frequency_hz" = [3, 8]`).
    #[serde(default)]
    pub bounds: BTreeMap<String, [f64; 2]>,
    /// How many subjects the measured value is the mean of: its standard error is spread/√n.
    /// Default 1 (the spread is the value's own uncertainty).
    #[serde(default = "one")]
    pub subjects: f64,
    /// Model-discrepancy standard deviation of a log gain (history matching's model-discrepancy
    /// term); default 0.03 (3 %). Valid 0–1.
    #[serde(default = "default_discrepancy")]
    pub discrepancy: f64,
    /// Bootstrap resamples for the intervals; default 400. Valid 50–100,000.
    #[serde(default = "default_bootstrap")]
    pub bootstrap: usize,
    /// Time-domain evaluations of the design that starts a nonlinear candidate's fit (its own
    /// parameters, Latin hypercube); default 8. Valid 1–1,000.
    #[serde(default = "default_td_points")]
    pub time_domain_points: usize,
    /// How the training tests are read: `asymptotic` (default: χ̄² for the likelihood ratio, χ² for
    /// the fits) or `bootstrap` (against their distributions over replicates of the design made from
    /// the fitted base by the time-domain solver: `diagnose::calibration`).
    #[serde(default = "default_calibration")]
    pub calibration: String,
    /// Replicates of the bootstrap calibration; default 200. Valid 20–10,000.
    #[serde(default = "default_replicates")]
    pub replicates: usize,
    /// The top candidates' effect-parameter intervals: `profile` (default: profile-likelihood 90 %
    /// intervals, the other parameters re-minimised by least squares, beside the Laplace sds) or
    /// `laplace` (the sds alone).
    #[serde(default = "default_intervals")]
    pub intervals: String,
    /// Screening: the number of single candidates fitted in full (multistart least squares), those
    /// with the largest training Δχ² after a short fit (`diagnose::policy::SHORT_FIT_STEPS` steps from
    /// the effect at its default on the base fit); the others keep their short fit. Nonlinear
    /// candidates are always fitted in full. Absent: every candidate is. Valid 1–1,000; needs
    /// `optimiser.kind = "levenberg_marquardt"`.
    pub screen: Option<usize>,
    #[serde(default)]
    pub thresholds: Thresholds,
}

fn default_calibration() -> String {
    "asymptotic".into()
}
fn default_intervals() -> String {
    "profile".into()
}
fn default_replicates() -> usize {
    200
}
fn one() -> f64 {
    1.0
}
fn default_discrepancy() -> f64 {
    0.03
}
fn default_bootstrap() -> usize {
    400
}
fn default_td_points() -> usize {
    8
}

#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum FoldsSpec {
    Rule(String),
    Groups(BTreeMap<String, Vec<String>>),
}

/// The decision thresholds (defaults justified by the withheld-effect benchmark, `gapbench`).
#[derive(Clone, Debug, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Thresholds {
    /// |z| of a band above which a miss is structural (history matching's 3σ rule). Valid 1–10.
    pub implausibility: f64,
    /// The held-out log-likelihood gain (nats) a candidate needs to be accepted. Valid 0–1,000.
    pub min_gain: f64,
    /// Significance of the likelihood-ratio test on the training data. Valid 0–0.5.
    pub lrt_alpha: f64,
    /// A fit is within the noise when its χ² test's p-value is at least this. Valid 0–0.5.
    pub fit_alpha: f64,
    /// Gap-closure fraction at which one candidate (or a pair) counts as explaining the gap, at the
    /// lower end of the closure's bootstrap 95 % interval. Valid 0–1.
    pub explained_closure: f64,
    /// Two candidates tie when their held-out gains differ by less than this many bootstrap standard
    /// deviations of the difference. Valid 0–10.
    pub tie_sd: f64,
    /// A condition is fitted on the time-domain solver where the base model's linearisation misses
    /// its time-domain values by more than this r.m.s. standardised residual. Valid 0–100.
    pub linearisation_tolerance: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            implausibility: 3.0,
            min_gain: 3.0,
            lrt_alpha: 0.01,
            fit_alpha: 0.001,
            explained_closure: 0.5,
            tie_sd: 1.0,
            linearisation_tolerance: 1.0,
        }
    }
}

/// One fold: conditions fitted and conditions held out (indices into the plan's conditions).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Fold {
    pub name: String,
    pub train: Vec<usize>,
    pub test: Vec<usize>,
}

/// A validated diagnosis.
#[derive(Clone, Debug)]
pub struct DiagnosisPlan {
    /// The calibration part, the measured spreads already replaced by the diagnosis's standard
    /// deviations (√((spread/√n)² + (discrepancy·value)²)).
    pub calibration: CalibrationPlan,
    pub folds: Vec<Fold>,
    pub candidates: Vec<Candidate>,
    pub settings: DiagnosisSpec,
}

#[derive(Deserialize)]
struct File {
    diagnosis: Option<DiagnosisSpec>,
}

/// Parses and validates a diagnosis file; `file` names it in messages and locates relative paths.
pub fn parse_diagnosis(file: &str, text: &str) -> anyhow::Result<DiagnosisPlan> {
    let mut calibration = parse_calibration(file, text)?;
    let parsed: File = toml::from_str(text).map_err(|e| crate::input::toml_error(file, e))?;
    let settings = parsed.diagnosis.ok_or_else(|| {
        anyhow::anyhow!("{file}: no [diagnosis] table; a diagnosis file is a calibration file with one (holdout or folds, candidates, thresholds)")
    })?;
    let mut problems = Vec::new();
    let folds = folds(&settings, &calibration, &mut problems);
    let candidates = candidates(&settings, &calibration, &mut problems);
    check_settings(&settings, &mut problems);
    if settings.screen.is_some() && calibration.optimiser.kind != "levenberg_marquardt" {
        problems.push(format!(
            "diagnosis.screen needs least squares (its short fits are Gauss–Newton steps), but optimiser.kind = \"{}\"; valid: optimiser.kind = \"levenberg_marquardt\", or no screen",
            calibration.optimiser.kind
        ));
    }
    if !problems.is_empty() {
        return Err(crate::input::report(file, text, &problems).into());
    }
    let n = settings.subjects;
    for p in &mut calibration.measured.points {
        p.spread = ((p.spread / n.sqrt()).powi(2) + (settings.discrepancy * p.value).powi(2)).sqrt();
    }
    Ok(DiagnosisPlan { calibration, folds, candidates, settings })
}

fn folds(s: &DiagnosisSpec, plan: &CalibrationPlan, problems: &mut Vec<String>) -> Vec<Fold> {
    let ids: Vec<&str> = plan.conditions.iter().map(|c| c.id.as_str()).collect();
    let mut groups: Vec<(String, Vec<usize>, String)> = Vec::new();
    let index = |key: &str, list: &[String], problems: &mut Vec<String>| -> Vec<usize> {
        let mut out = Vec::new();
        for (i, id) in list.iter().enumerate() {
            match ids.iter().position(|c| c == id) {
                Some(k) => out.push(k),
                None => problems
                    .push(format!("{key}[{i}] = \"{id}\" is not a condition of the file; valid: {}", ids.join(", "))),
            }
        }
        out
    };
    match (&s.holdout, &s.folds) {
        (Some(_), Some(_)) => problems.push("diagnosis.folds: give holdout or folds, not both".into()),
        (None, None) => problems.push(
            "diagnosis: give holdout = [condition ids] or folds = \"leave_one_condition_out\" (or named groups)".into(),
        ),
        (Some(list), None) => {
            groups.push(("holdout".into(), index("diagnosis.holdout", list, problems), "diagnosis.holdout".into()))
        }
        (None, Some(FoldsSpec::Rule(rule))) if rule == "leave_one_condition_out" => {
            for (k, id) in ids.iter().enumerate() {
                groups.push((id.to_string(), vec![k], "diagnosis.folds".into()));
            }
        }
        (None, Some(FoldsSpec::Rule(rule))) => problems.push(format!(
            "diagnosis.folds = \"{rule}\" is not valid; valid: \"leave_one_condition_out\" or a table of named groups of condition ids"
        )),
        (None, Some(FoldsSpec::Groups(named))) => {
            for (name, list) in named {
                let key = format!("diagnosis.folds.{name}");
                groups.push((name.clone(), index(&key, list, problems), key));
            }
        }
    }
    let mut out = Vec::new();
    for (name, test, key) in groups {
        let train: Vec<usize> = (0..ids.len()).filter(|k| !test.contains(k)).collect();
        if test.is_empty() && problems.is_empty() {
            problems.push(format!("{key}: holds out no condition; name at least one"));
        }
        if train.is_empty() {
            problems.push(format!("{key}: holds out every condition; no training condition is left"));
        }
        out.push(Fold { name, train, test });
    }
    out
}

fn candidates(s: &DiagnosisSpec, plan: &CalibrationPlan, problems: &mut Vec<String>) -> Vec<Candidate> {
    let Some(first) = plan.conditions.first() else { return Vec::new() };
    let base = &first.features;
    if let Some(c) = plan.conditions.iter().find(|c| c.features.enabled() != base.enabled()) {
        problems.push(format!(
            "conditions: condition {} has other features than {} ({:?} against {:?}); a diagnosis needs one base model",
            c.id,
            first.id,
            c.features.enabled(),
            base.enabled()
        ));
    }
    let sensors: Vec<String> = plan.measured.points.iter().map(|p| p.sensor.clone()).collect();
    let mut list = match &s.candidates {
        None => Candidate::library(base, &sensors),
        Some(names) => {
            let mut out = Vec::new();
            for (i, n) in names.iter().enumerate() {
                match Candidate::parse(n, base) {
                    Ok(c) if out.iter().any(|o: &Candidate| o.name == c.name) => {
                        problems.push(format!("diagnosis.candidates[{i}] = \"{n}\" is named twice"))
                    }
                    Ok(c) => out.push(c),
                    Err(e) => problems.push(format!("diagnosis.candidates[{i}]: {e}")),
                }
            }
            if names.is_empty() {
                problems.push(
                    "diagnosis.candidates is empty; name at least one effect (or leave it out for every feature)"
                        .into(),
                );
            }
            out
        }
    };
    for (key, [lo, hi]) in &s.bounds {
        let name = format!("feature.{key}");
        let found = list.iter_mut().flat_map(|c| c.parameters.iter_mut()).find(|p| p.name == name || p.name == *key);
        match found {
            Some(p) if lo.is_finite() && hi.is_finite() && lo < hi && (!p.log || *lo > 0.0) => {
                *p = CandidateParameter { name: p.name.clone(), min: *lo, max: *hi, log: p.log }
            }
            Some(p) => problems.push(format!(
                "diagnosis.bounds.\"{key}\" = [{lo}, {hi}] is not valid; need min < max, both finite{}",
                if p.log { ", min > 0 (a log-scaled parameter)" } else { "" }
            )),
            None => problems.push(format!(
                "diagnosis.bounds.\"{key}\" is not a parameter of any candidate; valid: {}",
                list.iter()
                    .flat_map(|c| c.parameters.iter().map(|p| p.name.trim_start_matches("feature.").to_string()))
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
        }
    }
    for c in &list {
        for p in &c.parameters {
            if plan.parameters.iter().any(|b| b.name == p.name) {
                problems.push(format!(
                    "parameters: {} is a base parameter and also candidate {}'s; leave it to the candidate",
                    p.name, c.name
                ));
            }
        }
    }
    list
}

/// The problems of a `[diagnosis]` table's settings (thresholds, subjects, discrepancy, bootstrap),
/// as a benchmark file gives them for every case's diagnosis; folds and candidates are checked
/// against each case's conditions when its diagnosis file is read.
pub fn setting_problems(table: &toml::Table) -> Vec<String> {
    let mut problems = Vec::new();
    match DiagnosisSpec::deserialize(toml::Value::Table(table.clone())) {
        Ok(s) => check_settings(&s, &mut problems),
        Err(e) => problems.push(format!("diagnosis: {}", e.message())),
    }
    problems
}

fn check_settings(s: &DiagnosisSpec, problems: &mut Vec<String>) {
    let t = &s.thresholds;
    let mut range = |key: &str, v: f64, lo: f64, hi: f64| {
        if !(v.is_finite() && v >= lo && v <= hi) {
            problems.push(format!("diagnosis.{key} = {v} is not valid; valid: {lo}–{hi}"));
        }
    };
    range("thresholds.implausibility", t.implausibility, 1.0, 10.0);
    range("thresholds.min_gain", t.min_gain, 0.0, 1000.0);
    range("thresholds.lrt_alpha", t.lrt_alpha, 0.0, 0.5);
    range("thresholds.fit_alpha", t.fit_alpha, 0.0, 0.5);
    range("thresholds.explained_closure", t.explained_closure, 0.0, 1.0);
    range("thresholds.tie_sd", t.tie_sd, 0.0, 10.0);
    range("thresholds.linearisation_tolerance", t.linearisation_tolerance, 0.0, 100.0);
    range("subjects", s.subjects, 1.0, 1e6);
    range("discrepancy", s.discrepancy, 0.0, 1.0);
    range("bootstrap", s.bootstrap as f64, 50.0, 100_000.0);
    range("time_domain_points", s.time_domain_points as f64, 1.0, 1_000.0);
    range("replicates", s.replicates as f64, 20.0, 10_000.0);
    if let Some(n) = s.screen {
        range("screen", n as f64, 1.0, 1_000.0);
    }
    // A bootstrap p-value is at least 1/(R + 1): fewer replicates could never reject at lrt_alpha.
    let needed = (1.0 / t.lrt_alpha - 1.0).ceil();
    if s.calibration == "bootstrap" && t.lrt_alpha > 0.0 && (s.replicates as f64) < needed {
        problems.push(format!(
            "diagnosis.replicates = {} cannot reach thresholds.lrt_alpha = {} (a bootstrap p-value is at least 1/(replicates + 1)); valid: at least {needed}",
            s.replicates, t.lrt_alpha
        ));
    }
    if !["profile", "laplace"].contains(&s.intervals.as_str()) {
        problems.push(format!("diagnosis.intervals = \"{}\" is not valid; valid: profile, laplace", s.intervals));
    }
    if !["asymptotic", "bootstrap"].contains(&s.calibration.as_str()) {
        problems
            .push(format!("diagnosis.calibration = \"{}\" is not valid; valid: asymptotic, bootstrap", s.calibration));
    }
}
