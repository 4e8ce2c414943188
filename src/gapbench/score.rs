//! Scoring diagnoses against their unsealed truths: per case (`cases.parquet`) and over the
//! benchmark (`scores.json`): top-1 and top-3 accuracy and mean reciprocal rank of the withheld
//! effect with Wilson 95 % intervals, the confusion matrix, false positives on null and
//! parameter-only cases, open-set rejection, set precision and recall on pairs, held-out closure
//! against the oracle's (the truth effect refitted), coverage of the truth's parameters by their
//! reported 90 % intervals, power against effect strength, and the cost of a diagnosis.

use super::cases::{Case, truth_names};
use crate::diagnose::Diagnosis;
use crate::diagnose::stats::wilson_interval;
use std::collections::BTreeMap;

/// One case's score.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct CaseScore {
    pub case: String,
    pub family: String,
    pub holdout: String,
    #[serde(deserialize_with = "f64_or_nan")]
    pub strength: f64,
    /// Sensor noise r.m.s. over the signal's (0: noise-free).
    #[serde(default)]
    pub noise: f64,
    pub truth: String,
    pub truth_parameters_json: String,
    pub verdict: String,
    pub named: String,
    pub top: Vec<String>,
    /// Rank of the withheld effect among the single candidates (single-effect cases).
    pub rank_of_truth: Option<usize>,
    /// Whether the truth effect, refitted in the diagnosis, improves the training fit significantly.
    pub detectable: Option<bool>,
    /// Where that refit found it not significant: whether the truth effect fitted from its true
    /// parameters does (`truth_start`; `None` where not checked). An effect either fit shows is
    /// detectable in training, so that an optimiser stall in the diagnosis's refit is scored as a miss.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detectable_from_truth: Option<bool>,
    #[serde(deserialize_with = "f64_or_nan")]
    pub closure: f64,
    /// The held-out closure of the truth effect refitted in the diagnosis; of its fit from the
    /// truth's parameters where only that fit shows the effect (`truth_start`).
    #[serde(deserialize_with = "f64_or_nan")]
    pub oracle_closure: f64,
    pub covered: usize,
    pub coverable: usize,
    #[serde(deserialize_with = "f64_or_nan")]
    pub wall_s: f64,
    pub evaluations: usize,
    /// Where the diagnosis's cost went (`cost.phases`; absent in records scored before it was kept).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub phases: Vec<crate::diagnose::Phase>,
    /// The statistics a case's ease is measured by: of the top candidate, and of the truth's candidate
    /// where the case has one (absent in records scored before they were kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub top_statistics: Option<CandidateStatistics>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth_statistics: Option<CandidateStatistics>,
    /// Why the case could not be measured (its verdict is then `not_measured`, and it is left out of
    /// every score); absent for a measured case.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub not_measured: Option<String>,
}

/// One candidate's test statistics in a case: the likelihood-ratio statistic and its p-value on the
/// training conditions, the held-out log-likelihood gain with its bootstrap 95 % interval (nats),
/// the held-out closure with its interval, and its parameters' values and Laplace sds.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct CandidateStatistics {
    pub name: String,
    /// Each number is `None` (JSON `null`) where it was not finite.
    pub lrt_statistic: Option<f64>,
    pub lrt_p: Option<f64>,
    pub added_parameters: usize,
    pub heldout_gain_nats: Option<f64>,
    pub heldout_gain_ci: [Option<f64>; 2],
    pub closure: Option<f64>,
    pub closure_ci: [Option<f64>; 2],
    /// (name, value, Laplace sd) per fitted parameter.
    pub parameters: Vec<(String, Option<f64>, Option<f64>)>,
    /// Per fitted parameter, its profile-likelihood 90 % interval (an open side at the range's
    /// bound), where computed.
    #[serde(default)]
    pub intervals_90: Vec<Option<[f64; 2]>>,
}

/// A number, or `None` where it is not finite (so that it reads back from JSON).
fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

