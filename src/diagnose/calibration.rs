//! The bootstrap calibration of the diagnosis's training tests (`[diagnosis] calibration =
//! "bootstrap"`): a parametric bootstrap under the fitted base (Davison & Hinkley 1997, "Bootstrap
//! Methods and their Application", §4.2.3). Replicates of the user's own design are made from the base
//! fit of each fold by the time-domain solver, each point log-normal about that value with the point's
//! own σ (the diagnosis's log residual is standardised by it); on each replicate the base is refitted,
//! and so is the top-ranked candidate, each from its fit on the data. The base's training and held-out
//! χ² and the candidate's likelihood-ratio statistic are then read against their replicate
//! distributions instead of the χ² and χ̄² tables, which assume every added parameter on its boundary
//! with orthogonal information and parameters identified under the null (Davies 1987); a bootstrap
//! needs neither, nor nested models.

use super::*;
use crate::calibrate::measured::Measured;
use crate::calibrate::spec::CalibrationPlan;
use fit::{model_at, vanishing_point};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// What the bootstrap made of the tests (in `diagnosis.json`).
#[derive(Clone, Debug, Serialize)]
pub struct TestCalibration {
    /// Replicates made: `replicates`, or fewer where every statistic was reached by ten of them
    /// (sequential stopping, Besag & Clifford 1991).
    pub replicates: usize,
    /// The base's training χ² (mean over folds) and held-out χ² (sum), with their χ²-table and
    /// bootstrap p-values.
    pub base_train_chi2: f64,
    pub p_fit_train_asymptotic: f64,
    pub p_fit_train_bootstrap: f64,
    pub base_heldout_chi2: f64,
    pub p_fit_heldout_asymptotic: f64,
    pub p_fit_heldout_bootstrap: f64,
    /// The candidate whose likelihood-ratio statistic was calibrated (the top-ranked one), the
    /// statistic, and its χ̄²-table and bootstrap p-values.
    pub candidate: Option<String>,
    pub lrt_statistic: f64,
    pub lrt_p_asymptotic: f64,
    pub lrt_p_bootstrap: f64,
    /// The replicates' statistic at the 99th percentile: the bootstrap's critical value at α = 0.01.
    pub lrt_critical_99: f64,
    /// The type-I error at α = 0.01 of each asymptotic test, measured by the bootstrap: the share of
    /// replicates (all made under the base) that the χ̄² likelihood-ratio test, and the χ² tests of the
    /// base's training and held-out fit, reject at 0.01.
    pub lrt_type_i_error_asymptotic: f64,
    pub fit_train_type_i_error_asymptotic: f64,
    pub fit_heldout_type_i_error_asymptotic: f64,
    pub evaluations: usize,
    pub wall_s: f64,
}

/// Replicates at or above an observed statistic after which the bootstrap stops (every statistic).
const EXCEEDANCES: usize = 10;

/// The bootstrap p-value of `observed` among `replicates`: (1 + #{t ≥ observed}) / (1 + R)
/// (Davison & Hinkley 1997, eq. 4.11); NaN without replicates.
pub fn bootstrap_p(observed: f64, replicates: &[f64]) -> f64 {
    if replicates.is_empty() {
        return f64::NAN;
    }
    let above = replicates.iter().filter(|&&t| t >= observed).count();
    (1 + above) as f64 / (1 + replicates.len()) as f64
}

/// The bootstrap p-value of `observed`, its tail extrapolated where the observed is beyond every
/// replicate (the Monte Carlo p-value is then only its floor 1/(R + 1), which a threshold below it
/// could never pass): the share of positive replicates times the upper tail of a scaled χ², a·χ²_ν,
/// fitted to the positive replicates by their mean and variance (Satterthwaite 1946: a = var/(2·mean),
/// ν = 2·mean²/var), by the Wilson–Hilferty cube-root normal approximation for real ν; never above the
/// floor. With fewer than 10 positive replicates the floor stands.
pub fn tail_p(observed: f64, replicates: &[f64]) -> f64 {
    let floor = bootstrap_p(observed, replicates);
    if replicates.iter().any(|&t| t >= observed) {
        return floor;
    }
    let positive: Vec<f64> = replicates.iter().copied().filter(|&t| t > 0.0).collect();
    if positive.len() < 10 {
        return floor;
    }
    let n = positive.len() as f64;
    let mean = positive.iter().sum::<f64>() / n;
    let var = positive.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / (n - 1.0);
    if var <= 0.0 {
        return floor;
    }
    let (a, nu) = (var / (2.0 * mean), 2.0 * mean * mean / var);
    let x = observed / a;
    let z = ((x / nu).cbrt() - (1.0 - 2.0 / (9.0 * nu))) / (2.0 / (9.0 * nu)).sqrt();
    let tail = crate::population::percentile::normal_cdf(-z);
    (n / replicates.len() as f64 * tail).min(floor)
}

