//! The fitting engine shared by calibration and the gap diagnosis: problems (which conditions count,
//! which parameters are free), a generation of candidates simulated as one batch, minimisation with the
//! plan's optimiser and multistart, and Laplace uncertainty. Each condition is evaluated on the
//! linearised model, on the time-domain solver, or on the linearised model corrected by the ratio of
//! time-domain to linearised values at a reference point (output space mapping: Bandler et al. 2004,
//! "Space mapping: the state of the art"; at the reference point it equals the time-domain solver).

use super::channels::ConditionInput;
use super::evaluate::{
    Simulated, chi_squared, evaluate_linear, linear_model_of, log_residual, objective, same_occupant,
    simulate_nonlinear,
};
use super::measured::Point;
use super::optim;
use super::spec::CalibrationPlan;
use crate::solver::backend::Runner;

/// A free parameter of a stage: the plan's parameter `index`, for one condition (extrinsic) or all.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slot {
    pub index: usize,
    pub condition: Option<usize>,
}

/// One optimisation problem: which conditions count, which parameters are free, which are fixed.
#[derive(Clone, Debug)]
pub struct Problem {
    pub conditions: Vec<usize>,
    pub slots: Vec<Slot>,
    pub fixed: Vec<(String, f64)>,
}

impl Problem {
    /// The parameter assignment of condition `c` at `u`.
    pub fn assignment(&self, plan: &CalibrationPlan, u: &[f64], c: usize) -> Vec<(String, f64)> {
        let mut out = self.fixed.clone();
        for (slot, x) in self.slots.iter().zip(u) {
            if slot.condition.is_none_or(|k| k == c) {
                let p = &plan.parameters[slot.index];
                out.push((p.name.clone(), p.value(*x)));
            }
        }
        out
    }

    /// The standardised residual (value − mean)/sd of every free parameter with a prior, at `u`.
    fn prior_residuals<'p>(&'p self, plan: &'p CalibrationPlan, u: &'p [f64]) -> impl Iterator<Item = f64> + 'p {
        self.slots.iter().zip(u).filter_map(|(s, x)| {
            let p = &plan.parameters[s.index];
            p.prior.map(|[m, sd]| (p.value(*x) - m) / sd)
        })
    }

    fn prior(&self, plan: &CalibrationPlan, u: &[f64]) -> f64 {
        self.prior_residuals(plan, u).map(|r| r * r).sum()
    }
}

/// A per-condition score of a simulation: the objective, or χ².
pub type Score = fn(&CalibrationPlan, &ConditionInput, &[&Point], &Result<Simulated, String>) -> f64;

/// The standardised residuals of one condition whose sum of squares is its [`Score`] (`None` where
/// the simulation failed), for the least-squares optimiser.
pub type ResidualScore = fn(&CalibrationPlan, &[&Point], &Result<Simulated, String>) -> Option<Vec<f64>>;

/// The residuals of seed 001's `log_gain` objective: log residuals over √n, so that their sum of
/// squares is the objective's mean.
fn log_gain_residuals(_: &CalibrationPlan, points: &[&Point], sim: &Result<Simulated, String>) -> Option<Vec<f64>> {
    let scale = 1.0 / (points.len().max(1) as f64).sqrt();
    log_residuals(points, sim).map(|r| r.into_iter().map(|x| x * scale).collect())
}

/// The standardised log residuals ([`log_residual`]) at the points.
pub fn log_residuals(points: &[&Point], sim: &Result<Simulated, String>) -> Option<Vec<f64>> {
    let s = sim.as_ref().ok()?;
    Some(points.iter().zip(&s.values).map(|(p, v)| log_residual(p, *v)).collect())
}

/// How one condition's candidates are evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Evaluation {
    /// |H(f)| of the linearised model.
    Linearised,
    /// The time-domain solver under the condition's own excitation (Welch H1, or seed 000's FFT peak).
    TimeDomain,
    /// The linearised model times the time-domain/linearised ratio at a reference point.
    Corrected,
}

/// Where a fit's simulations come from and how they are scored.
#[derive(Clone)]
pub struct Fitter<'a> {
    pub plan: &'a CalibrationPlan,
    pub inputs: Vec<ConditionInput>,
    pub points: Vec<Vec<Point>>,
    pub runner: &'a Runner,
    pub evaluations: usize,
    /// Per condition.
    pub evaluation: Vec<Evaluation>,
    /// Per condition, for [`Evaluation::Corrected`]: one factor per point.
    pub corrections: Vec<Vec<f64>>,
    /// What the optimiser minimises per condition.
    pub objective: Score,
    /// χ² of the likelihood the uncertainty is taken from.
    pub likelihood: Score,
    /// The objective as residuals, where it is a sum of squares (the least-squares optimiser needs it).
    pub residual: Option<ResidualScore>,
}

