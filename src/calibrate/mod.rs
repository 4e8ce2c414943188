//! Calibration against measured human data (`ridesweep calibrate CALIB.toml`): every generation of an
//! optimiser's candidates is evaluated as one batch (all candidates × conditions in parallel on the
//! linearised model, or one solver batch per condition on the nonlinear model), under the `joint`
//! protocol (all parameters at once) or seed 000's `two_stage` protocol (each condition fitted alone;
//! then the intrinsic values of the best-fitting condition fixed for all, the extrinsic ones refitted
//! per condition). The result: a parameter set a sweep can load, `calibration.json`, `fit.parquet`,
//! a report with the fit per condition and channel, parameter uncertainty (Laplace approximation: the
//! inverse Hessian of χ²/2 plus the priors, at the optimum), parameters at a bound, and the number of
//! model evaluations and the time taken.

pub mod channels;
pub mod evaluate;
pub mod fitting;
pub mod measured;
pub mod optim;
pub mod profile;
pub mod spec;

use evaluate::{chi_squared, objective};
use fitting::{Fitter, Problem, Slot};
use measured::Point;
use spec::CalibrationPlan;
use std::path::Path;
use std::time::Instant;

/// A fitted value, for the outputs.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FittedValue {
    pub name: String,
    pub group: &'static str,
    /// The condition of an extrinsic value.
    pub condition_id: Option<String>,
    pub value: f64,
    /// Laplace standard deviation (same unit), NaN if the Hessian was not positive definite.
    pub sd: f64,
    pub min: f64,
    pub max: f64,
    pub at_bound: bool,
    pub stage: &'static str,
    /// The profile-likelihood 95 % interval (same unit), where asked for (`profile = true`); an end is
    /// `None` where the profile stays below the threshold up to the bound (not identified that side).
    pub profile_lower: Option<f64>,
    pub profile_upper: Option<f64>,
    /// Whether both ends of the profile interval were found (None where no profile was computed).
    pub identified: Option<bool>,
}

/// The fit of one condition.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ConditionFit {
    pub condition_id: String,
    pub stage: &'static str,
    pub objective: f64,
    pub chi_squared: f64,
    #[serde(skip)]
    pub simulated: Vec<f64>,
    pub head_yaw_deg: f64,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct CalibrationReport {
    pub name: String,
    pub objective: String,
    pub protocol: &'static str,
    pub evaluation: &'static str,
    pub optimiser: String,
    pub evaluations: usize,
    pub generations: usize,
    pub wall_s: f64,
    pub conditions: Vec<ConditionFit>,
    pub parameters: Vec<FittedValue>,
    /// Preliminary-stage fits of a two-stage protocol.
    pub preliminary: Vec<ConditionFit>,
    /// The condition whose intrinsic values were fixed (two-stage).
    pub intrinsic_from: Option<String>,
}

