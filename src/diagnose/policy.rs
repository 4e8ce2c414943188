//! The fit policy: every candidate refitted with the base, nested in it (a candidate never credited
//! with a better base fit), in the evaluation modes its conditions need.

use super::*;

/// Keeps the models nested: each candidate with its effect vanishing is the base model, so no
/// candidate's fit may show the base fit short of its own optimum, and none may be worse than it.
/// Where a candidate's search found better base parameters than the base's own, the base is refitted
/// from them (otherwise a candidate would be credited with what is only a better base fit). A
/// candidate whose fit is then worse than the base by more than the likelihood-ratio test's threshold
/// for one parameter (its search, started from a worse base or stuck, missed the base's optimum, so
/// falling back to the base could hide a significant effect) is fitted again from the base, where it
/// nests the base; and every candidate takes its effect's vanishing point on the base where its own
/// fit is worse. A candidate `screened_out` keeps its short fit, or its vanishing point where that
/// fits better. Returns the fits added.
pub(super) fn keep_nested(
    plan: &DiagnosisPlan,
    runner: &crate::solver::backend::Runner,
    base: &mut [ModelFit],
    scored: &mut [(Vec<Candidate>, Vec<ModelFit>)],
    screened_out: &[bool],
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
        // The candidates side by side, each with its own seed.
        use rayon::prelude::*;
        let base_f = &base[f];
        let lines: Vec<Option<String>> = (scored.par_iter_mut().enumerate())
            .map(|(i, (cs, fitted))| {
                let mut line = None;
                let mut candidate = fitted[f].clone();
                let null = fit::vanishing_point(&candidate.plan, &base_f.u);
                let mut at_null = fit::fit_at(&candidate, runner, fold, null);
                // Nested: the candidate with its effect vanishing is the base model (not so for a
                // feature turned off, or an effect with no vanishing value).
                let nested = (at_null.train_chi2 - base_f.train_chi2).abs() <= 1e-6 * base_f.train_chi2.max(1.0);
                // A candidate the screen left with its short fit is not fitted again: it falls back
                // to its vanishing point where that fits better.
                let refit = !screened_out.get(i).copied().unwrap_or(false);
                if refit && nested && behind(&candidate, base_f) {
                    let was = candidate.train_chi2;
                    candidate = fit::refit_from_base(&candidate, base_f, runner, fold, seed ^ (0x5e7 + 31 * i as u64));
                    let names: Vec<&str> = cs.iter().map(|c| c.name.as_str()).collect();
                    line = Some(format!(
                        "fold {}: {} behind the base (training χ² {was:.1} against {:.1}), fitted again from it: {:.1}",
                        fold.name,
                        names.join(" + "),
                        base_f.train_chi2,
                        candidate.train_chi2
                    ));
                }
                fitted[f] = if at_null.train_chi2 < candidate.train_chi2 {
                    at_null.evaluations += candidate.evaluations;
                    at_null
                } else {
                    candidate
                };
                line
            })
            .collect();
        for line in lines.into_iter().flatten() {
            fits += 1;
            log(&line);
        }
    }
    fits
}

/// Which conditions the base model's linearisation serves, and which need the time-domain solver.
pub(super) fn evaluation_modes(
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

/// Gauss–Newton steps of a candidate's short fit, the screen of `[diagnosis] screen`.
pub const SHORT_FIT_STEPS: usize = 3;

/// The screen (`[diagnosis] screen = n`): every linear single candidate's short fit on each fold (one
/// start, the effect at its default on the base fit, [`SHORT_FIT_STEPS`] Levenberg–Marquardt steps),
/// and whether it is kept for the full fit: nonlinear candidates always are, and so are the `n`
/// linear ones whose short fits lower the training χ² (summed over the folds) most. `None` where
/// there is no screen.
pub(super) fn screen(
    plan: &DiagnosisPlan,
    runner: &crate::solver::backend::Runner,
    base: &[ModelFit],
    modes: &[Evaluation],
    seed: u64,
) -> Option<Vec<Screened>> {
    let keep = plan.settings.screen?;
    use rayon::prelude::*;
    let mut screened: Vec<Screened> = plan
        .candidates
        .par_iter()
        .enumerate()
        .map(|(i, c)| {
            if c.nonlinear {
                return Screened { short: None, delta_chi2: f64::INFINITY, kept: true };
            }
            let mut cplan = candidate_plan(&plan.calibration, &[c]);
            cplan.optimiser.starts = 1;
            cplan.optimiser.max_generations = SHORT_FIT_STEPS;
            let short: Vec<ModelFit> = plan
                .folds
                .iter()
                .zip(base)
                .enumerate()
                .map(|(f, (fold, b))| {
                    let [_, default] = starts_of(&cplan, &b.u);
                    let s = seed.wrapping_add(100 * (i as u64 + 1) + f as u64);
                    let mut fit = fit_model(cplan.clone(), runner, fold, modes, &[default], s);
                    fit.plan.optimiser = plan.calibration.optimiser.clone();
                    fit
                })
                .collect();
            let delta_chi2 = base.iter().zip(&short).map(|(b, s)| b.train_chi2 - s.train_chi2).sum();
            Screened { short: Some(short), delta_chi2, kept: false }
        })
        .collect();
    let mut order: Vec<usize> = (0..screened.len()).collect();
    order.sort_by(|&a, &b| screened[b].delta_chi2.total_cmp(&screened[a].delta_chi2));
    let linear: Vec<usize> = order.into_iter().filter(|&i| screened[i].short.is_some()).take(keep).collect();
    for i in linear {
        screened[i].kept = true;
    }
    Some(screened)
}

/// A candidate after the screen: its short fit per fold (none for a nonlinear candidate), the
/// training χ² it gained over the base (summed over the folds), and whether it is fitted in full.
pub(super) struct Screened {
    pub(super) short: Option<Vec<ModelFit>>,
    pub(super) delta_chi2: f64,
    pub(super) kept: bool,
}

/// `candidates` together, fitted on every fold from the base fit of that fold; `from` adds a start
/// per fold (a short fit's optimum, whose evaluations the fit then counts).
pub(super) fn fit_candidates(
    plan: &DiagnosisPlan,
    runner: &crate::solver::backend::Runner,
    candidates: &[&Candidate],
    base: &[ModelFit],
    modes: &[Evaluation],
    seed: u64,
    from: Option<&[ModelFit]>,
) -> Vec<ModelFit> {
    let cplan = candidate_plan(&plan.calibration, candidates);
    let nonlinear = candidates.iter().any(|c| c.nonlinear);
    // A nonlinear effect is fitted on the time-domain solver: its own parameters from the best of a
    // time-domain design, then every parameter on the corrected linearisation, refreshed to the
    // time-domain solver at each optimum.
    let cmodes: Vec<Evaluation> = if nonlinear { vec![Evaluation::Corrected; modes.len()] } else { modes.to_vec() };
    use rayon::prelude::*;
    plan.folds
        .par_iter()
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
            let mut starts = vec![x0, fresh];
            starts.extend(from.map(|short| short[f].u.clone()));
            let mut fit = fit_model(cplan.clone(), runner, fold, &cmodes, &starts, seed.wrapping_add(f as u64));
            fit.evaluations += from.map_or(0, |short| short[f].evaluations);
            fit
        })
        .collect()
}