impl CandidateStatistics {
    fn of(c: &crate::diagnose::CandidateScore) -> CandidateStatistics {
        CandidateStatistics {
            name: c.name.clone(),
            lrt_statistic: finite(c.lrt_statistic),
            lrt_p: finite(c.lrt_p),
            added_parameters: c.added_parameters,
            heldout_gain_nats: finite(c.heldout_gain_nats),
            heldout_gain_ci: c.heldout_gain_ci.map(finite),
            closure: finite(c.overall.closure),
            closure_ci: c.closure_ci.map(finite),
            parameters: c.parameters.iter().map(|p| (p.name.clone(), finite(p.value), finite(p.sd))).collect(),
            intervals_90: c.parameters.iter().map(|p| p.interval_90).collect(),
        }
    }
}

/// The verdict of a case whose truth could not be measured.
pub const NOT_MEASURED: &str = "not_measured";

/// A number written as JSON `null` where it was NaN.
fn f64_or_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    use serde::Deserialize;
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Whether a parameter's reported 90 % interval holds `truth`: its profile-likelihood interval where
/// the diagnosis computed one, else the Laplace interval value ± 1.645 sd; `None` where it has neither.
fn covers(p: &crate::diagnose::FittedParameter, truth: f64) -> Option<bool> {
    match p.interval_90 {
        Some([lo, hi]) => Some(lo <= truth && truth <= hi),
        None => p.sd.is_finite().then(|| (p.value - truth).abs() <= 1.645 * p.sd),
    }
}

/// Scores one diagnosed case.
pub fn score_case(case: &Case, d: &Diagnosis) -> CaseScore {
    let truth = truth_names(case);
    let singles: Vec<&crate::diagnose::CandidateScore> =
        d.candidates.iter().filter(|c| !c.name.contains(" + ")).collect();
    let rank = (truth.len() == 1).then(|| singles.iter().position(|c| c.name == truth[0]).map(|i| i + 1)).flatten();
    let oracle = (truth.len() == 1).then(|| singles.iter().find(|c| c.name == truth[0])).flatten();
    let detectable = oracle.map(|o| o.supported_in_training);
    let (mut covered, mut coverable) = (0, 0);
    if let Some(o) = oracle {
        for (name, v) in case.truth.withheld.iter().flat_map(|w| &w.parameters) {
            if let Some(inside) = o.parameters.iter().find(|p| &p.name == name).and_then(|p| covers(p, *v)) {
                coverable += 1;
                covered += usize::from(inside);
            }
        }
    }
    let named = d.effect.clone().unwrap_or_default();
    let closure =
        d.candidates.iter().find(|c| c.name == named).or(d.candidates.first()).map_or(f64::NAN, |c| c.overall.closure);
    CaseScore {
        verdict: d.verdict.clone(),
        named,
        top: singles.iter().take(3).map(|c| c.name.clone()).collect(),
        rank_of_truth: rank,
        detectable,
        closure,
        oracle_closure: oracle.map_or(f64::NAN, |o| o.overall.closure),
        covered,
        coverable,
        wall_s: d.cost.wall_s,
        evaluations: d.cost.model_evaluations,
        phases: d.cost.phases.clone(),
        top_statistics: d.candidates.first().map(CandidateStatistics::of),
        truth_statistics: oracle.map(|o| CandidateStatistics::of(o)),
        ..undiagnosed(case)
    }
}

/// The record of a case whose truth could not be measured (`reason`), after `wall_s` of trying:
/// its truth revealed, since no diagnosis will read the data.
pub fn not_measured(case: &Case, reason: String, wall_s: f64) -> CaseScore {
    CaseScore { verdict: NOT_MEASURED.into(), wall_s, not_measured: Some(reason), ..undiagnosed(case) }
}

