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
//!    held-out points), ΔBIC and a χ̄² likelihood-ratio test on the training data; candidates the data cannot
//!    tell apart are reported as ties, with the input where their predictions differ most.
//! 3. **Quantify**: on the held-out conditions, the error ratio G₀/G₁ and the gap-closure fraction
//!    (G₀ − G₁)/(G₀ − G_floor), G the r.m.s. standardised residual and G_floor = 1 the noise floor.
//!
//! Every parameter is shared by the conditions in a diagnosis (a held-out condition has no data of
//! its own to fit an extrinsic value with).

pub mod calibration;
pub mod candidates;
pub mod compare;
pub mod fit;
pub mod gapmap;
pub mod oracle;
pub mod power;
pub mod report;
pub mod separate;
pub mod spec;
pub mod stability;
pub mod stats;

mod policy;
mod results;
mod scoring;

use policy::*;
pub use results::*;
use scoring::*;

use crate::calibrate::channels::ConditionInput;
use crate::calibrate::evaluate::log_residual;
use crate::calibrate::fitting::Evaluation;
use crate::calibrate::measured::Point;
use candidates::Candidate;
use fit::{ModelFit, candidate_plan, fit_model, linearisation_misfit, starts_of};
use serde::Serialize;
use spec::{DiagnosisPlan, Fold};
use stats::{bootstrap, bootstrap_sum, chi_bar_squared_p, chi2_survival};
use std::path::Path;
use std::time::Instant;

