//! The withheld-effect benchmark (`ridesweep gapbench BENCH.toml`): cases whose truth is made by the
//! time-domain solver over a small population with an effect withheld from the base model (or
//! nothing, or something outside the library), each diagnosed by `diagnose` with its truth sealed,
//! then unsealed and scored. A case already scored in OUT (`case_score.json`) is not run again.

pub mod cases;
pub mod effects;
pub mod score;
pub mod spec;
pub mod truth;

use score::{CaseScore, Scores};
use spec::Bench;
use std::path::Path;
use std::time::Instant;

/// Which of a benchmark's cases a run takes, and whether it diagnoses those not yet scored.
#[derive(Clone, Copy, Debug, Default)]
pub struct Selection<'a> {
    /// Only the cases whose id contains this text.
    pub only: Option<&'a str>,
    /// Score only the cases already scored in OUT (a run in progress or stopped), diagnosing none.
    pub score_only: bool,
}

/// Runs every selected case not yet scored in `out` and writes the scores of all scored ones there.
pub fn run_bench(bench: &Bench, out: &Path, selection: Selection, log: &mut dyn FnMut(&str)) -> anyhow::Result<Scores> {
    let started = Instant::now();
    std::fs::create_dir_all(out).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", out.display()))?;
    let all = cases::cases(bench);
    let selected: Vec<&cases::Case> = all.iter().filter(|c| selection.only.is_none_or(|o| c.id.contains(o))).collect();
    let mut scored: Vec<CaseScore> = Vec::new();
    for &case in &selected {
        let dir = out.join("cases").join(&case.id);
        let done = dir.join("case_score.json");
        if let Ok(text) = std::fs::read_to_string(&done)
            && let Ok(s) = serde_json::from_str::<CaseScore>(&text)
        {
            scored.push(s);
            continue;
        }
        if selection.score_only {
            continue;
        }
        let path = cases::write_case(bench, case, &dir, log)?;
        let text = std::fs::read_to_string(&path)?;
        let plan = crate::diagnose::spec::parse_diagnosis(&path.display().to_string(), &text)?;
        let d = crate::diagnose::diagnose(
            &plan,
            &dir.join("diagnosis"),
            crate::solver::backend::Backend::Cpu,
            &mut |_| {},
        )?;
        let truth = cases::unseal(&dir)?;
        let case = cases::Case { truth, ..case.clone() };
        let s = score::score_case(&case, &d);
        log(&format!(
            "{} ({}, {}, strength {}, {} held out): verdict {}{}, truth ranked {}, {:.0} s",
            s.case,
            s.family,
            s.truth,
            s.strength,
            s.holdout,
            s.verdict,
            if s.named.is_empty() { String::new() } else { format!(" ({})", s.named) },
            s.rank_of_truth.map_or("-".into(), |r| r.to_string()),
            s.wall_s
        ));
        crate::output::atomic::write_atomically(&done, serde_json::to_string_pretty(&s)?.as_bytes())?;
        scored.push(s);
    }
    let scores = score::scores(&scored, selected.len(), started.elapsed().as_secs_f64());
    write_outputs(bench, &scored, &scores, out)?;
    Ok(scores)
}

fn write_outputs(bench: &Bench, cases: &[CaseScore], s: &Scores, out: &Path) -> anyhow::Result<()> {
    use crate::output::parquet::{ColumnData, write_parquet};
    crate::output::atomic::write_atomically(&out.join("scores.json"), serde_json::to_string_pretty(s)?.as_bytes())?;
    let col = |f: &dyn Fn(&CaseScore) -> String| ColumnData::Str(cases.iter().map(f).collect());
    let num = |f: &dyn Fn(&CaseScore) -> f64| ColumnData::F64(cases.iter().map(f).collect());
    write_parquet(
        &out.join("cases.parquet"),
        vec![
            ("case", col(&|c| c.case.clone())),
            ("family", col(&|c| c.family.clone())),
            ("holdout", col(&|c| c.holdout.clone())),
            ("strength", num(&|c| c.strength)),
            ("noise", num(&|c| c.noise)),
            ("truth", col(&|c| c.truth.clone())),
            ("truth_json", col(&|c| c.truth_parameters_json.clone())),
            ("verdict", col(&|c| c.verdict.clone())),
            ("named", col(&|c| c.named.clone())),
            ("top3", col(&|c| c.top.join(" "))),
            ("rank_of_truth", ColumnData::OptF64(cases.iter().map(|c| c.rank_of_truth.map(|r| r as f64)).collect())),
            ("detectable", col(&|c| c.detectable.map_or("n/a".into(), |d| d.to_string()))),
            ("closure", num(&|c| c.closure)),
            ("oracle_closure", num(&|c| c.oracle_closure)),
            ("parameters_covered", num(&|c| c.covered as f64)),
            ("parameters_coverable", num(&|c| c.coverable as f64)),
            ("wall_s", num(&|c| c.wall_s)),
            ("evaluations", num(&|c| c.evaluations as f64)),
        ],
    )?;
    power_plots(s, out)?;
    crate::output::atomic::write_atomically(&out.join("report.md"), markdown(bench, cases, s).as_bytes())
}

