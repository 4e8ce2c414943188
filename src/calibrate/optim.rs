//! Optimisers over the unit hypercube that evaluate a whole generation at once (one batch): a
//! projected Levenberg–Marquardt method on a residual vector for smooth least-squares problems
//! (Kanzow, Yamashita & Fukushima 2004, "Levenberg–Marquardt methods with strong local convergence
//! properties for solving nonlinear equations with convex constraints"; the Jacobian by forward
//! differences, its columns one batch), CMA-ES
//! (Hansen 2016, "The CMA Evolution Strategy: A Tutorial", default strategy parameters; points outside
//! [0, 1] are evaluated at their projection plus a quadratic penalty) and a real-coded genetic algorithm
//! comparable to seed 000's (tournament selection, blend crossover BLX-0.5, Gaussian mutation, two
//! elites). Seeded and reproducible; they stop at a target objective, after `stall` generations without
//! improvement (seed 000: 5), or at the generation limit.

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

#[derive(Clone, Debug)]
pub struct Settings {
    pub population: Option<usize>,
    pub max_generations: usize,
    pub target: f64,
    pub stall: usize,
    pub seed: u64,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct OptimResult {
    pub best_u: Vec<f64>,
    pub best_f: f64,
    pub generations: usize,
    pub evaluations: usize,
    /// The best objective after each generation.
    pub history: Vec<f64>,
}

/// A generation evaluator: points in [0, 1]^d → objective per point.
pub type Evaluate<'a> = dyn FnMut(&[Vec<f64>]) -> Vec<f64> + 'a;

struct Tracker {
    best_u: Vec<f64>,
    best_f: f64,
    history: Vec<f64>,
    stalled: usize,
    evaluations: usize,
}

impl Tracker {
    fn new(d: usize) -> Tracker {
        Tracker { best_u: vec![0.5; d], best_f: f64::INFINITY, history: vec![], stalled: 0, evaluations: 0 }
    }

    /// Records a generation; returns whether to stop.
    fn record(&mut self, points: &[Vec<f64>], values: &[f64], s: &Settings) -> bool {
        self.evaluations += points.len();
        let before = self.best_f;
        for (u, f) in points.iter().zip(values) {
            if *f < self.best_f {
                self.best_f = *f;
                self.best_u = u.iter().map(|x| x.clamp(0.0, 1.0)).collect();
            }
        }
        self.history.push(self.best_f);
        let improved = before.is_infinite() || self.best_f < before - 1e-12 * before.abs().max(1e-300);
        self.stalled = if improved { 0 } else { self.stalled + 1 };
        self.best_f < s.target || self.stalled >= s.stall || self.history.len() >= s.max_generations
    }