/// The `q` quantile of `values` (nearest rank), NaN where empty.
fn quantile(values: &[f64], q: f64) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1]
}

/// A replicate of `plan`'s data: every condition's points at `centres` (per condition, per point)
/// times exp(σ·ε), σ = spread/value the point's relative standard deviation; spreads kept.
pub(super) fn replicate(plan: &CalibrationPlan, centres: &[Vec<f64>], rng: &mut ChaCha8Rng) -> Measured {
    data_at(plan, centres, "bootstrap replicate", |sigma| {
        let e: f64 = StandardNormal.sample(rng);
        (sigma * e).exp()
    })
}

/// `plan`'s data with every point at its centre (per condition, per point) times `factor(σ)`, σ the
/// point's relative standard deviation (a point whose centre is not a positive number keeps its
/// value); spreads kept. `what` names the data in its source.
pub(super) fn data_at(
    plan: &CalibrationPlan,
    centres: &[Vec<f64>],
    what: &str,
    mut factor: impl FnMut(f64) -> f64,
) -> Measured {
    let mut points = Vec::new();
    for (c, cond) in plan.conditions.iter().enumerate() {
        for (p, centre) in plan.measured.of(&cond.id).into_iter().zip(&centres[c]) {
            let sigma = p.spread / p.value.abs().max(1e-12);
            let f = factor(sigma);
            let mut q = p.clone();
            q.value = if centre.is_finite() && *centre > 0.0 { centre * f } else { p.value };
            points.push(q);
        }
    }
    Measured { kind: plan.measured.kind, source: format!("{} ({what})", plan.measured.source), points }
}

/// The top candidate's fits and its members, where it has them.
fn top_candidate<'a>(fits: &'a Fits, scores: &[CandidateScore]) -> Option<(&'a [Candidate], &'a [ModelFit])> {
    report::entry_of(fits, &scores.first()?.name).map(|(cs, f)| (cs.as_slice(), f.as_slice()))
}

/// One replicate's statistics: the base's training χ² (mean over folds) and held-out χ² (sum), and
/// the top candidate's likelihood-ratio statistic (mean over folds; NaN without one); and the model
/// evaluations it took.
fn replicate_statistics(
    plan: &DiagnosisPlan,
    runner: &crate::solver::backend::Runner,
    fits: &Fits,
    top: Option<(&[Candidate], &[ModelFit])>,
    centres: &[Vec<Vec<f64>>],
    seed: u64,
) -> ([f64; 3], usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut train, mut heldout, mut lrt, mut evaluations) = (0.0, 0.0, 0.0, 0);
    for (f, fold) in plan.folds.iter().enumerate() {
        let mut rplan = plan.calibration.clone();
        rplan.measured = replicate(&plan.calibration, &centres[f], &mut rng);
        rplan.optimiser.starts = 1;
        let base = &fits.base[f];
        let b = fit_model(rplan.clone(), runner, fold, &base.evaluation, std::slice::from_ref(&base.u), seed);
        evaluations += b.evaluations;
        train += b.train_chi2;
        for &c in &fold.test {
            for (p, v) in rplan.measured.of(&rplan.conditions[c].id).into_iter().zip(&b.values[c]) {
                heldout += z(p, *v).powi(2);
            }
        }
        if let Some((cands, fitted)) = top {
            let refs: Vec<&Candidate> = cands.iter().collect();
            let cplan = candidate_plan(&rplan, &refs);
            let starts = [fitted[f].u.clone(), vanishing_point(&cplan, &b.u)];
            let c = fit_model(cplan, runner, fold, &fitted[f].evaluation, &starts, seed ^ 0xca);
            evaluations += c.evaluations;
            lrt += b.train_chi2 - c.train_chi2;
        }
    }
    let folds = plan.folds.len() as f64;
    let lrt = if top.is_some() { lrt / folds } else { f64::NAN };
    ([train / folds, heldout, lrt], evaluations)
}

