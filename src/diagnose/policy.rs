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
/// fit is worse. Returns the fits added.
pub(super) fn keep_nested(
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

/// `candidates` together, fitted on every fold from the base fit of that fold.
pub(super) fn fit_candidates(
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