    fn result(self) -> OptimResult {
        OptimResult {
            best_u: self.best_u,
            best_f: self.best_f,
            generations: self.history.len(),
            evaluations: self.evaluations,
            history: self.history,
        }
    }
}

fn project(u: &[f64]) -> (Vec<f64>, f64) {
    let clamped: Vec<f64> = u.iter().map(|x| x.clamp(0.0, 1.0)).collect();
    let penalty = u.iter().zip(&clamped).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
    (clamped, penalty)
}

/// A residual evaluator: points in [0, 1]^d → the residual vector per point (`None`: the simulation
/// failed there). The objective is the residuals' sum of squares.
pub type Residuals<'a> = dyn FnMut(&[Vec<f64>]) -> Vec<Option<Vec<f64>>> + 'a;

/// The objective of failed simulations (as the calibration's).
const FAILED: f64 = 1e12;
/// The forward-difference step of the Jacobian in the unit coordinate.
const JACOBIAN_STEP_U: f64 = 1e-5;

fn sum_of_squares(r: &Option<Vec<f64>>) -> f64 {
    r.as_ref().map_or(FAILED, |r| r.iter().map(|x| x * x).sum::<f64>().min(FAILED))
}

/// The forward-difference Jacobian of the residuals `r0` at `u` (one batch of `u.len()` points; the
/// step goes inward at the upper bound). A column whose point failed is zero (that parameter is held
/// for the iteration).
fn jacobian(u: &[f64], r0: &[f64], residuals: &mut Residuals, evaluations: &mut usize) -> DMatrix<f64> {
    let d = u.len();
    let steps: Vec<f64> =
        u.iter().map(|&x| if x + JACOBIAN_STEP_U > 1.0 { -JACOBIAN_STEP_U } else { JACOBIAN_STEP_U }).collect();
    let points: Vec<Vec<f64>> = (0..d)
        .map(|i| {
            let mut p = u.to_vec();
            p[i] += steps[i];
            p
        })
        .collect();
    *evaluations += d;
    let mut j = DMatrix::<f64>::zeros(r0.len(), d);
    for (i, r) in residuals(&points).into_iter().enumerate() {
        if let Some(r) = r.filter(|r| r.len() == r0.len()) {
            for (k, (a, b)) in r.iter().zip(r0).enumerate() {
                j[(k, i)] = (a - b) / steps[i];
            }
        }
    }
    j
}

/// The Levenberg–Marquardt step at damping `lambda` over the free parameters (those not at a bound
/// the gradient pushes against), projected onto the box.
fn damped_step(u: &[f64], j: &DMatrix<f64>, r: &[f64], lambda: f64) -> Vec<f64> {
    let g = j.transpose() * DVector::from_column_slice(r);
    let jtj = j.transpose() * j;
    // A parameter the residuals do not depend on (a zero column) is held: it would make the system
    // singular at small damping.
    let largest = (0..u.len()).map(|i| jtj[(i, i)]).fold(0.0, f64::max);
    let free: Vec<usize> = (0..u.len())
        .filter(|&i| jtj[(i, i)] > 1e-14 * largest)
        .filter(|&i| !((u[i] <= 0.0 && g[i] > 0.0) || (u[i] >= 1.0 && g[i] < 0.0)))
        .collect();
    let n = free.len();
    let mut a = DMatrix::<f64>::zeros(n, n);
    let mut b = DVector::<f64>::zeros(n);
    for (p, &i) in free.iter().enumerate() {
        b[p] = -g[i];
        for (q, &k) in free.iter().enumerate() {
            a[(p, q)] = jtj[(i, k)];
        }
        a[(p, p)] += lambda * jtj[(i, i)];
    }
    let mut next = u.to_vec();
    if let Some(delta) = a.cholesky().map(|c| c.solve(&b)) {
        for (p, &i) in free.iter().enumerate() {
            next[i] = (u[i] + delta[p]).clamp(0.0, 1.0);
        }
    }
    next
}

/// The sum of squares of the linear model r + J·(next − u): the reduction the step predicts.
fn predicted(u: &[f64], next: &[f64], j: &DMatrix<f64>, r: &[f64]) -> f64 {
    let delta = DVector::from_iterator(u.len(), next.iter().zip(u).map(|(a, b)| a - b));
    (DVector::from_column_slice(r) + j * delta).norm_squared()
}

/// Rejected steps in a row after which an iteration gives up (the damping then 2¹⁰–2⁴⁵ times larger).
const MAX_REJECTED: usize = 10;

/// Projected Levenberg–Marquardt from `start`: each iteration (a "generation") takes one Jacobian
/// and tries damped steps until one lowers the sum of squares, the damping updated by the ratio ρ
/// of the actual to the predicted reduction (Nielsen 1999: ×max(⅓, 1 − (2ρ − 1)³) on success, ×ν
/// with ν doubling on failure). It stops at `s.target`; where the step predicts a reduction below
/// 10⁻⁸ of the objective (a stationary point on the box); after `s.stall` accepted steps in a row
/// that lower it by less than 10⁻⁶ of it; after [`MAX_REJECTED`] rejected steps in a row; or at
/// `s.max_generations`.
pub fn levenberg_marquardt(d: usize, start: &[f64], s: &Settings, residuals: &mut Residuals) -> OptimResult {
    let mut u: Vec<f64> = start.iter().map(|x| x.clamp(0.0, 1.0)).collect();
    let mut r = residuals(std::slice::from_ref(&u)).swap_remove(0);
    let mut f = sum_of_squares(&r);
    let (mut evaluations, mut history, mut stalled) = (1, Vec::new(), 0);
    let (mut lambda, mut nu) = (1e-3, 2.0);
    let stall = s.stall.max(1);
    'iterations: while let Some(r0) = r.clone().filter(|_| history.len() < s.max_generations && f >= s.target && d > 0)
    {
        let j = jacobian(&u, &r0, residuals, &mut evaluations);
        let mut rejected = 0;
        let (next, rn, fn_) = loop {
            let next = damped_step(&u, &j, &r0, lambda);
            let predicted_reduction = f - predicted(&u, &next, &j, &r0);
            if next != u && predicted_reduction <= 1e-8 * f {
                history.push(f);
                break 'iterations;
            }
            // No step (the damped system was singular): damp more, without evaluating.
            let (rn, fn_) = if next == u {
                (None, f64::INFINITY)
            } else {
                evaluations += 1;
                let rn = residuals(std::slice::from_ref(&next)).swap_remove(0);
                let fn_ = sum_of_squares(&rn);
                (rn, fn_)
            };
            if fn_ < f {
                let rho = (f - fn_) / predicted_reduction;
                lambda = (lambda * (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3))).max(1e-12);
                nu = 2.0;
                break (next, rn, fn_);
            }
            rejected += 1;
            if rejected >= MAX_REJECTED {
                history.push(f);
                break 'iterations;
            }
            lambda *= nu;
            nu *= 2.0;
        };
        let gain = f - fn_;
        stalled = if gain < 1e-6 * f { stalled + 1 } else { 0 };
        (u, r, f) = (next, rn, fn_);
        history.push(f);
        if stalled >= stall {
            break;
        }
    }
    OptimResult { best_u: u, best_f: f, generations: history.len(), evaluations, history }
}