/// The replicates' statistics ([`replicate_statistics`]) until `plan`'s count, or until every
/// statistic tested (the third only with a `top` candidate) has been reached by [`EXCEEDANCES`] of
/// them (sequential stopping, Besag & Clifford 1991: its p-value is then far above any threshold and
/// more replicates change no decision); and the model evaluations they took.
fn run_replicates(
    plan: &DiagnosisPlan,
    runner: &crate::solver::backend::Runner,
    fits: &Fits,
    top: Option<(&[Candidate], &[ModelFit])>,
    observed: [f64; 3],
    log: &mut dyn FnMut(&str),
) -> (Vec<[f64; 3]>, usize) {
    let n = plan.calibration.conditions.len();
    let time_domain = vec![Evaluation::TimeDomain; n];
    // The replicates' centres: the base fit of each fold on the time-domain solver, every condition.
    use rayon::prelude::*;
    let centres: Vec<Vec<Vec<f64>>> = plan
        .folds
        .par_iter()
        .zip(&fits.base)
        .map(|(fold, b)| model_at(&b.plan, &time_domain, runner, fold, b.u.clone()).values)
        .collect();
    let seed = plan.calibration.optimiser.seed ^ 0xb007;
    let r = plan.settings.replicates;
    let tested = if top.is_some() { 3 } else { 2 };
    let mut stats: Vec<[f64; 3]> = Vec::with_capacity(r);
    let mut evaluations = n * plan.folds.len();
    // Batches of replicates side by side, read in order: the stop falls where a run one by one would
    // stop (each replicate has its own seed); the rest of its batch is counted in the cost, not used.
    let batch = rayon::current_num_threads().max(1);
    for first in (0..r).step_by(batch) {
        let made: Vec<([f64; 3], usize)> = (first..(first + batch).min(r))
            .into_par_iter()
            .map(|k| replicate_statistics(plan, runner, fits, top, &centres, seed.wrapping_add(k as u64)))
            .collect();
        evaluations += made.iter().map(|m| m.1).sum::<usize>();
        for (k, (s, _)) in (first..).zip(made) {
            stats.push(s);
            if (0..tested).all(|i| stats.iter().filter(|x| x[i] >= observed[i]).count() >= EXCEEDANCES) {
                log(&format!(
                    "bootstrap calibration: every statistic reached by {EXCEEDANCES} of {} replicates; stopped",
                    k + 1
                ));
                return (stats, evaluations);
            }
            if (k + 1) % 50 == 0 {
                log(&format!("bootstrap calibration: {} of {r} replicates", k + 1));
            }
        }
    }
    (stats, evaluations)
}

