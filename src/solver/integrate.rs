//! The fixed-step integrators and the run loop of one variant: classical 4th-order Runge–Kutta, and
//! the linearly implicit Rosenbrock-W method ROS34PW2 (`rosenbrock`) whose step is set by accuracy.
//!
//! RK4 is explicit, so the step must stay inside its stability region (|λ·h| ≲ 2.78 along the negative
//! real axis, 2.83 along the imaginary axis): `linear::stability_limit_s` gives the limit for a model
//! from its linearisation. The default step is justified by the convergence test in `tests/`.

use super::dynamics::{Dynamics, Workspace};
use super::rosenbrock::{ImplicitPart, Tableau};
use super::state::State;
use crate::excitation::BaseMotion;
use crate::math::Real;

/// Default time step (s): halving it changes the head vertical transmissibility by at most 0.2 % over
/// 0.5–20 Hz (test `halving_the_time_step_changes_head_transmissibility_by_under_one_percent`). It is
/// close to the RK4 stability limit of some occupants (1.07 ms with `muscle_tension`; 0.93 ms for the
/// ANSUR 5th-percentile woman on a rigid seat's tissue): `LinearModel::check_time_step` refuses a step
/// above the limit. Seed 001 ran its EHM at 5e-4 s.
pub const DEFAULT_TIME_STEP_S: f64 = 1.0e-3;

/// Why a variant stopped before the end of its run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub enum VariantStatus {
    Ok,
    /// The state became non-finite or left the plausible range at `time_s`.
    Unstable {
        time_s: f64,
        reason: String,
    },
}

impl VariantStatus {
    pub fn label(&self) -> &'static str {
        match self {
            VariantStatus::Ok => "ok",
            VariantStatus::Unstable { .. } => "unstable",
        }
    }
}

/// Plausibility limits of a state: a variant beyond them is frozen and flagged.
#[derive(Clone, Copy, Debug)]
pub struct PlausibleRange {
    /// Largest pelvis or spinal translation (m).
    pub max_translation_m: f64,
    /// Largest joint or pelvis rotation from the nominal posture (rad).
    pub max_rotation_rad: f64,
}

impl Default for PlausibleRange {
    fn default() -> Self {
        PlausibleRange { max_translation_m: 0.5, max_rotation_rad: 1.5 }
    }
}

/// How a run advances its state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Integrator {
    /// Classical explicit 4th-order Runge–Kutta: four evaluations a step, the step bounded by
    /// stability (`LinearModel::check_time_step`).
    #[default]
    Rk4,
    /// The linearly implicit Rosenbrock-W method ROS34PW2 (`solver::rosenbrock`), `W` the equilibrium
    /// Jacobian: four evaluations and four solves a step, L-stable, the step set by accuracy.
    Ros34pw2,
}

impl Integrator {
    /// The name in sweep files and manifests.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Rk4 => "rk4",
            Integrator::Ros34pw2 => "ros34pw2",
        }
    }

    /// From its name in a sweep file.
    pub fn parse(name: &str) -> Option<Integrator> {
        [Integrator::Rk4, Integrator::Ros34pw2].into_iter().find(|i| i.name() == name)
    }
}

/// The scratch buffers and the workspace of one variant (or one group of lanes).
pub struct Stepper<T> {
    pub dynamics: Dynamics<T>,
    pub ws: Workspace<T>,
    kq: [Vec<T>; 4],
    kqd: [Vec<T>; 4],
    kz: [Vec<T>; 4],
    stage: State<T>,
    /// The Rosenbrock-W solve and its stage vectors `u_i` and right-hand side, over `[q, q̇, z]`;
    /// none for RK4.
    implicit: Option<Implicit<T>>,
}

struct Implicit<T> {
    part: ImplicitPart<T>,
    /// The stage times (fractions of the step) and, in `T` once, the transformed tableau's `a`, `c`
    /// (not yet divided by h) and `m`.
    stage_time: [f64; 4],
    a: [[T; 4]; 4],
    c: [[T; 4]; 4],
    m: [T; 4],
    u: [Vec<T>; 4],
    r: Vec<T>,
    /// The state's deviation from equilibrium and the linear-exact correction of the step.
    deviation: Vec<T>,
    correction: Vec<T>,
}

