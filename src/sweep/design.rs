//! Seat design variables and the designs over them (`[seat.values]`, `[seat.design]` of a sweep file).
//!
//! A design variable is a named seat property in SI units (`buttock_stiffness_n_per_m`,
//! `backrest_angle_deg` …) that replaces the reference seat's value (seed 004 Table 1, seed 001 §2.1,
//! §4.1) before the occupant's scaling is applied, so a design value is the value for seed 001's
//! 50th-percentile male and scales with each occupant like the reference seat does.
//!
//! Designs place points in the unit hypercube and map them onto each variable's range (linear, or
//! logarithmic for `scale = "log"`): a full factorial `grid` (each variable's `values`, or `levels`
//! evenly spaced points of its range), `latin_hypercube`, `sobol` (digitally shifted), `morris`
//! trajectories and `saltelli` samples (for `study sensitivity`, see `study::sensitivity`).

use crate::math::sampling::UnitRange;
use crate::math::sensitivity::{MorrisDesign, SaltelliDesign};
use crate::model::seat::{SeatDesignPoint, seat_variable};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use std::collections::BTreeMap;

/// How the population meets the seat designs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Pairing {
    /// Every subject sits on every seat.
    #[default]
    Crossed,
    /// Subject i sits on design point i (the population and the design sampled jointly: equal counts).
    Joint,
}

/// A variable's range or values in `[seat.design.variables]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a table: { min = …, max = …, scale = \"linear\" or \"log\" } or { values = [ … ] }"
)]
pub struct VariableSpec {
    pub min: Option<f64>,
    pub max: Option<f64>,
    /// `linear` (default) or `log` (for stiffness and damping spanning decades; min > 0).
    #[serde(default)]
    pub scale: Option<String>,
    /// Explicit levels (grid only).
    pub values: Option<Vec<f64>>,
}

/// `[seat.design]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignSpec {
    /// grid, latin_hypercube, sobol, morris, saltelli.
    pub kind: String,
    /// Points of a latin_hypercube or sobol design.
    pub points: Option<usize>,
    /// Levels per variable: a grid's evenly spaced points (default 3), Morris' grid (default 4, even).
    pub levels: Option<usize>,
    /// Morris trajectories (default 10).
    pub trajectories: Option<usize>,
    /// Saltelli base rows (a power of two; the design has base·(d + 2) points).
    pub base_points: Option<usize>,
    #[serde(default)]
    pub seed: u64,
    #[serde(default)]
    pub pairing: Pairing,
    /// Seat variables, subject measures (`subject.stature_m` …) or model parameters by name
    /// (`gain.neck.pitch.kp` …), each with its range.
    #[serde(default)]
    pub variables: BTreeMap<String, VariableSpec>,
    /// Instead of `variables`: a SALib problem file (JSON: names, bounds), relative to the sweep file.
    pub salib_problem: Option<String>,
}

pub const DESIGN_KINDS: [&str; 5] = ["grid", "latin_hypercube", "sobol", "morris", "saltelli"];

/// A validated design: its points, and what a study needs to read the results back.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SeatDesign {
    pub kind: String,
    pub pairing: Pairing,
    pub seed: u64,
    pub variables: Vec<String>,
    /// Each variable's range and scale, as mapped.
    pub ranges: Vec<UnitRange>,
    /// Points of a latin_hypercube or sobol design.
    pub sample_points: Option<usize>,
    pub levels: Option<usize>,
    pub trajectories: Option<usize>,
    pub base_points: Option<usize>,
    #[serde(skip)]
    pub points: Vec<SeatDesignPoint>,
}

impl SeatDesign {
    /// The design's points in the unit hypercube (before mapping), by kind.
    pub fn unit_points(&self) -> Result<Vec<Vec<f64>>, String> {
        let d = self.variables.len();
        match self.kind.as_str() {
            "latin_hypercube" => Ok(crate::math::sampling::latin_hypercube(
                self.sample_points.unwrap_or(0).max(1),
                d,
                &mut ChaCha8Rng::seed_from_u64(self.seed),
            )),
            "sobol" => {
                let mut sobol = crate::math::sobol::Sobol::new(d, Some(self.seed))?;
                Ok((0..self.sample_points.unwrap_or(0)).map(|_| sobol.next_point()).collect())
            }
            "morris" => {
                Ok(MorrisDesign::new(d, self.trajectories.unwrap_or(10), self.levels.unwrap_or(4), self.seed)?.points())
            }
            "saltelli" => Ok(SaltelliDesign::new(d, self.base_points.unwrap_or(0), self.seed)?.points),
            other => Err(format!("{other} has no unit points")),
        }
    }
}