/// What the replicates `stats` make of the base's fit tests (`base` as observed) and of the top
/// candidate's likelihood-ratio test (`top`: its score, and whether its statistic was replicated).
fn read_replicates(
    stats: &[[f64; 3]],
    base: &BaseFit,
    base_parameters: usize,
    top: Option<(&CandidateScore, bool)>,
) -> TestCalibration {
    let column = |i: usize| -> Vec<f64> { stats.iter().map(|s| s[i]).filter(|x| x.is_finite()).collect() };
    // The share of replicates (all under the base) a table's test rejects at 0.01.
    let share = |i: usize, p: &dyn Fn(f64) -> f64| -> f64 {
        let values = column(i);
        values.iter().filter(|&&t| p(t) < 0.01).count() as f64 / values.len().max(1) as f64
    };
    let k = top.map_or(0, |(s, _)| s.added_parameters);
    let train_dof = base.train_points.saturating_sub(base_parameters).max(1);
    let heldout_dof = base.heldout_points.max(1);
    TestCalibration {
        replicates: stats.len(),
        base_train_chi2: base.train_chi2,
        p_fit_train_asymptotic: base.p_fit_train,
        p_fit_train_bootstrap: tail_p(base.train_chi2, &column(0)),
        base_heldout_chi2: base.heldout_chi2,
        p_fit_heldout_asymptotic: base.p_fit_heldout,
        p_fit_heldout_bootstrap: tail_p(base.heldout_chi2, &column(1)),
        candidate: top.map(|(s, _)| s.name.clone()),
        lrt_statistic: top.map_or(f64::NAN, |(s, _)| s.lrt_statistic),
        lrt_p_asymptotic: top.map_or(f64::NAN, |(s, _)| s.lrt_p),
        // A candidate whose statistic is not positive has p = 1 whatever the replicates say.
        lrt_p_bootstrap: top.map_or(
            f64::NAN,
            |(s, replicated)| {
                if replicated { tail_p(s.lrt_statistic, &column(2)) } else { 1.0 }
            },
        ),
        lrt_critical_99: quantile(&column(2), 0.99),
        lrt_type_i_error_asymptotic: share(2, &|t| stats::chi_bar_squared_p(t.max(0.0), k)),
        fit_train_type_i_error_asymptotic: share(0, &|t| stats::chi2_survival(t, train_dof)),
        fit_heldout_type_i_error_asymptotic: share(1, &|t| stats::chi2_survival(t, heldout_dof)),
        evaluations: 0,
        wall_s: 0.0,
    }
}

/// Calibrates the base's fit tests and the top candidate's likelihood-ratio test by the bootstrap,
/// and reads them so: `base`'s p-values and the top candidate's `lrt_p`, support and acceptance are
/// replaced by the bootstrap's (the ranking is then redone).
pub(super) fn calibrate_tests(
    plan: &DiagnosisPlan,
    runner: &crate::solver::backend::Runner,
    fits: &Fits,
    base: &mut BaseFit,
    scores: &mut [CandidateScore],
    log: &mut dyn FnMut(&str),
) -> TestCalibration {
    let started = Instant::now();
    let observed_lrt = scores.first().map_or(f64::NAN, |s| s.lrt_statistic);
    let top = top_candidate(fits, scores).filter(|_| observed_lrt > 0.0);
    let observed = [base.train_chi2, base.heldout_chi2, observed_lrt];
    let (stats, evaluations) = run_replicates(plan, runner, fits, top, observed, log);
    let mut out = read_replicates(&stats, base, fits.base[0].k, scores.first().map(|s| (s, top.is_some())));
    out.evaluations = evaluations;
    base.p_fit_train = out.p_fit_train_bootstrap;
    base.p_fit_heldout = out.p_fit_heldout_bootstrap;
    if let Some(s) = scores.first_mut() {
        s.lrt_p = out.lrt_p_bootstrap;
        let t = &plan.settings.thresholds;
        // A Monte Carlo test rejecting at p ≤ α is exact where α(R + 1) is whole (Davison & Hinkley
        // 1997, §4.2.1). Where nothing is added (ΔBIC decides asymptotically) it decides too.
        s.supported_in_training = s.lrt_p <= t.lrt_alpha;
        s.accepted = accepts(t, s.heldout_gain_nats, s.heldout_gain_lower_simultaneous, s.supported_in_training);
        s.notes.push(format!(
            "training test calibrated by a {}-replicate parametric bootstrap: p {:.3} (χ̄² table {:.2e})",
            out.replicates, out.lrt_p_bootstrap, out.lrt_p_asymptotic
        ));
    }
    rank(scores);
    out.wall_s = started.elapsed().as_secs_f64();
    log(&summary(&out));
    out
}

