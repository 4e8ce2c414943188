//! Profile-likelihood intervals (Venzon & Moolgavkar 1988; Raue et al. 2009, "Structural and practical
//! identifiability analysis … exploiting the profile likelihood"): for each free parameter, step it
//! away from the optimum in the optimiser's unit coordinate and re-minimise χ² + priors over the others
//! at every step, until the profile rises by a χ²₁ quantile (3.84 for 95 %, 2.71 for 90 %) — the
//! interval's end, found by regula falsi within the last step — or the parameter's bound is reached, where
//! the interval is open and the parameter not identified on that side.
//!
//! The re-minimisation is CMA-ES over any objective ([`profile_intervals`], the calibration's), or
//! Levenberg–Marquardt where χ² is the residuals' sum of squares ([`profile_least_squares`], the
//! diagnosis's), each from the previous step's optimum.

use super::fitting::{Fitter, Problem};
use super::optim;

/// The χ²₁ quantile at 95 %.
pub const CHI2_95: f64 = 3.841_458_820_694_124;
/// The χ²₁ quantile at 90 %.
pub const CHI2_90: f64 = 2.705_543_454_095_404;
/// The first step in the unit coordinate (1/40 of the range: log-spaced for log parameters).
const STEP_U: f64 = 0.025;
/// The factor each further step grows by, so that an end far from the optimum (or a side open to
/// the bound) takes a few steps, not a step per 1/40 of the range.
const STEP_GROWTH: f64 = 1.6;
/// An end is found where the profile is within this of its threshold (χ² units: 0.3 % of the 95 %
/// threshold, a 0.01 % change of coverage)…
const END_TOLERANCE: f64 = 0.01;
/// … or its bracket narrower than this in the unit coordinate.
const END_WIDTH_U: f64 = 2e-4;
/// At most this many re-minimisations locate an end within its bracket.
const MAX_CROSSING_STEPS: u64 = 12;

/// One parameter's profile interval, in the unit coordinate; `None` where the profile stays below the
/// threshold up to the bound (not identified on that side).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ProfileInterval {
    pub lower_u: Option<f64>,
    pub upper_u: Option<f64>,
}

impl ProfileInterval {
    /// Both ends found: the parameter is identified.
    pub fn identified(&self) -> bool {
        self.lower_u.is_some() && self.upper_u.is_some()
    }
}

/// The profiled objective's minimum over every slot but `held`, with `held` at `value_u`, from
/// `start` (full length, its other slots' values) with optimiser seed `seed`: the minimum and its point.
pub type HeldMinimum<'a> = dyn FnMut(usize, f64, &[f64], u64) -> (f64, Vec<f64>) + 'a;

/// `start` with slot `held` at `value_u` and the others at `x` (clamped to the unit box).
fn with_held(start: &[f64], held: usize, value_u: f64, x: &[f64]) -> Vec<f64> {
    let mut u = start.to_vec();
    u[held] = value_u;
    for (k, i) in (0..start.len()).filter(|&k| k != held).enumerate() {
        u[i] = x[k].clamp(0.0, 1.0);
    }
    u
}

/// The other slots' values of `start`.
fn others_of(start: &[f64], held: usize) -> Vec<f64> {
    (0..start.len()).filter(|&k| k != held).map(|k| start[k]).collect()
}

/// [`HeldMinimum`] by CMA-ES over any objective `f` (its value per full-length point).
fn cmaes_held(
    f: &mut dyn FnMut(&[Vec<f64>]) -> Vec<f64>,
    held: usize,
    value_u: f64,
    start: &[f64],
    seed: u64,
) -> (f64, Vec<f64>) {
    let x0 = others_of(start, held);
    if x0.is_empty() {
        let u = with_held(start, held, value_u, &[]);
        return (f(std::slice::from_ref(&u))[0], u);
    }
    let settings = optim::Settings { population: None, max_generations: 80, target: 0.0, stall: 12, seed };
    let mut g = |xs: &[Vec<f64>]| {
        let us: Vec<Vec<f64>> = xs.iter().map(|x| with_held(start, held, value_u, x)).collect();
        f(&us)
    };
    let r = optim::cmaes(x0.len(), &x0, 0.05, &settings, &mut g);
    (r.best_f, with_held(start, held, value_u, &r.best_u))
}