/// What a case's score has before any diagnosis: the case and its truth, revealed, and no verdict.
fn undiagnosed(case: &Case) -> CaseScore {
    CaseScore {
        case: case.id.clone(),
        family: case.family.clone(),
        holdout: case.holdout.clone(),
        strength: case.strength,
        noise: case.noise,
        truth: truth_label(case),
        truth_parameters_json: serde_json::to_string(&case.truth).unwrap_or_default(),
        verdict: String::new(),
        named: String::new(),
        top: vec![],
        rank_of_truth: None,
        detectable: None,
        detectable_from_truth: None,
        closure: f64::NAN,
        oracle_closure: f64::NAN,
        covered: 0,
        coverable: 0,
        wall_s: f64::NAN,
        evaluations: 0,
        phases: Vec::new(),
        top_statistics: None,
        truth_statistics: None,
        not_measured: None,
    }
}

/// The truth's name: its withheld candidates joined by " + ", the kind of its out-of-library
/// effect, or `none`.
fn truth_label(case: &Case) -> String {
    let truth = truth_names(case);
    if !truth.is_empty() {
        return truth.join(" + ");
    }
    case.truth.outside.as_ref().map_or_else(
        || "none".into(),
        |o| serde_json::to_value(o).ok().and_then(|v| v["kind"].as_str().map(String::from)).unwrap_or_default(),
    )
}

/// A proportion with its Wilson interval.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Rate {
    pub value: f64,
    pub successes: usize,
    pub n: usize,
    pub ci95: [f64; 2],
}

fn rate(successes: usize, n: usize) -> Rate {
    let (lo, hi) = wilson_interval(successes, n);
    Rate { value: if n > 0 { successes as f64 / n as f64 } else { f64::NAN }, successes, n, ci95: [lo, hi] }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
}

/// The benchmark's scores.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Scores {
    /// The cases scored; fewer than `benchmark_cases` while a run is in progress or stopped.
    pub cases: usize,
    /// The cases the benchmark (or its `--only` selection) has.
    pub benchmark_cases: usize,
    /// The recorded cases whose truth could not be measured, each with its reason; they count in
    /// `cases` and in no score.
    pub not_measured: Vec<String>,
    pub detectable_cases: usize,
    pub not_detectable_in_training: Vec<String>,
    /// Detectable cases whose effect only the fit from its true parameters showed: the diagnosis's
    /// own refit stopped short of it.
    pub detectable_only_from_truth: Vec<String>,
    pub top1: Rate,
    pub top3: Rate,
    pub mean_reciprocal_rank: f64,
    /// Truth → top-1 candidate → count (detectable single-effect cases).
    pub confusion: BTreeMap<String, BTreeMap<String, usize>>,
    /// `explained` or `partially_explained` on a negative (null, parameter-only, null with noise).
    pub false_positive_rate: Rate,
    /// Any verdict but `no_gap` on a negative: a structural gap claimed where the truth has none
    /// (`unexplained` among them), what a user reads as a false alarm.
    pub false_gap_rate: Rate,
    /// `explained` naming the truth, and the truth alone, on detectable single-effect cases.
    pub verdict_accuracy: Rate,
    /// The verdicts on detectable single-effect cases, counted.
    pub single_verdicts: BTreeMap<String, usize>,
    pub open_set_rejection: Rate,
    /// The pair cases scored, and the set precision and recall of their named effects.
    pub pair_cases: usize,
    pub pair_precision: f64,
    pub pair_recall: f64,
    pub median_closure: f64,
    pub median_oracle_closure: f64,
    pub closure_to_oracle: f64,
    pub parameter_coverage_90: Rate,
    /// Per strength, noise-free cases: (top-1, median closure, detectable share).
    pub power: Vec<PowerPoint>,
    /// Per sensor-noise level, cases at strength 1 (the noise-free ones at level 0).
    pub power_noise: Vec<PowerPoint>,
    pub median_wall_s: f64,
    pub median_evaluations: f64,
    /// Each phase's evaluations and seconds summed over the cases that record them, in the order the
    /// diagnosis runs them.
    pub phases: Vec<crate::diagnose::Phase>,
    /// The diagnoses' wall time summed over the scored cases, over every run that scored them (s).
    pub diagnosis_wall_s: f64,
    /// This run's wall time (s): less than `diagnosis_wall_s` where the run resumed scored cases.
    pub total_wall_s: f64,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct PowerPoint {
    pub strength: f64,
    pub noise: f64,
    pub cases: usize,
    pub detectable: Rate,
    pub top1: Rate,
    pub median_closure: f64,
}