/// The calibration in one log line.
fn summary(t: &TestCalibration) -> String {
    format!(
        "bootstrap calibration ({} replicates, {:.0} s): the tables' type-I error at 0.01 {:.3} (likelihood ratio), {:.3} and {:.3} (training and held-out fit); base fit p {:.3} (training), {:.3} (held out){}",
        t.replicates,
        t.wall_s,
        t.lrt_type_i_error_asymptotic,
        t.fit_train_type_i_error_asymptotic,
        t.fit_heldout_type_i_error_asymptotic,
        t.p_fit_train_bootstrap,
        t.p_fit_heldout_bootstrap,
        t.candidate.as_ref().map_or(String::new(), |c| format!("; {c}: likelihood-ratio p {:.3}", t.lrt_p_bootstrap))
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y = a + b·x + ε with σ = 1, the null b = 0 tested against b ≥ 0 (its boundary): the
    /// likelihood-ratio statistic is max(0, β̂)²/var(β̂), the χ̄² ½χ²₀ + ½χ²₁ of Self & Liang 1987.
    /// A χ²₁ table rejects at half the nominal rate there; the parametric bootstrap of the statistic
    /// (replicates from the null fit, both models refitted) rejects at the nominal rate: at α = 0.05
    /// over 400 null data sets, within 0.025–0.08 (a binomial 95 % band about 0.05 is 0.03–0.072).
    #[test]
    fn the_bootstrap_gives_the_nominal_type_one_error_where_the_chi_squared_table_does_not() {
        let x: Vec<f64> = (0..20).map(|i| i as f64 / 19.0 - 0.5).collect();
        let sxx: f64 = x.iter().map(|v| v * v).sum();
        // The statistic of data y, and the null fit's intercept.
        let statistic = |y: &[f64]| -> (f64, f64) {
            let mean = y.iter().sum::<f64>() / y.len() as f64;
            let slope = x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>() / sxx;
            (slope.max(0.0).powi(2) * sxx, mean)
        };
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut normal = move || -> f64 { StandardNormal.sample(&mut rng) };
        let (mut bootstrap_rejects, mut table_rejects) = (0, 0);
        let sets = 400;
        for _ in 0..sets {
            let y: Vec<f64> = x.iter().map(|_| 2.0 + normal()).collect();
            let (t, a) = statistic(&y);
            let replicates: Vec<f64> = (0..199)
                .map(|_| {
                    let yr: Vec<f64> = x.iter().map(|_| a + normal()).collect();
                    statistic(&yr).0
                })
                .collect();
            bootstrap_rejects += usize::from(bootstrap_p(t, &replicates) <= 0.05);
            table_rejects += usize::from(stats::chi2_survival(t, 1) <= 0.05);
        }
        let (boot, table) = (bootstrap_rejects as f64 / sets as f64, table_rejects as f64 / sets as f64);
        println!("type-I error at α = 0.05: bootstrap {boot}, χ²₁ table {table}");
        assert!((0.025..=0.08).contains(&boot), "bootstrap type-I error {boot}");
        assert!(table < 0.04, "χ²₁ table {table}: conservative on the boundary");
    }

    /// Replicates drawn from 3·χ²₄: an observed 75, beyond all of them, takes the scaled χ²'s tail,
    /// within a factor e of the true P(χ²₄ > 25) = e^(−12.5)·(1 + 12.5) = 5.0·10⁻⁵, not the floor 1/401.
    #[test]
    fn the_tail_beyond_every_replicate_is_extrapolated_by_a_scaled_chi_squared() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut normal = move || -> f64 { StandardNormal.sample(&mut rng) };
        let reps: Vec<f64> = (0..400).map(|_| 3.0 * (0..4).map(|_| normal().powi(2)).sum::<f64>()).collect();
        let far = 3.0 * 25.0;
        let truth = stats::chi2_survival(25.0, 4);
        let p = tail_p(far, &reps);
        assert!(p < bootstrap_p(far, &reps) && p > 0.0, "{p}");
        println!("extrapolated {p:.3e}, true {truth:.3e}");
        assert!((p.ln() - truth.ln()).abs() < 1.0, "{p} against {truth}");
        // Inside the replicates the Monte Carlo p-value stands.
        assert_eq!(tail_p(3.0, &reps), bootstrap_p(3.0, &reps));
    }

    #[test]
    fn bootstrap_p_counts_the_observed_among_its_replicates() {
        assert_eq!(bootstrap_p(5.0, &[1.0, 2.0, 6.0, 7.0]), 3.0 / 5.0);
        assert_eq!(bootstrap_p(10.0, &[1.0; 99]), 0.01);
        assert!(bootstrap_p(1.0, &[]).is_nan());
        assert_eq!(quantile(&[3.0, 1.0, 2.0, 4.0], 0.5), 2.0);
    }
}