/// The least-squares optimiser's settings for a profile's (re-)minimisations from a nearby optimum.
fn least_squares_settings(seed: u64) -> optim::Settings {
    optim::Settings { population: None, max_generations: 50, target: 0.0, stall: 3, seed }
}

/// [`HeldMinimum`] by Levenberg–Marquardt on `residuals` (per full-length point), whose sum of
/// squares is the profiled objective; never worse than `start` with the held value.
pub fn least_squares_held(
    residuals: &mut optim::Residuals,
    held: usize,
    value_u: f64,
    start: &[f64],
    seed: u64,
) -> (f64, Vec<f64>) {
    let x0 = others_of(start, held);
    let settings = least_squares_settings(seed);
    let mut g = |xs: &[Vec<f64>]| {
        let us: Vec<Vec<f64>> = xs.iter().map(|x| with_held(start, held, value_u, x)).collect();
        residuals(&us)
    };
    let r = optim::levenberg_marquardt(x0.len(), &x0, &settings, &mut g);
    (r.best_f, with_held(start, held, value_u, &r.best_u))
}

/// The crossing of `best + threshold` between `inside` (below it) and `outside` (above), each with the
/// profile's excess over the threshold there, by regula falsi with the Illinois modification (the
/// profile is smooth, so it converges superlinearly where bisection halves): until the excess is
/// within [`END_TOLERANCE`] of zero or the bracket narrower than [`END_WIDTH_U`].
fn crossing(
    minimum: &mut HeldMinimum,
    held: usize,
    (mut inside, mut outside): ((f64, f64), (f64, f64)),
    start: &[f64],
    (best, threshold): (f64, f64),
    seed: u64,
) -> f64 {
    let mut side = 0;
    for k in 0..MAX_CROSSING_STEPS {
        if (outside.0 - inside.0).abs() < END_WIDTH_U {
            break;
        }
        let t = inside.0 - inside.1 * (outside.0 - inside.0) / (outside.1 - inside.1);
        let t = if t.is_finite() { t } else { 0.5 * (inside.0 + outside.0) };
        let (f, _) = minimum(held, t, start, seed.wrapping_add(1000 + k));
        let g = f - best - threshold;
        if g.abs() < END_TOLERANCE {
            return t;
        }
        // Illinois: halve the excess of the end kept twice running, so that it moves too.
        if g >= 0.0 {
            outside = (t, g);
            if side == 1 {
                inside.1 *= 0.5;
            }
            side = 1;
        } else {
            inside = (t, g);
            if side == -1 {
                outside.1 *= 0.5;
            }
            side = -1;
        }
    }
    0.5 * (inside.0 + outside.0)
}

/// One side (`direction` ±1) of slot `held`'s profile from the optimum `u` with value `best`: steps
/// of [`STEP_U`] growing by [`STEP_GROWTH`] until the profile crosses the threshold (then
/// [`crossing`] between the last two) or the bound is reached (`None`).
fn profile_side(
    minimum: &mut HeldMinimum,
    held: usize,
    u: &[f64],
    (best, threshold): (f64, f64),
    direction: f64,
    seed: u64,
) -> Option<f64> {
    let mut start = u.to_vec();
    let mut previous = (u[held], -threshold);
    let mut step = STEP_U;
    for k in 1.. {
        let at = (previous.0 + direction * step).clamp(0.0, 1.0);
        let (f, point) = minimum(held, at, &start, seed.wrapping_add(k));
        let g = f - best - threshold;
        if g >= 0.0 {
            return Some(crossing(minimum, held, (previous, (at, g)), &start, (best, threshold), seed.wrapping_add(k)));
        }
        if at <= 0.0 || at >= 1.0 {
            return None;
        }
        (previous, start) = ((at, g), point);
        step *= STEP_GROWTH;
    }
    None
}

/// The profile interval at `threshold` of each slot of `held` about the optimum `u` (value `best`),
/// the others re-minimised by `minimum`.
pub fn profile_of(
    minimum: &mut HeldMinimum,
    u: &[f64],
    best: f64,
    threshold: f64,
    held: &[usize],
    seed: u64,
) -> Vec<ProfileInterval> {
    held.iter()
        .map(|&h| ProfileInterval {
            lower_u: profile_side(minimum, h, u, (best, threshold), -1.0, side_seed(seed, h, -1.0)),
            upper_u: profile_side(minimum, h, u, (best, threshold), 1.0, side_seed(seed, h, 1.0)),
        })
        .collect()
}