impl<T: Real> Stepper<T> {
    pub fn new(dynamics: Dynamics<T>) -> Self {
        let ws = Workspace::new(&dynamics);
        let n = dynamics.dof_count();
        let n_controllers = dynamics.controllers.len();
        let zeros = |m: usize| [vec![T::zero(); m], vec![T::zero(); m], vec![T::zero(); m], vec![T::zero(); m]];
        let stage = State {
            q: vec![T::zero(); n],
            qd: vec![T::zero(); n],
            z: vec![T::zero(); n_controllers],
            anchors: vec![crate::math::Vec3::zero(); dynamics.contacts.len()],
        };
        Stepper { dynamics, ws, kq: zeros(n), kqd: zeros(n), kz: zeros(n_controllers), stage, implicit: None }
    }

    /// A stepper that advances with ROS34PW2 and the solve `part` (built for the step it will take).
    pub fn rosenbrock(dynamics: Dynamics<T>, part: ImplicitPart<T>) -> Self {
        let mut stepper = Stepper::new(dynamics);
        let len = 2 * stepper.dynamics.dof_count() + stepper.dynamics.controllers.len();
        let zeros = || vec![T::zero(); len];
        let u = [zeros(), zeros(), zeros(), zeros()];
        let (r, deviation, correction) = (zeros(), zeros(), zeros());
        let t = Tableau::ros34pw2();
        let (a, c, m) =
            (t.a.map(|row| row.map(T::from_f64)), t.c.map(|row| row.map(T::from_f64)), t.m.map(T::from_f64));
        stepper.implicit = Some(Implicit { part, stage_time: t.stage_time, a, c, m, u, r, deviation, correction });
        stepper
    }

    /// Completes step `n` of `h` seconds from `state`, whose stage 1 [`Stepper::evaluate`] has done at
    /// `base[n]`; `base` holds the seat motion at every step (RK4 interpolates it linearly at the half
    /// step, ROS34PW2 with 4 points at its stage times).
    pub fn advance(&mut self, state: &mut State<T>, base: &[BaseMotion<f64>], n: usize, h: T) {
        if let Some(imp) = &self.implicit {
            let at = |i: usize| BaseMotion::interpolate(base, n, imp.stage_time[i]).cast::<T>();
            let stages = [at(1), at(2), base[n + 1].cast::<T>()];
            // The seat accelerations at the interpolation nodes n−1 … n+2 (none where they shift).
            let nodes = (n >= 1 && n + 2 < base.len())
                .then(|| std::array::from_fn(|axis| std::array::from_fn(|k| base[n + k - 1].accel_mps2.0[axis])));
            self.finish_rosenbrock(state, &stages, nodes.as_ref(), h);
        } else {
            let (b0, b1) = (base[n].cast::<T>(), base[n + 1].cast::<T>());
            self.finish_step(state, &b0.lerp(&b1, T::from_f64(0.5)), &b1, h);
        }
    }

