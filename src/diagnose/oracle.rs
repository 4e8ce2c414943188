//! Whether the training data can show an effect at all, judged from its true parameters: the
//! candidate fitted from a start at them (a start only a benchmark that knows the truth has), against
//! the base fit, by the same rule the diagnosis ranks with (χ̄² likelihood-ratio test). A candidate's
//! own fit in the diagnosis starts where the truth is unknown; where it stops short (an optimiser
//! stall at the effect's vanishing point), it cannot tell the stall from an effect that cannot show,
//! and this check can.

use super::candidates::Candidate;
use super::fit::{candidate_plan, fit_model, model_at, starts_of, vanishing_point};
use super::spec::DiagnosisPlan;
use crate::calibrate::fitting::Evaluation;
use crate::solver::backend::Runner;

/// The base fit a diagnosis recorded (`diagnosis.json`): its parameters' values by name, and how
/// each condition was evaluated.
#[derive(Clone, Debug, serde::Deserialize)]
pub struct RecordedBase {
    pub parameters: Vec<(String, f64)>,
    pub evaluation: Vec<Evaluation>,
}

impl RecordedBase {
    /// The base fit of `diagnosis.json`'s text (`path` names it in errors).
    pub fn from_diagnosis_json(path: &str, text: &str) -> anyhow::Result<Self> {
        #[derive(serde::Deserialize)]
        struct Base {
            parameters: Vec<(String, f64)>,
        }
        #[derive(serde::Deserialize)]
        struct Condition {
            evaluation: Evaluation,
        }
        #[derive(serde::Deserialize)]
        struct File {
            base: Base,
            conditions: Vec<Condition>,
        }
        let f: File = serde_json::from_str(text).map_err(|e| anyhow::anyhow!("{path}: not a diagnosis.json: {e}"))?;
        Ok(Self { parameters: f.base.parameters, evaluation: f.conditions.into_iter().map(|c| c.evaluation).collect() })
    }
}

/// The candidate fitted from its true parameters, against the base.
#[derive(Clone, Debug, PartialEq)]
pub struct TruthStart {
    /// Training χ² of the base at its recorded fit, of the candidate at its true parameters on the
    /// base fit (the start), and of the candidate fitted from the truth.
    pub base_chi2: f64,
    pub start_chi2: f64,
    pub candidate_chi2: f64,
    /// χ̄² likelihood-ratio p-value of the improvement.
    pub lrt_p: f64,
    /// Whether the training data support the candidate (the diagnosis's own rule).
    pub supported: bool,
    /// The fraction of the base's held-out gap the fit closes (as a diagnosis's candidate's
    /// `overall.closure`).
    pub heldout_closure: f64,
    pub evaluations: usize,
}

/// Fits `candidate` on the diagnosis's one fold from `truth` (its parameters' true values by name;
/// one it does not list starts at its default), with the base parameters at `base`'s fit and at the
/// middle of their ranges, keeping the start or the effect vanishing on the base fit where either is
/// better (so that the fit nests the base); then tests its training χ² against the base's.
pub fn support_from_truth(
    plan: &DiagnosisPlan,
    runner: &Runner,
    base: &RecordedBase,
    candidate: &Candidate,
    truth: &[(String, f64)],
) -> anyhow::Result<TruthStart> {
    let [fold] = plan.folds.as_slice() else {
        anyhow::bail!(
            "the truth-started check reads a one-fold diagnosis's base fit; this one has {}",
            plan.folds.len()
        )
    };
    let calibration = &plan.calibration;
    anyhow::ensure!(
        base.evaluation.len() == calibration.conditions.len(),
        "the recorded base fit has {} conditions' evaluations, the plan {} conditions",
        base.evaluation.len(),
        calibration.conditions.len()
    );
    let base_u = calibration
        .parameters
        .iter()
        .map(|p| {
            let value = base.parameters.iter().find(|(n, _)| *n == p.name).map(|(_, v)| *v);
            value.map(|v| p.range.unit(v)).ok_or_else(|| anyhow::anyhow!("the recorded base fit lacks {}", p.name))
        })
        .collect::<anyhow::Result<Vec<f64>>>()?;
    let base_fit = model_at(calibration, &base.evaluation, runner, fold, base_u.clone());
    let cplan = candidate_plan(calibration, &[candidate]);
    let modes =
        if candidate.nonlinear { vec![Evaluation::Corrected; base.evaluation.len()] } else { base.evaluation.clone() };
    let at_truth = |base_part: &[f64]| {
        let mut u = base_part.to_vec();
        let [_, default] = starts_of(&cplan, base_part);
        for (i, p) in cplan.parameters.iter().enumerate().skip(base_part.len()) {
            let value = truth.iter().find(|(n, _)| *n == p.name).map(|(_, v)| *v);
            u.push(value.map_or(default[i], |v| p.range.unit(v)));
        }
        u
    };
    // From the truth only (the better of the two base parts), not from the best of these and the
    // vanishing point: a truth that fits worse than the base at the base's parameters would otherwise
    // never be the optimiser's start. The fit then falls back to the vanishing point, so it nests the
    // base.
    let starts = [at_truth(&base_u), at_truth(&vec![0.5; base_u.len()])];
    let start = model_at(&cplan, &modes, runner, fold, starts[0].clone());
    let from_truth = fit_model(cplan.clone(), runner, fold, &modes, &starts, calibration.optimiser.seed ^ 0x7e57);
    let vanished = model_at(&cplan, &modes, runner, fold, vanishing_point(&cplan, &base_u));
    let evaluations = base_fit.evaluations + start.evaluations + from_truth.evaluations + vanished.evaluations;
    // The best of the three by the time-domain χ² each ends on (on corrected conditions a fit ends
    // on its optimum's correction, which can leave its χ² above its start's).
    let start_chi2 = start.train_chi2;
    let fitted = [from_truth, start, vanished]
        .into_iter()
        .min_by(|a, b| a.train_chi2.total_cmp(&b.train_chi2))
        .expect("three fits");
    let d = base_fit.train_chi2 - fitted.train_chi2;
    let k = fitted.k - base_fit.k;
    let (_, lrt_p, supported) = super::training_test(d, k, fitted.n_train, plan.settings.thresholds.lrt_alpha);
    let cells = super::cells(plan, std::slice::from_ref(&base_fit), std::slice::from_ref(&fitted));
    let heldout_closure = super::gap_of("all", &cells.iter().collect::<Vec<_>>()).closure;
    Ok(TruthStart {
        base_chi2: base_fit.train_chi2,
        start_chi2,
        candidate_chi2: fitted.train_chi2,
        lrt_p,
        supported,
        heldout_closure,
        evaluations,
    })
}