/// The seed of slot `held`'s profile on the side `direction` (−1 lower, +1 upper).
fn side_seed(seed: u64, held: usize, direction: f64) -> u64 {
    seed ^ (held as u64 * 31 + if direction < 0.0 { 1 } else { 2 })
}

/// The 95 % profile interval of every free slot of `problem` about its optimum `u` (re-minimised for
/// χ² first by CMA-ES, so that the profile starts at its own minimum); also returns that minimum.
pub fn profile_intervals(ctx: &mut Fitter, problem: &Problem, u: &[f64], seed: u64) -> (f64, Vec<ProfileInterval>) {
    let settings = optim::Settings { population: None, max_generations: 150, target: 0.0, stall: 20, seed };
    let mut f = |us: &[Vec<f64>]| ctx.log_posterior2(problem, us);
    let r = optim::cmaes(u.len(), u, 0.05, &settings, &mut f);
    let at_u = f(&[u.to_vec()])[0];
    let (best, u) = if r.best_f < at_u { (r.best_f, r.best_u) } else { (at_u, u.to_vec()) };
    let mut minimum =
        |held: usize, value_u: f64, start: &[f64], seed: u64| cmaes_held(&mut f, held, value_u, start, seed);
    let all: Vec<usize> = (0..u.len()).collect();
    let intervals = profile_of(&mut minimum, &u, best, CHI2_95, &all, seed);
    (best, intervals)
}

