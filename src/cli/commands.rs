//! One function per command of the command line: each reads its input, calls the library and says
//! what it wrote.

use super::QUICKSTART;
use super::StudyCommand;
use crate::model::{EhmParameters, Posture, Subject, assemble_ehm};
use crate::solver::backend::Backend;
use crate::solver::gpu::list_adapters;
use crate::sweep::spec::parse_sweep;
use crate::sweep::{RunOptions, load_sweep, run_job};
use std::path::Path;

/// The text of `path`, or an error naming it.
fn read_text(path: &Path) -> anyhow::Result<String> {
    std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", path.display()))
}

/// Whether `--quiet` silences the log lines.
static QUIET: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// `--quiet`: no log lines from here on (errors are still printed, by `main`).
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, std::sync::atomic::Ordering::Relaxed);
}

/// A log line of a long command, on standard error (none under `--quiet`).
pub(super) fn log(line: &str) {
    if !QUIET.load(std::sync::atomic::Ordering::Relaxed) {
        eprintln!("ridesweep: {line}");
    }
}

/// `ridesweep population FILE [--out CSV]`.
pub fn population(path: &Path, out: Option<&Path>) -> anyhow::Result<()> {
    let text = read_text(path)?;
    let subjects = crate::population::load_population(&path.display().to_string(), &text)?;
    let lines = population_table(&subjects, out)?;
    lines.iter().for_each(|l| println!("{l}"));
    Ok(())
}

/// Expands the population file `path` into the Parquet table `out` (one row per subject: body
/// dimensions, the model's body masses, the static seat load), printing nothing; returns the subjects.
pub fn write_population(path: &Path, out: &Path) -> anyhow::Result<usize> {
    let text = read_text(path)?;
    let subjects = crate::population::load_population(&path.display().to_string(), &text)?;
    population_table(&subjects, Some(out))?;
    Ok(subjects.len())
}

/// `ridesweep shards OUT`: each shard's state, and the sbatch line for the ones not done.
pub fn shards(out: &Path, sweep: &str) -> anyhow::Result<()> {
    use crate::sweep::shards::{ShardState, array_list, states};
    let (count, states) = states(out).map_err(anyhow::Error::msg)?;
    let mut not_done = Vec::new();
    for (i, state) in states.iter().enumerate() {
        println!("shard {}/{count}: {state}", i + 1);
        if *state != ShardState::Done {
            not_done.push(i + 1);
        }
    }
    if not_done.is_empty() {
        println!("all {count} shards are done; merge them with: ridesweep merge {}", out.display());
    } else {
        println!(
            "{} of {count} not done; rerun them (each resumes its finished batches):\nsbatch --array={} scripts/ridesweep.sbatch {sweep} {} {count}",
            not_done.len(),
            array_list(&not_done),
            out.display()
        );
    }
    Ok(())
}

/// `ridesweep export [SWEEP] --variant ID --mjcf FILE`.
pub fn export_mjcf(sweep: Option<&Path>, variant: u64, mjcf: &Path) -> anyhow::Result<()> {
    let plan = match sweep {
        Some(path) => load_sweep(path)?.1,
        None => parse_sweep("built-in quickstart", QUICKSTART)?.1,
    };
    let keys = crate::sweep::variant::expand(&plan);
    let Some(key) = keys.get(variant as usize) else {
        anyhow::bail!("--variant {variant}: the sweep has variants 0–{}", keys.len().saturating_sub(1));
    };
    let v = crate::sweep::variant::build_variant(&plan, variant, *key)?;
    let name = format!("{} variant {variant} ({})", plan.name, v.model.subject.label);
    let exported = crate::export::mjcf::export(&v.model, &v.initial, plan.time_step_s, &name)?;
    for w in &exported.warnings {
        log(&format!("warning: {w}"));
    }
    crate::output::atomic::write_atomically(mjcf, exported.xml.as_bytes())?;
    println!("wrote {} ({} warning(s))", mjcf.display(), exported.warnings.len());
    Ok(())
}

