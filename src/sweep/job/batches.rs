//! The batches: each one's variants assembled, stepped on the backend, reduced and written as its
//! part tables (on a GPU while the next batch runs).

use super::*;
use crate::excitation::Excitation;
use crate::metrics::streaming::StreamPlan;
use crate::model::Model;
use crate::solver::backend::BatchRequest;
use crate::solver::{Recording, State};
use crate::sweep::batch_tables::{write_spectra, write_timeseries, write_variants};
use crate::sweep::parts::PartStore;
use crate::sweep::progress::Progress;
use crate::sweep::spec::SweepPlan;
use crate::sweep::variant::{Variant, build_variant};
use rayon::prelude::*;
use std::time::Instant;

/// What the batches run by this process read back from the device: bytes and variants (zero on the CPU).
pub(super) struct Readback {
    pub(super) bytes: u64,
    pub(super) variants: usize,
    /// Variants whose frames came back (time histories asked for, or a dwell's FFT peak).
    pub(super) frame_variants: usize,
}

/// Runs every batch not yet done: assembles its variants, steps them and writes its part tables;
/// returns what the device read back over them. On a GPU the host writes batch k's tables while the
/// device runs batch k+1 (a batch is marked done once its tables are written, so an interrupted run
/// resumes at the first unwritten one); on the CPU, where both would share the same cores, one after
/// the other.
pub(super) fn run_batches(
    plan: &SweepPlan,
    job: &PreparedJob,
    options: &RunOptions,
    log: &mut dyn FnMut(&str),
) -> anyhow::Result<Readback> {
    let readback_before = crate::solver::gpu::device::readback_bytes();
    let (keys, parts) = (&job.keys, &job.parts);
    let total: usize = job.batches.iter().map(|r| r.len()).sum();
    let mut done = Completion {
        progress: Progress::new(total, job.already, options.progress),
        // Fault injection for the resume tests: abort (as a kill would) after this many batches.
        abort_after: std::env::var("RIDESWEEP_ABORT_AFTER_BATCHES").ok().and_then(|v| v.parse().ok()),
        batches: 0,
        variants: 0,
        write_s: 0.0,
        wait_s: 0.0,
    };
    let (mut run_s, mut frame_variants) = (0.0, 0);
    std::thread::scope(|scope| -> anyhow::Result<()> {
        let mut pending: Option<PendingWrite> = None;
        for (b, range) in job.batches.iter().enumerate() {
            if parts.is_done(b) {
                continue;
            }
            if crate::sweep::progress::CONTROL.stop_requested() {
                if let Some(p) = pending.take() {
                    done.complete(parts, p)?.iter().for_each(|w| log(w));
                }
                let (d, t) = crate::sweep::progress::CONTROL.counts();
                anyhow::bail!(
                    "stopped on request after {d} of {t} variants; the finished batches are kept: run it again with --resume to finish"
                );
            }
            let stepped = step_batch(plan, job, range.clone())?;
            run_s += stepped.run_s;
            frame_variants += stepped.frame_variants;
            if let Some(p) = pending.take() {
                done.complete(parts, p)?.iter().for_each(|w| log(w));
            }
            let (variants, duration_s) = (stepped.variants.len(), stepped.excitation.total_duration_s());
            let seat_variables = &job.seat_variables;
            let writer = scope.spawn(move || {
                let t = Instant::now();
                write_stepped(plan, parts, b, &stepped, seat_variables).map(|w| (t.elapsed().as_secs_f64(), w))
            });
            pending = Some(PendingWrite { batch: b, variants, duration_s, writer });
            if job.on_cpu()
                && let Some(p) = pending.take()
            {
                done.complete(parts, p)?.iter().for_each(|w| log(w));
            }
        }
        match pending.take() {
            Some(p) => done.complete(parts, p).map(|w| w.iter().for_each(|l| log(l))),
            None => Ok(()),
        }
    })?;
    if run_s > 0.0 {
        let simulated: f64 = job
            .batches
            .iter()
            .flat_map(|r| r.clone())
            .map(|id| plan.excitations[keys[id].excitation].1.total_duration_s())
            .sum();
        log(&format!("stepping: {run_s:.2} s wall ({:.1} occupant-s/s over the batches run now)", simulated / run_s));
        log(&format!(
            "tables: {:.2} s on the host, {:.2} s of it not overlapped with stepping",
            done.write_s, done.wait_s
        ));
    }
    let bytes = crate::solver::gpu::device::readback_bytes() - readback_before;
    Ok(Readback { bytes, variants: done.variants, frame_variants })
}