/// Runs the calibration on the CPU and writes its outputs into `out_dir`.
pub fn calibrate(
    plan: &CalibrationPlan,
    out_dir: &Path,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<CalibrationReport> {
    calibrate_on(plan, out_dir, crate::solver::backend::Backend::Cpu, log)
}

/// Runs the calibration with `backend` for nonlinear evaluations (a generation's candidates are one
/// batch per condition there; linearised evaluations run on the CPU threads).
pub fn calibrate_on(
    plan: &CalibrationPlan,
    out_dir: &Path,
    backend: crate::solver::backend::Backend,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<CalibrationReport> {
    let started = Instant::now();
    std::fs::create_dir_all(out_dir).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", out_dir.display()))?;
    let runner = crate::solver::backend::Runner::new(backend, log)?;
    let mut ctx = Fitter::new(plan, &runner);
    let mut fits = Fits::default();
    if plan.two_stage {
        two_stage(plan, &mut ctx, &mut fits, log);
    } else {
        joint(plan, &mut ctx, &mut fits, log);
    }
    let report = CalibrationReport {
        name: plan.name.clone(),
        objective: plan.objective.clone(),
        protocol: if plan.two_stage { "two_stage" } else { "joint" },
        evaluation: if plan.nonlinear { "nonlinear" } else { "linearised" },
        optimiser: plan.optimiser.kind.clone(),
        evaluations: ctx.evaluations,
        generations: fits.generations,
        wall_s: started.elapsed().as_secs_f64(),
        conditions: fits.conditions,
        parameters: fits.parameters,
        preliminary: fits.preliminary,
        intrinsic_from: fits.intrinsic_from,
    };
    write_outputs(plan, &ctx.points, &report, out_dir)?;
    Ok(report)
}

/// What a protocol's stages found.
#[derive(Default)]
struct Fits {
    generations: usize,
    /// The final parameter values, and the final fit per condition.
    parameters: Vec<FittedValue>,
    conditions: Vec<ConditionFit>,
    /// A two-stage protocol's preliminary fits, and the condition its intrinsic values come from.
    preliminary: Vec<ConditionFit>,
    intrinsic_from: Option<String>,
}

/// The plan's intrinsic and extrinsic parameter indices.
fn parameter_groups(plan: &CalibrationPlan) -> (Vec<usize>, Vec<usize>) {
    let intrinsic = (0..plan.parameters.len()).filter(|&i| !plan.parameters[i].extrinsic).collect();
    let extrinsic = (0..plan.parameters.len()).filter(|&i| plan.parameters[i].extrinsic).collect();
    (intrinsic, extrinsic)
}

/// Records the fit `u` of `problem` at `stage`: each parameter's value with its Laplace sd, into
/// `fitted`, and each condition's objective, χ² and simulated values, into `out`.
fn record_fit(
    plan: &CalibrationPlan,
    ctx: &mut Fitter,
    problem: &Problem,
    u: &[f64],
    stage: &'static str,
    fitted: &mut Vec<FittedValue>,
    out: &mut Vec<ConditionFit>,
) {
    let sd = ctx.uncertainty(problem, u);
    for ((slot, x), s) in problem.slots.iter().zip(u).zip(&sd) {
        let p = &plan.parameters[slot.index];
        fitted.push(FittedValue {
            name: p.name.clone(),
            group: if p.extrinsic { "extrinsic" } else { "intrinsic" },
            condition_id: slot.condition.map(|c| plan.conditions[c].id.clone()),
            value: p.value(*x),
            sd: s * p.slope(*x),
            min: p.range.min,
            max: p.range.max,
            at_bound: *x < 0.005 || *x > 0.995,
            stage,
            profile_lower: None,
            profile_upper: None,
            identified: None,
        });
    }
    let sims = ctx.simulate(problem, &[u.to_vec()]);
    for (&c, sim) in problem.conditions.iter().zip(&sims[0]) {
        let pts: Vec<&Point> = ctx.points[c].iter().collect();
        out.push(ConditionFit {
            condition_id: plan.conditions[c].id.clone(),
            stage,
            objective: objective(plan, &ctx.inputs[c], &pts, sim),
            chi_squared: chi_squared(&pts, sim),
            simulated: sim.as_ref().map(|s| s.values.clone()).unwrap_or_default(),
            head_yaw_deg: sim.as_ref().map_or(f64::NAN, |s| s.head_yaw_deg),
        });
    }
}

/// Seed 000's protocol: each condition alone first (intrinsic and extrinsic together); the intrinsic
/// values of the best preliminary fit are then fixed, and each condition's extrinsic values refitted.
fn two_stage(plan: &CalibrationPlan, ctx: &mut Fitter, fits: &mut Fits, log: &mut dyn FnMut(&str)) {
    let (intrinsic, extrinsic) = parameter_groups(plan);
    let seed = plan.optimiser.seed;
    let mut stage1: Vec<(f64, Vec<FittedValue>)> = Vec::new();
    for c in 0..plan.conditions.len() {
        let slots: Vec<Slot> = intrinsic
            .iter()
            .map(|&i| Slot { index: i, condition: None })
            .chain(extrinsic.iter().map(|&i| Slot { index: i, condition: Some(c) }))
            .collect();
        let problem = Problem { conditions: vec![c], slots, fixed: vec![] };
        let r = ctx.minimise(&problem, seed.wrapping_add(c as u64 * 1000));
        fits.generations += r.generations;
        log(&format!(
            "preliminary, condition {}: objective {:.4} after {} generations",
            plan.conditions[c].id, r.best_f, r.generations
        ));
        let mut values = Vec::new();
        record_fit(plan, ctx, &problem, &r.best_u, "preliminary", &mut values, &mut fits.preliminary);
        stage1.push((r.best_f, values));
    }
    let best = (0..stage1.len()).min_by(|&a, &b| stage1[a].0.total_cmp(&stage1[b].0)).expect("a condition");
    fits.intrinsic_from = Some(plan.conditions[best].id.clone());
    log(&format!("decisive: intrinsic parameters fixed from condition {}", plan.conditions[best].id));
    let shared: Vec<FittedValue> =
        stage1.swap_remove(best).1.into_iter().filter(|v| v.condition_id.is_none()).collect();
    let fixed: Vec<(String, f64)> = shared.iter().map(|v| (v.name.clone(), v.value)).collect();
    fits.parameters.extend(shared);
    for c in 0..plan.conditions.len() {
        let slots: Vec<Slot> = extrinsic.iter().map(|&i| Slot { index: i, condition: Some(c) }).collect();
        let problem = Problem { conditions: vec![c], slots, fixed: fixed.clone() };
        if problem.slots.is_empty() {
            record_fit(plan, ctx, &problem, &[], "decisive", &mut fits.parameters, &mut fits.conditions);
            continue;
        }
        let r = ctx.minimise(&problem, seed.wrapping_add(c as u64 * 1000 + 7));
        fits.generations += r.generations;
        log(&format!(
            "decisive, condition {}: objective {:.4} after {} generations",
            plan.conditions[c].id, r.best_f, r.generations
        ));
        record_fit(plan, ctx, &problem, &r.best_u, "decisive", &mut fits.parameters, &mut fits.conditions);
    }
}

/// One fit of every condition at once: intrinsic values shared, extrinsic values per condition.
fn joint(plan: &CalibrationPlan, ctx: &mut Fitter, fits: &mut Fits, log: &mut dyn FnMut(&str)) {
    let (intrinsic, extrinsic) = parameter_groups(plan);
    let slots: Vec<Slot> = intrinsic
        .iter()
        .map(|&i| Slot { index: i, condition: None })
        .chain(
            (0..plan.conditions.len())
                .flat_map(|c| extrinsic.iter().map(move |&i| Slot { index: i, condition: Some(c) })),
        )
        .collect();
    let problem = Problem { conditions: (0..plan.conditions.len()).collect(), slots, fixed: vec![] };
    let r = ctx.minimise(&problem, plan.optimiser.seed);
    fits.generations += r.generations;
    log(&format!("joint: objective {:.4} after {} generations", r.best_f, r.generations));
    record_fit(plan, ctx, &problem, &r.best_u, "joint", &mut fits.parameters, &mut fits.conditions);
    if plan.profile {
        let (chi2, intervals) = profile::profile_intervals(ctx, &problem, &r.best_u, plan.optimiser.seed ^ 0x9f);
        log(&format!("profile likelihood: χ² {chi2:.3} at its minimum; {} parameter(s) profiled", intervals.len()));
        let start = fits.parameters.len() - problem.slots.len();
        for ((v, slot), interval) in fits.parameters[start..].iter_mut().zip(&problem.slots).zip(&intervals) {
            let p = &plan.parameters[slot.index];
            v.profile_lower = interval.lower_u.map(|x| p.value(x));
            v.profile_upper = interval.upper_u.map(|x| p.value(x));
            v.identified = Some(interval.identified());
        }
    }
}

/// One row of `fit.parquet` per measured point: the data with its spread, and the final simulation.
#[derive(Default)]
struct FitRows {
    condition_id: Vec<String>,
    sensor: Vec<String>,
    quantity: Vec<String>,
    axis: Vec<String>,
    freq_hz: Vec<f64>,
    measured: Vec<f64>,
    spread: Vec<f64>,
    simulated: Vec<f64>,
}

impl FitRows {
    fn new(plan: &CalibrationPlan, points: &[Vec<Point>], report: &CalibrationReport) -> FitRows {
        let mut rows = FitRows::default();
        for fit in &report.conditions {
            let c = plan.conditions.iter().position(|c| c.id == fit.condition_id).expect("a condition");
            for (p, s) in points[c].iter().zip(fit.simulated.iter().copied().chain(std::iter::repeat(f64::NAN))) {
                rows.condition_id.push(p.condition_id.clone());
                rows.sensor.push(p.sensor.clone());
                rows.quantity.push(p.quantity.clone());
                rows.axis.push(p.axis.clone());
                rows.freq_hz.push(p.freq_hz);
                rows.measured.push(p.value);
                rows.spread.push(p.spread);
                rows.simulated.push(s);
            }
        }
        rows
    }
}

/// Writes `calibration.json`, `calibrated.toml`, `fit.parquet`, `fit.svg` and `report.md`.
fn write_outputs(
    plan: &CalibrationPlan,
    points: &[Vec<Point>],
    report: &CalibrationReport,
    out_dir: &Path,
) -> anyhow::Result<()> {
    use crate::output::atomic::write_atomically;
    use crate::output::parquet::{ColumnData, write_parquet};
    write_atomically(&out_dir.join("calibration.json"), serde_json::to_string_pretty(report)?.as_bytes())?;
    let mut set = crate::model::parameters::ParameterSet {
        source: format!("ridesweep calibrate: {}", plan.name),
        ..Default::default()
    };
    // The values held fixed in every condition, then the report's parameters, the final ones: shared
    // values (fixed from the preliminary stage in a two-stage protocol) and per-condition values.
    set.parameters.extend(plan.fixed.iter().cloned());
    for v in &report.parameters {
        match &v.condition_id {
            None => {
                set.parameters.insert(v.name.clone(), v.value);
            }
            Some(c) => {
                set.conditions.entry(c.clone()).or_default().insert(v.name.clone(), v.value);
            }
        }
    }
    write_atomically(&out_dir.join("calibrated.toml"), toml::to_string_pretty(&set)?.as_bytes())?;
    let rows = FitRows::new(plan, points, report);
    write_parquet(
        &out_dir.join("fit.parquet"),
        vec![
            ("condition_id", ColumnData::Str(rows.condition_id.clone())),
            ("sensor", ColumnData::Str(rows.sensor.clone())),
            ("quantity", ColumnData::Str(rows.quantity.clone())),
            ("axis", ColumnData::Str(rows.axis.clone())),
            ("freq_hz", ColumnData::F64(rows.freq_hz.clone())),
            ("measured", ColumnData::F64(rows.measured.clone())),
            ("spread", ColumnData::F64(rows.spread.clone())),
            ("simulated", ColumnData::F64(rows.simulated.clone())),
        ],
    )?;
    fit_chart(plan, &rows).write(&out_dir.join("fit.svg"))?;
    write_atomically(&out_dir.join("report.md"), report_markdown(plan, report, &rows).as_bytes())?;
    Ok(())
}

/// The fit per condition: measured with its spread against simulated.
fn fit_chart(plan: &CalibrationPlan, rows: &FitRows) -> crate::plot::Chart {
    use crate::plot::{Chart, Layer, PALETTE};
    let (measured, spread, simulated) = (&rows.measured, &rows.spread, &rows.simulated);
    let mut chart = Chart::new(
        &format!("Calibration {}: measured (band: ± spread) and simulated", plan.name),
        "point (condition, axis, frequency in fit.parquet order)",
        "value",
    );
    let x: Vec<f64> = (0..measured.len()).map(|i| i as f64).collect();
    chart.layers.push(Layer::Band {
        x: x.clone(),
        lower: measured.iter().zip(spread).map(|(m, s)| m - s).collect(),
        upper: measured.iter().zip(spread).map(|(m, s)| m + s).collect(),
        colour: PALETTE[0].into(),
        label: "measured ± spread".into(),
    });
    chart.layers.push(Layer::Scatter {
        points: x.iter().copied().zip(measured.iter().copied()).collect(),
        values: None,
        colour: PALETTE[0].into(),
        label: "measured".into(),
    });
    chart.layers.push(Layer::Scatter {
        points: x.iter().copied().zip(simulated.iter().copied()).collect(),
        values: None,
        colour: PALETTE[1].into(),
        label: "simulated".into(),
    });
    chart
}

/// `report.md`: the run, the fits per condition and stage, the points, the parameters.
fn report_markdown(plan: &CalibrationPlan, report: &CalibrationReport, rows: &FitRows) -> String {
    let mut md = format!(
        "# Calibration `{}`\n\nObjective `{}`, protocol `{}`, {} evaluation, optimiser `{}`: {} model evaluations in {} generations, {:.1} s.\n\n",
        plan.name,
        report.objective,
        report.protocol,
        report.evaluation,
        report.optimiser,
        report.evaluations,
        report.generations,
        report.wall_s
    );
    if plan.objective == "seed000" {
        md.push_str(&format!(
            "Seed 000 (§4) ran its genetic algorithm for up to 15 generations of 30–90 candidates per stage and case (at most {} model runs for the two stages of six cases); this calibration made {} model evaluations.\n\n",
            15 * 90 * 2 * plan.conditions.len(),
            report.evaluations
        ));
    }
    if let Some(c) = &report.intrinsic_from {
        md.push_str(&format!("Intrinsic parameters fixed from condition {c} (the best preliminary fit).\n\n"));
    }
    md.push_str("| condition | stage | objective | χ² |\n|---|---|---|---|\n");
    for f in report.preliminary.iter().chain(&report.conditions) {
        md.push_str(&format!("| {} | {} | {:.4} | {:.3} |\n", f.condition_id, f.stage, f.objective, f.chi_squared));
    }
    md.push_str(
        "\n| condition | sensor | axis | f (Hz) | measured | spread | simulated |\n|---|---|---|---|---|---|---|\n",
    );
    for i in 0..rows.condition_id.len() {
        md.push_str(&format!(
            "| {} | head | {} | {} | {:.4} | {:.4} | {:.4} |\n",
            rows.condition_id[i], rows.axis[i], rows.freq_hz[i], rows.measured[i], rows.spread[i], rows.simulated[i]
        ));
    }
    md.push_str("\n| parameter | group | condition | value | sd (Laplace) | profile 95 % interval | at a bound |\n|---|---|---|---|---|---|---|\n");
    let end = |x: Option<f64>, bound: f64| x.map_or(format!("open (bound {bound})"), |x| format!("{x:.6}"));
    for v in &report.parameters {
        let profile = match v.identified {
            None => "–".to_string(),
            Some(_) => format!("{} – {}", end(v.profile_lower, v.min), end(v.profile_upper, v.max)),
        };
        md.push_str(&format!(
            "| {} | {} | {} | {:.6} | {:.3e} | {} | {} |\n",
            v.name,
            v.group,
            v.condition_id.as_deref().unwrap_or("all"),
            v.value,
            v.sd,
            profile,
            if v.at_bound { "yes" } else { "" }
        ));
    }
    md
}