/// `ridesweep merge OUT`.
pub fn merge(out: &Path) -> anyhow::Result<()> {
    let merged = crate::sweep::merge::merge(out, &mut |line| log(line))?;
    println!(
        "merged {} shard(s): {} variant(s), {} ok, {} spectra row(s); tables {:.1} s, summary and plots {:.1} s; wrote {}",
        merged.shards,
        merged.variants,
        merged.ok,
        merged.spectra_rows,
        merged.tables_s,
        merged.derived_s,
        out.display()
    );
    Ok(())
}

/// `ridesweep info`: the adapters, and which backend `--backend auto` would take.
pub fn info() -> anyhow::Result<()> {
    let adapters = list_adapters();
    if adapters.is_empty() {
        println!("no Vulkan adapters (install a GPU driver, or mesa-vulkan-drivers for --backend software-gpu)");
    }
    for (i, a) in adapters.iter().enumerate() {
        println!(
            "{i}: {}{} — {:?}, {:?}, driver {}; max storage binding {} MiB, max workgroups per dimension {}",
            a.name,
            if a.facts.pci_bus_id.is_empty() { String::new() } else { format!(" at {}", a.facts.pci_bus_id) },
            a.device_type,
            a.backend,
            a.driver.trim(),
            a.max_storage_buffer_binding_size >> 20,
            a.max_compute_workgroups_per_dimension
        );
    }
    let facts: Vec<_> = adapters.iter().map(|a| a.facts.clone()).collect();
    match crate::solver::gpu::select::choose(&facts, false) {
        Ok(Some((i, why))) if !facts[i].cpu => println!(
            "--backend auto would run on adapter {i}, the GPU \"{}\"{}",
            facts[i].name,
            why.map_or(String::new(), |w| format!(" ({w})"))
        ),
        Err(message) => println!("--backend gpu would fail: {message}"),
        _ => println!(
            "--backend auto would run the CPU solver ({} threads){}",
            rayon::current_num_threads(),
            if adapters.is_empty() { "" } else { "; --backend software-gpu runs the kernels on the software adapter" }
        ),
    }
    Ok(())
}

/// The command line's choices around the job: whether it may clear a folder holding another run,
/// whether a run with every variant unstable is accepted, and whether the result prints as JSON.
#[derive(Clone, Copy, Debug, Default)]
pub struct RunFlags {
    pub force: bool,
    pub allow_unstable: bool,
    pub json: bool,
    /// Print the main metrics' table (or its JSON) on stdout: the command line's result; the Python
    /// package returns the run instead.
    pub print: bool,
}

/// `ridesweep run [SWEEP] --out OUT …`: the sweep file, or the built-in quickstart. The main metrics'
/// table goes to stdout, the log to stderr.
pub fn run(sweep: Option<&Path>, out: &Path, options: &RunOptions, flags: RunFlags) -> anyhow::Result<()> {
    let plan = match sweep {
        Some(path) => load_sweep(path)?.1,
        None => parse_sweep("built-in quickstart", QUICKSTART)?.1,
    };
    run_plan(&plan, out, options, flags)
}

/// `run` of a sweep given as text, read as the file `name` (whose folder resolves the files it names;
/// the file need not exist): the Python package's `Sweep.run`.
pub fn run_text(name: &str, text: &str, out: &Path, options: &RunOptions, flags: RunFlags) -> anyhow::Result<()> {
    run_plan(&parse_sweep(name, text)?.1, out, options, flags)
}