/// Whether the case's withheld effect can show in its training conditions: the diagnosis's refit of
/// it, or its fit from its true parameters, improves the training fit significantly.
pub fn detectable_in_training(c: &CaseScore) -> bool {
    c.detectable == Some(true) || c.detectable_from_truth == Some(true)
}

/// A single-effect case in a list: its id, truth, strength and hold-out.
fn single_label(c: &CaseScore) -> String {
    format!("{} ({}, strength {}, {} held out)", c.case, c.truth, c.strength, c.holdout)
}

fn single_effect(c: &CaseScore) -> bool {
    (c.family == "leave_one_out" || c.family == "sensor_artefact") && !c.truth.contains(" + ")
}

/// The scores over the scored `cases` of a benchmark with `benchmark_cases` in all.
pub fn scores(recorded: &[CaseScore], benchmark_cases: usize, total_wall_s: f64) -> Scores {
    let cases: Vec<CaseScore> = recorded.iter().filter(|c| c.not_measured.is_none()).cloned().collect();
    let cases = cases.as_slice();
    let singles: Vec<&CaseScore> = cases.iter().filter(|c| single_effect(c)).collect();
    let detectable: Vec<&CaseScore> = singles.iter().copied().filter(|c| detectable_in_training(c)).collect();
    let hits = |k: usize| detectable.iter().filter(|c| c.rank_of_truth.is_some_and(|r| r <= k)).count();
    let mut confusion: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
    for c in &detectable {
        *confusion
            .entry(c.truth.clone())
            .or_default()
            .entry(c.top.first().cloned().unwrap_or_default())
            .or_default() += 1;
    }
    let negatives: Vec<&CaseScore> =
        cases.iter().filter(|c| c.family == "null" || c.family == "parameter_only").collect();
    let fp = negatives.iter().filter(|c| c.verdict == "explained" || c.verdict == "partially_explained").count();
    let false_gaps = negatives.iter().filter(|c| c.verdict != "no_gap").count();
    let right = detectable.iter().filter(|c| c.verdict == "explained" && c.named == c.truth).count();
    let mut single_verdicts: BTreeMap<String, usize> = BTreeMap::new();
    for c in &detectable {
        *single_verdicts.entry(c.verdict.clone()).or_default() += 1;
    }
    let outside: Vec<&CaseScore> = cases.iter().filter(|c| c.family == "out_of_library").collect();
    let rejected = outside.iter().filter(|c| c.verdict == "unexplained" || c.verdict == "partially_explained").count();
    let pairs: Vec<&CaseScore> = cases.iter().filter(|c| c.family == "pairs").collect();
    let (mut tp, mut predicted, mut actual) = (0, 0, 0);
    for c in &pairs {
        let truth: Vec<&str> = c.truth.split(" + ").collect();
        let named: Vec<&str> = c.named.split(" + ").filter(|s| !s.is_empty()).collect();
        tp += named.iter().filter(|n| truth.contains(n)).count();
        predicted += named.len();
        actual += truth.len();
    }
    let median_closure = median(detectable.iter().map(|c| c.closure).collect());
    let median_oracle = median(detectable.iter().map(|c| c.oracle_closure).collect());
    let noise_free: Vec<&CaseScore> = singles.iter().copied().filter(|c| c.noise == 0.0).collect();
    let power = power_points(&noise_free, |c| (c.strength, 0.0));
    let at_full: Vec<&CaseScore> =
        singles.iter().copied().filter(|c| c.strength == 1.0 && c.family == "leave_one_out").collect();
    let power_noise = power_points(&at_full, |c| (1.0, c.noise));
    Scores {
        cases: recorded.len(),
        benchmark_cases,
        not_measured: recorded
            .iter()
            .filter_map(|c| c.not_measured.as_ref().map(|r| format!("{} ({}, {}): {r}", c.case, c.family, c.truth)))
            .collect(),
        detectable_cases: detectable.len(),
        not_detectable_in_training: singles
            .iter()
            .filter(|c| !detectable_in_training(c))
            .map(|c| single_label(c))
            .collect(),
        detectable_only_from_truth: detectable
            .iter()
            .filter(|c| c.detectable != Some(true))
            .map(|c| single_label(c))
            .collect(),
        top1: rate(hits(1), detectable.len()),
        top3: rate(hits(3), detectable.len()),
        mean_reciprocal_rank: detectable.iter().map(|c| c.rank_of_truth.map_or(0.0, |r| 1.0 / r as f64)).sum::<f64>()
            / detectable.len().max(1) as f64,
        confusion,
        false_positive_rate: rate(fp, negatives.len()),
        false_gap_rate: rate(false_gaps, negatives.len()),
        verdict_accuracy: rate(right, detectable.len()),
        single_verdicts,
        open_set_rejection: rate(rejected, outside.len()),
        pair_cases: pairs.len(),
        pair_precision: tp as f64 / predicted.max(1) as f64,
        pair_recall: tp as f64 / actual.max(1) as f64,
        median_closure,
        median_oracle_closure: median_oracle,
        closure_to_oracle: median_closure / median_oracle,
        parameter_coverage_90: rate(cases.iter().map(|c| c.covered).sum(), cases.iter().map(|c| c.coverable).sum()),
        power,
        power_noise,
        median_wall_s: median(cases.iter().map(|c| c.wall_s).collect()),
        median_evaluations: median(cases.iter().map(|c| c.evaluations as f64).collect()),
        phases: summed_phases(cases),
        diagnosis_wall_s: cases.iter().map(|c| c.wall_s).sum(),
        total_wall_s,
    }
}