/// Power against effect strength (noise-free cases, `power.svg`) and against sensor noise (at
/// strength 1, `power_noise.svg`, when the benchmark has a noise family).
fn power_plots(s: &Scores, out: &Path) -> anyhow::Result<()> {
    power_plot(&s.power, |p| p.strength, "effect strength", &out.join("power.svg"))?;
    if s.power_noise.iter().any(|p| p.noise > 0.0) {
        power_plot(&s.power_noise, |p| p.noise, "sensor noise r.m.s. / signal r.m.s.", &out.join("power_noise.svg"))?;
    }
    Ok(())
}

fn power_plot(
    points: &[score::PowerPoint],
    x: impl Fn(&score::PowerPoint) -> f64,
    x_label: &str,
    path: &Path,
) -> anyhow::Result<()> {
    use crate::plot::{Chart, Layer, PALETTE};
    let mut chart = Chart::new(&format!("Power: against {x_label} (single-effect cases)"), x_label, "share");
    let line = |pts: Vec<(f64, f64)>, c: &str, l: &str| Layer::Line {
        points: pts,
        colour: c.into(),
        label: l.into(),
        dashed: false,
    };
    chart.layers.push(line(
        points.iter().map(|p| (x(p), p.detectable.value)).collect(),
        PALETTE[0],
        "detectable in training",
    ));
    chart.layers.push(line(points.iter().map(|p| (x(p), p.top1.value)).collect(), PALETTE[1], "top-1"));
    chart.layers.push(line(points.iter().map(|p| (x(p), p.median_closure)).collect(), PALETTE[2], "median closure"));
    chart.write(path)
}

fn markdown(bench: &Bench, cases: &[CaseScore], s: &Scores) -> String {
    let mut md = format!("# Withheld-effect benchmark `{}`\n\n", bench.spec.name);
    for l in score::headline(s) {
        md.push_str(&format!("- {l}\n"));
    }
    md.push_str(
        "\n## Confusion (truth → top-1, detectable single-effect cases)\n\n| truth | top-1 (count) |\n|---|---|\n",
    );
    for (t, row) in &s.confusion {
        md.push_str(&format!(
            "| {t} | {} |\n",
            row.iter().map(|(k, v)| format!("{k} ({v})")).collect::<Vec<_>>().join(", ")
        ));
    }
    md.push_str("\n## Power\n\n| strength | sensor noise | cases | detectable | top-1 | median closure |\n|---|---|---|---|---|---|\n");
    let noisy = s.power_noise.iter().filter(|p| p.noise > 0.0);
    for p in s.power.iter().chain(noisy) {
        md.push_str(&format!(
            "| {} | {} | {} | {:.2} ({}/{}) | {:.2} ({}/{}) | {:.2} |\n",
            p.strength,
            p.noise,
            p.cases,
            p.detectable.value,
            p.detectable.successes,
            p.detectable.n,
            p.top1.value,
            p.top1.successes,
            p.top1.n,
            p.median_closure
        ));
    }
    if !s.not_detectable_in_training.is_empty() {
        md.push_str("\nNot detectable in training (scored apart):\n\n");
        for c in &s.not_detectable_in_training {
            md.push_str(&format!("- {c}\n"));
        }
    }
    md.push_str("\n## Cases\n\n| case | family | truth | strength | noise | held out | verdict | named | top 3 | rank | closure | oracle | s |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for c in cases {
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.2} | {:.2} | {:.0} |\n",
            c.case,
            c.family,
            c.truth,
            c.strength,
            c.noise,
            c.holdout,
            c.verdict,
            c.named,
            c.top.join(", "),
            c.rank_of_truth.map_or("-".into(), |r| r.to_string()),
            c.closure,
            c.oracle_closure,
            c.wall_s
        ));
    }
    md
}