/// The profile interval at `threshold` of the slots `held` of `problem` about its optimum `u`, where
/// χ² + priors is the sum of squares of `ctx`'s residuals (re-minimised by least squares first);
/// also returns that minimum. Each side of each slot is profiled on its own core, with the seed
/// [`profile_of`] gives it, so the intervals are those of one side after another.
pub fn profile_least_squares(
    ctx: &mut Fitter,
    problem: &Problem,
    u: &[f64],
    threshold: f64,
    held: &[usize],
    seed: u64,
) -> (f64, Vec<ProfileInterval>) {
    use rayon::prelude::*;
    let r = {
        let mut residuals = |us: &[Vec<f64>]| ctx.residuals(problem, us);
        optim::levenberg_marquardt(u.len(), u, &least_squares_settings(seed), &mut residuals)
    };
    let sides: Vec<(usize, f64)> = held.iter().flat_map(|&h| [(h, -1.0), (h, 1.0)]).collect();
    let shared: &Fitter = ctx;
    let ends: Vec<(Option<f64>, usize)> = sides
        .par_iter()
        .map(|&(h, direction)| {
            let mut local = shared.clone();
            local.evaluations = 0;
            let end = {
                let mut residuals = |us: &[Vec<f64>]| local.residuals(problem, us);
                let mut minimum = |h: usize, value_u: f64, start: &[f64], seed: u64| {
                    least_squares_held(&mut residuals, h, value_u, start, seed)
                };
                profile_side(
                    &mut minimum,
                    h,
                    &r.best_u,
                    (r.best_f, threshold),
                    direction,
                    side_seed(seed, h, direction),
                )
            };
            (end, local.evaluations)
        })
        .collect();
    ctx.evaluations += ends.iter().map(|e| e.1).sum::<usize>();
    let intervals = ends.chunks(2).map(|pair| ProfileInterval { lower_u: pair[0].0, upper_u: pair[1].0 }).collect();
    (r.best_f, intervals)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Data of y = a + β·x with unit-sd noise (fixed pseudo-random draws), x = 0…9.
    fn data() -> (Vec<f64>, Vec<f64>) {
        let noise = [0.3, -1.1, 0.7, 0.2, -0.4, 1.3, -0.9, 0.1, 0.6, -0.5];
        let x: Vec<f64> = (0..10).map(f64::from).collect();
        let y = x.iter().zip(noise).map(|(x, e)| 1.0 + 0.8 * x + e).collect();
        (x, y)
    }

    /// The least-squares slope of `data` and its standard error (unit noise sd): the closed form.
    fn slope_and_se(x: &[f64], y: &[f64]) -> (f64, f64) {
        let n = x.len() as f64;
        let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
        let sxx: f64 = x.iter().map(|x| (x - mx).powi(2)).sum();
        let sxy: f64 = x.iter().zip(y).map(|(x, y)| (x - mx) * (y - my)).sum();
        (sxy / sxx, 1.0 / sxx.sqrt())
    }

    /// The profile interval of β with the intercept profiled out, by least squares, at `threshold`,
    /// with β = `slope(u₁)` and a = 4u₀ − 2 on the unit box.
    fn profiled_slope(slope: fn(f64) -> f64, threshold: f64) -> (ProfileInterval, Vec<f64>) {
        let (x, y) = data();
        let mut residuals = |us: &[Vec<f64>]| -> Vec<Option<Vec<f64>>> {
            us.iter()
                .map(|u| {
                    let (a, b) = (4.0 * u[0] - 2.0, slope(u[1]));
                    Some(x.iter().zip(&y).map(|(x, y)| a + b * x - y).collect())
                })
                .collect()
        };
        let settings = optim::Settings { population: None, max_generations: 100, target: 0.0, stall: 3, seed: 1 };
        let fit = optim::levenberg_marquardt(2, &[0.5, 0.5], &settings, &mut residuals);
        let mut minimum = |h: usize, v: f64, s: &[f64], seed: u64| least_squares_held(&mut residuals, h, v, s, seed);
        let interval = profile_of(&mut minimum, &fit.best_u, fit.best_f, threshold, &[1], 3)[0];
        (interval, fit.best_u)
    }

    /// In a linear model with known noise the profile interval is the closed form β̂ ± z·se exactly
    /// (z² the χ²₁ quantile), at 95 % and at 90 %; each end is found to 0.01 in χ².
    #[test]
    fn a_linear_models_profile_interval_is_the_closed_form() {
        let (x, y) = data();
        let (b, se) = slope_and_se(&x, &y);
        let slope = |u: f64| 2.0 * u; // β on 0–2
        for threshold in [CHI2_95, CHI2_90] {
            let (interval, _) = profiled_slope(slope, threshold);
            let z = threshold.sqrt();
            let (lo, hi) = (slope(interval.lower_u.unwrap()), slope(interval.upper_u.unwrap()));
            assert!((lo - (b - z * se)).abs() < 2.0 * 3e-4, "lower {lo} against {}", b - z * se);
            assert!((hi - (b + z * se)).abs() < 2.0 * 3e-4, "upper {hi} against {}", b + z * se);
        }
    }

    /// The profile interval does not depend on the parametrisation: with β = e^θ (θ linear in u) the
    /// interval of θ is the log of the linear model's interval of β, asymmetric about θ̂ where a
    /// Laplace (Wald) interval in θ is symmetric.
    #[test]
    fn a_profile_interval_follows_a_reparametrisation() {
        let (x, y) = data();
        let (b, se) = slope_and_se(&x, &y);
        let theta = |u: f64| -2.0 + 3.0 * u; // θ on −2…1, β = e^θ on 0.14–2.7
        let (interval, u) = profiled_slope(|u| (-2.0 + 3.0 * u).exp(), CHI2_95);
        let z = CHI2_95.sqrt();
        let (lo, hi) = (theta(interval.lower_u.unwrap()), theta(interval.upper_u.unwrap()));
        let tolerance = 3.0 * 3e-4;
        assert!((lo - (b - z * se).ln()).abs() < tolerance, "lower {lo} against {}", (b - z * se).ln());
        assert!((hi - (b + z * se).ln()).abs() < tolerance, "upper {hi} against {}", (b + z * se).ln());
        let centre = theta(u[1]);
        assert!((centre - b.ln()).abs() < 1e-4);
        assert!((centre - lo) - (hi - centre) > 0.005, "asymmetric: {lo} {centre} {hi}");
    }

    /// A parameter the data do not pin is open on the side where the profile stays flat.
    #[test]
    fn a_parameter_without_information_is_open() {
        let mut residuals = |us: &[Vec<f64>]| -> Vec<Option<Vec<f64>>> {
            us.iter().map(|u| Some(vec![4.0 * (u[0] - 0.5), 0.0 * u[1]])).collect()
        };
        let mut minimum = |h: usize, v: f64, s: &[f64], seed: u64| least_squares_held(&mut residuals, h, v, s, seed);
        let interval = profile_of(&mut minimum, &[0.5, 0.5], 0.0, CHI2_95, &[0, 1], 3);
        assert!(interval[0].identified());
        assert_eq!(interval[1], ProfileInterval { lower_u: None, upper_u: None });
    }
}
