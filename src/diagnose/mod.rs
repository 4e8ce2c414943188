//! The sim-to-real gap diagnosis (`ridesweep diagnose DIAG.toml`): where the model misses the
//! measurements, which unmodelled effect causes it, and how far the gap shrinks once that effect is
//! added, scored on conditions kept out of every fit.
//!
//! 1. **Locate**: the base model is fitted on the training conditions; the gap map gives each
//!    condition × channel × one-third-octave band (or dwell) the standardised residual of log gain and
//!    its implausibility (history matching: |z| > 3 is a miss no parameter value reaches), with the
//!    signature of the miss (peak shift, peak ratio, missing or extra peaks, asymptote).
//! 2. **Attribute**: every candidate effect (`candidates`) is refitted together with the base
//!    parameters and scored by its held-out log-likelihood gain (with a bootstrap interval over
//!    channels), ΔBIC and a χ̄² likelihood-ratio test on the training data; candidates the data cannot
//!    tell apart are reported as ties, with the input where their predictions differ most.
//! 3. **Quantify**: on the held-out conditions, the error ratio G₀/G₁ and the gap-closure fraction
//!    (G₀ − G₁)/(G₀ − G_floor), G the r.m.s. standardised residual and G_floor = 1 the noise floor.
//!
//! Every parameter is shared by the conditions in a diagnosis (a held-out condition has no data of
//! its own to fit an extrinsic value with).

pub mod candidates;
pub mod fit;
pub mod gapmap;
pub mod oracle;
pub mod report;
pub mod separate;
pub mod spec;
pub mod stats;

use crate::calibrate::channels::ConditionInput;
use crate::calibrate::evaluate::log_residual;
use crate::calibrate::fitting::{Evaluation, Fitter, Problem, Slot};
use crate::calibrate::measured::Point;
use candidates::Candidate;
use fit::{ModelFit, candidate_plan, fit_model, linearisation_misfit, starts_of};
use serde::Serialize;
use spec::{DiagnosisPlan, Fold};
use stats::{bootstrap, bootstrap_sum, chi_bar_squared_p, chi2_survival};
use std::path::Path;
use std::time::Instant;

/// A standardised residual standing in for a failed simulation.
const FAILED_Z: f64 = 30.0;

/// One fitted parameter of a candidate.
#[derive(Clone, Debug, Serialize)]
pub struct FittedParameter {
    pub name: String,
    pub value: f64,
    /// Laplace standard deviation (same unit); NaN where not computed or at a bound.
    pub sd: f64,
    pub min: f64,
    pub max: f64,
    pub at_bound: bool,
    /// At a bound where the effect does not vanish (a frequency, a damping ratio, a stiffness at the
    /// edge of its valid range): the data ask for more than the effect can physically be.
    pub pinned: bool,
}

/// The gap of one channel (or of everything) on the held-out conditions.
#[derive(Clone, Debug, Serialize)]
pub struct Gap {
    pub channel: String,
    pub points: usize,
    /// r.m.s. standardised residual of the base model (G₀) and of the candidate (G₁).
    pub g_base: f64,
    pub g_candidate: f64,
    /// G₀/G₁.
    pub error_ratio: f64,
    /// (G₀ − G₁)/(G₀ − 1); NaN where the base is within the noise floor.
    pub closure: f64,
}

/// A candidate (or a pair) scored.
#[derive(Clone, Debug, Serialize)]
pub struct CandidateScore {
    pub name: String,
    pub rank: usize,
    /// How its conditions were evaluated (`linearised`, `time_domain`, `corrected`, or a mix).
    pub evaluation: String,
    /// Σ over held-out points of (z₀² − z₁²)/2 (nats), and its bootstrap 95 % interval over channels.
    pub heldout_gain_nats: f64,
    pub heldout_gain_ci: [f64; 2],
    /// ΔBIC on the training data, base minus candidate (positive favours the candidate), fold mean.
    pub delta_bic: f64,
    /// The likelihood-ratio statistic χ²₀ − χ²₁ on the training data (fold mean) and its χ̄² p-value.
    pub lrt_statistic: f64,
    pub lrt_p: f64,
    pub added_parameters: usize,
    pub parameters: Vec<FittedParameter>,
    pub overall: Gap,
    pub closure_ci: [f64; 2],
    pub error_ratio_ci: [f64; 2],
    pub per_channel: Vec<Gap>,
    /// p-values of the χ² tests of the candidate's fit: training (n − k degrees of freedom) and held out.
    pub p_fit_train: f64,
    pub p_fit_heldout: f64,
    /// Whether the training data support the candidate: its likelihood-ratio p below `lrt_alpha`
    /// (ΔBIC > 0 for a candidate that adds no parameter). Acceptance needs it, and the ranking puts
    /// the supported candidates first.
    pub supported_in_training: bool,
    pub accepted: bool,
    /// Candidates it cannot be told from.
    pub ties: Vec<String>,
    pub evaluations: usize,
    pub notes: Vec<String>,
}