    /// Stages 2–4 of ROS34PW2 and the new state, stage 1's derivative in `kq[0]`, `kqd[0]`, `kz[0]`;
    /// `stages` is the seat motion at stages 2, 3 and 4, `nodes` the seat accelerations at the samples
    /// `n−1 … n+2` for the input correction.
    fn finish_rosenbrock(
        &mut self,
        state: &mut State<T>,
        stages: &[BaseMotion<T>; 3],
        nodes: Option<&[[f64; 4]; 3]>,
        h: T,
    ) {
        // Only ROS34PW2 steppers come here (`advance`).
        let Some(imp) = self.implicit.as_mut() else { return };
        let (n, n_z) = (state.q.len(), state.z.len());
        let inv_h = T::one() / h;
        imp.r[..n].copy_from_slice(&self.kq[0]);
        imp.r[n..2 * n].copy_from_slice(&self.kqd[0]);
        imp.r[2 * n..].copy_from_slice(&self.kz[0]);
        imp.part.solve(&imp.r, &mut imp.u[0]);
        self.stage.anchors.copy_from_slice(&state.anchors);
        for i in 1..4 {
            let a = imp.a[i];
            let c = imp.c[i].map(|cij| cij * inv_h);
            let at = |k: usize, u: &[Vec<T>; 4]| (0..i).fold(T::zero(), |s, j| s + a[j] * u[j][k]);
            for k in 0..n {
                self.stage.q[k] = state.q[k] + at(k, &imp.u);
                self.stage.qd[k] = state.qd[k] + at(n + k, &imp.u);
            }
            for k in 0..n_z {
                self.stage.z[k] = state.z[k] + at(2 * n + k, &imp.u);
            }
            let (q, qd, z) = (&self.stage.q, &self.stage.qd, &self.stage.z);
            let base = &stages[i - 1];
            self.dynamics.derivative(&mut self.ws, q, qd, z, &mut self.stage.anchors, base, false, &mut self.kz[i]);
            imp.r[..n].copy_from_slice(&self.stage.qd);
            imp.r[n..2 * n].copy_from_slice(&self.ws.qdd);
            imp.r[2 * n..].copy_from_slice(&self.kz[i]);
            for (k, r) in imp.r.iter_mut().enumerate() {
                *r += (0..i).fold(T::zero(), |s, j| s + c[j] * imp.u[j][k]);
            }
            imp.part.solve(&imp.r, &mut imp.u[i]);
        }
        imp.part.correct((&state.q, &state.qd, &state.z), &mut imp.deviation, &mut imp.correction);
        if let Some(a) = nodes {
            imp.part.correct_input(a, &mut imp.correction);
        }
        let (m, u, k_dev) = (imp.m, &imp.u, &imp.correction);
        let sum = |k: usize| m[0] * u[0][k] + m[1] * u[1][k] + m[2] * u[2][k] + m[3] * u[3][k] + k_dev[k];
        for k in 0..n {
            state.q[k] += sum(k);
            state.qd[k] += sum(n + k);
        }
        for k in 0..n_z {
            state.z[k] += sum(2 * n + k);
        }
    }

    /// Evaluates the derivative at `state` (stage 1 of a step); afterwards the workspace holds the
    /// kinematics, forces and accelerations of `state`, which the recorder reads.
    pub fn evaluate(&mut self, state: &mut State<T>, base: &BaseMotion<T>) {
        let (q, qd, z) = (&state.q, &state.qd, &state.z);
        self.dynamics.derivative(&mut self.ws, q, qd, z, &mut state.anchors, base, true, &mut self.kz[0]);
        self.kq[0].copy_from_slice(qd);
        self.kqd[0].copy_from_slice(&self.ws.qdd);
    }

    /// Completes one RK4 step of `h` seconds from `state`, whose stage 1 [`Stepper::evaluate`] has done;
    /// `b_mid` and `b_end` are the base motion at the half and full step.
    pub fn finish_step(&mut self, state: &mut State<T>, b_mid: &BaseMotion<T>, b_end: &BaseMotion<T>, h: T) {
        let half = T::from_f64(0.5);
        let sixth = T::from_f64(1.0 / 6.0);
        let n = state.q.len();
        let n_controllers = state.z.len();
        self.stage.anchors.copy_from_slice(&state.anchors);
        for s in 1..4 {
            let f = if s == 3 { h } else { h * half };
            for i in 0..n {
                self.stage.q[i] = state.q[i] + f * self.kq[s - 1][i];
                self.stage.qd[i] = state.qd[i] + f * self.kqd[s - 1][i];
            }
            for k in 0..n_controllers {
                self.stage.z[k] = state.z[k] + f * self.kz[s - 1][k];
            }
            let base = if s == 3 { b_end } else { b_mid };
            let (q, qd, z) = (&self.stage.q, &self.stage.qd, &self.stage.z);
            self.dynamics.derivative(&mut self.ws, q, qd, z, &mut self.stage.anchors, base, false, &mut self.kz[s]);
            self.kq[s].copy_from_slice(&self.stage.qd);
            self.kqd[s].copy_from_slice(&self.ws.qdd);
        }
        let two = T::from_f64(2.0);
        for i in 0..n {
            state.q[i] += h * sixth * (self.kq[0][i] + two * self.kq[1][i] + two * self.kq[2][i] + self.kq[3][i]);
            state.qd[i] += h * sixth * (self.kqd[0][i] + two * self.kqd[1][i] + two * self.kqd[2][i] + self.kqd[3][i]);
        }
        for k in 0..n_controllers {
            state.z[k] += h * sixth * (self.kz[0][k] + two * self.kz[1][k] + two * self.kz[2][k] + self.kz[3][k]);
        }
    }