/// Validates `[seat.design]` and expands it; every problem is returned (each naming its key).
pub fn expand_design(spec: &DesignSpec) -> Result<SeatDesign, Vec<String>> {
    let mut problems = Vec::new();
    if !DESIGN_KINDS.contains(&spec.kind.as_str()) {
        problems.push(format!("seat.design.kind = \"{}\" is not valid; valid: {}", spec.kind, DESIGN_KINDS.join(", ")));
    }
    if spec.variables.is_empty() {
        problems
            .push("seat.design.variables is empty; name at least one design variable (or give salib_problem)".into());
    }
    let grid = spec.kind == "grid";
    // Each variable's grid levels are allocated below: bound them first.
    if let Some(levels) = spec.levels
        && let Err(e) = check_design_size("seat.design.levels", levels as f64, 1)
    {
        problems.push(e);
        return Err(problems);
    }
    let mut ranges = Vec::new();
    let mut grid_levels: Vec<Vec<f64>> = Vec::new();
    for (name, v) in &spec.variables {
        if let Some((levels, range)) = variable_range(spec, name, v, &mut problems) {
            grid_levels.push(levels);
            ranges.push(range);
        }
    }
    let mut design = SeatDesign {
        kind: spec.kind.clone(),
        pairing: spec.pairing,
        seed: spec.seed,
        variables: spec.variables.keys().cloned().collect(),
        ranges: ranges.clone(),
        sample_points: None,
        levels: spec.levels,
        trajectories: spec.trajectories,
        base_points: spec.base_points,
        points: vec![],
    };
    match spec.kind.as_str() {
        "latin_hypercube" | "sobol" => match spec.points {
            Some(n) if n >= 1 => design.sample_points = Some(n),
            _ => problems.push(format!("seat.design.points: a {} design needs points ≥ 1", spec.kind)),
        },
        "saltelli" if spec.base_points.is_none() => {
            problems.push("seat.design.base_points: a saltelli design needs base_points (a power of two ≥ 16)".into())
        }
        "morris" if spec.levels.is_none() => design.levels = Some(4),
        _ => {}
    }
    if problems.is_empty()
        && let Err(e) = check_design_size("seat.design", design_point_count(&design, &grid_levels), ranges.len())
    {
        problems.push(e);
    }
    if !problems.is_empty() {
        return Err(problems);
    }
    let values: Vec<Vec<f64>> = if grid {
        grid_levels.iter().fold(vec![vec![]], |acc, levels| {
            acc.iter().flat_map(|row| levels.iter().map(move |x| [row.clone(), vec![*x]].concat())).collect()
        })
    } else {
        match design.unit_points() {
            Ok(unit) => unit.iter().map(|u| u.iter().zip(&ranges).map(|(u, r)| r.value(*u)).collect()).collect(),
            Err(e) => return Err(vec![format!("seat.design: {e}")]),
        }
    };
    design.points = values
        .into_iter()
        .enumerate()
        .map(|(index, row)| SeatDesignPoint { index, values: design.variables.iter().cloned().zip(row).collect() })
        .collect();
    Ok(design)
}

/// How many points a validated design of this kind expands to (`grid_levels`: each variable's grid
/// levels), counted in `f64` so that a 10¹⁰-point grid is refused, not built.
fn design_point_count(design: &SeatDesign, grid_levels: &[Vec<f64>]) -> f64 {
    let d = design.variables.len() as f64;
    match design.kind.as_str() {
        "grid" => crate::input::limits::product(grid_levels.iter().map(Vec::len)),
        "latin_hypercube" | "sobol" => design.sample_points.unwrap_or(0) as f64,
        "morris" => design.trajectories.unwrap_or(10) as f64 * (d + 1.0),
        "saltelli" => design.base_points.unwrap_or(0) as f64 * (d + 2.0),
        _ => 0.0,
    }
}

