//! The diagnosis's files: `diagnosis.json`, `gap_map.parquet` (long form, base and best candidate),
//! `candidates.parquet`, `report.md` in plain words, and the plots (the gap map as a channel × band
//! heatmap before and after; measured against base and best on the held-out conditions).

use super::candidates::Candidate;
use super::fit::ModelFit;
use super::gapmap::{self, MapRow};
use super::spec::DiagnosisPlan;
use super::{Diagnosis, Fits, points_of};
use crate::output::atomic::write_atomically;
use crate::output::parquet::{ColumnData, write_parquet};
use crate::plot::{Chart, Layer, PALETTE};
use std::path::Path;

/// The fits of the named candidate (or pair).
pub fn fits_of<'a>(fits: &'a Fits, name: &str) -> Option<&'a [ModelFit]> {
    entry_of(fits, name).map(|(_, f)| f.as_slice())
}

/// The name of a candidate or of a pair (`a + b`).
pub fn name_of(candidates: &[Candidate]) -> String {
    candidates.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(" + ")
}

/// The candidate (or pair) `name`'s members and fits on every fold.
pub fn entry_of<'a>(fits: &'a Fits, name: &str) -> Option<&'a (Vec<Candidate>, Vec<ModelFit>)> {
    fits.candidates.iter().find(|(cs, _)| name_of(cs) == name)
}

/// The verdict and its figures in a few sentences.
pub fn summary(d: &Diagnosis) -> Vec<String> {
    let mut out = Vec::new();
    let verdict = match d.verdict.as_str() {
        "no_gap" => "No gap: the base model fits the training and the held-out data within the noise, and no candidate improves the held-out prediction significantly.".to_string(),
        "unexplained" => "Unexplained gap: the base model misses the data, and no candidate effect closes the miss on the held-out conditions; the gap map says where it lies.".to_string(),
        v => {
            let best = &d.candidates[0];
            format!(
                "{}: adding {} raises the held-out log-likelihood by {:.1} nats (95 % interval {:.1}–{:.1}); the held-out error falls ×{:.2} (G₀ {:.2} → G₁ {:.2}), closing {:.0} % of the gap above the noise floor (95 % interval {:.0}–{:.0} %).",
                if v == "explained" { "Explained" } else { "Partially explained" },
                best.name,
                best.heldout_gain_nats,
                best.heldout_gain_ci[0],
                best.heldout_gain_ci[1],
                best.overall.error_ratio,
                best.overall.g_base,
                best.overall.g_candidate,
                100.0 * best.overall.closure,
                100.0 * best.closure_ci[0],
                100.0 * best.closure_ci[1]
            )
        }
    };
    out.push(verdict);
    let pinned: Vec<String> = d
        .candidates
        .first()
        .filter(|_| d.verdict == "partially_explained")
        .map(|best| best.parameters.iter().filter(|p| p.pinned).map(|p| format!("{} = {}", p.name, p.value)).collect())
        .unwrap_or_default();
    if !pinned.is_empty() {
        out.push(format!(
            "Only partially: {} ran to the edge of the valid range, so the effect is the library's nearest stand-in for something it cannot be.",
            pinned.join(", ")
        ));
    }
    for t in &d.ties {
        out.push(format!(
            "{} and {} cannot be told apart on these data (held-out gains differ by {:.1} ± {:.1} nats); {} would separate them.",
            t.a, t.b, t.gain_difference_nats, t.difference_sd, t.separating_condition
        ));
    }
    if let Some(m) = d.largest_misses.first() {
        out.push(format!("The base model's largest miss: {m}."));
    }
    out
}