fn run_plan(
    plan: &crate::sweep::spec::SweepPlan,
    out: &Path,
    options: &RunOptions,
    flags: RunFlags,
) -> anyhow::Result<()> {
    let target = options.shard.map_or_else(|| out.to_path_buf(), |s| out.join(s.folder()));
    if !options.resume
        && let Some(what) = crate::sweep::job::folder::earlier_run(&target)
    {
        if !flags.force {
            anyhow::bail!(
                "{}: holds another run ({what}); choose another --out, add --resume to continue it, or --force to clear it and run afresh",
                target.display()
            );
        }
        crate::sweep::job::folder::clear_run(&target)?;
        log(&format!("--force: cleared {what} in {}", target.display()));
    }
    let summary = run_job(plan, out, options, &mut |line| log(line))?;
    if flags.print && flags.json {
        println!("{}", serde_json::to_string_pretty(&summary.population)?);
    } else if flags.print && !summary.population.is_empty() {
        println!("the main metrics over the variants (summary.json):");
        crate::sweep::summary::table(&summary.population).iter().for_each(|l| println!("{l}"));
    }
    log(&format!(
        "{} variant(s), {} ok, {} unstable; wrote {} in {:.1} s",
        summary.variants,
        summary.ok,
        summary.unstable,
        out.display(),
        summary.wall_s
    ));
    if summary.variants > 0 && summary.ok == 0 && !flags.allow_unstable {
        anyhow::bail!(
            "every one of the {} variant(s) went unstable{}: no metric could be computed (variants.parquet records each one's status and failed_at_s); try a smaller solver.time_step_s or solver.integrator = \"ros34pw2\", or pass --allow-unstable to accept such a run",
            summary.variants,
            first_failure(&target).map_or(String::new(), |(id, t)| format!(" (the first, variant {id}, at {t:.3} s)"))
        );
    }
    Ok(())
}

/// The variant that went unstable first in the run in `dir`, and when (s).
fn first_failure(dir: &Path) -> Option<(u64, f64)> {
    use crate::output::parquet::{column_f64, column_u64, read_parquet};
    let table = read_parquet(&dir.join("variants.parquet")).ok()?;
    let ids = column_u64(&table, "variant_id").ok()?;
    let at = column_f64(&table, "failed_at_s").ok()?;
    ids.into_iter().zip(at).filter_map(|(id, t)| Some((id, t?))).min_by(|a, b| a.1.total_cmp(&b.1))
}

/// `ridesweep diagnose FILE --out OUT [--seeds N | --power [R]]`.
pub fn diagnose(file: &Path, out: &Path, backend: Backend, seeds: usize, power: Option<usize>) -> anyhow::Result<()> {
    let plan = crate::diagnose::spec::parse_diagnosis(&file.display().to_string(), &read_text(file)?)?;
    if seeds > 1 && power.is_some() {
        anyhow::bail!("--seeds {seeds} with --power: give one of them (the power is of one diagnosis)");
    }
    if seeds > 1 {
        let s = crate::diagnose::stability::diagnose_seeds(&plan, out, backend, seeds, &mut |line| log(line))?;
        for line in s.lines() {
            println!("{line}");
        }
        println!("wrote {}", out.display());
        return Ok(());
    }
    let (d, p) = crate::diagnose::diagnose_with_power(&plan, out, backend, power, &mut |line| log(line))?;
    for s in &d.summary {
        println!("{s}");
    }
    if let Some(p) = &p {
        print!("{}", crate::diagnose::power::markdown(p));
    }
    println!(
        "verdict {}; {} model evaluations in {} fits, {:.1} s; wrote {}",
        d.verdict,
        d.cost.model_evaluations,
        d.cost.fits,
        d.cost.wall_s,
        out.display()
    );
    print!("{}", crate::diagnose::report::phases_line(&d.cost));
    Ok(())
}

/// `ridesweep gapbench FILE --out OUT [--only CASE] [--score-only]`.
pub fn gapbench(file: &Path, out: &Path, selection: crate::gapbench::Selection) -> anyhow::Result<()> {
    let bench = crate::gapbench::spec::parse_bench(&file.display().to_string(), &read_text(file)?)?;
    let scores = crate::gapbench::run_bench(&bench, out, selection, &mut |line| log(line))?;
    for line in crate::gapbench::score::headline(&scores) {
        println!("{line}");
    }
    println!("wrote {}", out.display());
    Ok(())
}