impl<'a> Fitter<'a> {
    /// A fitter of `plan`'s own objective and χ², every condition evaluated as the plan says.
    pub fn new(plan: &'a CalibrationPlan, runner: &'a Runner) -> Fitter<'a> {
        let evaluation = if plan.nonlinear { Evaluation::TimeDomain } else { Evaluation::Linearised };
        Fitter {
            plan,
            inputs: plan.conditions.iter().map(|c| ConditionInput::of(&c.excitation, plan.time_step_s)).collect(),
            points: plan.conditions.iter().map(|c| plan.measured.of(&c.id).into_iter().cloned().collect()).collect(),
            runner,
            evaluations: 0,
            evaluation: vec![evaluation; plan.conditions.len()],
            corrections: vec![Vec::new(); plan.conditions.len()],
            objective,
            likelihood: |_, _, pts, sim| chi_squared(pts, sim),
            residual: (plan.objective == "log_gain").then_some(log_gain_residuals as ResidualScore),
        }
    }

    /// Simulations of every candidate for every condition of `problem` (candidate-major).
    pub fn simulate(&mut self, problem: &Problem, us: &[Vec<f64>]) -> Vec<Vec<Result<Simulated, String>>> {
        use rayon::prelude::*;
        let plan = self.plan;
        self.evaluations += us.len() * problem.conditions.len();
        let mut out: Vec<Vec<Result<Simulated, String>>> = vec![Vec::new(); us.len()];
        let time_domain: Vec<usize> =
            problem.conditions.iter().copied().filter(|&c| self.evaluation[c] == Evaluation::TimeDomain).collect();
        // The conditions side by side (a batch of one occupant runs on one core).
        let nonlinear: Vec<Vec<Result<Simulated, String>>> = time_domain
            .par_iter()
            .map(|&c| {
                let cond = &plan.conditions[c];
                let assignments: Vec<Vec<(String, f64)>> = us.iter().map(|u| problem.assignment(plan, u, c)).collect();
                let pts: Vec<&Point> = self.points[c].iter().collect();
                simulate_nonlinear(plan, self.runner, cond, &assignments, &pts)
            })
            .collect();
        // One linearised occupant per candidate and distinct occupant (conditions that differ only in
        // their excitation share it), then each condition's values from it.
        let linear_conditions: Vec<usize> =
            problem.conditions.iter().copied().filter(|c| !time_domain.contains(c)).collect();
        let (models, jobs) = linear_jobs(plan, problem, us, &linear_conditions);
        let built: Vec<Result<(crate::model::Model, crate::solver::LinearModel), String>> = models
            .par_iter()
            .map(|&(k, c)| linear_model_of(&plan.conditions[c], &problem.assignment(plan, &us[k], c), &self.inputs[c]))
            .collect();
        let linear: Vec<Result<Simulated, String>> = jobs
            .par_iter()
            .map(|&(_, c, m)| {
                let pts: Vec<&Point> = self.points[c].iter().collect();
                let sim = built[m]
                    .as_ref()
                    .map_err(Clone::clone)
                    .and_then(|b| evaluate_linear(plan, &plan.conditions[c], &self.inputs[c], b, &pts));
                match (self.evaluation[c], sim) {
                    (Evaluation::Corrected, Ok(mut s)) => {
                        for (v, f) in s.values.iter_mut().zip(&self.corrections[c]) {
                            *v *= f;
                        }
                        Ok(s)
                    }
                    (_, sim) => sim,
                }
            })
            .collect();
        let mut linear = linear.into_iter();
        for (k, row) in out.iter_mut().enumerate() {
            for &c in &problem.conditions {
                match time_domain.iter().position(|&t| t == c) {
                    Some(t) => row.push(nonlinear[t][k].clone()),
                    None => row.push(linear.next().expect("one linear result per job")),
                }
            }
        }
        out
    }

    /// Per candidate: `score` summed over the problem's conditions, plus the priors.
    pub fn scores(&mut self, problem: &Problem, us: &[Vec<f64>], score: Score) -> Vec<f64> {
        let sims = self.simulate(problem, us);
        sims.iter()
            .zip(us)
            .map(|(per_condition, u)| {
                problem
                    .conditions
                    .iter()
                    .zip(per_condition)
                    .map(|(&c, sim)| {
                        let pts: Vec<&Point> = self.points[c].iter().collect();
                        score(self.plan, &self.inputs[c], &pts, sim)
                    })
                    .sum::<f64>()
                    + problem.prior(self.plan, u)
            })
            .collect()
    }

    /// Per candidate: the objective's residuals over the problem's conditions, then the priors' (their
    /// sum of squares is [`Fitter::objectives`]); `None` where a simulation failed or the objective is
    /// not a sum of squares.
    pub fn residuals(&mut self, problem: &Problem, us: &[Vec<f64>]) -> Vec<Option<Vec<f64>>> {
        let Some(residual) = self.residual else { return vec![None; us.len()] };
        let plan = self.plan;
        let sims = self.simulate(problem, us);
        sims.iter()
            .zip(us)
            .map(|(per_condition, u)| {
                let mut out = Vec::new();
                for (&c, sim) in problem.conditions.iter().zip(per_condition) {
                    let pts: Vec<&Point> = self.points[c].iter().collect();
                    out.extend(residual(plan, &pts, sim)?);
                }
                out.extend(problem.prior_residuals(plan, u));
                Some(out)
            })
            .collect()
    }

    /// Whether `problem` is minimised by least squares: the plan asks for it, the objective is a sum
    /// of squares and no condition is evaluated on the time-domain solver (whose residual is not smooth
    /// in the parameters: CMA-ES minimises those).
    fn least_squares(&self, problem: &Problem) -> bool {
        self.plan.optimiser.kind == "levenberg_marquardt"
            && self.residual.is_some()
            && problem.conditions.iter().all(|&c| self.evaluation[c] != Evaluation::TimeDomain)
    }

    /// The objective per candidate (plus the priors).
    pub fn objectives(&mut self, problem: &Problem, us: &[Vec<f64>]) -> Vec<f64> {
        self.scores(problem, us, self.objective)
    }

    /// χ² + priors per candidate (the negative log posterior × 2).
    pub fn log_posterior2(&mut self, problem: &Problem, us: &[Vec<f64>]) -> Vec<f64> {
        self.scores(problem, us, self.likelihood)
    }

    /// Minimises `problem` with the plan's optimiser and multistart, the first start from `x0` (the
    /// middle of every range where `None`). CMA-ES and the genetic algorithm take their further starts
    /// at random; least squares, a local method, from the best points of a Latin-hypercube screen of
    /// [`SCREEN_PER_PARAMETER`]·d points (one batch), so that its starts lie in distinct good basins.
    pub fn minimise_from(&mut self, problem: &Problem, seed: u64, x0: Option<&[f64]>) -> optim::OptimResult {
        use rand::{RngExt, SeedableRng};
        let o = &self.plan.optimiser;
        let d = problem.slots.len();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xca1);
        let first = x0.map_or_else(|| vec![0.5; d], <[f64]>::to_vec);
        let least_squares = self.least_squares(problem);
        let mut starts = vec![first];
        let mut evaluations = 0;
        if least_squares && o.starts > 1 {
            let screen = crate::math::sampling::latin_hypercube(SCREEN_PER_PARAMETER * d, d, &mut rng);
            let f = self.objectives(problem, &screen);
            evaluations += screen.len();
            let mut order: Vec<usize> = (0..screen.len()).collect();
            order.sort_by(|&a, &b| f[a].total_cmp(&f[b]));
            starts.extend(order.iter().take(o.starts - 1).map(|&i| screen[i].clone()));
        } else {
            starts.extend((1..o.starts).map(|_| (0..d).map(|_| rng.random::<f64>()).collect()));
        }
        let mut best: Option<optim::OptimResult> = None;
        for (k, x0) in starts.iter().enumerate() {
            let settings = optim::Settings {
                population: o.population,
                max_generations: o.max_generations,
                target: o.target,
                stall: o.stall_generations,
                seed: seed.wrapping_add(k as u64),
            };
            let r = if least_squares {
                let mut r = |us: &[Vec<f64>]| self.residuals(problem, us);
                optim::levenberg_marquardt(d, x0, &settings, &mut r)
            } else {
                let mut f = |us: &[Vec<f64>]| self.objectives(problem, us);
                if o.kind == "genetic" {
                    optim::genetic(d, x0, &settings, &mut f)
                } else {
                    optim::cmaes(d, x0, 0.25, &settings, &mut f)
                }
            };
            evaluations += r.evaluations;
            if best.as_ref().is_none_or(|b| r.best_f < b.best_f) {
                best = Some(r);
            }
        }
        let mut best = best.expect("at least one start");
        best.evaluations = evaluations;
        best
    }

    /// Minimises `problem` from the middle of every range.
    pub fn minimise(&mut self, problem: &Problem, seed: u64) -> optim::OptimResult {
        self.minimise_from(problem, seed, None)
    }

    /// Standard deviations in u of the free parameters (Laplace: covariance = 2·H⁻¹ of χ² + priors).
    /// Parameters at a bound are held there (NaN); directions in which the posterior is flat or not
    /// convex (eigenvalues of H ≤ 1e-9 of the largest) are unidentified and give infinity.
    pub fn uncertainty(&mut self, problem: &Problem, u: &[f64]) -> Vec<f64> {
        let interior: Vec<usize> = (0..u.len()).filter(|&i| u[i] > 0.005 && u[i] < 0.995).collect();
        let d = interior.len();
        let h = 1e-3;
        let at = |moves: &[(usize, f64)]| {
            let mut v = u.to_vec();
            for &(k, s) in moves {
                v[interior[k]] += s;
            }
            v
        };
        let mut pts = vec![u.to_vec()];
        for i in 0..d {
            pts.push(at(&[(i, h)]));
            pts.push(at(&[(i, -h)]));
            for j in i + 1..d {
                for (a, b) in [(h, h), (h, -h), (-h, h), (-h, -h)] {
                    pts.push(at(&[(i, a), (j, b)]));
                }
            }
        }
        let f = self.log_posterior2(problem, &pts);
        let mut hess = nalgebra::DMatrix::<f64>::zeros(d, d);
        let mut k = 1;
        for i in 0..d {
            hess[(i, i)] = (f[k] - 2.0 * f[0] + f[k + 1]) / (h * h);
            k += 2;
            for j in i + 1..d {
                let (pp, pm, mp, mm) = (f[k], f[k + 1], f[k + 2], f[k + 3]);
                k += 4;
                hess[(i, j)] = (pp - pm - mp + mm) / (4.0 * h * h);
                hess[(j, i)] = hess[(i, j)];
            }
        }
        let mut sd = vec![f64::NAN; u.len()];
        if d == 0 {
            return sd;
        }
        let eig = nalgebra::SymmetricEigen::new(hess);
        let largest = eig.eigenvalues.iter().copied().fold(0.0, f64::max);
        for (a, &i) in interior.iter().enumerate() {
            let mut var = 0.0;
            for (m, lambda) in eig.eigenvalues.iter().enumerate() {
                let v = eig.eigenvectors[(a, m)];
                if v.abs() < 1e-12 {
                    continue;
                }
                var += if *lambda > 1e-9 * largest && largest > 0.0 { 2.0 * v * v / lambda } else { f64::INFINITY };
            }
            sd[i] = var.sqrt();
        }
        sd
    }
}