/// Writes every output of the diagnosis.
pub fn write(plan: &DiagnosisPlan, d: &Diagnosis, fits: &Fits, out_dir: &Path) -> anyhow::Result<()> {
    write_atomically(&out_dir.join("diagnosis.json"), serde_json::to_string_pretty(d)?.as_bytes())?;
    let best_name = d.candidates.first().map(|c| c.name.clone());
    let best = best_name.as_deref().and_then(|n| fits_of(fits, n));
    let mut map = gapmap::rows(plan, "base", &fits.base);
    let mut signatures = gapmap::signatures(plan, "base", &fits.base);
    if let (Some(name), Some(best)) = (&best_name, best) {
        map.extend(gapmap::rows(plan, name, best));
        signatures.extend(gapmap::signatures(plan, name, best));
    }
    write_map(&out_dir.join("gap_map.parquet"), &map)?;
    write_candidates(&out_dir.join("candidates.parquet"), d)?;
    heatmap(&map, "base", &out_dir.join("gap_map_base.svg"))?;
    if let Some(name) = &best_name {
        heatmap(&map, name, &out_dir.join("gap_map_best.svg"))?;
    }
    heldout_plot(plan, fits, best_name.as_deref().zip(best), &out_dir.join("heldout.svg"))?;
    write_atomically(&out_dir.join("report.md"), markdown(plan, d, &signatures).as_bytes())?;
    Ok(())
}

fn write_map(path: &Path, rows: &[MapRow]) -> anyhow::Result<()> {
    let s = |f: &dyn Fn(&MapRow) -> String| ColumnData::Str(rows.iter().map(f).collect());
    let x = |f: &dyn Fn(&MapRow) -> f64| ColumnData::F64(rows.iter().map(f).collect());
    write_parquet(
        path,
        vec![
            ("model", s(&|r| r.model.clone())),
            ("fold", s(&|r| r.fold.clone())),
            ("role", s(&|r| r.role.to_string())),
            ("condition_id", s(&|r| r.condition_id.clone())),
            ("input_axis", s(&|r| r.input_axis.clone())),
            ("sensor", s(&|r| r.sensor.clone())),
            ("quantity", s(&|r| r.quantity.clone())),
            ("output_axis", s(&|r| r.output_axis.clone())),
            ("band_lo_hz", x(&|r| r.band_lo_hz)),
            ("band_centre_hz", x(&|r| r.band_centre_hz)),
            ("band_hi_hz", x(&|r| r.band_hi_hz)),
            ("points", ColumnData::U64(rows.iter().map(|r| r.points as u64).collect())),
            ("measured_mean", x(&|r| r.measured_mean)),
            ("simulated_mean", x(&|r| r.simulated_mean)),
            ("error_pct", x(&|r| r.error_pct)),
            ("z_mean", x(&|r| r.z_mean)),
            ("implausibility", x(&|r| r.implausibility)),
            ("max_abs_z", x(&|r| r.max_abs_z)),
            ("structural", s(&|r| r.structural.to_string())),
        ],
    )
}