/// One batch stepped: its variants, their recordings (reduced), and what its tables are written from.
pub(super) struct SteppedBatch<'p> {
    pub(super) excitation: &'p Excitation,
    pub(super) motion: crate::excitation::SampledMotion,
    pub(super) base: Vec<crate::excitation::BaseMotion<f64>>,
    pub(super) stream: StreamPlan,
    pub(super) variants: Vec<Variant>,
    pub(super) recordings: Vec<Recording>,
    /// Wall time of the solver (s), and the variants whose frames came back.
    pub(super) run_s: f64,
    pub(super) frame_variants: usize,
}

/// Assembles the variants `ids`, steps them on the job's backend and reduces what the solver did not.
pub(super) fn step_batch<'p>(
    plan: &'p SweepPlan,
    job: &PreparedJob,
    ids: std::ops::Range<usize>,
) -> anyhow::Result<SteppedBatch<'p>> {
    let keys = &job.keys;
    let variants: Vec<Variant> = ids
        .clone()
        .into_par_iter()
        .map(|id| build_variant(plan, id as u64, keys[id]))
        .collect::<anyhow::Result<_>>()?;
    let excitation = &plan.excitations[keys.get(ids.start).map_or(0, |k| k.excitation)].1;
    let motion = excitation.sample(plan.time_step_s);
    let batch: Vec<(Model, State<f64>)> = variants.iter().map(|v| (v.model.clone(), v.initial.clone())).collect();
    let base = crate::solver::base_for(&motion, &batch);
    let t_run = Instant::now();
    let stream = crate::sweep::metrics_table::stream_plan(plan, excitation, &motion);
    let step = crate::solver::StepSettings {
        time_step_s: plan.time_step_s,
        decimation: plan.decimation,
        integrator: plan.integrator,
    };
    let request =
        BatchRequest { stream: Some(&stream), frames: false, ..crate::solver::request_for(&batch, &base, step) };
    let with_frames: Vec<bool> = variants.iter().map(|v| frames_needed(plan, excitation, v.id)).collect();
    let mut recordings = run_split(&*job.runner.solver(plan.precision), &request, &with_frames)?;
    let run_s = t_run.elapsed().as_secs_f64();
    reduce_missing(&variants, &stream, &mut recordings);
    let frame_variants = with_frames.iter().filter(|f| **f).count();
    Ok(SteppedBatch { excitation, motion, base, stream, variants, recordings, run_s, frame_variants })
}

/// A batch whose tables a thread is writing.
pub(super) struct PendingWrite<'s> {
    pub(super) batch: usize,
    pub(super) variants: usize,
    pub(super) duration_s: f64,
    /// The writer: its time (s) and its warnings on success.
    pub(super) writer: std::thread::ScopedJoinHandle<'s, anyhow::Result<(f64, Vec<String>)>>,
}

/// The batches completed so far: progress, variants, host time writing and waiting for the writers.
pub(super) struct Completion {
    pub(super) progress: Progress,
    pub(super) abort_after: Option<usize>,
    pub(super) batches: usize,
    pub(super) variants: usize,
    pub(super) write_s: f64,
    pub(super) wait_s: f64,
}

impl Completion {
    /// Waits for `p`'s writer, marks its batch done and returns the writer's warnings.
    pub(super) fn complete(&mut self, parts: &PartStore, p: PendingWrite) -> anyhow::Result<Vec<String>> {
        let t = Instant::now();
        let (written, warnings) =
            p.writer.join().map_err(|_| anyhow::anyhow!("the thread writing batch {} panicked", p.batch))??;
        self.wait_s += t.elapsed().as_secs_f64();
        self.write_s += written;
        parts.mark_done(p.batch)?;
        self.variants += p.variants;
        self.progress.advance(p.variants, p.duration_s);
        self.batches += 1;
        if self.abort_after == Some(self.batches) {
            std::process::abort();
        }
        Ok(warnings)
    }
}