/// The phases of `cases`, each summed over the cases (in the order they first appear).
fn summed_phases(cases: &[CaseScore]) -> Vec<crate::diagnose::Phase> {
    let mut out: Vec<crate::diagnose::Phase> = Vec::new();
    for p in cases.iter().flat_map(|c| &c.phases) {
        match out.iter_mut().find(|o| o.name == p.name) {
            Some(o) => {
                o.model_evaluations += p.model_evaluations;
                o.wall_s += p.wall_s;
            }
            None => out.push(p.clone()),
        }
    }
    out
}

/// One power point per distinct (strength, noise) that `key` gives the single-effect `cases`.
fn power_points(cases: &[&CaseScore], key: impl Fn(&CaseScore) -> (f64, f64)) -> Vec<PowerPoint> {
    let mut levels: Vec<(f64, f64)> = cases.iter().map(|c| key(c)).collect();
    levels.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    levels.dedup();
    levels
        .into_iter()
        .map(|(strength, noise)| {
            let at: Vec<&&CaseScore> = cases.iter().filter(|c| key(c) == (strength, noise)).collect();
            let det: Vec<&&&CaseScore> = at.iter().filter(|c| detectable_in_training(c)).collect();
            PowerPoint {
                strength,
                noise,
                cases: at.len(),
                detectable: rate(det.len(), at.len()),
                top1: rate(det.iter().filter(|c| c.rank_of_truth == Some(1)).count(), det.len()),
                median_closure: median(det.iter().map(|c| c.closure).collect()),
            }
        })
        .collect()
}