fn write_candidates(path: &Path, d: &Diagnosis) -> anyhow::Result<()> {
    let c = &d.candidates;
    let x = |f: &dyn Fn(&super::CandidateScore) -> f64| ColumnData::F64(c.iter().map(f).collect());
    write_parquet(
        path,
        vec![
            ("rank", ColumnData::U64(c.iter().map(|s| s.rank as u64).collect())),
            ("candidate", ColumnData::Str(c.iter().map(|s| s.name.clone()).collect())),
            ("evaluation", ColumnData::Str(c.iter().map(|s| s.evaluation.clone()).collect())),
            ("heldout_gain_nats", x(&|s| s.heldout_gain_nats)),
            ("heldout_gain_lo", x(&|s| s.heldout_gain_ci[0])),
            ("heldout_gain_hi", x(&|s| s.heldout_gain_ci[1])),
            ("heldout_gain_lo_simultaneous", x(&|s| s.heldout_gain_lower_simultaneous)),
            ("delta_bic", x(&|s| s.delta_bic)),
            ("lrt_statistic", x(&|s| s.lrt_statistic)),
            ("lrt_p", x(&|s| s.lrt_p)),
            ("added_parameters", ColumnData::U64(c.iter().map(|s| s.added_parameters as u64).collect())),
            ("g_base", x(&|s| s.overall.g_base)),
            ("g_candidate", x(&|s| s.overall.g_candidate)),
            ("error_ratio", x(&|s| s.overall.error_ratio)),
            ("closure", x(&|s| s.overall.closure)),
            ("closure_lo", x(&|s| s.closure_ci[0])),
            ("closure_hi", x(&|s| s.closure_ci[1])),
            ("supported_in_training", ColumnData::Str(c.iter().map(|s| s.supported_in_training.to_string()).collect())),
            ("accepted", ColumnData::Str(c.iter().map(|s| s.accepted.to_string()).collect())),
            (
                "at_bound",
                ColumnData::Str(c.iter().map(|s| s.parameters.iter().any(|p| p.at_bound).to_string()).collect()),
            ),
            ("ties", ColumnData::Str(c.iter().map(|s| s.ties.join(" ")).collect())),
            (
                "parameters_json",
                ColumnData::Str(c.iter().map(|s| serde_json::to_string(&s.parameters).unwrap_or_default()).collect()),
            ),
            ("evaluations", ColumnData::U64(c.iter().map(|s| s.evaluations as u64).collect())),
        ],
    )
}

/// The map of one model as a heatmap: channel (condition, sensor, quantity, axis) against band, each
/// cell coloured by its signed standardised residual.
fn heatmap(map: &[MapRow], model: &str, path: &Path) -> anyhow::Result<()> {
    let rows: Vec<&MapRow> = map.iter().filter(|r| r.model == model).collect();
    let mut channels: Vec<String> = Vec::new();
    for r in &rows {
        let ch = format!("{} {} {} {}", r.condition_id, r.sensor, r.quantity, r.output_axis);
        if !channels.contains(&ch) {
            channels.push(ch);
        }
    }
    let mut chart = Chart::new(
        &format!("Gap map, {model}: z̄ of log gain per band (blue low, red high; rows: {})", channels.join(" | ")),
        "band centre (Hz)",
        "channel (row)",
    );
    chart.x_log = true;
    let points = rows
        .iter()
        .map(|r| {
            let ch = format!("{} {} {} {}", r.condition_id, r.sensor, r.quantity, r.output_axis);
            (r.band_centre_hz, channels.iter().position(|c| *c == ch).unwrap_or(0) as f64)
        })
        .collect();
    chart.layers.push(Layer::Scatter {
        points,
        values: Some(rows.iter().map(|r| r.z_mean.clamp(-10.0, 10.0)).collect()),
        colour: PALETTE[0].into(),
        label: "z̄ (clamped to ±10)".into(),
    });
    chart.write(path)
}

/// Measured (± spread) against the base and the best candidate on the held-out conditions.
fn heldout_plot(
    plan: &DiagnosisPlan,
    fits: &Fits,
    best: Option<(&str, &[ModelFit])>,
    path: &Path,
) -> anyhow::Result<()> {
    let mut chart = Chart::new(
        "Held-out conditions: measured (band: ± σ) against the base model and the best candidate",
        "point (held-out condition, channel, frequency)",
        "gain",
    );
    let (mut x, mut m, mut lo, mut hi, mut b, mut c) = (vec![], vec![], vec![], vec![], vec![], vec![]);
    for (f, fold) in plan.folds.iter().enumerate() {
        for &k in &fold.test {
            for (i, p) in points_of(plan, k).into_iter().enumerate() {
                x.push(x.len() as f64);
                m.push(p.value);
                lo.push(p.value - p.spread);
                hi.push(p.value + p.spread);
                b.push(fits.base[f].values[k][i]);
                c.push(best.map_or(f64::NAN, |(_, fs)| fs[f].values[k][i]));
            }
        }
    }
    chart.layers.push(Layer::Band {
        x: x.clone(),
        lower: lo,
        upper: hi,
        colour: PALETTE[0].into(),
        label: "measured ± σ".into(),
    });
    let line = |v: &[f64], colour: &str, label: &str, dashed: bool| Layer::Line {
        points: x.iter().copied().zip(v.iter().copied()).filter(|p| p.1.is_finite()).collect(),
        colour: colour.into(),
        label: label.into(),
        dashed,
    };
    chart.layers.push(line(&m, PALETTE[0], "measured", false));
    chart.layers.push(line(&b, PALETTE[1], "base model", true));
    if let Some((name, _)) = best {
        chart.layers.push(line(&c, PALETTE[2], name, false));
    }
    chart.write(path)
}