    /// One full RK4 step.
    pub fn step(&mut self, state: &mut State<T>, b0: &BaseMotion<T>, b_mid: &BaseMotion<T>, b1: &BaseMotion<T>, h: T) {
        self.evaluate(state, b0);
        self.finish_step(state, b_mid, b1, h);
    }

    /// Per lane 1 where the state has left the plausible range or is not finite, else 0: one pass of
    /// lane-wise operations, so that checking every step costs little (`nominal` is per lane).
    pub fn implausible_lanes(&self, state: &State<T>, nominal: &[T], range: &PlausibleRange) -> T {
        let (zero, one) = (T::zero(), T::one());
        let translation = T::from_f64(range.max_translation_m);
        let rotation = T::from_f64(range.max_rotation_rad);
        let speed = T::from_f64(1e6);
        let mut flag = zero;
        for (i, l) in self.dynamics.links.iter().enumerate() {
            let limit = if l.prismatic { translation } else { rotation };
            // `limit > x` is false for NaN, so a non-finite value is flagged too.
            flag = flag.max(limit.select_gt((state.q[i] - nominal[i]).abs(), zero, one));
            flag = flag.max(speed.select_gt(state.qd[i].abs(), zero, one));
        }
        flag
    }

    /// Checks lane `lane` of a state against the plausible range; `Some(reason)` when it has left it.
    pub fn implausible(
        &self,
        state: &State<T>,
        lane: usize,
        nominal_q: &[f64],
        range: &PlausibleRange,
    ) -> Option<String> {
        let finite = state.q.iter().chain(&state.qd).chain(&state.z).all(|v| v.lane(lane).is_finite());
        if !finite {
            return Some("state became non-finite".into());
        }
        for (i, l) in self.dynamics.links.iter().enumerate() {
            let dev = (state.q[i].lane(lane) - nominal_q[i]).abs();
            let limit = if l.prismatic { range.max_translation_m } else { range.max_rotation_rad };
            if dev > limit {
                return Some(format!("DOF {i} moved {dev:.3} from the nominal posture (limit {limit})"));
            }
        }
        None
    }
}

/// Treats subnormal floating-point numbers as zero while alive (x86-64: the MXCSR flush-to-zero and
/// denormals-are-zero bits), restoring the previous mode on drop.
///
/// Near equilibrium the velocities decay into the `f32` subnormal range, where x86 arithmetic is ~30×
/// slower: without this the `f32` stepper ran at a third of the `f64` speed (`cargo bench`). GPUs flush
/// subnormals too, so this also keeps the CPU's `f32` closer to the WGSL kernels. The values flushed are
/// below 1.2e-38 (f32) or 2.2e-308 (f64), far below any tolerance of the model.
pub struct SubnormalsFlushed {
    #[cfg(target_arch = "x86_64")]
    saved: u32,
}

impl SubnormalsFlushed {
    #[allow(deprecated)]
    pub fn new() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: reading and writing MXCSR only changes how this thread rounds subnormals; the
            // previous value is restored on drop.
            let saved = unsafe { std::arch::x86_64::_mm_getcsr() };
            unsafe { std::arch::x86_64::_mm_setcsr(saved | 0x8040) };
            SubnormalsFlushed { saved }
        }
        #[cfg(not(target_arch = "x86_64"))]
        SubnormalsFlushed {}
    }
}

impl Default for SubnormalsFlushed {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for SubnormalsFlushed {
    #[allow(deprecated)]
    fn drop(&mut self) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: restores the MXCSR value read in `new` on this same thread.
        unsafe {
            std::arch::x86_64::_mm_setcsr(self.saved)
        };
    }
}

