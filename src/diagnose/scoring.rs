//! Scoring and verdict: the held-out cells, each candidate's gain, tests and closure, the ranking,
//! ties and the verdict.

use super::*;
use crate::calibrate::profile::{self, CHI2_90};

pub(super) fn points_of(plan: &DiagnosisPlan, c: usize) -> Vec<&Point> {
    plan.calibration.measured.of(&plan.calibration.conditions[c].id)
}

pub(super) fn z(p: &Point, v: f64) -> f64 {
    if v.is_finite() && v > 0.0 { log_residual(p, v).clamp(-FAILED_Z, FAILED_Z) } else { FAILED_Z }
}

/// The channel label of a point.
pub fn channel_label(p: &Point) -> String {
    format!("{} {} {}", p.sensor, p.quantity, p.axis)
}

/// Held-out cells of a candidate against the base, one per held-out point (fold × condition ×
/// channel × band or dwell): the units the held-out bootstrap resamples. A whole channel was the unit
/// before, which left two to six units in a diagnosis (the reference's two folds of one channel: two),
/// too few for a bootstrap; one-third-octave bands of Welch estimates with Hann windows share little
/// leakage, so a band is nearly independent of its neighbours.
pub(super) fn cells(plan: &DiagnosisPlan, base: &[ModelFit], cand: &[ModelFit]) -> Vec<Cell> {
    let mut out: Vec<Cell> = Vec::new();
    for (f, fold) in plan.folds.iter().enumerate() {
        for &c in &fold.test {
            for (i, p) in points_of(plan, c).into_iter().enumerate() {
                let (z0, z1) = (z(p, base[f].values[c][i]), z(p, cand[f].values[c][i]));
                out.push(Cell { channel: channel_label(p), base: z0 * z0, candidate: z1 * z1 });
            }
        }
    }
    out
}

