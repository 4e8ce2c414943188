//! The recording itself, through the rerun SDK (the `rerun` cargo feature, on by default).

use super::{RerunTarget, equivalent_ellipsoid};
use crate::solver::state::Quantity;
use crate::solver::{OutputLayout, StepSettings, VariantStatus, run_observed};
use crate::sweep::spec::SweepPlan;
use crate::sweep::variant::{Variant, VariantKey, build_variant};
use std::path::Path;

/// Frames per second of the 3-D poses.
const POSE_RATE_HZ: f64 = 50.0;

/// Lateral spacing of the variants' seats in the scene (m).
const SEAT_SPACING_M: f32 = 1.0;

/// Records `chosen` variant ids of `plan` (ids index `keys`).
pub fn record(
    plan: &SweepPlan,
    keys: &[VariantKey],
    chosen: &[u64],
    out_dir: &Path,
    target: &RerunTarget,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<()> {
    let rec = open_stream(target)?;
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    let spectra = out_dir.join("spectra.parquet");
    for (slot, &id) in chosen.iter().enumerate() {
        let Some(&key) = keys.get(id as usize) else {
            anyhow::bail!("--rerun-variants: {id} is not a variant of this sweep (it has {})", keys.len());
        };
        let variant = build_variant(plan, id, key)?;
        let root = format!("world/variant_{id}");
        let links = log_bodies(&rec, &variant, &format!("{root}/seat"))?;
        log_label(&rec, &root, id, &variant)?;
        let unstable = log_motion(&rec, plan, &variant, slot, &root, &links)?;
        if let Some(time_s) = unstable {
            log(&format!("rerun: variant {id} went unstable at {time_s:.3} s; recorded until then"));
        }
        if spectra.exists() {
            log_transmissibility(&rec, &root, id, &spectra)?;
        }
    }
    rec.flush_blocking().map_err(|e| anyhow::anyhow!("rerun: {e}"))?;
    if let RerunTarget::File(path) = target {
        log(&format!("rerun recording of {} variant(s): {}", chosen.len(), path.display()));
    }
    Ok(())
}

/// The recording stream: a file, or a viewer spawned (or already listening).
fn open_stream(target: &RerunTarget) -> anyhow::Result<rerun::RecordingStream> {
    let builder = rerun::RecordingStreamBuilder::new("ridesweep");
    Ok(match target {
        RerunTarget::File(path) => builder.save(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?,
        RerunTarget::Spawn => builder.spawn().map_err(|e| {
            anyhow::anyhow!("--spawn: cannot start or reach a rerun viewer: {e}; install it (pip install rerun-sdk==0.36.3) or use --rerun FILE.rrd")
        })?,
    })
}

/// The bodies of `variant` under `seat`: one ellipsoid per massive link, logged once (their poses
/// move); returns each one's link, entity name and semi-axes (m).
fn log_bodies(
    rec: &rerun::RecordingStream,
    variant: &Variant,
    seat: &str,
) -> anyhow::Result<Vec<(usize, String, [f64; 3])>> {
    let links: Vec<(usize, String, [f64; 3])> = variant
        .model
        .topology
        .links
        .iter()
        .enumerate()
        .filter(|(_, l)| l.mass.mass_kg > 0.0)
        .map(|(i, l)| {
            let name = l.body.clone().unwrap_or_else(|| l.name.clone());
            let inertia = [0, 1, 2].map(|k| l.mass.inertia_com_kgm2[k][k]);
            (i, name, equivalent_ellipsoid(l.mass.mass_kg, inertia))
        })
        .collect();
    for (i, name, semi) in &links {
        let com = variant.model.topology.links[*i].mass.com_m;
        rec.log_static(
            format!("{seat}/bodies/{name}/shape"),
            &rerun::Ellipsoids3D::from_centers_and_half_sizes(
                [[com[0] as f32, com[1] as f32, com[2] as f32]],
                [[semi[0] as f32, semi[1] as f32, semi[2] as f32]],
            )
            .with_fill_mode(rerun::FillMode::Solid),
        )?;
    }
    Ok(links)
}

/// What the variant is, in words, beside it in the scene.
fn log_label(rec: &rerun::RecordingStream, root: &str, id: u64, variant: &Variant) -> anyhow::Result<()> {
    let m = &variant.model;
    rec.log_static(
        format!("{root}/label"),
        &rerun::TextDocument::new(format!(
            "variant {id}: {} ({}, {:.2} m, {:.1} kg), posture {}, seat point {}, {}",
            m.subject.label,
            m.subject.sex.label(),
            m.subject.stature_m,
            m.total_mass_kg(),
            m.posture.name,
            variant.seat.index,
            variant.excitation_label
        )),
    )?;
    Ok(())
}

/// Logs the seat's displacement, every body's pose at `POSE_RATE_HZ`, the head, chest and pelvis
/// accelerations and the seat input, stepping the variant as the sweep does (its integrator and step,
/// `solver::run_observed`); returns the time (s) at which it went unstable, if it did.
fn log_motion(
    rec: &rerun::RecordingStream,
    plan: &SweepPlan,
    variant: &Variant,
    slot: usize,
    root: &str,
    links: &[(usize, String, [f64; 3])],
) -> anyhow::Result<Option<f64>> {
    let seat = format!("{root}/seat");
    let motion = plan.excitations[variant.key.excitation].1.sample(plan.time_step_s);
    let base = motion.base_motion(variant.model.gravity_mps2);
    let layout = OutputLayout::new(&variant.model);
    let traces: Vec<(usize, String)> = ["head", "chest", "pelvis"]
        .iter()
        .flat_map(|s| (0..3).map(move |k| (*s, k)))
        .filter_map(|(s, k)| layout.find(s, Quantity::Accel, k).map(|ch| (ch, layout.channels[ch].name.clone())))
        .collect();
    let every = ((1.0 / POSE_RATE_HZ) / plan.time_step_s).round().max(1.0) as usize;
    let step = StepSettings { time_step_s: plan.time_step_s, decimation: every, integrator: plan.integrator };
    let mut failure: Option<anyhow::Error> = None;
    let recording = run_observed(&variant.model, &variant.initial, &base, step, &mut |n, ws, frames| {
        if failure.is_some() {
            return;
        }
        rec.set_duration_secs("sim_time", n as f64 * plan.time_step_s);
        let go = || -> anyhow::Result<()> {
            let d = |k: usize| motion.axis(k).map_or(0.0, |m| m.displacement[n]) as f32;
            rec.log(
                seat.as_str(),
                &rerun::Transform3D::from_translation([d(0), d(1) + slot as f32 * SEAT_SPACING_M, d(2)]),
            )?;
            for (i, name, _) in links.iter() {
                let (r, p) = (ws.rot[*i].0, ws.pos[*i].0);
                let m = rerun::datatypes::Mat3x3::from([
                    [r[0][0] as f32, r[1][0] as f32, r[2][0] as f32],
                    [r[0][1] as f32, r[1][1] as f32, r[2][1] as f32],
                    [r[0][2] as f32, r[1][2] as f32, r[2][2] as f32],
                ]);
                rec.log(
                    format!("{seat}/bodies/{name}"),
                    &rerun::Transform3D::from_translation_mat3x3([p[0] as f32, p[1] as f32, p[2] as f32], m),
                )?;
            }
            for (ch, name) in &traces {
                rec.log(format!("{root}/sensors/{name}"), &rerun::Scalars::single(frames[0][*ch]))?;
            }
            for (k, axis) in ["x", "y", "z"].iter().enumerate() {
                rec.log(
                    format!("{root}/seat_input/accel_{axis}_mps2"),
                    &rerun::Scalars::single(base[n].accel_mps2.0[k]),
                )?;
            }
            Ok(())
        };
        if let Err(e) = go() {
            failure = Some(e);
        }
    });
    match (failure, recording.status) {
        (Some(e), _) => Err(e),
        (None, VariantStatus::Unstable { time_s, .. }) => Ok(Some(time_s)),
        (None, VariantStatus::Ok) => Ok(None),
    }
}

/// The Welch H1 gains of variant `id` from `spectra.parquet`, one series per sensor, quantity and axis.
fn log_transmissibility(rec: &rerun::RecordingStream, root: &str, id: u64, spectra: &Path) -> anyhow::Result<()> {
    crate::sweep::batch_tables::SpectraColumns::scan(spectra, &mut |sp| {
        for i in 0..sp.len() {
            if sp.variant_id[i] != id || sp.method[i] != "welch_h1" {
                continue;
            }
            let (Some(f), Some(g)) = (sp.freq_hz[i], sp.gain[i]) else { continue };
            rec.set_time_sequence("frequency_mhz", (f * 1000.0).round() as i64);
            rec.log(
                format!("{root}/transmissibility/{}/{}_{}", sp.sensor[i], sp.quantity[i], sp.output_axis[i]),
                &rerun::Scalars::single(g),
            )?;
        }
        Ok(())
    })
}