/// A parameter's profile interval as the report prints it: an open side, which the profile does not
/// close before the range's bound, with a round bracket.
fn interval_text(p: &super::FittedParameter) -> String {
    let Some([lo, hi]) = p.interval_90 else { return "—".into() };
    let (l, r) = (if p.interval_open[0] { "(" } else { "[" }, if p.interval_open[1] { ")" } else { "]" });
    format!("{l}{lo:.4}, {hi:.4}{r}")
}

/// Where a diagnosis's cost went, one line: each phase's evaluations and seconds.
pub fn phases_line(cost: &super::Cost) -> String {
    let parts: Vec<String> = cost
        .phases
        .iter()
        .filter(|p| p.model_evaluations > 0 || p.wall_s >= 0.05)
        .map(|p| format!("{} {} evaluations, {:.1} s", p.name, p.model_evaluations, p.wall_s))
        .collect();
    format!("Where it went: {}.\n\n", parts.join("; "))
}

fn markdown(plan: &DiagnosisPlan, d: &Diagnosis, signatures: &[gapmap::Signature]) -> String {
    let mut md = format!("# Gap diagnosis `{}`\n\n**Verdict: `{}`**", d.name, d.verdict);
    if let Some(e) = &d.effect {
        md.push_str(&format!(" — `{e}`"));
    }
    md.push_str("\n\n");
    for s in &d.summary {
        md.push_str(&format!("{s}\n\n"));
    }
    md.push_str(&format!(
        "Noise model: each point's σ of log gain is √((spread/√{})² + {}²)/value-relative (measured spread over √subjects, and a model-discrepancy term). Folds: {}. Cost: {} model evaluations in {} fits, {:.1} s.\n\n",
        plan.settings.subjects,
        plan.settings.discrepancy,
        d.folds.iter().map(|f| format!("{} (held out: {})", f.name, f.test.iter().map(|&c| plan.calibration.conditions[c].id.clone()).collect::<Vec<_>>().join(", "))).collect::<Vec<_>>().join("; "),
        d.cost.model_evaluations,
        d.cost.fits,
        d.cost.wall_s
    ));
    md.push_str(&phases_line(&d.cost));
    md.push_str("## Where the base model misses\n\n");
    md.push_str(&format!(
        "Base fit: χ² {:.1} on {} training points (p = {:.3}), {:.1} on {} held-out points (p = {:.3}).\n\n",
        d.base.train_chi2,
        d.base.train_points,
        d.base.p_fit_train,
        d.base.heldout_chi2,
        d.base.heldout_points,
        d.base.p_fit_heldout
    ));
    for m in &d.largest_misses {
        md.push_str(&format!("- {m}\n"));
    }
    md.push('\n');
    for s in signatures.iter().filter(|s| s.model == "base").take(12) {
        md.push_str(&format!("- {}\n", s.words));
    }
    md.push_str("\n## How each condition was evaluated\n\n| condition | evaluation | why |\n|---|---|---|\n");
    for c in &d.conditions {
        md.push_str(&format!("| {} | {:?} | {} |\n", c.condition_id, c.evaluation, c.reason));
    }
    md.push_str(&candidates_markdown(d));
    md.push_str(&test_calibration_markdown(d));
    md.push_str("\nFiles: `diagnosis.json`, `gap_map.parquet`, `candidates.parquet`, `gap_map_base.svg`, `gap_map_best.svg`, `heldout.svg`.\n");
    md
}