/// `ridesweep biofidelity [REFERENCE…] --out OUT`.
pub fn biofidelity(
    references: &[std::path::PathBuf],
    out: &Path,
    settings: &crate::biofidelity::simulate::SimulationSettings,
) -> anyhow::Result<()> {
    if !(20.0..=600.0).contains(&settings.duration_s) {
        anyhow::bail!(
            "--duration-s {}: not valid; valid: 20–600 s (at least two of the 10.24 s Welch segments)",
            settings.duration_s
        );
    }
    crate::input::limits::check_time_step("--time-step-s", settings.time_step_s).map_err(anyhow::Error::msg)?;
    let mut settings = settings.clone();
    // A parameter file is named relative to the working folder; the sweeps the command runs need it whole.
    if let Some(p) = settings.parameters.as_mut().filter(|p| !p.starts_with("builtin:")) {
        *p = std::fs::canonicalize(&*p)
            .map_err(|e| anyhow::anyhow!("--parameters {p}: cannot read: {e}"))?
            .display()
            .to_string();
    }
    if let Some(p) = &settings.parameters {
        crate::model::parameters::ParameterSet::load(Path::new(p)).map_err(|e| anyhow::anyhow!("--parameters: {e}"))?;
    }
    let settings = &settings;
    let references = crate::biofidelity::load_references(references)?;
    let b = crate::biofidelity::biofidelity(&references, settings, out, &mut |line| log(line))?;
    for c in &b.curves {
        println!(
            "{}: rating {:.3} ({}), peak {:.3} at {:.2} Hz (reference {:.3} at {:.2} Hz)",
            c.id,
            c.rating.overall,
            c.rating.grade,
            c.model_peak.1,
            c.model_peak.0,
            c.reference_peak.1,
            c.reference_peak.0
        );
    }
    for r in &b.resonances {
        println!(
            "{}: peak falls {:.2} Hz over the magnitudes (reference {:.2} Hz)",
            r.id, r.model_fall_hz, r.reference_fall_hz
        );
    }
    println!(
        "{} curve(s), {} resonance table(s), {} skipped, {:.1} s; wrote {}",
        b.curves.len(),
        b.resonances.len(),
        b.skipped.len(),
        b.wall_s,
        out.display()
    );
    Ok(())
}

/// `ridesweep calibrate FILE --out OUT`.
pub fn calibrate(file: &Path, out: &Path, backend: Backend) -> anyhow::Result<()> {
    let plan = crate::calibrate::spec::parse_calibration(&file.display().to_string(), &read_text(file)?)?;
    let report = crate::calibrate::calibrate_on(&plan, out, backend, &mut |line| log(line))?;
    for c in &report.conditions {
        println!("condition {}: objective {:.4} ({})", c.condition_id, c.objective, c.stage);
    }
    println!(
        "{} model evaluations in {} generations, {:.1} s; wrote {}",
        report.evaluations,
        report.generations,
        report.wall_s,
        out.display()
    );
    Ok(())
}

/// `ridesweep study comfort|design|sensitivity …` over a finished run.
pub fn study(command: StudyCommand) -> anyhow::Result<()> {
    use crate::study::RunTables;
    let open = |out: &Path, allow_partial: bool| RunTables::open(out, allow_partial, &mut |line| log(line));
    let written = match command {
        StudyCommand::Comfort { out, metric, allow_partial } => {
            crate::study::comfort::comfort_study(&open(&out, allow_partial)?, metric.as_deref())?
        }
        StudyCommand::Design { out, metrics, allow_partial } => {
            crate::study::design_space::design_study(&open(&out, allow_partial)?, &metrics)?
        }
        StudyCommand::Sensitivity { out, metrics, allow_partial } => {
            crate::study::sensitivity_study::sensitivity_study(&open(&out, allow_partial)?, &metrics)?
        }
    };
    for path in written {
        println!("{}", path.display());
    }
    Ok(())
}