/// How a condition was evaluated, and why.
#[derive(Clone, Debug, Serialize)]
pub struct ConditionEvaluation {
    pub condition_id: String,
    pub evaluation: Evaluation,
    /// r.m.s. standardised difference between the base model's time-domain and linearised values.
    pub linearisation_misfit: f64,
    pub reason: String,
}

/// Two candidates the data cannot tell apart, and where their predictions differ most.
#[derive(Clone, Debug, Serialize)]
pub struct Tie {
    pub a: String,
    pub b: String,
    pub gain_difference_nats: f64,
    pub difference_sd: f64,
    pub separating_condition: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct BaseFit {
    pub train_chi2: f64,
    pub train_points: usize,
    pub heldout_chi2: f64,
    pub heldout_points: usize,
    pub p_fit_train: f64,
    pub p_fit_heldout: f64,
    pub parameters: Vec<(String, f64)>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Cost {
    pub model_evaluations: usize,
    pub fits: usize,
    pub wall_s: f64,
}

/// The diagnosis (`diagnosis.json`).
#[derive(Clone, Debug, Serialize)]
pub struct Diagnosis {
    pub name: String,
    /// `no_gap`, `explained`, `partially_explained` or `unexplained`.
    pub verdict: String,
    /// The effect (or `a + b`) named, where the verdict names one.
    pub effect: Option<String>,
    pub summary: Vec<String>,
    pub folds: Vec<Fold>,
    pub conditions: Vec<ConditionEvaluation>,
    pub base: BaseFit,
    pub candidates: Vec<CandidateScore>,
    pub ties: Vec<Tie>,
    pub largest_misses: Vec<String>,
    pub thresholds: spec::Thresholds,
    pub cost: Cost,
}

/// Per held-out channel of a fold: Σz² of the base and the candidate, and the point count.
#[derive(Clone, Debug)]
struct Cell {
    channel: String,
    base: f64,
    candidate: f64,
    n: usize,
}

/// The fits of everything a diagnosis compares, per fold.
pub struct Fits {
    pub base: Vec<ModelFit>,
    pub candidates: Vec<(Vec<Candidate>, Vec<ModelFit>)>,
}

/// Runs the diagnosis and writes its outputs into `out_dir`.
pub fn diagnose(
    plan: &DiagnosisPlan,
    out_dir: &Path,
    backend: crate::solver::backend::Backend,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<Diagnosis> {
    let started = Instant::now();
    std::fs::create_dir_all(out_dir).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", out_dir.display()))?;
    let runner = crate::solver::backend::Runner::new(backend, log)?;
    let (diagnosis, fits) = run(plan, &runner, log, started)?;
    report::write(plan, &diagnosis, &fits, out_dir)?;
    Ok(diagnosis)
}

/// The diagnosis without its files.
pub fn run(
    plan: &DiagnosisPlan,
    runner: &crate::solver::backend::Runner,
    log: &mut dyn FnMut(&str),
    started: Instant,
) -> anyhow::Result<(Diagnosis, Fits)> {
    let base_plan = &plan.calibration;
    let seed = base_plan.optimiser.seed;
    let (modes, conditions) = evaluation_modes(plan, runner, log);
    let mut fits = 0;
    let mut base: Vec<ModelFit> = plan
        .folds
        .iter()
        .enumerate()
        .map(|(f, fold)| {
            fits += 1 + fit::BASE_RESTARTS;
            fit::fit_base(base_plan, runner, fold, &modes, seed.wrapping_add(f as u64))
        })
        .collect();
    let chi2: Vec<String> = base.iter().map(|b| format!("{:.1}", b.train_chi2)).collect();
    log(&format!("base model fitted on {} fold(s): training χ² {}", plan.folds.len(), chi2.join(", ")));
    let mut scored: Vec<(Vec<Candidate>, Vec<ModelFit>)> = Vec::new();
    for (i, c) in plan.candidates.iter().enumerate() {
        let fitted = fit_candidates(plan, runner, &[c], &base, &modes, seed.wrapping_add(100 * (i as u64 + 1)));
        fits += fitted.len();
        scored.push((vec![c.clone()], fitted));
        log(&format!("candidate {} fitted", c.name));
    }
    fits += keep_nested(plan, runner, &mut base, &mut scored, seed, log);
    let mut scores: Vec<CandidateScore> = scored.iter().map(|(cs, fs)| score(plan, &base, cs, fs)).collect();
    rank(&mut scores);
    let best = scores.first().filter(|s| s.accepted).map(|s| s.name.clone());
    if let Some(best) = &best
        && !explains(&plan.settings.thresholds, scores.first().expect("a best"))
    {
        for partner in pair_partners(&scores, best) {
            let a = plan.candidates.iter().find(|c| &c.name == best).expect("a candidate");
            let b = plan.candidates.iter().find(|c| c.name == partner).expect("a candidate");
            let fitted = fit_candidates(plan, runner, &[a, b], &base, &modes, seed.wrapping_add(7_777));
            fits += fitted.len();
            let s = score(plan, &base, &[a.clone(), b.clone()], &fitted);
            log(&format!("pair {} fitted: held-out gain {:.1}", s.name, s.heldout_gain_nats));
            scored.push((vec![a.clone(), b.clone()], fitted));
            scores.push(s);
        }
        rank(&mut scores);
    }
    let fits_all = Fits { base, candidates: scored };
    add_uncertainty(plan, runner, &fits_all, &mut scores);
    let ties = ties(plan, &fits_all, &mut scores);
    let base_fit = base_summary(plan, &fits_all.base);
    let (verdict, effect) = verdict(plan, &base_fit, &scores);
    let evaluations =
        fits_all.base.iter().chain(fits_all.candidates.iter().flat_map(|c| &c.1)).map(|f| f.evaluations).sum();
    let largest_misses = gapmap::largest_misses(plan, &fits_all, 5);
    let mut diagnosis = Diagnosis {
        name: base_plan.name.clone(),
        verdict: verdict.to_string(),
        effect,
        summary: Vec::new(),
        folds: plan.folds.clone(),
        conditions,
        base: base_fit,
        candidates: scores,
        ties,
        largest_misses,
        thresholds: plan.settings.thresholds.clone(),
        cost: Cost { model_evaluations: evaluations, fits, wall_s: started.elapsed().as_secs_f64() },
    };
    diagnosis.summary = report::summary(&diagnosis);
    Ok((diagnosis, fits_all))
}

/// Keeps the models nested: each candidate with its effect vanishing is the base model, so no
/// candidate's fit may show the base fit short of its own optimum, and none may be worse than it.
/// Where a candidate's search found better base parameters than the base's own, the base is refitted
/// from them (otherwise a candidate would be credited with what is only a better base fit). A
/// candidate whose fit is then worse than the base by more than the likelihood-ratio test's threshold
/// for one parameter (its search, started from a worse base or stuck, missed the base's optimum, so
/// falling back to the base could hide a significant effect) is fitted again from the base, where it
/// nests the base; and every candidate takes its effect's vanishing point on the base where its own
/// fit is worse. Returns the fits added.
fn keep_nested(
    plan: &DiagnosisPlan,
    runner: &crate::solver::backend::Runner,
    base: &mut [ModelFit],
    scored: &mut [(Vec<Candidate>, Vec<ModelFit>)],
    seed: u64,
    log: &mut dyn FnMut(&str),
) -> usize {
    let mut fits = 0;
    let alpha = plan.settings.thresholds.lrt_alpha;
    let behind = |fit: &ModelFit, b: &ModelFit| {
        fit.train_chi2 > b.train_chi2 && chi2_survival(fit.train_chi2 - b.train_chi2, 1) < alpha
    };
    for (f, fold) in plan.folds.iter().enumerate() {
        let k = base[f].u.len();
        let others: Vec<Vec<f64>> = scored.iter().map(|(_, fitted)| fitted[f].u[..k].to_vec()).collect();
        if let Some(refit) = fit::refit_base_from(&base[f], runner, fold, &others, seed ^ (0x4e57 + f as u64)) {
            log(&format!(
                "fold {}: a candidate's fit found better base parameters; base refitted (training χ² {:.1} → {:.1})",
                fold.name, base[f].train_chi2, refit.train_chi2
            ));
            fits += 1;
            base[f] = refit;
        }
        for (i, (cs, fitted)) in scored.iter_mut().enumerate() {
            let mut candidate = fitted[f].clone();
            let null = fit::vanishing_point(&candidate.plan, &base[f].u);
            let mut at_null = fit::fit_at(&candidate, runner, fold, null);
            // Nested: the candidate with its effect vanishing is the base model (not so for a feature
            // turned off, or an effect with no vanishing value).
            let nested = (at_null.train_chi2 - base[f].train_chi2).abs() <= 1e-6 * base[f].train_chi2.max(1.0);
            if nested && behind(&candidate, &base[f]) {
                let was = candidate.train_chi2;
                candidate = fit::refit_from_base(&candidate, &base[f], runner, fold, seed ^ (0x5e7 + 31 * i as u64));
                fits += 1;
                let names: Vec<&str> = cs.iter().map(|c| c.name.as_str()).collect();
                log(&format!(
                    "fold {}: {} behind the base (training χ² {was:.1} against {:.1}), fitted again from it: {:.1}",
                    fold.name,
                    names.join(" + "),
                    base[f].train_chi2,
                    candidate.train_chi2
                ));
            }
            fitted[f] = if at_null.train_chi2 < candidate.train_chi2 {
                at_null.evaluations += candidate.evaluations;
                at_null
            } else {
                candidate
            };
        }
    }
    fits
}

/// Which conditions the base model's linearisation serves, and which need the time-domain solver.
fn evaluation_modes(
    plan: &DiagnosisPlan,
    runner: &crate::solver::backend::Runner,
    log: &mut dyn FnMut(&str),
) -> (Vec<Evaluation>, Vec<ConditionEvaluation>) {
    let base = &plan.calibration;
    let n = base.conditions.len();
    let linear = vec![Evaluation::Linearised; n];
    let first = fit_model(base.clone(), runner, &plan.folds[0], &linear, &[], base.optimiser.seed ^ 0x11);
    let misfit = linearisation_misfit(base, runner, &first.u);
    let tolerance = plan.settings.thresholds.linearisation_tolerance;
    let mut modes = Vec::new();
    let mut out = Vec::new();
    for (c, m) in base.conditions.iter().zip(&misfit) {
        let corrected = *m > tolerance;
        let mode = if corrected { Evaluation::Corrected } else { Evaluation::Linearised };
        let reason = if corrected {
            format!(
                "the base model's linearisation misses its time-domain values by {m:.2} σ r.m.s. (> {tolerance}): fitted on the time-domain solver (linearised model corrected by the time-domain ratio, refreshed at each optimum)"
            )
        } else {
            format!("the linearisation is within {m:.2} σ r.m.s. of the time-domain solver (≤ {tolerance})")
        };
        log(&format!("condition {}: {reason}", c.id));
        modes.push(mode);
        out.push(ConditionEvaluation {
            condition_id: c.id.clone(),
            evaluation: mode,
            linearisation_misfit: *m,
            reason,
        });
    }
    (modes, out)
}

/// `candidates` together, fitted on every fold from the base fit of that fold.
fn fit_candidates(
    plan: &DiagnosisPlan,
    runner: &crate::solver::backend::Runner,
    candidates: &[&Candidate],
    base: &[ModelFit],
    modes: &[Evaluation],
    seed: u64,
) -> Vec<ModelFit> {
    let cplan = candidate_plan(&plan.calibration, candidates);
    let nonlinear = candidates.iter().any(|c| c.nonlinear);
    // A nonlinear effect is fitted on the time-domain solver: its own parameters from the best of a
    // time-domain design, then every parameter on the corrected linearisation, refreshed to the
    // time-domain solver at each optimum.
    let cmodes: Vec<Evaluation> = if nonlinear { vec![Evaluation::Corrected; modes.len()] } else { modes.to_vec() };
    plan.folds
        .iter()
        .zip(base)
        .enumerate()
        .map(|(f, (fold, b))| {
            // From the base fit and from the middle of the base ranges (the base fit may have bent
            // its parameters to stand in for the missing effect), the effect at its default in both;
            // not from the effect vanishing on the base fit. That start is the base's optimum, so it
            // is the best start wherever the effect at its default fits worse on the bent base, and
            // an optimiser started there stalls where the effect is small (seed 2028's case 003,
            // head-in-space; seed 2027's case 039, separate arms). `keep_nested` then fits a
            // candidate behind the base again from the base, and falls back to its vanishing point.
            let [_, default] = starts_of(&cplan, &b.u);
            let [_, fresh] = starts_of(&cplan, &vec![0.5; b.u.len()]);
            let mut x0 = default;
            if nonlinear {
                let points = plan.settings.time_domain_points;
                x0 = fit::time_domain_start(&cplan, runner, fold, &x0, b.u.len(), points, seed ^ f as u64);
            }
            fit_model(cplan.clone(), runner, fold, &cmodes, &[x0, fresh], seed.wrapping_add(f as u64))
        })
        .collect()
}

fn points_of(plan: &DiagnosisPlan, c: usize) -> Vec<&Point> {
    plan.calibration.measured.of(&plan.calibration.conditions[c].id)
}

fn z(p: &Point, v: f64) -> f64 {
    if v.is_finite() && v > 0.0 { log_residual(p, v).clamp(-FAILED_Z, FAILED_Z) } else { FAILED_Z }
}

/// The channel label of a point.
pub fn channel_label(p: &Point) -> String {
    format!("{} {} {}", p.sensor, p.quantity, p.axis)
}

/// Held-out cells (fold × condition × channel) of a candidate against the base.
fn cells(plan: &DiagnosisPlan, base: &[ModelFit], cand: &[ModelFit]) -> Vec<Cell> {
    let mut out: Vec<Cell> = Vec::new();
    for (f, fold) in plan.folds.iter().enumerate() {
        for &c in &fold.test {
            let start = out.len();
            for (i, p) in points_of(plan, c).into_iter().enumerate() {
                let label = channel_label(p);
                let (z0, z1) = (z(p, base[f].values[c][i]), z(p, cand[f].values[c][i]));
                match out[start..].iter_mut().find(|x| x.channel == label) {
                    Some(x) => {
                        x.base += z0 * z0;
                        x.candidate += z1 * z1;
                        x.n += 1;
                    }
                    None => out.push(Cell { channel: label, base: z0 * z0, candidate: z1 * z1, n: 1 }),
                }
            }
        }
    }
    out
}

fn gap_of(channel: &str, cells: &[&Cell]) -> Gap {
    let n: usize = cells.iter().map(|c| c.n).sum();
    let g0 = (cells.iter().map(|c| c.base).sum::<f64>() / n.max(1) as f64).sqrt();
    let g1 = (cells.iter().map(|c| c.candidate).sum::<f64>() / n.max(1) as f64).sqrt();
    Gap {
        channel: channel.to_string(),
        points: n,
        g_base: g0,
        g_candidate: g1,
        error_ratio: g0 / g1,
        closure: if g0 > 1.0 { (g0 - g1) / (g0 - 1.0) } else { f64::NAN },
    }
}

fn evaluation_label(modes: &[Evaluation]) -> String {
    let mut names: Vec<&str> = modes
        .iter()
        .map(|m| match m {
            Evaluation::Linearised => "linearised",
            Evaluation::TimeDomain => "time_domain",
            Evaluation::Corrected => "corrected",
        })
        .collect();
    names.sort();
    names.dedup();
    names.join(" + ")
}

/// Scores one candidate (or pair) against the base over the folds.
fn score(plan: &DiagnosisPlan, base: &[ModelFit], candidates: &[Candidate], fitted: &[ModelFit]) -> CandidateScore {
    let s = &plan.settings;
    let cells = cells(plan, base, fitted);
    let gains: Vec<f64> = cells.iter().map(|c| (c.base - c.candidate) / 2.0).collect();
    let gain: f64 = gains.iter().sum();
    let (lo, hi, _) = bootstrap_sum(&gains, s.bootstrap, plan.calibration.optimiser.seed ^ 0xb00);
    let all: Vec<&Cell> = cells.iter().collect();
    let overall = gap_of("all", &all);
    let pick_gap = |pick: &[usize]| gap_of("", &pick.iter().map(|&i| &cells[i]).collect::<Vec<_>>());
    let seed = plan.calibration.optimiser.seed ^ 0xc105e;
    let (c_lo, c_hi, _) = bootstrap(cells.len(), s.bootstrap, seed, |p| pick_gap(p).closure);
    let (r_lo, r_hi, _) = bootstrap(cells.len(), s.bootstrap, seed, |p| pick_gap(p).error_ratio);
    let mut channels: Vec<String> = cells.iter().map(|c| c.channel.clone()).collect();
    channels.sort();
    channels.dedup();
    let per_channel =
        channels.iter().map(|ch| gap_of(ch, &cells.iter().filter(|c| &c.channel == ch).collect::<Vec<_>>())).collect();
    let folds = base.len() as f64;
    let d: f64 = base.iter().zip(fitted).map(|(b, c)| b.train_chi2 - c.train_chi2).sum::<f64>() / folds;
    let k = fitted[0].k - base[0].k;
    let (delta_bic, lrt_p, supported_in_training) = training_test(d, k, fitted[0].n_train, s.thresholds.lrt_alpha);
    let train_chi2 = fitted.iter().map(|f| f.train_chi2).sum::<f64>() / folds;
    let p_fit_train = chi2_survival(train_chi2, (fitted[0].n_train.saturating_sub(fitted[0].k)).max(1));
    let p_fit_heldout = chi2_survival(cells.iter().map(|c| c.candidate).sum(), overall.points.max(1));
    let last = fitted.last().expect("a fold");
    let parameters: Vec<FittedParameter> = last.plan.parameters[base[0].k..]
        .iter()
        .zip(&last.u[base[0].k..])
        .map(|(p, u)| FittedParameter {
            name: p.name.clone(),
            value: p.value(*u),
            sd: f64::NAN,
            min: p.range.min,
            max: p.range.max,
            at_bound: *u < 0.005 || *u > 0.995,
            pinned: (*u < 0.005 && candidates::vanishing_value(&p.name) != Some(p.range.min)) || *u > 0.995,
        })
        .collect();
    let mut notes = Vec::new();
    for p in parameters.iter().filter(|p| p.at_bound) {
        notes.push(format!("{} ran to a bound ({} in {}–{})", p.name, p.value, p.min, p.max));
    }
    let accepted = gain > s.thresholds.min_gain && lo > 0.0 && supported_in_training;
    CandidateScore {
        name: candidates.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(" + "),
        rank: 0,
        evaluation: evaluation_label(&fitted[0].evaluation),
        heldout_gain_nats: gain,
        heldout_gain_ci: [lo, hi],
        delta_bic,
        lrt_statistic: d,
        lrt_p,
        added_parameters: k,
        parameters,
        overall,
        closure_ci: [c_lo, c_hi],
        error_ratio_ci: [r_lo, r_hi],
        per_channel,
        p_fit_train,
        p_fit_heldout,
        supported_in_training,
        accepted,
        ties: Vec::new(),
        evaluations: fitted.iter().map(|f| f.evaluations).sum(),
        notes,
    }
}

/// The training data's test of an effect that lowers the training χ² by `d` with `k` added
/// parameters on `n_train` points: ΔBIC, the χ̄² likelihood-ratio p-value, and whether the data
/// support it at `alpha` ([`supported`]).
fn training_test(d: f64, k: usize, n_train: usize, alpha: f64) -> (f64, f64, bool) {
    let delta_bic = d - k as f64 * (n_train as f64).ln();
    let lrt_p = chi_bar_squared_p(d.max(0.0), k);
    (delta_bic, lrt_p, supported(k, delta_bic, lrt_p, alpha))
}

/// Whether training data support an effect that adds `added_parameters` parameters: the χ̄²
/// likelihood-ratio test at `alpha` (Self & Liang 1987, for parameters on the boundary), or ΔBIC > 0
/// where nothing is added (a feature turned off, which no likelihood-ratio test can score).
fn supported(added_parameters: usize, delta_bic: f64, lrt_p: f64, alpha: f64) -> bool {
    if added_parameters == 0 { delta_bic > 0.0 } else { lrt_p < alpha }
}

/// Ranks the candidates: those the training data support first, each group by held-out gain. A
/// candidate that improves the held-out fit but not the training fit (where the held-out gain is
/// only a better extrapolation of a wrong structure) then ranks below one that both data sets support.
fn rank(scores: &mut [CandidateScore]) {
    scores.sort_by(|a, b| {
        b.supported_in_training.cmp(&a.supported_in_training).then(b.heldout_gain_nats.total_cmp(&a.heldout_gain_nats))
    });
    for (i, s) in scores.iter_mut().enumerate() {
        s.rank = i + 1;
    }
}

/// Whether the candidate explains the gap: its fit is within the noise, or it closes at least
/// `explained_closure` of the held-out gap at the lower end of its bootstrap 95 % interval (so that
/// one closing about half of it on a few channels, and little on others, is only partial: the smoke
/// benchmark's seat-frame resonance, fitted by a sensor mount at 6 Hz with muscle tension, closes
/// 0.54, 95 % 0.17–0.81), with every parameter inside its valid range (one pinned at the edge of its
/// range is the nearest library effect standing in for something else).
fn explains(t: &spec::Thresholds, s: &CandidateScore) -> bool {
    let within_noise = s.p_fit_train >= t.fit_alpha && s.p_fit_heldout >= t.fit_alpha;
    within_noise || (s.closure_ci[0] >= t.explained_closure && !s.parameters.iter().any(|p| p.pinned))
}

/// Up to two partners for the best candidate: the next candidates with a positive held-out gain on
/// another feature.
fn pair_partners(scores: &[CandidateScore], best: &str) -> Vec<String> {
    let feature = |n: &str| n.split(':').next().unwrap_or(n).trim_start_matches("no_").to_string();
    scores
        .iter()
        .filter(|s| s.name != best && !s.name.contains(" + ") && s.heldout_gain_nats > 0.0)
        .filter(|s| feature(&s.name) != feature(best))
        .take(2)
        .map(|s| s.name.clone())
        .collect()
}

/// Laplace standard deviations of the top three candidates' parameters (last fold).
fn add_uncertainty(
    plan: &DiagnosisPlan,
    runner: &crate::solver::backend::Runner,
    fits: &Fits,
    scores: &mut [CandidateScore],
) {
    for s in scores.iter_mut().take(3) {
        let Some(fitted) = report::fits_of(fits, &s.name) else {
            continue;
        };
        let last = fitted.last().expect("a fold");
        let fold = plan.folds.last().expect("a fold");
        let mut fitter = Fitter::new(&last.plan, runner);
        fitter.objective = |_, _, pts, sim| crate::calibrate::evaluate::log_chi_squared(pts, sim);
        fitter.likelihood = fitter.objective;
        // The Hessian on the fit's own evaluation, time-domain conditions at their final correction.
        fitter.evaluation = vec![Evaluation::Linearised; last.evaluation.len()];
        let slots: Vec<Slot> = (0..last.k).map(|index| Slot { index, condition: None }).collect();
        let problem = Problem { conditions: fold.train.clone(), slots, fixed: vec![] };
        let sd = fitter.uncertainty(&problem, &last.u);
        let k0 = last.k - s.parameters.len();
        for (j, p) in s.parameters.iter_mut().enumerate() {
            let i = k0 + j;
            p.sd = sd[i] * last.plan.parameters[i].slope(last.u[i]);
        }
        if last.evaluation.iter().any(|e| *e != Evaluation::Linearised) {
            s.notes.push("parameter standard deviations from the linearised model's Hessian".into());
        }
    }
}

/// Candidates whose held-out gains the data cannot tell from the best's.
fn ties(plan: &DiagnosisPlan, fits: &Fits, scores: &mut [CandidateScore]) -> Vec<Tie> {
    let Some(best) = scores.first().cloned() else { return Vec::new() };
    if !best.accepted {
        return Vec::new();
    }
    let find = |name: &str| report::fits_of(fits, name);
    let Some(best_fits) = find(&best.name) else { return Vec::new() };
    let best_cells = cells(plan, &fits.base, best_fits);
    let mut out = Vec::new();
    for s in scores.iter().skip(1).filter(|s| s.heldout_gain_nats > 0.0 && !s.name.contains(" + ")) {
        let Some(other) = find(&s.name) else { continue };
        let other_cells = cells(plan, &fits.base, other);
        let diffs: Vec<f64> =
            best_cells.iter().zip(&other_cells).map(|(a, b)| (b.candidate - a.candidate) / 2.0).collect();
        let d: f64 = diffs.iter().sum();
        let (_, _, sd) = bootstrap_sum(&diffs, plan.settings.bootstrap, plan.calibration.optimiser.seed ^ 0x71e);
        if d < plan.settings.thresholds.tie_sd * sd {
            let separating = separate::separating_condition(
                &plan.calibration,
                (&best.name, best_fits.last().expect("a fold")),
                (&s.name, other.last().expect("a fold")),
            );
            out.push(Tie {
                a: best.name.clone(),
                b: s.name.clone(),
                gain_difference_nats: d,
                difference_sd: sd,
                separating_condition: separating,
            });
        }
    }
    for t in &out {
        for s in scores.iter_mut() {
            if s.name == t.a {
                s.ties.push(t.b.clone());
            }
            if s.name == t.b {
                s.ties.push(t.a.clone());
            }
        }
    }
    out
}

fn base_summary(plan: &DiagnosisPlan, base: &[ModelFit]) -> BaseFit {
    let folds = base.len() as f64;
    let train_chi2 = base.iter().map(|f| f.train_chi2).sum::<f64>() / folds;
    let (mut heldout, mut n) = (0.0, 0);
    for (f, fold) in plan.folds.iter().enumerate() {
        for &c in &fold.test {
            for (i, p) in points_of(plan, c).into_iter().enumerate() {
                heldout += z(p, base[f].values[c][i]).powi(2);
                n += 1;
            }
        }
    }
    BaseFit {
        train_chi2,
        train_points: base[0].n_train,
        heldout_chi2: heldout,
        heldout_points: n,
        p_fit_train: chi2_survival(train_chi2, base[0].n_train.saturating_sub(base[0].k).max(1)),
        p_fit_heldout: chi2_survival(heldout, n.max(1)),
        parameters: base.last().expect("a fold").values_of_parameters(),
    }
}

/// The verdict and the effect it names.
fn verdict(plan: &DiagnosisPlan, base: &BaseFit, scores: &[CandidateScore]) -> (&'static str, Option<String>) {
    let t = &plan.settings.thresholds;
    let base_fits = base.p_fit_train >= t.fit_alpha && base.p_fit_heldout >= t.fit_alpha;
    match scores.first().filter(|s| s.accepted) {
        None if base_fits => ("no_gap", None),
        None => ("unexplained", None),
        Some(best) if explains(t, best) => ("explained", Some(best.name.clone())),
        Some(best) => ("partially_explained", Some(best.name.clone())),
    }
}

/// The input axis of every condition.
pub fn input_axes(plan: &DiagnosisPlan) -> Vec<usize> {
    plan.calibration
        .conditions
        .iter()
        .map(|c| ConditionInput::of(&c.excitation, plan.calibration.time_step_s).axis)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn candidate(name: &str, heldout_gain_nats: f64, supported_in_training: bool) -> CandidateScore {
        let gap = Gap {
            channel: "all".into(),
            points: 0,
            g_base: f64::NAN,
            g_candidate: f64::NAN,
            error_ratio: f64::NAN,
            closure: f64::NAN,
        };
        CandidateScore {
            name: name.into(),
            rank: 0,
            evaluation: "linearised".into(),
            heldout_gain_nats,
            heldout_gain_ci: [heldout_gain_nats; 2],
            delta_bic: 0.0,
            lrt_statistic: 0.0,
            lrt_p: 1.0,
            added_parameters: 1,
            parameters: Vec::new(),
            overall: gap,
            closure_ci: [f64::NAN; 2],
            error_ratio_ci: [f64::NAN; 2],
            per_channel: Vec::new(),
            p_fit_train: 0.0,
            p_fit_heldout: 0.0,
            supported_in_training,
            accepted: false,
            ties: Vec::new(),
            evaluations: 0,
            notes: Vec::new(),
        }
    }

    /// Seed 2026's case 036 in miniature: the effect the training data support ranks above one with
    /// a larger held-out gain that the training fit does not support.
    #[test]
    fn candidates_the_training_data_support_rank_above_those_they_do_not() {
        let mut scores = vec![
            candidate("pelvis_mobility", 50.0, false),
            candidate("viscera", 20.0, true),
            candidate("spine_compression", 30.0, true),
            candidate("foam", -5.0, false),
        ];
        rank(&mut scores);
        let order: Vec<(&str, usize)> = scores.iter().map(|s| (s.name.as_str(), s.rank)).collect();
        assert_eq!(order, [("spine_compression", 1), ("viscera", 2), ("pelvis_mobility", 3), ("foam", 4)]);
    }

    /// "Explained" by closure reads the lower end of its 95 % interval: the smoke benchmark's
    /// seat-frame resonance, 0.54 (0.17–0.81), is not explained; 0.54 (0.51–0.81) is, unless a
    /// parameter is pinned at the edge of its range; a fit within the noise is, whatever it closes.
    #[test]
    fn explained_by_closure_needs_the_lower_end_of_its_interval_above_the_threshold() {
        let t = spec::Thresholds::default();
        let with = |closure: f64, lo: f64, pinned: bool, p_fit: f64| {
            let mut s = candidate("sensor_mounting", 100.0, true);
            s.overall.closure = closure;
            s.closure_ci = [lo, 0.81];
            s.p_fit_train = p_fit;
            s.p_fit_heldout = p_fit;
            s.parameters.push(FittedParameter {
                name: "feature.sensor_mounting.damping_ratio".into(),
                value: 0.32,
                sd: f64::NAN,
                min: 0.05,
                max: 1.0,
                at_bound: pinned,
                pinned,
            });
            explains(&t, &s)
        };
        assert!(!with(0.54, 0.17, false, 0.0));
        assert!(with(0.54, 0.51, false, 0.0));
        assert!(!with(0.54, 0.51, true, 0.0));
        assert!(with(0.1, -0.2, false, 0.5));
    }

    /// Support is the likelihood-ratio test where the effect adds parameters, and ΔBIC where it adds
    /// none (a feature turned off).
    #[test]
    fn support_is_the_likelihood_ratio_test_or_bic_where_no_parameter_is_added() {
        assert!(supported(1, -3.0, 0.01, 0.05));
        assert!(!supported(1, 3.0, 0.2, 0.05));
        assert!(supported(0, 0.5, 1.0, 0.05));
        assert!(!supported(0, -0.5, 0.0, 0.05));
    }
}