/// `key` = `points` design points of `dims` variables must stay within `MAX_DESIGN_POINTS`.
fn check_design_size(key: &str, points: f64, dims: usize) -> Result<(), String> {
    let limit = crate::input::limits::MAX_DESIGN_POINTS;
    crate::input::limits::check_count(key, points, limit, "design points", 8.0 * dims as f64 + 64.0)
}

/// One variable of `[seat.design.variables]`: its grid levels (explicit values, or `levels` evenly
/// spaced over its range) and the range its unit interval maps onto; none where the variable is
/// unknown or gives neither values nor a range.
fn variable_range(
    spec: &DesignSpec,
    name: &str,
    v: &VariableSpec,
    problems: &mut Vec<String>,
) -> Option<(Vec<f64>, UnitRange)> {
    let key = format!("seat.design.variables.{name}");
    if let Err(e) = check_design_name(name) {
        problems.push(format!("{key}: {e}"));
        return None;
    }
    let log = match v.scale.as_deref() {
        None | Some("linear") => false,
        Some("log") => true,
        Some(other) => {
            problems.push(format!("{key}.scale = \"{other}\" is not valid; valid: linear, log"));
            false
        }
    };
    if let Some(values) = &v.values {
        if spec.kind != "grid" {
            problems.push(format!("{key}.values: explicit values are for a grid; give min and max"));
        }
        if values.is_empty() {
            problems.push(format!("{key}.values is empty"));
        }
        problems.extend(values.iter().filter_map(|x| check_design_value(&format!("{key}.values"), name, *x).err()));
        let range = UnitRange {
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            log,
        };
        return Some((values.clone(), range));
    }
    let (Some(a), Some(b)) = (v.min, v.max) else {
        problems.push(format!("{key}: give min and max (or values, for a grid)"));
        return None;
    };
    for (which, x) in [("min", a), ("max", b)] {
        if let Err(e) = check_design_value(&format!("{key}.{which}"), name, x) {
            problems.push(e);
        }
    }
    if a >= b {
        problems.push(format!("{key}: min = {a} must be below max = {b}"));
    }
    if log && a <= 0.0 {
        problems.push(format!("{key}: a log scale needs min > 0"));
    }
    let range = UnitRange { min: a, max: b, log };
    let levels = spec.levels.unwrap_or(3).max(2);
    Some(((0..levels).map(|i| range.value(i as f64 / (levels - 1) as f64)).collect(), range))
}

/// What a design variable's name addresses: a seat variable (`buttock_stiffness_n_per_m`), a subject
/// measure (`subject.stature_m`, `subject.mass_kg`, `subject.sitting_height_m`), or any model parameter
/// by its name (`gain.neck.pitch.kp`, `his.pitch`, `integral_rate_per_s`,
/// `feature.muscle_tension.gain_factor`; see `model::parameters`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DesignTarget {
    Seat,
    Subject,
    Model,
}

/// Which kind of variable `name` is, or why it is none.
pub fn check_design_name(name: &str) -> Result<DesignTarget, String> {
    if seat_variable(name).is_ok() {
        return Ok(DesignTarget::Seat);
    }
    if let Some(measure) = name.strip_prefix("subject.") {
        let value = crate::model::Subject::MEASURES.iter().find(|m| m.0 == measure).map_or(f64::NAN, |m| m.1);
        return crate::model::Subject::check_measure(name, measure, value).map(|_| DesignTarget::Subject);
    }
    if name.contains('.') || name == "integral_rate_per_s" {
        return crate::model::parameters::check_name(name).map(|_| DesignTarget::Model);
    }
    Err(format!(
        "{}; or subject.stature_m|mass_kg|sitting_height_m, or a model parameter (gain.<dof>.kp|kd, his.pitch|roll|yaw, integral_rate_per_s, feature.<feature>.<parameter>)",
        seat_variable(name).err().unwrap_or_default()
    ))
}

/// Checks a design value of the variable `name`, as a file giving it directly would be checked.
fn check_design_value(key: &str, name: &str, x: f64) -> Result<(), String> {
    match check_design_name(name)? {
        DesignTarget::Seat => seat_variable(name)?.check(key, x),
        DesignTarget::Subject => crate::model::Subject::check_measure(key, &name["subject.".len()..], x),
        DesignTarget::Model => crate::model::parameters::check(key, name, x),
    }
}