/// Writes a stepped batch's part tables.
pub(super) fn write_stepped(
    plan: &SweepPlan,
    parts: &PartStore,
    b: usize,
    s: &SteppedBatch,
    seat_variables: &[String],
) -> anyhow::Result<Vec<String>> {
    let written = (&s.stream, s.base.as_slice());
    write_batch(plan, parts, b, (s.excitation, &s.motion), written, &s.variants, &s.recordings, seat_variables)
}

/// Whether a variant's recording must bring its frames back: for its time histories, or seed 000's
/// FFT peak of a dwell (the metrics' one frame-based measure). Otherwise a solver keeps only what it
/// reduced as it ran: a GPU reads back no frames, the CPU keeps none in memory.
pub(super) fn frames_needed(plan: &SweepPlan, excitation: &Excitation, id: u64) -> bool {
    excitation.dwell_frequency_hz().is_some() || plan.timeseries.includes(id)
}

/// Runs `request` as two: the variants whose `with_frames` is set with their frames, the others
/// without (each variant's result is independent of its batch: `tests/conformance.rs`); recordings in
/// the request's order.
pub(super) fn run_split(
    solver: &dyn crate::solver::backend::BatchSolver,
    request: &BatchRequest,
    with_frames: &[bool],
) -> Result<Vec<Recording>, crate::solver::backend::SolverError> {
    if let Some(&first) = with_frames.first()
        && with_frames.iter().all(|f| *f == first)
    {
        return solver.run_batch(&BatchRequest { frames: first, ..*request });
    }
    let mut out: Vec<Option<Recording>> = (0..request.variants.len()).map(|_| None).collect();
    for frames in [true, false] {
        let picked: Vec<usize> = (0..with_frames.len()).filter(|&i| with_frames[i] == frames).collect();
        if picked.is_empty() {
            continue;
        }
        let variants: Vec<(Model, State<f64>)> = picked.iter().map(|&i| request.variants[i].clone()).collect();
        let part = BatchRequest { variants: &variants, frames, ..*request };
        for (i, r) in picked.into_iter().zip(solver.run_batch(&part)?) {
            out[i] = Some(r);
        }
    }
    Ok(out.into_iter().map(|r| r.expect("every variant ran")).collect())
}

/// Reduces the frames of every recording whose solver did not reduce them as it ran (one that kept
/// its frames on the CPU), by the same definitions (`solver::reduce`).
pub(super) fn reduce_missing(variants: &[Variant], stream: &StreamPlan, recordings: &mut [Recording]) {
    recordings.par_iter_mut().zip(variants).filter(|(r, _)| r.reduced.is_none()).for_each(|(r, v)| {
        r.reduced = Some(crate::solver::reduce::reduce_frames(&v.model, stream, r));
    });
}

/// Writes one batch's part tables.
#[allow(clippy::too_many_arguments)]
pub(super) fn write_batch(
    plan: &SweepPlan,
    parts: &PartStore,
    b: usize,
    (excitation, motion): (&Excitation, &crate::excitation::SampledMotion),
    (stream, base): (&StreamPlan, &[crate::excitation::BaseMotion<f64>]),
    variants: &[Variant],
    recordings: &[Recording],
    seat_variables: &[String],
) -> anyhow::Result<Vec<String>> {
    let first_step = (base, plan.time_step_s);
    write_variants(&parts.part("variants", b), variants, recordings, seat_variables, first_step)?;
    let models: Vec<&Model> = variants.iter().map(|v| &v.model).collect();
    let ids: Vec<u64> = variants.iter().map(|v| v.id).collect();
    let warnings = crate::sweep::metrics_table::write_metrics(
        &parts.part("metrics", b),
        &parts.part("effort", b),
        plan,
        excitation,
        motion,
        &models,
        &ids,
        recordings,
        base,
    )?;
    write_spectra(&parts.part("spectra", b), plan, stream.spectra.as_ref(), variants, recordings)?;
    let picked: Vec<usize> = (0..variants.len()).filter(|&i| plan.timeseries.includes(variants[i].id)).collect();
    if !picked.is_empty() {
        let v: Vec<&Variant> = picked.iter().map(|&i| &variants[i]).collect();
        let r: Vec<&Recording> = picked.iter().map(|&i| &recordings[i]).collect();
        write_timeseries(&parts.part("timeseries", b), &v, &r)?;
    }
    Ok(warnings)
}