/// `ridesweep validate FILE`: a sweep, calibration, diagnosis or benchmark file, by its tables.
pub fn validate(file: &Path) -> anyhow::Result<()> {
    let text = read_text(file)?;
    let name = file.display().to_string();
    let line = validate_text(&name, &text)?;
    println!("{name}: {line}");
    Ok(())
}

/// What `validate` says of an input file's `text` read as `name` (its folder resolves the files it
/// names): its kind and size, or every problem.
pub fn validate_text(name: &str, text: &str) -> anyhow::Result<String> {
    let table = toml::from_str::<toml::Table>(text).unwrap_or_default();
    let line = if table.contains_key("diagnosis") && !table.contains_key("measured") {
        let bench = crate::gapbench::spec::parse_bench(name, text)?;
        format!("valid withheld-effect benchmark; {} case(s)", crate::gapbench::cases::cases(&bench).len())
    } else if table.contains_key("diagnosis") {
        let plan = crate::diagnose::spec::parse_diagnosis(name, text)?;
        format!(
            "valid diagnosis; {} condition(s), {} fold(s), {} candidate(s), {} measured point(s)",
            plan.calibration.conditions.len(),
            plan.folds.len(),
            plan.candidates.len(),
            plan.calibration.measured.points.len()
        )
    } else if !table.contains_key("population")
        && ["subjects", "percentiles", "sample"].iter().any(|k| table.contains_key(*k))
    {
        let subjects = crate::population::load_population(name, text)?;
        let women = subjects.iter().filter(|s| s.sex == crate::model::Sex::Female).count();
        format!("valid population; {} subject(s), {women} women and {} men", subjects.len(), subjects.len() - women)
    } else if table.contains_key("measured") {
        let plan = crate::calibrate::spec::parse_calibration(name, text)?;
        format!(
            "valid calibration; {} condition(s), {} parameter(s), {} measured point(s)",
            plan.conditions.len(),
            plan.parameters.len(),
            plan.measured.points.len()
        )
    } else {
        let (_, plan) = parse_sweep(name, text)?;
        let joint = plan.design.as_ref().is_some_and(|d| d.pairing == crate::sweep::design::Pairing::Joint);
        format!(
            "valid; {} excitation(s) × {} subject(s) × {} seat(s){} × {} posture(s) × {} feature set(s) = {} variant(s)",
            plan.excitations.len(),
            plan.subjects.len(),
            plan.seats.len(),
            if joint { " (paired with the subjects)" } else { "" },
            plan.postures.len(),
            plan.feature_sets.len(),
            crate::sweep::variant::expand(&plan).len()
        )
    };
    Ok(line)
}

/// `ridesweep model show --posture P --features F --subject S`: the assembled occupant's tables.
pub fn model_show(posture: &str, features: &[String], subject: &str, json: bool) -> anyhow::Result<()> {
    let (model, enabled) = assemble_named(posture, features, subject)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&super::model_show::to_json(&model, &enabled))?);
    } else {
        super::model_show::print_text(&model, &enabled);
    }
    Ok(())
}

/// The model of `model show --json`, as a value (for the Python module).
pub fn model_json(posture: &str, features: &[String], subject: &str) -> anyhow::Result<serde_json::Value> {
    let (model, enabled) = assemble_named(posture, features, subject)?;
    Ok(super::model_show::to_json(&model, &enabled))
}

/// The occupant a posture, a feature list and a subject name describe, and its features on.
fn assemble_named(
    posture: &str,
    features: &[String],
    subject: &str,
) -> anyhow::Result<(crate::model::Model, Vec<&'static str>)> {
    let p = Posture::by_name(posture).ok_or_else(|| {
        anyhow::anyhow!("--posture {posture}: not a known posture; valid: {}", Posture::BUILT_IN.join(", "))
    })?;
    let features = crate::model::Features::from_names(features).map_err(|e| anyhow::anyhow!("--features: {e}"))?;
    let subject =
        crate::population::named_subject(&crate::population::AnsurDerived::built_in(), subject).ok_or_else(|| {
            anyhow::anyhow!("--subject {subject}: not a known subject; valid: M50, ansur_F05 … ansur_M95")
        })?;
    let params = EhmParameters { features: features.clone(), ..Default::default() };
    let model = assemble_ehm(subject, p, &params)?;
    Ok((model, features.enabled()))
}

