//! The withheld-effect benchmark (`ridesweep gapbench BENCH.toml`): cases whose truth is made by the
//! time-domain solver over a small population with an effect withheld from the base model (or
//! nothing, or something outside the library), each diagnosed by `diagnose` with its truth sealed,
//! then unsealed and scored. A case already scored in OUT (`case_score.json`) is not run again.

pub mod cases;
pub mod effects;
pub mod score;
pub mod spec;
pub mod truth;
pub mod truth_start;

use score::{CaseScore, Scores};
use spec::Bench;
use std::path::Path;
use std::time::Instant;

/// Which of a benchmark's cases a run takes, and whether it diagnoses those not yet scored.
#[derive(Clone, Copy, Debug, Default)]
pub struct Selection<'a> {
    /// Only the cases whose id contains this text.
    pub only: Option<&'a str>,
    /// Diagnose only shard I of N: the cases whose place k (from 0) has k mod N = I − 1, so that
    /// each shard has a mix of families. Shards write into the same OUT, each its own cases.
    pub shard: Option<crate::sweep::job::Shard>,
    /// Score only the cases already scored in OUT (a run in progress or stopped), diagnosing none.
    pub score_only: bool,
}

/// Diagnoses every selected case of the run's shard not yet scored in `out`, then writes into `out`
/// the scores of every selected case scored there (by this run or any other, so that the last shard
/// to end writes the whole benchmark's).
pub fn run_bench(bench: &Bench, out: &Path, selection: Selection, log: &mut dyn FnMut(&str)) -> anyhow::Result<Scores> {
    let started = Instant::now();
    std::fs::create_dir_all(out).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", out.display()))?;
    let all = cases::cases(bench);
    let selected: Vec<(usize, &cases::Case)> =
        all.iter().enumerate().filter(|(_, c)| selection.only.is_none_or(|o| c.id.contains(o))).collect();
    let ours = |k: usize| selection.shard.is_none_or(|s| in_shard(k, s));
    if !selection.score_only {
        for &(_, case) in selected.iter().filter(|(k, _)| ours(*k)) {
            if scored_case(out, case).is_none() {
                run_case(bench, case, &out.join("cases").join(&case.id), log)?;
            }
        }
    }
    let mut scored: Vec<CaseScore> = Vec::new();
    for &(k, case) in &selected {
        let Some(mut s) = scored_case(out, case) else { continue };
        // A case diagnosed by this run, or any scored case where only scoring: the truth-started label.
        if selection.score_only || ours(k) {
            truth_start::label(&mut s, &out.join("cases").join(&case.id), log)?;
        }
        scored.push(s);
    }
    let scores = score::scores(&scored, selected.len(), started.elapsed().as_secs_f64());
    write_outputs(bench, &scored, &scores, out)?;
    Ok(scores)
}

/// Whether the case at place `k` (from 0) is shard `s`'s: every N-th case from the I-th.
fn in_shard(k: usize, s: crate::sweep::job::Shard) -> bool {
    k % s.count == s.index - 1
}

/// The case's score if a run has written it into `out`.
fn scored_case(out: &Path, case: &cases::Case) -> Option<CaseScore> {
    let text = std::fs::read_to_string(out.join("cases").join(&case.id).join("case_score.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// Measures the case into `dir`, diagnoses it with its truth sealed, then unseals and scores it
/// (`case_score.json`).
fn run_case(bench: &Bench, case: &cases::Case, dir: &Path, log: &mut dyn FnMut(&str)) -> anyhow::Result<()> {
    let started = Instant::now();
    let path = match cases::write_case(bench, case, dir, log)? {
        cases::Measurement::Measured(path) => path,
        cases::Measurement::Unstable(reason) => {
            let s = score::not_measured(case, reason, started.elapsed().as_secs_f64());
            log(&format!(
                "{} ({}, {}): not measured: {}",
                s.case,
                s.family,
                s.truth,
                s.not_measured.as_deref().unwrap_or("")
            ));
            return write_case_score(dir, &s);
        }
    };
    let text = std::fs::read_to_string(&path)?;
    let plan = crate::diagnose::spec::parse_diagnosis(&path.display().to_string(), &text)?;
    let d =
        crate::diagnose::diagnose(&plan, &dir.join("diagnosis"), crate::solver::backend::Backend::Cpu, &mut |_| {})?;
    let truth = cases::unseal(dir)?;
    let case = cases::Case { truth, ..case.clone() };
    let mut s = score::score_case(&case, &d);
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
    write_case_score(dir, &s)?;
    truth_start::label(&mut s, dir, log)
}

pub(crate) fn write_case_score(dir: &Path, s: &CaseScore) -> anyhow::Result<()> {
    crate::output::atomic::write_atomically(&dir.join("case_score.json"), serde_json::to_string_pretty(s)?.as_bytes())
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
            ("detectable_from_truth", col(&|c| c.detectable_from_truth.map_or("n/a".into(), |d| d.to_string()))),
            ("closure", num(&|c| c.closure)),
            ("oracle_closure", num(&|c| c.oracle_closure)),
            ("parameters_covered", num(&|c| c.covered as f64)),
            ("parameters_coverable", num(&|c| c.coverable as f64)),
            ("wall_s", num(&|c| c.wall_s)),
            ("evaluations", num(&|c| c.evaluations as f64)),
            ("not_measured", col(&|c| c.not_measured.clone().unwrap_or_default())),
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
    let apart = [
        ("Not detectable in training (scored apart)", &s.not_detectable_in_training),
        (
            "Detectable only from the truth's parameters (the diagnosis's own refit stopped short; scored)",
            &s.detectable_only_from_truth,
        ),
        ("Not measured (in no score)", &s.not_measured),
    ];
    for (title, list) in apart.into_iter().filter(|(_, l)| !l.is_empty()) {
        md.push_str(&format!("\n{title}:\n\n"));
        for c in list {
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

#[cfg(test)]
mod tests {
    use crate::sweep::job::Shard;

    /// N shards take every case exactly once, N-th by N-th, their sizes within one of each other.
    #[test]
    fn shards_partition_the_cases() {
        for count in 1..=7 {
            let sizes: Vec<usize> = (1..=count)
                .map(|index| (0..69).filter(|&k| super::in_shard(k, Shard { index, count })).count())
                .collect();
            assert_eq!(sizes.iter().sum::<usize>(), 69);
            assert!(sizes.iter().max().unwrap() - sizes.iter().min().unwrap() <= 1, "{sizes:?}");
            for k in 0..69 {
                let owners = (1..=count).filter(|&index| super::in_shard(k, Shard { index, count })).count();
                assert_eq!(owners, 1, "case {k} of {count} shards");
            }
        }
    }
}