/// The recorded output of one variant's run.
#[derive(Clone, Debug)]
pub struct Recording {
    /// Sample interval (s) of the frames.
    pub sample_interval_s: f64,
    /// One frame per sample, each in the channel order of `state::OutputLayout`.
    pub frames: Vec<Vec<f64>>,
    /// The seat acceleration input at each frame (seat axes, m/s²): x, y, z, roll, pitch, yaw.
    pub input: Vec<[f64; 6]>,
    pub status: VariantStatus,
    pub final_state: State<f64>,
    /// The signals a GPU kernel weighted and accumulated as it ran (`metrics::streaming::StreamPlan`);
    /// empty from the CPU solver and for a variant that failed.
    pub streamed: Vec<crate::metrics::streaming::StreamedStats>,
    /// The spectra and moments a GPU kernel reduced as it ran (`solver::reduce`); none from the CPU
    /// solver, whose frames `solver::reduce::reduce_frames` reduces by the same definitions.
    pub reduced: Option<crate::metrics::reduction::Reduced>,
}

/// Runs one variant (every lane of `T` the same) through `base`; see [`run_lanes`].
pub fn run_variant<T: Real>(
    dynamics: Dynamics<T>,
    initial: &State<f64>,
    nominal_q: &[f64],
    base: &[BaseMotion<f64>],
    time_step_s: f64,
    decimation: usize,
) -> Recording {
    run_variant_into(Stepper::new(dynamics), initial, nominal_q, base, (time_step_s, decimation), None)
}

/// [`run_variant`] with its frames fed to `sinks` (one per lane of `T`) instead of kept, when given
/// ([`run_lanes_into`]).
pub fn run_variant_into<T: Real>(
    stepper: Stepper<T>,
    initial: &State<f64>,
    nominal_q: &[f64],
    base: &[BaseMotion<f64>],
    timing: (f64, usize),
    sinks: Option<Vec<Box<dyn FrameSink>>>,
) -> Recording {
    let initials = vec![initial; T::LANES];
    let nominals = vec![nominal_q; T::LANES];
    run_lanes_into(stepper, &initials, &nominals, base, timing, sinks).swap_remove(0)
}

/// Runs `T::LANES` variants, one per lane of `dynamics` (see `Dynamics::new_lanes`), through the same
/// seat motion `base` (sampled at the solver rate, one sample per step plus the last), recording every
/// `decimation`-th step. A variant that goes unstable is flagged with the time, keeps what it recorded
/// until then and its last plausible state; the other lanes go on.
pub fn run_lanes<T: Real>(
    dynamics: Dynamics<T>,
    initials: &[&State<f64>],
    nominal_qs: &[&[f64]],
    base: &[BaseMotion<f64>],
    time_step_s: f64,
    decimation: usize,
) -> Vec<Recording> {
    run_lanes_into(Stepper::new(dynamics), initials, nominal_qs, base, (time_step_s, decimation), None)
}

/// What a run keeps of each recorded frame instead of the frame (`solver::reduce::FrameReducer`): a
/// run into sinks holds no frames, so its memory does not grow with the record.
pub trait FrameSink: Send {
    /// Recorded sample `sample`: its frame and the seat input.
    fn push(&mut self, sample: usize, frame: &[f64], input: &[f64; 6]);
    /// The reductions and the weighted signals' statistics.
    fn finish(self: Box<Self>) -> (crate::metrics::reduction::Reduced, Vec<crate::metrics::streaming::StreamedStats>);
}

/// [`run_lanes`], each lane's frames fed to its sink (one per lane) instead of kept when `sinks` is
/// given: the recordings then hold no frames and no input, and carry `reduced` and `streamed` (none
/// for a lane that failed).
pub fn run_lanes_into<T: Real>(
    stepper: Stepper<T>,
    initials: &[&State<f64>],
    nominal_qs: &[&[f64]],
    base: &[BaseMotion<f64>],
    timing: (f64, usize),
    sinks: Option<Vec<Box<dyn FrameSink>>>,
) -> Vec<Recording> {
    run_loop(stepper, initials, nominal_qs, base, timing, sinks, None)
}

/// A callback of the run loop at each recorded step: the step index, the workspace (the link poses,
/// contact forces and accelerations of that step's state) and each lane's frame just recorded. For
/// inspection (rerun recordings, `batch::run_observed`).
pub type Observer<'a, T> = dyn FnMut(usize, &Workspace<T>, &[Vec<f64>]) + 'a;