/// The subjects' table: written to `out` (Parquet) when given, and returned as printable lines.
fn population_table(subjects: &[Subject], out: Option<&std::path::Path>) -> anyhow::Result<Vec<String>> {
    use crate::output::parquet::{ColumnData, write_parquet};
    let bodies: Vec<String> = crate::model::tables::ehm_bodies().iter().map(|b| b.name.clone()).collect();
    let mut body_masses: Vec<Vec<f64>> = vec![Vec::new(); bodies.len()];
    let mut seat_load = Vec::new();
    // The file is written before anything is printed, so that a reader that closes the pipe early
    // (`| head`) does not cost it.
    let mut lines = vec![format!(
        "{:>6}  {:<10} {:<6} {:>9} {:>8} {:>10} {:>12} {:>13}",
        "id", "label", "sex", "stature_m", "mass_kg", "sitting_m", "head_kg", "seat_load_n"
    )];
    for (i, s) in subjects.iter().enumerate() {
        let model = assemble_ehm(s.clone(), Posture::erect_high(), &EhmParameters::default())?;
        let (scaled, _) = crate::model::scaling::BodyScaling::for_subject(s)
            .scale_tables(&crate::model::tables::ehm_bodies(), &crate::model::tables::ehm_joints());
        for (k, b) in scaled.iter().enumerate() {
            body_masses[k].push(b.mass_kg);
        }
        let eq = crate::solver::solve_equilibrium(&model)?;
        let dynamics = crate::solver::Dynamics::<f64>::new(&model);
        let mut ws = crate::solver::Workspace::new(&dynamics);
        let mut state = eq.state.clone();
        let mut zd = vec![0.0; state.z.len()];
        let (q, qd, z) = (state.q.clone(), state.qd.clone(), state.z.clone());
        let rest = crate::excitation::BaseMotion::at_rest(model.gravity_mps2);
        dynamics.derivative(&mut ws, &q, &qd, &z, &mut state.anchors, &rest, false, &mut zd);
        let load: f64 = model
            .contacts
            .iter()
            .zip(&ws.contact_force)
            .filter(|(c, _)| c.surface == crate::model::Surface::SeatPan)
            .map(|(_, f)| f.0[2])
            .sum();
        seat_load.push(load);
        lines.push(format!(
            "{i:>6}  {:<10} {:<6} {:>9.3} {:>8.1} {:>10.3} {:>12.2} {:>13.1}",
            s.label,
            s.sex.label(),
            s.stature_m,
            s.mass_kg,
            s.sitting_height_m,
            body_masses[0][i],
            load
        ));
    }
    if let Some(path) = out {
        let mut cols: Vec<(&str, ColumnData)> = vec![
            ("variant_id", ColumnData::U64((0..subjects.len() as u64).collect())),
            ("label", ColumnData::Str(subjects.iter().map(|s| s.label.clone()).collect())),
            ("sex", ColumnData::Str(subjects.iter().map(|s| s.sex.label().to_string()).collect())),
            ("stature_m", ColumnData::F64(subjects.iter().map(|s| s.stature_m).collect())),
            ("mass_kg", ColumnData::F64(subjects.iter().map(|s| s.mass_kg).collect())),
            ("sitting_height_m", ColumnData::F64(subjects.iter().map(|s| s.sitting_height_m).collect())),
            ("seat_pan_static_load_n", ColumnData::F64(seat_load)),
        ];
        let names: Vec<String> = bodies.iter().map(|b| format!("{b}_mass_kg")).collect();
        for (name, masses) in names.iter().zip(body_masses) {
            cols.push((name.as_str(), ColumnData::F64(masses)));
        }
        write_parquet(path, cols)?;
        log(&format!("wrote {} subjects to {}", subjects.len(), path.display()));
    }
    Ok(lines)
}