/// CMA-ES from `start` with step size `sigma0` (in units of the hypercube).
pub fn cmaes(d: usize, start: &[f64], sigma0: f64, s: &Settings, evaluate: &mut Evaluate) -> OptimResult {
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let lambda = s.population.unwrap_or(4 + (3.0 * (d as f64).ln()).floor() as usize).max(4);
    let mu = lambda / 2;
    let raw: Vec<f64> = (0..mu).map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - ((i + 1) as f64).ln()).collect();
    let total: f64 = raw.iter().sum();
    let w: Vec<f64> = raw.iter().map(|x| x / total).collect();
    let mu_eff = 1.0 / w.iter().map(|x| x * x).sum::<f64>();
    let n = d as f64;
    let cc = (4.0 + mu_eff / n) / (n + 4.0 + 2.0 * mu_eff / n);
    let cs = (mu_eff + 2.0) / (n + mu_eff + 5.0);
    let c1 = 2.0 / ((n + 1.3).powi(2) + mu_eff);
    let cmu = (1.0 - c1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((n + 2.0).powi(2) + mu_eff));
    let damps = 1.0 + 2.0 * (0.0f64).max(((mu_eff - 1.0) / (n + 1.0)).sqrt() - 1.0) + cs;
    let chi_n = n.sqrt() * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n * n));
    let mut mean = DVector::from_column_slice(start);
    let mut sigma = sigma0;
    let mut c = DMatrix::<f64>::identity(d, d);
    let (mut pc, mut ps) = (DVector::<f64>::zeros(d), DVector::<f64>::zeros(d));
    let mut tracker = Tracker::new(d);
    loop {
        let eig = SymmetricEigen::new(c.clone());
        let sqrt_diag = DMatrix::from_diagonal(&eig.eigenvalues.map(|v| v.max(1e-20).sqrt()));
        let b = eig.eigenvectors.clone();
        let bd = &b * &sqrt_diag;
        let z: Vec<DVector<f64>> =
            (0..lambda).map(|_| DVector::from_iterator(d, (0..d).map(|_| StandardNormal.sample(&mut rng)))).collect();
        let x: Vec<DVector<f64>> = z.iter().map(|zi| &mean + sigma * (&bd * zi)).collect();
        let projected: Vec<(Vec<f64>, f64)> = x.iter().map(|xi| project(xi.as_slice())).collect();
        let points: Vec<Vec<f64>> = projected.iter().map(|p| p.0.clone()).collect();
        let raw_f = evaluate(&points);
        let f: Vec<f64> = raw_f.iter().zip(&projected).map(|(v, p)| v + 1e3 * p.1).collect();
        let stop = tracker.record(&points, &raw_f, s);
        let mut order: Vec<usize> = (0..lambda).collect();
        order.sort_by(|&a, &b| f[a].partial_cmp(&f[b]).unwrap_or(std::cmp::Ordering::Equal));
        let old = mean.clone();
        mean = order[..mu].iter().zip(&w).fold(DVector::zeros(d), |acc, (&i, wi)| acc + *wi * &x[i]);
        let y = (&mean - &old) / sigma;
        let inv_sqrt = &b * DMatrix::from_diagonal(&eig.eigenvalues.map(|v| 1.0 / v.max(1e-20).sqrt())) * b.transpose();
        ps = (1.0 - cs) * &ps + (cs * (2.0 - cs) * mu_eff).sqrt() * (&inv_sqrt * &y);
        let generation = tracker.history.len() as f64;
        let hsig = ps.norm() / (1.0 - (1.0 - cs).powf(2.0 * generation)).sqrt() / chi_n < 1.4 + 2.0 / (n + 1.0);
        pc = (1.0 - cc) * &pc + if hsig { (cc * (2.0 - cc) * mu_eff).sqrt() } else { 0.0 } * &y;
        let mut rank_mu = DMatrix::<f64>::zeros(d, d);
        for (&i, wi) in order[..mu].iter().zip(&w) {
            let yi = (&x[i] - &old) / sigma;
            rank_mu += *wi * &yi * yi.transpose();
        }
        let delta = if hsig { 0.0 } else { cc * (2.0 - cc) };
        c = (1.0 - c1 - cmu + c1 * delta) * &c + c1 * &pc * pc.transpose() + cmu * rank_mu;
        c = (&c + c.transpose()) * 0.5;
        sigma *= ((cs / damps) * (ps.norm() / chi_n - 1.0)).exp();
        sigma = sigma.min(1.0);
        if stop || sigma < 1e-10 {
            break;
        }
    }
    tracker.result()
}