/// Runs the diagnosis and writes its outputs into `out_dir`.
pub fn diagnose(
    plan: &DiagnosisPlan,
    out_dir: &Path,
    backend: crate::solver::backend::Backend,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<Diagnosis> {
    Ok(diagnose_with_power(plan, out_dir, backend, None, log)?.0)
}

/// The diagnosis and, with `power` (simulated replicates per candidate), the design's power after
/// it, written into `out_dir` (`power.json`, `power.md` beside the diagnosis's files).
pub fn diagnose_with_power(
    plan: &DiagnosisPlan,
    out_dir: &Path,
    backend: crate::solver::backend::Backend,
    power: Option<usize>,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<(Diagnosis, Option<power::Power>)> {
    let started = Instant::now();
    std::fs::create_dir_all(out_dir).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", out_dir.display()))?;
    let runner = crate::solver::backend::Runner::new(backend, log)?;
    let (diagnosis, fits) = run(plan, &runner, log, started)?;
    report::write(plan, &diagnosis, &fits, out_dir)?;
    let Some(replicates) = power else { return Ok((diagnosis, None)) };
    let p = power::power(plan, &runner, &fits, &diagnosis.candidates, replicates, log);
    let json = serde_json::to_string_pretty(&p)?;
    crate::output::atomic::write_atomically(&out_dir.join("power.json"), json.as_bytes())?;
    crate::output::atomic::write_atomically(&out_dir.join("power.md"), power::markdown(&p).as_bytes())?;
    Ok((diagnosis, Some(p)))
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
    let mut clock = PhaseClock::new();
    let (modes, conditions) = evaluation_modes(plan, runner, log);
    clock.mark("evaluation modes", 0);
    let mut base = fit_bases(plan, runner, &modes, log);
    let mut fits = base.len() * (1 + fit::BASE_RESTARTS);
    clock.mark("base fits", total_evaluations(&base, &[]));
    let (mut scored, screened, added) = fit_singles(plan, runner, &base, &modes, &mut clock, log);
    fits += added;
    clock.mark("candidate fits", total_evaluations(&base, &scored));
    let screened_out: Vec<bool> = screened.iter().flatten().map(|s| !s.kept).collect();
    fits += keep_nested(plan, runner, &mut base, &mut scored, &screened_out, seed, log);
    clock.mark("nesting checks and refits", total_evaluations(&base, &scored));
    let mut scores: Vec<CandidateScore> = scored.iter().map(|(cs, fs)| score(plan, &base, cs, fs)).collect();
    for (score, s) in scores.iter_mut().zip(screened.iter().flatten()).filter(|(_, s)| !s.kept) {
        score.notes.push(format!(
            "screened out: its short fit ({SHORT_FIT_STEPS} steps) lowered the training χ² by {:.1}, less than the {} fitted in full",
            s.delta_chi2,
            plan.settings.screen.unwrap_or(0)
        ));
    }
    adjust_for_selection(plan, &base, &scored, &mut scores);
    rank(&mut scores);
    fits += fit_pairs(plan, runner, &base, &modes, &mut scored, &mut scores, log);
    clock.mark("pairs", total_evaluations(&base, &scored));
    let fits_all = Fits { base, candidates: scored };
    // The tests are calibrated before the uncertainty and the ties, which read the final ranking.
    let mut base_fit = base_summary(plan, &fits_all.base);
    let test_calibration = (plan.settings.calibration == "bootstrap")
        .then(|| calibration::calibrate_tests(plan, runner, &fits_all, &mut base_fit, &mut scores, log));
    let mut evaluations = total_evaluations(&fits_all.base, &fits_all.candidates)
        + test_calibration.as_ref().map_or(0, |t| t.evaluations);
    clock.mark("test calibration", evaluations);
    evaluations += add_uncertainty(plan, runner, &fits_all, &mut scores);
    clock.mark("intervals", evaluations);
    let ties = ties(plan, &fits_all, &mut scores);
    let (verdict, effect) = verdict(plan, &base_fit, &scores);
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
        test_calibration,
        cost: Cost { model_evaluations: evaluations, fits, wall_s: started.elapsed().as_secs_f64(), phases: vec![] },
    };
    diagnosis.summary = report::summary(&diagnosis);
    clock.mark("ties, verdict and report", evaluations);
    diagnosis.cost.phases = clock.phases;
    Ok((diagnosis, fits_all))
}

/// The base model fitted on every fold.
fn fit_bases(
    plan: &DiagnosisPlan,
    runner: &crate::solver::backend::Runner,
    modes: &[Evaluation],
    log: &mut dyn FnMut(&str),
) -> Vec<ModelFit> {
    let seed = plan.calibration.optimiser.seed;
    use rayon::prelude::*;
    let base: Vec<ModelFit> = (plan.folds.par_iter().enumerate())
        .map(|(f, fold)| fit::fit_base(&plan.calibration, runner, fold, modes, seed.wrapping_add(f as u64)))
        .collect();
    let chi2: Vec<String> = base.iter().map(|b| format!("{:.1}", b.train_chi2)).collect();
    log(&format!("base model fitted on {} fold(s): training χ² {}", plan.folds.len(), chi2.join(", ")));
    base
}

/// Every single candidate fitted on every fold, after the screen where there is one (a candidate
/// screened out keeps its short fit); with the screen and the fits made.
fn fit_singles(
    plan: &DiagnosisPlan,
    runner: &crate::solver::backend::Runner,
    base: &[ModelFit],
    modes: &[Evaluation],
    clock: &mut PhaseClock,
    log: &mut dyn FnMut(&str),
) -> (Vec<CandidateFits>, Option<Vec<Screened>>, usize) {
    let seed = plan.calibration.optimiser.seed;
    let mut fits = 0;
    let screened = screen(plan, runner, base, modes, seed);
    if let Some(s) = &screened {
        fits += s.iter().filter_map(|s| s.short.as_ref()).map(Vec::len).sum::<usize>();
        let short: usize = s.iter().filter_map(|s| s.short.as_ref()).flatten().map(|f| f.evaluations).sum();
        clock.mark("screen", total_evaluations(base, &[]) + short);
    }
    // The candidates side by side, each with its own seed (the same fits in any order).
    use rayon::prelude::*;
    let fitted: Vec<(Vec<ModelFit>, bool, String)> = (plan.candidates.par_iter().enumerate())
        .map(|(i, c)| {
            let s = screened.as_ref().map(|s| &s[i]);
            let short = s.and_then(|s| s.short.as_deref());
            match s {
                Some(s) if !s.kept => {
                    let fitted = short.expect("a screened-out candidate has its short fit").to_vec();
                    (
                        fitted,
                        false,
                        format!("candidate {} screened out (short fit: training Δχ² {:.1})", c.name, s.delta_chi2),
                    )
                }
                _ => {
                    let seed = seed.wrapping_add(100 * (i as u64 + 1));
                    (
                        fit_candidates(plan, runner, &[c], base, modes, seed, short),
                        true,
                        format!("candidate {} fitted", c.name),
                    )
                }
            }
        })
        .collect();
    let mut scored: Vec<CandidateFits> = Vec::new();
    for (c, (fitted, full, line)) in plan.candidates.iter().zip(fitted) {
        log(&line);
        fits += if full { fitted.len() } else { 0 };
        scored.push((vec![c.clone()], fitted));
    }
    (scored, screened, fits)
}

/// Where the best accepted candidate does not explain the gap: it paired with each partner
/// (`pair_partners`), fitted, scored and ranked with the rest; the fits made.
fn fit_pairs(
    plan: &DiagnosisPlan,
    runner: &crate::solver::backend::Runner,
    base: &[ModelFit],
    modes: &[Evaluation],
    scored: &mut Vec<CandidateFits>,
    scores: &mut Vec<CandidateScore>,
    log: &mut dyn FnMut(&str),
) -> usize {
    let best = scores.first().filter(|s| s.accepted).map(|s| s.name.clone());
    let Some(best) = best.filter(|_| !explains(&plan.settings.thresholds, scores.first().expect("a best"))) else {
        return 0;
    };
    let mut fits = 0;
    let seed = plan.calibration.optimiser.seed.wrapping_add(7_777);
    for partner in pair_partners(scores, &best) {
        let a = plan.candidates.iter().find(|c| c.name == best).expect("a candidate");
        let b = plan.candidates.iter().find(|c| c.name == partner).expect("a candidate");
        let fitted = fit_candidates(plan, runner, &[a, b], base, modes, seed, None);
        fits += fitted.len();
        let s = score(plan, base, &[a.clone(), b.clone()], &fitted);
        log(&format!("pair {} fitted: held-out gain {:.1}", s.name, s.heldout_gain_nats));
        scored.push((vec![a.clone(), b.clone()], fitted));
        scores.push(s);
    }
    adjust_for_selection(plan, base, scored, scores);
    rank(scores);
    fits
}

/// A candidate set and its fit on every fold.
type CandidateFits = (Vec<Candidate>, Vec<ModelFit>);

/// The model evaluations of every fit in `base` and `candidates`.
fn total_evaluations(base: &[ModelFit], candidates: &[CandidateFits]) -> usize {
    base.iter().chain(candidates.iter().flat_map(|c| &c.1)).map(|f| f.evaluations).sum()
}

/// The input axis of every condition.
pub fn input_axes(plan: &DiagnosisPlan) -> Vec<usize> {
    plan.calibration
        .conditions
        .iter()
        .map(|c| ConditionInput::axis_of(&c.excitation, plan.calibration.time_step_s))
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
            heldout_gain_lower_simultaneous: heldout_gain_nats,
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
                interval_90: None,
                interval_open: [false; 2],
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
