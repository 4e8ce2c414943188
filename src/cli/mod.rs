//! The command line: thin wrappers over the library.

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
    },
    /// List the Vulkan adapters, their limits, and which backend `auto` would pick.
    Info,
    /// Parse and validate a sweep file with the real parser; prints every problem.
    Validate { sweep: PathBuf },
    /// Model inspection.
    Model {
        #[command(subcommand)]
        command: ModelCommand,
    },
}

#[derive(Subcommand)]
pub enum ModelCommand {
    /// Print the assembled model: links, degrees of freedom, controllers, contacts, sensors, mass.
    Show {
        /// Built-in posture: erect_high, erect_low, slouched_high, rig_david.
        #[arg(long, default_value = "erect_high")]
        posture: String,
    },
}

pub fn main_with(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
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
        Command::Run { sweep, out, backend } => {
            let (text, plan) = match &sweep {
                Some(path) => load_sweep(path)?,
                None => (QUICKSTART.to_string(), parse_sweep("built-in quickstart", QUICKSTART)?.1),
            };
            let summary = run_job(&plan, &text, &out, backend, &mut |line| eprintln!("ridesweep: {line}"))?;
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
        Command::Validate { sweep } => {
            let (_, plan) = load_sweep(&sweep)?;
            println!(
                "{}: valid; {} subject(s) × {} posture(s) = {} variant(s)",
                sweep.display(),
                plan.subjects.len(),
                plan.postures.len(),
                plan.subjects.len() * plan.postures.len()
            );
            Ok(())
        }
        Command::Model { command: ModelCommand::Show { posture } } => {
            let p = Posture::by_name(&posture).ok_or_else(|| {
                anyhow::anyhow!("--posture {posture}: not a known posture; valid: {}", Posture::BUILT_IN.join(", "))
            })?;
            let model = assemble_ehm(Subject::ehm_m50(), p, &EhmParameters::default())?;
            print_model(&model);
            Ok(())
        }
    }
}

fn print_model(model: &crate::model::Model) {
    println!("EHM (seed 001), subject {}, posture {}", model.subject.label, model.posture.name);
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
        println!("  {:<20} kp {:>9.1}  ki {:>9.1}  kd {:>7.1}", model.topology.links[c.dof].name, c.kp, c.ki, c.kd);
    }
    println!("head-in-space loops:");
    for h in &model.head_in_space {
        println!("  {:<20} gain {:.2} N·m·s/rad", model.topology.links[h.dof].name, h.gain_nms_per_rad);
    }
    println!("contacts:");
    for c in &model.contacts {
        println!(
            "  {:<16} {:?} k {:>7.0} N/m  c {:>5.0} N·s/m  shear {:?}",
            c.name, c.surface, c.stiffness_n_per_m, c.damping_n_s_per_m, c.shear
        );
    }
    println!("sensors: {}", model.sensors.iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join(", "));
}