/// Latin-hypercube points per free parameter in the screen that places least squares' further starts.
pub const SCREEN_PER_PARAMETER: usize = 10;

/// A linearised occupant by (candidate, condition).
type OccupantKey = (usize, usize);
/// A (candidate, condition) and the index of its occupant among the built ones.
type LinearJob = (usize, usize, usize);

/// The linearised occupants to build for `us` over `linear_conditions` (candidate, condition: one per
/// candidate and distinct occupant, conditions that differ only in their excitation sharing it), and
/// each (candidate, condition)'s job with the index of its occupant among them.
fn linear_jobs(
    plan: &CalibrationPlan,
    problem: &Problem,
    us: &[Vec<f64>],
    linear_conditions: &[usize],
) -> (Vec<OccupantKey>, Vec<LinearJob>) {
    let representative: Vec<usize> = linear_conditions
        .iter()
        .map(|&c| {
            *linear_conditions
                .iter()
                .find(|&&r| same_occupant(&plan.conditions[r], &plan.conditions[c]))
                .expect("itself")
        })
        .collect();
    let mut models: Vec<(usize, usize)> = Vec::new();
    for (k, u) in us.iter().enumerate() {
        for (&c, &r) in linear_conditions.iter().zip(&representative) {
            let shared = problem.assignment(plan, u, c) == problem.assignment(plan, u, r);
            let key = (k, if shared { r } else { c });
            if !models.contains(&key) {
                models.push(key);
            }
        }
    }
    let jobs: Vec<(usize, usize, usize)> = (0..us.len())
        .flat_map(|k| {
            let models = &models;
            linear_conditions.iter().zip(&representative).map(move |(&c, &r)| {
                let m = models
                    .iter()
                    .position(|&key| key == (k, r))
                    .filter(|_| problem.assignment(plan, &us[k], c) == problem.assignment(plan, &us[k], r));
                (k, c, m.unwrap_or_else(|| models.iter().position(|&key| key == (k, c)).expect("built")))
            })
        })
        .collect();
    (models, jobs)
}
