//! The command line: thin wrappers over the library.

mod iso2631;

use crate::model::{EhmParameters, Posture, Subject, assemble_ehm};
use crate::solver::backend::Backend;
use crate::solver::gpu::list_adapters;
use crate::sweep::spec::parse_sweep;
use crate::sweep::{load_sweep, run_job};

/// The first job, built in so that `ridesweep run` works from any folder.
pub const QUICKSTART: &str = include_str!("../../sweeps/quickstart.toml");
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "ridesweep", version, about = "Population variant sweeps of seated-occupant vibration comfort")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Run a sweep file and write its outputs (variants, spectra, time histories, manifest).
    Run {
        /// The sweep file (TOML); without one, the built-in quickstart (sweeps/quickstart.toml).
        sweep: Option<PathBuf>,
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// auto: a real GPU if there is one, else the CPU; gpu: a real GPU or fail; cpu; software-gpu:
        /// the WGSL kernels on Mesa lavapipe.
        #[arg(long, value_enum, default_value = "auto")]
        backend: Backend,
        /// Run only shard I of N (a deterministic contiguous slice of the variants), writing into
        /// OUT/shard-I-of-N/; the shards' tables together are the whole run.
        #[arg(long)]
        shard: Option<crate::sweep::job::Shard>,
        /// Continue an interrupted run in OUT: only the batches it had not finished are run.
        #[arg(long)]
        resume: bool,
        /// Write a rerun recording of chosen variants (bodies in 3-D, sensor traces, transmissibility).
        #[arg(long, value_name = "FILE.rrd")]
        rerun: Option<PathBuf>,
        /// Stream the recording to a rerun viewer (spawned if none is listening) instead of a file.
        #[arg(long, conflicts_with = "rerun")]
        spawn: bool,
        /// The variant ids to record (comma-separated); default the first three.
        #[arg(long, value_delimiter = ',')]
        rerun_variants: Vec<u64>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// List the Vulkan adapters, their limits, and which backend `auto` would pick.
    Info,
    /// Expand a population file and print it: body dimensions, the model's body masses and the static
    /// seat load of each subject (in the erect posture with high support); `--out` writes Parquet.
    Population {
        path: PathBuf,
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Evaluate a measured acceleration record by ISO 2631-1:1997: a_w, MTVV, VDV, crest factor and
    /// ratios per axis, the vibration total value and its comfort class, MSDV_z and the health a_w.
    /// FILE is CSV or Parquet with `time_s` and any of x_mps2, y_mps2, z_mps2, rx_radps2, ry_radps2, rz_radps2.
    Iso2631 {
        file: PathBuf,
        /// Where it was measured: seat (surface), backrest, feet.
        #[arg(long, default_value = "seat")]
        point: String,
        /// Print JSON, with the unit in each key.
        #[arg(long)]
        json: bool,
    },
    /// Parse and validate a sweep (or calibration) file with the real parser; prints every problem.
    Validate { sweep: PathBuf },
    /// Calibrate model parameters against measured data (CMA-ES or a genetic algorithm, a generation
    /// per batch); writes calibrated.toml (a parameter set sweeps load), calibration.json, fit.parquet,
    /// report.md and fit.svg into OUT.
    Calibrate {
        file: PathBuf,
        #[arg(long, default_value = "out/calibration")]
        out: PathBuf,
        /// Where nonlinear evaluations run (auto, gpu, cpu, software-gpu); linearised ones use the CPU.
        #[arg(long, value_enum, default_value = "cpu")]
        backend: Backend,
    },
    /// Diagnose the sim-to-real gap: where the model misses measured data, which library effect
    /// explains the miss on held-out conditions, and how far the gap shrinks; writes diagnosis.json,
    /// gap_map.parquet, candidates.parquet, report.md and plots into OUT. DIAG.toml is a calibration
    /// file with a [diagnosis] table.
    Diagnose {
        file: PathBuf,
        #[arg(long, default_value = "out/diagnosis")]
        out: PathBuf,
        /// Where time-domain evaluations run (auto, gpu, cpu, software-gpu); linearised ones use the CPU.
        #[arg(long, value_enum, default_value = "cpu")]
        backend: Backend,
    },
    /// The withheld-effect benchmark of the gap diagnosis: generates cases (truth data from the
    /// time-domain solver over a small population), diagnoses each with its truth sealed, and scores
    /// the diagnoses (scores.json, cases.parquet, report.md) in OUT.
    Gapbench {
        file: PathBuf,
        #[arg(long, default_value = "out/gapbench")]
        out: PathBuf,
        /// Run only the cases whose id contains this text.
        #[arg(long)]
        only: Option<String>,
    },
    /// Studies over a finished run's tables, written into OUT/study_<name>/ (Parquet and SVG).
    Study {
        #[command(subcommand)]
        command: StudyCommand,
    },
    /// Model inspection.
    Model {
        #[command(subcommand)]
        command: ModelCommand,
    },
}

#[derive(Subcommand)]
pub enum StudyCommand {
    /// Population comfort statistics: a metric by sex and stature band, the share above each ISO 2631-1
    /// comfort reaction, and what the worst-off tenth have in common.
    Comfort {
        /// The run's output folder.
        out: PathBuf,
        /// The metric (a metrics.parquet column); default the occupant-side vibration total value.
        #[arg(long)]
        metric: Option<String>,
    },
    /// Seat design-space exploration: P50 and P95 per design point, the Pareto front between two
    /// metrics, the best design per sex and stature band.
    Design {
        out: PathBuf,
        /// Two metrics to trade off (comma-separated).
        #[arg(long, value_delimiter = ',')]
        metrics: Vec<String>,
    },
    /// Monte-Carlo sensitivity over a morris or saltelli seat design: Morris μ*, σ or Sobol indices
    /// with bootstrap intervals, per metric and per octave band of the head's transmissibility.
    Sensitivity {
        out: PathBuf,
        /// Metrics (comma-separated); default the main metrics the run has.
        #[arg(long, value_delimiter = ',')]
        metrics: Vec<String>,
    },
}

#[derive(Subcommand)]
pub enum ModelCommand {
    /// Print the assembled model: links, degrees of freedom, controllers, contacts, sensors, mass.
    Show {
        /// Built-in posture: erect_high, erect_low, slouched_high, rig_david.
        #[arg(long, default_value = "erect_high")]
        posture: String,
        /// Features to turn on at their defaults, or off with a `no_` prefix (comma-separated), for
        /// example `muscle_tension,no_spine_compression`.
        #[arg(long, value_delimiter = ',')]
        features: Vec<String>,
        /// The occupant: M50 (seed 001's model) or an ANSUR II percentile such as ansur_F05.
        #[arg(long, default_value = "M50")]
        subject: String,
    },
}

pub fn main_with(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Population { path, out } => {
            let text = std::fs::read_to_string(&path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            let subjects = crate::population::load_population(&path.display().to_string(), &text)?;
            print_population(&subjects, out.as_deref())
        }
        Command::Iso2631 { file, point, json } => {
            let point = point.parse().map_err(|e: String| anyhow::anyhow!("--point: {e}"))?;
            iso2631::run(&file, point, json)
        }
        Command::Info => {
            let adapters = list_adapters();
            if adapters.is_empty() {
                println!(
                    "no Vulkan adapters (install a GPU driver, or mesa-vulkan-drivers for --backend software-gpu)"
                );
            }
            for a in &adapters {
                println!(
                    "{} — {:?}, {:?}, driver {}; max storage binding {} MiB, max workgroups per dimension {}",
                    a.name,
                    a.device_type,
                    a.backend,
                    a.driver.trim(),
                    a.max_storage_buffer_binding_size >> 20,
                    a.max_compute_workgroups_per_dimension
                );
            }
            let real = adapters.iter().find(|a| a.device_type != wgpu::DeviceType::Cpu);
            match real {
                Some(a) => println!("--backend auto would run on the GPU \"{}\"", a.name),
                None => println!(
                    "--backend auto would run the CPU solver ({} threads){}",
                    rayon::current_num_threads(),
                    if adapters.is_empty() {
                        ""
                    } else {
                        "; --backend software-gpu runs the kernels on the software adapter"
                    }
                ),
            }
            Ok(())
        }
        Command::Run { sweep, out, backend, shard, resume, rerun, spawn, rerun_variants, quiet } => {
            let (text, plan) = match &sweep {
                Some(path) => load_sweep(path)?,
                None => (QUICKSTART.to_string(), parse_sweep("built-in quickstart", QUICKSTART)?.1),
            };
            use crate::output::rerun_log::RerunTarget;
            let options = crate::sweep::RunOptions {
                backend,
                shard,
                resume,
                progress: !quiet,
                rerun: if spawn { Some(RerunTarget::Spawn) } else { rerun.map(RerunTarget::File) },
                rerun_variants,
            };
            let summary = run_job(&plan, &text, &out, &options, &mut |line| eprintln!("ridesweep: {line}"))?;
            eprintln!(
                "ridesweep: {} variant(s), {} ok, {} unstable; wrote {} in {:.1} s",
                summary.variants,
                summary.ok,
                summary.unstable,
                out.display(),
                summary.wall_s
            );
            Ok(())
        }
        Command::Diagnose { file, out, backend } => {
            let text =
                std::fs::read_to_string(&file).map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", file.display()))?;
            let plan = crate::diagnose::spec::parse_diagnosis(&file.display().to_string(), &text)?;
            let d = crate::diagnose::diagnose(&plan, &out, backend, &mut |line| eprintln!("ridesweep: {line}"))?;
            for s in &d.summary {
                println!("{s}");
            }
            println!(
                "verdict {}; {} model evaluations in {} fits, {:.1} s; wrote {}",
                d.verdict,
                d.cost.model_evaluations,
                d.cost.fits,
                d.cost.wall_s,
                out.display()
            );
            Ok(())
        }
        Command::Gapbench { file, out, only } => {
            let text =
                std::fs::read_to_string(&file).map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", file.display()))?;
            let bench = crate::gapbench::spec::parse_bench(&file.display().to_string(), &text)?;
            let scores =
                crate::gapbench::run_bench(&bench, &out, only.as_deref(), &mut |line| eprintln!("ridesweep: {line}"))?;
            for line in crate::gapbench::score::headline(&scores) {
                println!("{line}");
            }
            println!("wrote {}", out.display());
            Ok(())
        }
        Command::Calibrate { file, out, backend } => {
            let text =
                std::fs::read_to_string(&file).map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", file.display()))?;
            let plan = crate::calibrate::spec::parse_calibration(&file.display().to_string(), &text)?;
            let report =
                crate::calibrate::calibrate_on(&plan, &out, backend, &mut |line| eprintln!("ridesweep: {line}"))?;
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
        Command::Study { command } => {
            use crate::study::RunTables;
            let written = match command {
                StudyCommand::Comfort { out, metric } => {
                    crate::study::comfort::comfort_study(&RunTables::open(&out)?, metric.as_deref())?
                }
                StudyCommand::Design { out, metrics } => {
                    crate::study::design_space::design_study(&RunTables::open(&out)?, &metrics)?
                }
                StudyCommand::Sensitivity { out, metrics } => {
                    crate::study::sensitivity_study::sensitivity_study(&RunTables::open(&out)?, &metrics)?
                }
            };
            for path in written {
                println!("{}", path.display());
            }
            Ok(())
        }
        Command::Validate { sweep } => {
            let text = std::fs::read_to_string(&sweep)
                .map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", sweep.display()))?;
            let table = toml::from_str::<toml::Table>(&text).unwrap_or_default();
            if table.contains_key("diagnosis") && !table.contains_key("measured") {
                let bench = crate::gapbench::spec::parse_bench(&sweep.display().to_string(), &text)?;
                println!(
                    "{}: valid withheld-effect benchmark; {} case(s)",
                    sweep.display(),
                    crate::gapbench::cases::cases(&bench).len()
                );
                return Ok(());
            }
            if table.contains_key("diagnosis") {
                let plan = crate::diagnose::spec::parse_diagnosis(&sweep.display().to_string(), &text)?;
                println!(
                    "{}: valid diagnosis; {} condition(s), {} fold(s), {} candidate(s), {} measured point(s)",
                    sweep.display(),
                    plan.calibration.conditions.len(),
                    plan.folds.len(),
                    plan.candidates.len(),
                    plan.calibration.measured.points.len()
                );
                return Ok(());
            }
            if toml::from_str::<toml::Table>(&text).is_ok_and(|t| t.contains_key("measured")) {
                let plan = crate::calibrate::spec::parse_calibration(&sweep.display().to_string(), &text)?;
                println!(
                    "{}: valid calibration; {} condition(s), {} parameter(s), {} measured point(s)",
                    sweep.display(),
                    plan.conditions.len(),
                    plan.parameters.len(),
                    plan.measured.points.len()
                );
                return Ok(());
            }
            let (_, plan) = parse_sweep(&sweep.display().to_string(), &text)?;
            println!(
                "{}: valid; {} excitation(s) × {} subject(s) × {} seat(s){} × {} posture(s) × {} feature set(s) = {} variant(s)",
                sweep.display(),
                plan.excitations.len(),
                plan.subjects.len(),
                plan.seats.len(),
                if plan.design.as_ref().is_some_and(|d| d.pairing == crate::sweep::design::Pairing::Joint) {
                    " (paired with the subjects)"
                } else {
                    ""
                },
                plan.postures.len(),
                plan.feature_sets.len(),
                crate::sweep::job::expand(&plan).len()
            );
            Ok(())
        }
        Command::Model { command: ModelCommand::Show { posture, features, subject } } => {
            let p = Posture::by_name(&posture).ok_or_else(|| {
                anyhow::anyhow!("--posture {posture}: not a known posture; valid: {}", Posture::BUILT_IN.join(", "))
            })?;
            let features =
                crate::model::Features::from_names(&features).map_err(|e| anyhow::anyhow!("--features: {e}"))?;
            let subject = crate::sweep::spec::named_subject(&crate::population::AnsurDerived::built_in(), &subject)
                .ok_or_else(|| {
                    anyhow::anyhow!("--subject {subject}: not a known subject; valid: M50, ansur_F05 … ansur_M95")
                })?;
            let params = EhmParameters { features: features.clone(), ..Default::default() };
            let model = assemble_ehm(subject, p, &params)?;
            println!("features on: {}", features.enabled().join(", "));
            print_model(&model);
            Ok(())
        }
    }
}

fn print_model(model: &crate::model::Model) {
    println!("EHM (seed 001), subject {}, posture {}", model.subject.label, model.posture.name);
    let springs = model.controllers.iter().filter(|c| c.ki == 0.0).count();
    println!(
        "{} links, {} controllers ({springs} of them passive spring-dampers: hung masses, relaxed arms), {} head-in-space loops, {} contacts ({:?}), {} sensors",
        model.topology.links.len(),
        model.controllers.len(),
        model.head_in_space.len(),
        model.contacts.len(),
        model.contacts.first().map(|c| &c.shear),
        model.sensors.len()
    );
    println!("{} degrees of freedom, total mass {:.3} kg", model.dof_count(), model.total_mass_kg());
    println!("\n{:>3}  {:<20} {:<10} {:<9} {:>26}  {:>8}  body", "dof", "link", "parent", "kind", "axis", "mass_kg");
    for (i, l) in model.topology.links.iter().enumerate() {
        let parent = l.parent.map_or("seat".to_string(), |p| model.topology.links[p].name.clone());
        println!(
            "{i:>3}  {:<20} {:<10} {:<9} [{:>7.3} {:>7.3} {:>7.3}]  {:>8.3}  {}",
            l.name,
            parent.split('.').next().unwrap_or(""),
            format!("{:?}", l.kind),
            l.axis[0],
            l.axis[1],
            l.axis[2],
            l.mass.mass_kg,
            l.body.as_deref().unwrap_or("")
        );
    }
    println!("\ncontrollers (PID on each joint DOF):");
    for c in &model.controllers {
        let lag = if c.leak_per_s > 0.0 {
            format!("  lagged reflex, T = {:.0} ms (ki acts on the lag state)", 1e3 / c.leak_per_s)
        } else {
            String::new()
        };
        println!(
            "  {:<20} kp {:>9.1}  ki {:>9.1}  kd {:>7.1}{lag}",
            model.topology.links[c.dof].name, c.kp, c.ki, c.kd
        );
    }
    println!("head-in-space loops:");
    for h in &model.head_in_space {
        println!("  {:<20} gain {:.2} N·m·s/rad", model.topology.links[h.dof].name, h.gain_nms_per_rad);
    }
    println!("contacts:");
    for c in &model.contacts {
        let surface = match c.surface_link {
            Some(l) => model.topology.links[l].body.clone().unwrap_or_default(),
            None => format!("{:?}", c.surface),
        };
        let law = if c.bonded {
            "bonded (3-D spring-damper, tension too)".to_string()
        } else {
            format!("shear {:?}", c.shear)
        };
        println!(
            "  {:<16} {:<12} k {:>7.0} N/m  c {:>5.0} N·s/m  {law}",
            c.name, surface, c.stiffness_n_per_m, c.damping_n_s_per_m
        );
    }
    println!(
        "sensors: {}",
        model
            .sensors
            .iter()
            .map(|s| format!("{} on {}", s.name, model.topology.links[s.link].body.as_deref().unwrap_or("?")))
            .collect::<Vec<_>>()
            .join(", ")
    );
}

fn print_population(subjects: &[Subject], out: Option<&std::path::Path>) -> anyhow::Result<()> {
    use crate::output::parquet::{ColumnData, write_parquet};
    let bodies: Vec<String> = crate::model::tables::ehm_bodies().iter().map(|b| b.name.clone()).collect();
    let mut body_masses: Vec<Vec<f64>> = vec![Vec::new(); bodies.len()];
    let mut seat_load = Vec::new();
    println!(
        "{:>6}  {:<10} {:<6} {:>9} {:>8} {:>10} {:>12} {:>13}",
        "id", "label", "sex", "stature_m", "mass_kg", "sitting_m", "head_kg", "seat_load_n"
    );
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
        let rest = crate::solver::BaseMotion::at_rest(model.gravity_mps2);
        dynamics.derivative(&mut ws, &q, &qd, &z, &mut state.anchors, &rest, false, &mut zd);
        let load: f64 = model
            .contacts
            .iter()
            .zip(&ws.contact_force)
            .filter(|(c, _)| c.surface == crate::model::Surface::SeatPan)
            .map(|(_, f)| f.0[2])
            .sum();
        seat_load.push(load);
        println!(
            "{i:>6}  {:<10} {:<6} {:>9.3} {:>8.1} {:>10.3} {:>12.2} {:>13.1}",
            s.label,
            s.sex.label(),
            s.stature_m,
            s.mass_kg,
            s.sitting_height_m,
            body_masses[0][i],
            load
        );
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
        eprintln!("ridesweep: wrote {} subjects to {}", subjects.len(), path.display());
    }
    Ok(())
}