pub(super) fn gap_of(channel: &str, cells: &[&Cell]) -> Gap {
    let n = cells.len();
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

pub(super) fn evaluation_label(modes: &[Evaluation]) -> String {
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
pub(super) fn score(
    plan: &DiagnosisPlan,
    base: &[ModelFit],
    candidates: &[Candidate],
    fitted: &[ModelFit],
) -> CandidateScore {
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
            interval_90: None,
            interval_open: [false; 2],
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
    let accepted = accepts(&s.thresholds, gain, lo, supported_in_training);
    CandidateScore {
        name: report::name_of(candidates),
        rank: 0,
        evaluation: evaluation_label(&fitted[0].evaluation),
        heldout_gain_nats: gain,
        heldout_gain_ci: [lo, hi],
        heldout_gain_lower_simultaneous: lo,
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
pub(super) fn training_test(d: f64, k: usize, n_train: usize, alpha: f64) -> (f64, f64, bool) {
    let delta_bic = d - k as f64 * (n_train as f64).ln();
    let lrt_p = chi_bar_squared_p(d.max(0.0), k);
    (delta_bic, lrt_p, supported(k, delta_bic, lrt_p, alpha))
}

/// Whether training data support an effect that adds `added_parameters` parameters: the χ̄²
/// likelihood-ratio test at `alpha` (Self & Liang 1987, for parameters on the boundary), or ΔBIC > 0
/// where nothing is added (a feature turned off, which no likelihood-ratio test can score).
pub(super) fn supported(added_parameters: usize, delta_bic: f64, lrt_p: f64, alpha: f64) -> bool {
    if added_parameters == 0 { delta_bic > 0.0 } else { lrt_p < alpha }
}

/// Whether a candidate is accepted: its held-out gain above `min_gain`, the gain's lower bound
/// `gain_lo` above zero (simultaneous over the candidates once all are scored:
/// [`adjust_for_selection`]), and the training data's support.
pub(super) fn accepts(t: &spec::Thresholds, gain: f64, gain_lo: f64, supported_in_training: bool) -> bool {
    gain > t.min_gain && gain_lo > 0.0 && supported_in_training
}

/// Makes the held-out gain bounds of the contenders (the candidates of `scores` with a positive gain;
/// `scored`: their fits, by name) simultaneous over them and accepts by them, so that the largest of
/// several noisy gains is not taken for an effect: the cells of every contender resampled together
/// (`stats::simultaneous_lower_bounds`). The others keep their marginal bound (they are not accepted).
pub(super) fn adjust_for_selection(
    plan: &DiagnosisPlan,
    base: &[ModelFit],
    scored: &[(Vec<Candidate>, Vec<ModelFit>)],
    scores: &mut [CandidateScore],
) {
    // The contenders: a candidate whose gain is not positive is never the one picked.
    let contenders: Vec<usize> = (0..scores.len()).filter(|&i| scores[i].heldout_gain_nats > 0.0).collect();
    let rows: Vec<Vec<f64>> = contenders
        .iter()
        .map(|&i| {
            let fitted =
                &scored.iter().find(|(cs, _)| report::name_of(cs) == scores[i].name).expect("a scored candidate").1;
            cells(plan, base, fitted).iter().map(|c| (c.base - c.candidate) / 2.0).collect()
        })
        .collect();
    let seed = plan.calibration.optimiser.seed ^ 0x5e1ec7;
    let bounds = stats::simultaneous_lower_bounds(&rows, plan.settings.bootstrap, seed);
    for s in scores.iter_mut() {
        s.heldout_gain_lower_simultaneous = s.heldout_gain_ci[0];
    }
    for (&i, b) in contenders.iter().zip(bounds) {
        scores[i].heldout_gain_lower_simultaneous = b;
    }
    for s in scores.iter_mut() {
        let b = s.heldout_gain_lower_simultaneous;
        s.accepted = accepts(&plan.settings.thresholds, s.heldout_gain_nats, b, s.supported_in_training);
    }
}

/// Ranks the candidates: those the training data support first, each group by held-out gain. A
/// candidate that improves the held-out fit but not the training fit (where the held-out gain is
/// only a better extrapolation of a wrong structure) then ranks below one that both data sets support.
pub(super) fn rank(scores: &mut [CandidateScore]) {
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
pub(super) fn explains(t: &spec::Thresholds, s: &CandidateScore) -> bool {
    let within_noise = s.p_fit_train >= t.fit_alpha && s.p_fit_heldout >= t.fit_alpha;
    within_noise || (s.closure_ci[0] >= t.explained_closure && !s.parameters.iter().any(|p| p.pinned))
}

/// Up to two partners for the best candidate: the next candidates with a positive held-out gain on
/// another feature.
pub(super) fn pair_partners(scores: &[CandidateScore], best: &str) -> Vec<String> {
    let feature = |n: &str| n.split(':').next().unwrap_or(n).trim_start_matches("no_").to_string();
    scores
        .iter()
        .filter(|s| s.name != best && !s.name.contains(" + ") && s.heldout_gain_nats > 0.0)
        .filter(|s| feature(&s.name) != feature(best))
        .take(2)
        .map(|s| s.name.clone())
        .collect()
}

/// Laplace standard deviations of the top three candidates' parameters (last fold), and with
/// `intervals = "profile"` their profile-likelihood 90 % intervals; returns the model evaluations.
pub(super) fn add_uncertainty(
    plan: &DiagnosisPlan,
    runner: &crate::solver::backend::Runner,
    fits: &Fits,
    scores: &mut [CandidateScore],
) -> usize {
    use rayon::prelude::*;
    let top = scores.len().min(3);
    // The top three side by side.
    let each = |s: &mut CandidateScore| -> usize {
        let Some(fitted) = report::fits_of(fits, &s.name) else {
            return 0;
        };
        let last = fitted.last().expect("a fold");
        let fold = plan.folds.last().expect("a fold");
        // The Hessian and the profile on the linearised model (time-domain conditions uncorrected).
        let linearised = vec![Evaluation::Linearised; last.evaluation.len()];
        let (mut fitter, problem) = fit::fitter_of(&last.plan, runner, fold, &linearised);
        let sd = fitter.uncertainty(&problem, &last.u);
        let k0 = last.k - s.parameters.len();
        for (j, p) in s.parameters.iter_mut().enumerate() {
            let i = k0 + j;
            p.sd = sd[i] * last.plan.parameters[i].slope(last.u[i]);
        }
        if plan.settings.intervals == "profile" {
            let held: Vec<usize> = (k0..last.k).collect();
            let seed = plan.calibration.optimiser.seed ^ 0x9f;
            let (_, intervals) = profile::profile_least_squares(&mut fitter, &problem, &last.u, CHI2_90, &held, seed);
            for (p, (i, interval)) in s.parameters.iter_mut().zip(held.iter().zip(intervals)) {
                let spec = &last.plan.parameters[*i];
                let end = |x: Option<f64>, bound: f64| x.map_or(spec.value(bound), |x| spec.value(x));
                p.interval_90 = Some([end(interval.lower_u, 0.0), end(interval.upper_u, 1.0)]);
                p.interval_open = [interval.lower_u.is_none(), interval.upper_u.is_none()];
            }
        }
        if last.evaluation.iter().any(|e| *e != Evaluation::Linearised) {
            s.notes.push("parameter standard deviations and intervals from the linearised model".into());
        }
        fitter.evaluations
    };
    scores[..top].par_iter_mut().map(each).sum()
}

/// Candidates whose held-out gains the data cannot tell from the best's.
pub(super) fn ties(plan: &DiagnosisPlan, fits: &Fits, scores: &mut [CandidateScore]) -> Vec<Tie> {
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

pub(super) fn base_summary(plan: &DiagnosisPlan, base: &[ModelFit]) -> BaseFit {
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
pub(super) fn verdict(
    plan: &DiagnosisPlan,
    base: &BaseFit,
    scores: &[CandidateScore],
) -> (&'static str, Option<String>) {
    let t = &plan.settings.thresholds;
    let base_fits = base.p_fit_train >= t.fit_alpha && base.p_fit_heldout >= t.fit_alpha;
    match scores.first().filter(|s| s.accepted) {
        None if base_fits => ("no_gap", None),
        None => ("unexplained", None),
        Some(best) if explains(t, best) => ("explained", Some(best.name.clone())),
        Some(best) => ("partially_explained", Some(best.name.clone())),
    }
}