/// Validates `[seat.values]` (fixed values for every variant).
pub fn fixed_values(values: &BTreeMap<String, f64>) -> Result<Vec<(String, f64)>, Vec<String>> {
    let mut problems = Vec::new();
    for (name, x) in values {
        let key = format!("seat.values.{name}");
        if let Err(e) = seat_variable(name).map_err(|e| format!("{key}: {e}")).and_then(|v| v.check(&key, *x)) {
            problems.push(e);
        }
    }
    if problems.is_empty() { Ok(values.iter().map(|(k, v)| (k.clone(), *v)).collect()) } else { Err(problems) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(kind: &str, vars: &[(&str, VariableSpec)]) -> DesignSpec {
        DesignSpec {
            kind: kind.into(),
            points: Some(8),
            levels: None,
            trajectories: Some(3),
            base_points: Some(16),
            seed: 1,
            pairing: Pairing::Crossed,
            salib_problem: None,
            variables: vars.iter().map(|(k, v)| (k.to_string(), v.clone())).collect(),
        }
    }

    fn range(min: f64, max: f64) -> VariableSpec {
        VariableSpec { min: Some(min), max: Some(max), scale: None, values: None }
    }

    #[test]
    fn a_grid_is_every_combination_and_maps_log_ranges() {
        let mut log = range(1e4, 1e5);
        log.scale = Some("log".into());
        let d = expand_design(&spec(
            "grid",
            &[
                ("buttock_stiffness_n_per_m", log),
                (
                    "backrest_angle_deg",
                    VariableSpec { values: Some(vec![5.0, 20.0]), min: None, max: None, scale: None },
                ),
            ],
        ))
        .unwrap();
        assert_eq!(d.points.len(), 6);
        // Variables are in name order: backrest_angle_deg first.
        assert_eq!(d.points[0].values[0], ("backrest_angle_deg".into(), 5.0));
        let k: Vec<f64> = d.points.iter().take(3).map(|p| p.values[1].1).collect();
        assert!((k[1] - 10f64.powf(4.5)).abs() < 1e-6 * k[1], "{k:?}");
    }

    #[test]
    fn latin_hypercube_has_one_point_per_stratum() {
        let d = expand_design(&spec("latin_hypercube", &[("seat_pan_angle_deg", range(0.0, 10.0))])).unwrap();
        let mut strata: Vec<usize> = d.points.iter().map(|p| (p.values[0].1 / 10.0 * 8.0) as usize).collect();
        strata.sort();
        assert_eq!(strata, (0..8).collect::<Vec<_>>());
    }

    #[test]
    fn sampled_designs_have_the_sizes_of_their_kind() {
        let vars = [("seat_pan_angle_deg", range(0.0, 10.0)), ("backrest_angle_deg", range(5.0, 25.0))];
        assert_eq!(expand_design(&spec("morris", &vars)).unwrap().points.len(), 3 * 3);
        assert_eq!(expand_design(&spec("saltelli", &vars)).unwrap().points.len(), 16 * 4);
        assert_eq!(expand_design(&spec("sobol", &vars)).unwrap().points.len(), 8);
    }

    #[test]
    fn every_problem_is_named() {
        let mut bad = range(5.0, 1.0);
        bad.scale = Some("cubic".into());
        let err = expand_design(&spec(
            "lattice",
            &[
                ("cushion_colour", range(0.0, 1.0)),
                ("backrest_angle_deg", range(50.0, 60.0)),
                ("seat_pan_angle_deg", bad),
            ],
        ))
        .unwrap_err()
        .join("\n");
        for needle in [
            "seat.design.kind = \"lattice\" is not valid; valid: grid, latin_hypercube",
            "seat.design.variables.cushion_colour: \"cushion_colour\" is not a seat design variable; valid: buttock_stiffness_n_per_m",
            "seat.design.variables.backrest_angle_deg.min = 50 is outside the plausible range 0–45",
            "seat.design.variables.seat_pan_angle_deg.scale = \"cubic\" is not valid",
            "seat.design.variables.seat_pan_angle_deg: min = 5 must be below max = 1",
        ] {
            assert!(err.contains(needle), "missing {needle:?} in\n{err}");
        }
    }
}