/// The bootstrap's reading of the training tests, where it was asked for.
fn test_calibration_markdown(d: &Diagnosis) -> String {
    let Some(t) = &d.test_calibration else { return String::new() };
    let mut md = format!(
        "\n## The tests, calibrated by a parametric bootstrap ({} replicates of the design from the base fit, time-domain solver, {:.0} s)\n\n| test | statistic | p (table) | p (bootstrap) | table's type-I error at 0.01 |\n|---|---|---|---|---|\n",
        t.replicates, t.wall_s
    );
    md.push_str(&format!(
        "| base fit, training χ² | {:.1} | {:.2e} | {:.3} | {:.3} |\n| base fit, held-out χ² | {:.1} | {:.2e} | {:.3} | {:.3} |\n",
        t.base_train_chi2,
        t.p_fit_train_asymptotic,
        t.p_fit_train_bootstrap,
        t.fit_train_type_i_error_asymptotic,
        t.base_heldout_chi2,
        t.p_fit_heldout_asymptotic,
        t.p_fit_heldout_bootstrap,
        t.fit_heldout_type_i_error_asymptotic
    ));
    if let Some(c) = &t.candidate {
        md.push_str(&format!(
            "| `{c}`, likelihood ratio (bootstrap critical value at 0.01: {:.1}) | {:.1} | {:.2e} | {:.3} | {:.3} |\n",
            t.lrt_critical_99, t.lrt_statistic, t.lrt_p_asymptotic, t.lrt_p_bootstrap, t.lrt_type_i_error_asymptotic
        ));
    }
    md
}

/// The candidates' table, and the best candidate's parameters and per-channel closure.
fn candidates_markdown(d: &Diagnosis) -> String {
    let mut md = String::new();
    md.push_str("\n## Candidates (those the training data support first, each group ranked by held-out log-likelihood gain)\n\n| rank | candidate | evaluation | held-out gain (nats, 95 %) | ΔBIC | LRT p | supported in training | G₀/G₁ | closure (95 %) | accepted | notes |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for s in &d.candidates {
        md.push_str(&format!(
            "| {} | {} | {} | {:.1} ({:.1}–{:.1}) | {:.1} | {:.2e} | {} | {:.2} | {:.2} ({:.2}–{:.2}) | {} | {} |\n",
            s.rank,
            s.name,
            s.evaluation,
            s.heldout_gain_nats,
            s.heldout_gain_ci[0],
            s.heldout_gain_ci[1],
            s.delta_bic,
            s.lrt_p,
            if s.supported_in_training { "yes" } else { "" },
            s.overall.error_ratio,
            s.overall.closure,
            s.closure_ci[0],
            s.closure_ci[1],
            if s.accepted { "yes" } else { "" },
            s.notes.join("; ")
        ));
    }
    if let Some(best) = d.candidates.first() {
        md.push_str(&format!("\n## The best candidate, `{}`\n\n| parameter | value | sd (Laplace) | profile 90 % interval | range | at a bound |\n|---|---|---|---|---|---|\n", best.name));
        for p in &best.parameters {
            md.push_str(&format!(
                "| {} | {:.5} | {:.2e} | {} | {}–{} | {} |\n",
                p.name,
                p.value,
                p.sd,
                interval_text(p),
                p.min,
                p.max,
                if p.at_bound { "yes" } else { "" }
            ));
        }
        md.push_str("\n| channel (held out) | points | G₀ | G₁ | G₀/G₁ | closure |\n|---|---|---|---|---|---|\n");
        for g in &best.per_channel {
            md.push_str(&format!(
                "| {} | {} | {:.2} | {:.2} | {:.2} | {:.2} |\n",
                g.channel, g.points, g.g_base, g.g_candidate, g.error_ratio, g.closure
            ));
        }
    }
    md
}