/// The one run loop: [`run_lanes_into`], calling `observe` at every recorded step when given.
pub(super) fn run_loop<T: Real>(
    mut stepper: Stepper<T>,
    initials: &[&State<f64>],
    nominal_qs: &[&[f64]],
    base: &[BaseMotion<f64>],
    (time_step_s, decimation): (f64, usize),
    mut sinks: Option<Vec<Box<dyn FrameSink>>>,
    mut observe: Option<&mut Observer<T>>,
) -> Vec<Recording> {
    let lanes = T::LANES;
    let _flush = SubnormalsFlushed::new();
    let surfaces = stepper.dynamics.contact_surfaces();
    let mut state: State<T> = State::from_lanes(initials);
    let h = T::from_f64(time_step_s);
    let range = PlausibleRange::default();
    let steps = base.len().saturating_sub(1);
    let capacity = steps / decimation.max(1) + 1;
    let mut frames: Vec<Vec<Vec<f64>>> = (0..lanes).map(|_| Vec::with_capacity(capacity)).collect();
    let mut input = Vec::with_capacity(capacity);
    let mut status = vec![VariantStatus::Ok; lanes];
    let mut last_good: Vec<Option<State<f64>>> = vec![None; lanes];
    let mut scratch = vec![Vec::new(); lanes];
    let mut previous = state.clone();
    let nominal: Vec<T> =
        (0..nominal_qs[0].len()).map(|i| T::from_lanes(&nominal_qs.iter().map(|q| q[i]).collect::<Vec<_>>())).collect();
    for n in 0..steps {
        let b0: BaseMotion<T> = base[n].cast();
        stepper.evaluate(&mut state, &b0);
        if n % decimation == 0 {
            stepper.dynamics.write_frames(&stepper.ws, &state.qd, &b0, &surfaces, &mut scratch);
            let row = base[n].input_row();
            for lane in 0..lanes {
                if status[lane] != VariantStatus::Ok {
                    continue;
                }
                match sinks.as_mut() {
                    Some(sinks) => sinks[lane].push(n / decimation, &scratch[lane], &row),
                    None => frames[lane].push(scratch[lane].clone()),
                }
            }
            if sinks.is_none() {
                input.push(row);
            }
            if let Some(observe) = observe.as_mut() {
                observe(n, &stepper.ws, &scratch);
            }
        }
        previous.clone_from(&state);
        stepper.advance(&mut state, base, n, h);
        let flags = stepper.implausible_lanes(&state, &nominal, &range);
        for lane in 0..lanes {
            if status[lane] != VariantStatus::Ok || flags.lane(lane) == 0.0 {
                continue;
            }
            let reason = stepper
                .implausible(&state, lane, nominal_qs[lane], &range)
                .unwrap_or_else(|| "a joint velocity exceeded 1e6 rad/s or m/s".into());
            status[lane] = VariantStatus::Unstable { time_s: (n + 1) as f64 * time_step_s, reason };
            last_good[lane] = Some(previous.lane(lane));
        }
        if status.iter().all(|s| *s != VariantStatus::Ok) {
            break;
        }
    }
    let finals: Vec<State<f64>> =
        last_good.into_iter().enumerate().map(|(lane, good)| good.unwrap_or_else(|| state.lane(lane))).collect();
    recordings(time_step_s * decimation as f64, frames, &input, status, finals, sinks)
}

/// Each lane's recording: its frames (and the input beside them), status and final state, and what its
/// sink reduced (none for a lane that failed).
fn recordings(
    sample_interval_s: f64,
    frames: Vec<Vec<Vec<f64>>>,
    input: &[[f64; 6]],
    status: Vec<VariantStatus>,
    finals: Vec<State<f64>>,
    sinks: Option<Vec<Box<dyn FrameSink>>>,
) -> Vec<Recording> {
    let mut sinks = sinks.map(|s| s.into_iter().map(Some).collect::<Vec<_>>());
    frames
        .into_iter()
        .zip(status)
        .zip(finals)
        .enumerate()
        .map(|(lane, ((frames, status), final_state))| {
            let sink = sinks.as_mut().and_then(|s| s[lane].take());
            let (reduced, streamed) = match sink {
                Some(sink) if status == VariantStatus::Ok => {
                    let (reduced, streamed) = sink.finish();
                    (Some(reduced), streamed)
                }
                _ => (None, Vec::new()),
            };
            Recording {
                sample_interval_s,
                input: input[..frames.len()].to_vec(),
                frames,
                status,
                final_state,
                streamed,
                reduced,
            }
        })
        .collect()
}