/// A real-coded genetic algorithm.
pub fn genetic(d: usize, start: &[f64], s: &Settings, evaluate: &mut Evaluate) -> OptimResult {
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let size = s.population.unwrap_or(50).max(4);
    let mut population: Vec<Vec<f64>> = (0..size)
        .map(|i| if i == 0 { start.to_vec() } else { (0..d).map(|_| rng.random::<f64>()).collect() })
        .collect();
    let mut tracker = Tracker::new(d);
    loop {
        let f = evaluate(&population);
        let stop = tracker.record(&population, &f, s);
        if stop {
            break;
        }
        let mut order: Vec<usize> = (0..size).collect();
        order.sort_by(|&a, &b| f[a].partial_cmp(&f[b]).unwrap_or(std::cmp::Ordering::Equal));
        let mut next: Vec<Vec<f64>> = order[..2].iter().map(|&i| population[i].clone()).collect();
        let tournament = |rng: &mut ChaCha8Rng| {
            let (a, b) = (rng.random_range(0..size), rng.random_range(0..size));
            if f[a] <= f[b] { a } else { b }
        };
        while next.len() < size {
            let (pa, pb) = (tournament(&mut rng), tournament(&mut rng));
            let child: Vec<f64> = (0..d)
                .map(|k| {
                    let (lo, hi) = (population[pa][k].min(population[pb][k]), population[pa][k].max(population[pb][k]));
                    let span = hi - lo;
                    let mut v = lo - 0.5 * span + rng.random::<f64>() * 2.0 * span;
                    if rng.random::<f64>() < 1.0 / d as f64 {
                        let n: f64 = StandardNormal.sample(&mut rng);
                        v += 0.1 * n;
                    }
                    v.clamp(0.0, 1.0)
                })
                .collect();
            next.push(child);
        }
        population = next;
    }
    tracker.result()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(seed: u64) -> Settings {
        Settings { population: None, max_generations: 400, target: 1e-10, stall: 400, seed }
    }

    /// A shifted, ill-conditioned quadratic with its minimum inside the box.
    fn ellipsoid(points: &[Vec<f64>]) -> Vec<f64> {
        let opt = [0.3, 0.7, 0.55];
        points
            .iter()
            .map(|u| u.iter().zip(opt).enumerate().map(|(i, (x, o))| 10f64.powi(i as i32 * 2) * (x - o).powi(2)).sum())
            .collect()
    }

    #[test]
    fn cmaes_finds_the_minimum_of_an_ill_conditioned_quadratic() {
        let r = cmaes(3, &[0.5; 3], 0.3, &settings(1), &mut ellipsoid);
        assert!(r.best_f < 1e-10, "{r:?}");
        assert!((r.best_u[2] - 0.55).abs() < 1e-5);
        // Reproducible by seed.
        assert_eq!(r.best_u, cmaes(3, &[0.5; 3], 0.3, &settings(1), &mut ellipsoid).best_u);
    }

    /// The Rosenbrock function as residuals (10(y − x²), 1 − x) scaled into the box, its minimum at
    /// u = (0.75, 0.75), and a linear least-squares problem whose unconstrained minimum lies outside the
    /// box (the constrained one on its face, known in closed form).
    #[test]
    fn levenberg_marquardt_solves_rosenbrock_and_stops_on_the_boundary() {
        let mut s = settings(0);
        s.max_generations = 200;
        s.stall = 10;
        s.target = 0.0;
        let rosenbrock = &mut |p: &[Vec<f64>]| -> Vec<Option<Vec<f64>>> {
            p.iter()
                .map(|u| {
                    let (x, y) = (4.0 * u[0] - 2.0, 4.0 * u[1] - 2.0);
                    Some(vec![10.0 * (y - x * x), 1.0 - x])
                })
                .collect()
        };
        let r = levenberg_marquardt(2, &[0.2, 0.8], &s, rosenbrock);
        assert!(r.best_f < 1e-12, "{r:?}");
        assert!((r.best_u[0] - 0.75).abs() < 1e-6 && (r.best_u[1] - 0.75).abs() < 1e-6, "{r:?}");
        // min (x − 1.5)² + (y − 0.3)² + (x + y − 1)² over the box: x at its bound 1, then
        // y = argmin (y − 0.3)² + y² = 0.15.
        let linear = &mut |p: &[Vec<f64>]| -> Vec<Option<Vec<f64>>> {
            p.iter().map(|u| Some(vec![u[0] - 1.5, u[1] - 0.3, u[0] + u[1] - 1.0])).collect()
        };
        let r = levenberg_marquardt(2, &[0.5, 0.5], &s, linear);
        assert!((r.best_u[0] - 1.0).abs() < 1e-9 && (r.best_u[1] - 0.15).abs() < 1e-4, "{r:?}");
        assert!(r.evaluations < 100, "{}", r.evaluations);
    }

    #[test]
    fn the_genetic_algorithm_gets_close_and_stops_when_stalled() {
        let mut s = settings(2);
        s.max_generations = 150;
        s.target = 1e-4;
        let r = genetic(3, &[0.5; 3], &s, &mut ellipsoid);
        assert!(r.best_f < 1e-3, "{}", r.best_f);
        s.stall = 3;
        s.target = 0.0;
        let flat = &mut |p: &[Vec<f64>]| vec![1.0; p.len()];
        assert_eq!(genetic(3, &[0.5; 3], &s, flat).generations, 4);
    }
}