/// The headline numbers in a few lines.
pub fn headline(s: &Scores) -> Vec<String> {
    let r = |x: &Rate| {
        if x.n == 0 {
            return "no cases".to_string();
        }
        format!(
            "{:.0} % ({}/{}, 95 % {:.0}–{:.0} %)",
            100.0 * x.value,
            x.successes,
            x.n,
            100.0 * x.ci95[0],
            100.0 * x.ci95[1]
        )
    };
    let partial = if s.cases < s.benchmark_cases {
        format!(" (of {}: a partial run, whose scores cover only these)", s.benchmark_cases)
    } else {
        String::new()
    };
    let unmeasured = if s.not_measured.is_empty() {
        String::new()
    } else {
        format!(" ({} not measured, in no score: {})", s.not_measured.len(), s.not_measured.join("; "))
    };
    vec![
        format!(
            "{} cases{partial}{unmeasured}, {} with the withheld effect detectable in training{}",
            s.cases,
            s.detectable_cases,
            match s.detectable_only_from_truth.len() {
                0 => String::new(),
                n => format!(" ({n} of them only from the truth's parameters: the diagnosis's refit stopped short)"),
            }
        ),
        format!("top-1 {}; top-3 {}; MRR {:.2}", r(&s.top1), r(&s.top3), s.mean_reciprocal_rank),
        format!(
            "false gaps (any verdict but no_gap) on null and parameter-only cases: {}; of them explained or partially explained: {}",
            r(&s.false_gap_rate),
            r(&s.false_positive_rate)
        ),
        format!(
            "verdict accuracy (explained, naming the truth alone) on detectable single effects: {}; verdicts {}",
            r(&s.verdict_accuracy),
            s.single_verdicts.iter().map(|(v, n)| format!("{v} {n}")).collect::<Vec<_>>().join(", ")
        ),
        format!("open-set rejection on out-of-library cases: {}", r(&s.open_set_rejection)),
        if s.pair_cases == 0 {
            "pairs: no cases".to_string()
        } else {
            format!("pairs ({} cases): precision {:.2}, recall {:.2}", s.pair_cases, s.pair_precision, s.pair_recall)
        },
        format!(
            "median held-out closure {:.2} (oracle {:.2}, ratio {:.2}); parameter coverage of 90 % intervals {}",
            s.median_closure,
            s.median_oracle_closure,
            s.closure_to_oracle,
            r(&s.parameter_coverage_90)
        ),
        format!(
            "cost: median {:.0} s and {:.0} model evaluations per diagnosis; {:.0} s of diagnoses in all, this run {:.0} s",
            s.median_wall_s, s.median_evaluations, s.diagnosis_wall_s, s.total_wall_s
        ),
        phase_shares(&s.phases),
    ]
}

/// Each phase's share of the diagnoses' evaluations and time, one line.
fn phase_shares(phases: &[crate::diagnose::Phase]) -> String {
    let evaluations: usize = phases.iter().map(|p| p.model_evaluations).sum();
    let wall_s: f64 = phases.iter().map(|p| p.wall_s).sum();
    if phases.is_empty() || wall_s <= 0.0 {
        return "where the cost went: not recorded".into();
    }
    let parts: Vec<String> = phases
        .iter()
        .filter(|p| p.model_evaluations > 0 || p.wall_s >= 0.005 * wall_s)
        .map(|p| {
            let e = 100.0 * p.model_evaluations as f64 / evaluations.max(1) as f64;
            format!("{} {e:.0} % of evaluations, {:.0} % of time", p.name, 100.0 * p.wall_s / wall_s)
        })
        .collect();
    format!("where the cost went: {}", parts.join("; "))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gapbench::cases::Truth;
    use crate::gapbench::effects::Withheld;

    fn case(id: &str, family: &str, withheld: &[&str]) -> Case {
        let withheld = withheld
            .iter()
            .map(|f| Withheld { candidate: f.to_string(), feature: f.to_string(), parameters: vec![] })
            .collect();
        Case {
            id: id.into(),
            family: family.into(),
            strength: 1.0,
            holdout: "axis".into(),
            seed: 1,
            truth: Truth { withheld, outside: None, perturbed: vec![] },
            noise: 0.0,
        }
    }

    /// The benchmark's cost by phase is each phase summed over the cases (a phase one case lacks
    /// counts what the others spent on it), and its line gives each phase's share.
    #[test]
    fn the_cost_by_phase_sums_the_cases_and_gives_each_share() {
        let phase = |name: &str, e: usize, t: f64| crate::diagnose::Phase {
            name: name.into(),
            model_evaluations: e,
            wall_s: t,
        };
        let with = |phases: Vec<crate::diagnose::Phase>| CaseScore {
            verdict: "no_gap".into(),
            not_measured: None,
            phases,
            ..not_measured(&case("case-000", "null", &[]), String::new(), 0.0)
        };
        let a = with(vec![phase("base fits", 100, 1.0), phase("candidate fits", 300, 5.0)]);
        let b = with(vec![phase("base fits", 100, 1.0), phase("test calibration", 500, 3.0)]);
        let summed = summed_phases(&[a, b]);
        let got: Vec<(&str, usize, f64)> =
            summed.iter().map(|p| (p.name.as_str(), p.model_evaluations, p.wall_s)).collect();
        assert_eq!(got, [("base fits", 200, 2.0), ("candidate fits", 300, 5.0), ("test calibration", 500, 3.0)]);
        assert_eq!(
            phase_shares(&summed),
            "where the cost went: base fits 20 % of evaluations, 20 % of time; candidate fits 30 % of evaluations, 50 % of time; test calibration 50 % of evaluations, 30 % of time"
        );
        assert_eq!(phase_shares(&[]), "where the cost went: not recorded");
    }

    /// A case whose truth could not be measured counts among the recorded cases, is listed with its
    /// reason, and enters no score: here an unmeasured pair and an unmeasured null case beside a
    /// null case with a false positive give no pair cases and a false-positive rate of 1/1.
    #[test]
    fn a_case_that_could_not_be_measured_is_listed_and_in_no_score() {
        let unmeasured_pair =
            not_measured(&case("case-021", "pairs", &["reflex_delay", "muscle_tension"]), "unstable".into(), 90.0);
        let unmeasured_null = not_measured(&case("case-000", "null", &[]), "unstable".into(), 80.0);
        let false_positive = CaseScore {
            verdict: "explained".into(),
            named: "seat_shear".into(),
            wall_s: 400.0,
            evaluations: 1000,
            not_measured: None,
            ..not_measured(&case("case-001", "null", &[]), String::new(), 0.0)
        };
        let s = scores(&[unmeasured_pair, unmeasured_null, false_positive], 69, 1.0);
        assert_eq!(s.cases, 3);
        assert_eq!(s.not_measured.len(), 2);
        assert!(s.not_measured[0].starts_with("case-021 (pairs, reflex_delay + muscle_tension): unstable"));
        assert_eq!(s.pair_cases, 0);
        assert_eq!((s.false_positive_rate.successes, s.false_positive_rate.n), (1, 1));
        assert_eq!(s.median_wall_s, 400.0);
        assert!(headline(&s)[0].contains("2 not measured, in no score"), "{}", headline(&s)[0]);
    }

    /// A case's statistics read back from its JSON where a number was not finite (an infinite sd, a
    /// NaN closure), as `case_score.json` is read by `--score-only` and the tests.
    #[test]
    fn case_statistics_with_non_finite_numbers_read_back() {
        let stats = CandidateStatistics {
            name: "reflex_delay".into(),
            lrt_statistic: finite(12.5),
            lrt_p: finite(f64::NAN),
            added_parameters: 2,
            heldout_gain_nats: finite(3.0),
            heldout_gain_ci: [finite(f64::NEG_INFINITY), finite(5.0)],
            closure: finite(f64::NAN),
            closure_ci: [finite(0.1), finite(0.9)],
            parameters: vec![("feature.reflex_delay.delay_s".into(), finite(0.04), finite(f64::INFINITY))],
            intervals_90: vec![Some([0.03, 0.2])],
        };
        let score = CaseScore {
            top_statistics: Some(stats.clone()),
            truth_statistics: Some(stats),
            ..not_measured(&case("case-001", "leave_one_out", &["reflex_delay"]), String::new(), 1.0)
        };
        let back: CaseScore = serde_json::from_str(&serde_json::to_string(&score).unwrap()).unwrap();
        let s = back.truth_statistics.unwrap();
        assert_eq!((s.lrt_statistic, s.lrt_p, s.closure), (Some(12.5), None, None));
        assert_eq!(s.heldout_gain_ci, [None, Some(5.0)]);
        assert_eq!(s.parameters[0].2, None);
    }

    /// A false gap is any verdict but `no_gap` on a negative (so `unexplained` counts, which the
    /// false-positive rate leaves out); a verdict is right only when it is `explained` and names the
    /// truth alone (a pair naming it, a partial explanation and a miss are not).
    #[test]
    fn false_gaps_and_verdicts_count_what_a_user_reads() {
        let negative = |id: &str, verdict: &str| CaseScore {
            verdict: verdict.into(),
            not_measured: None,
            ..not_measured(
                &case(id, if id.ends_with('0') { "null" } else { "parameter_only" }, &[]),
                String::new(),
                0.0,
            )
        };
        let single = |id: &str, verdict: &str, named: &str| CaseScore {
            verdict: verdict.into(),
            named: named.into(),
            rank_of_truth: Some(1),
            detectable: Some(true),
            not_measured: None,
            ..not_measured(&case(id, "leave_one_out", &["reflex_delay"]), String::new(), 0.0)
        };
        let s = scores(
            &[
                negative("case-000", "unexplained"),
                negative("case-001", "no_gap"),
                negative("case-010", "partially_explained"),
                negative("case-011", "no_gap"),
                single("case-020", "explained", "reflex_delay"),
                single("case-021", "explained", "reflex_delay + muscle_tension"),
                single("case-022", "partially_explained", "reflex_delay"),
                single("case-023", "explained", "muscle_tension"),
            ],
            8,
            1.0,
        );
        assert_eq!((s.false_gap_rate.successes, s.false_gap_rate.n), (2, 4));
        assert_eq!((s.false_positive_rate.successes, s.false_positive_rate.n), (1, 4));
        assert_eq!((s.verdict_accuracy.successes, s.verdict_accuracy.n), (1, 4));
        assert_eq!(s.single_verdicts["explained"], 3);
        assert!(headline(&s).iter().any(|l| l.starts_with("false gaps") && l.contains("50 % (2/4")));
    }

    /// A single-effect case whose diagnosis's refit found its effect not detectable, but whose fit
    /// from the truth's parameters does, is scored (here a miss at rank 2: top-1 1/2, top-3 2/2) and
    /// listed; one that neither fit shows is scored apart; one not yet checked is scored apart too.
    #[test]
    fn an_effect_only_the_truth_started_fit_shows_is_scored_as_detectable() {
        let scored = |id: &str, rank: usize, own: bool, from_truth: Option<bool>| CaseScore {
            verdict: "explained".into(),
            rank_of_truth: Some(rank),
            detectable: Some(own),
            detectable_from_truth: from_truth,
            closure: 0.9,
            oracle_closure: 0.9,
            not_measured: None,
            ..not_measured(&case(id, "leave_one_out", &["separate_arms"]), String::new(), 0.0)
        };
        let s = scores(
            &[
                scored("case-038", 1, true, None),
                scored("case-039", 2, false, Some(true)),
                scored("case-040", 1, false, Some(false)),
                scored("case-041", 1, false, None),
            ],
            4,
            1.0,
        );
        assert_eq!(s.detectable_cases, 2);
        assert_eq!((s.top1.successes, s.top1.n, s.top3.successes), (1, 2, 2));
        assert_eq!(s.detectable_only_from_truth, ["case-039 (separate_arms, strength 1, axis held out)"]);
        assert_eq!(s.not_detectable_in_training.len(), 2);
        assert!(headline(&s)[0].contains("1 of them only from the truth's parameters"), "{}", headline(&s)[0]);
        let needs: Vec<bool> =
            [scored("a", 1, true, None), scored("b", 1, false, None), scored("c", 1, false, Some(false))]
                .iter()
                .map(crate::gapbench::truth_start::needs_label)
                .collect();
        assert_eq!(needs, [false, true, false]);
    }

    /// A case score written before the field existed reads back as measured.
    #[test]
    fn a_case_score_without_the_field_reads_as_measured() {
        let mut v = serde_json::to_value(not_measured(&case("case-002", "null", &[]), "x".into(), 1.0)).unwrap();
        v.as_object_mut().unwrap().remove("not_measured");
        let back: CaseScore = serde_json::from_value(v).unwrap();
        assert!(back.not_measured.is_none());
    }
}
