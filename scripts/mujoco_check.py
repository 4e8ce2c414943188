"""The exported occupant in MuJoCo against ridesweep (issue 17): the two engines check each other.

ridesweep runs seed 001's M50 (erect, high back support) without head-in-space feedback and without
integral action (the linear variant both engines can express) under 60 s of vertical random vibration
(0.5-20 Hz, 0.1 m/s^2 r.m.s.: the linear regime), recording the seat input and every sensor at the solver rate; `ridesweep
export` writes the same variant as MJCF. MuJoCo (development tool: `pip install mujoco`, never a
dependency of the binary) steps the exported model with RK4 at the same 1 ms step under the same seat
acceleration, applied as gravity g - a_seat(t) in the seat's frame; the absolute acceleration of each
sensor site is R * accelerometer + g. Both records go through the same Welch H1 estimator (scipy's
defaults: periodic Hann, 50 % overlap, mean removed, 10.24 s segments) over the same analysis window;
the head, chest and pelvis transmissibility of the two engines must agree within 2 % over 0.5-20 Hz.
(Measured 2026-12-21: 0.14 % at most. At 0.5 m/s^2 the largest difference is 4.6 %, at 19.5 Hz on the
head, where ridesweep's own time-domain response departs by as much from its linearisation, which
MuJoCo's linear export follows: that is the nonlinearity of ridesweep's contacts, not a difference of
the engines.)

    python3 scripts/mujoco_check.py RIDESWEEP_BINARY [--bench]

With --bench it also finds MuJoCo's largest step (RK4 or implicitfast, 0.5-8 ms) whose head, chest and
pelvis transmissibility stays within 1 % of MuJoCo's own converged reference (RK4 at 0.25 ms), and
finds ridesweep's largest ROS34PW2 step (2-10 ms) within 1 % of ridesweep's own converged reference
(RK4 at 0.1 ms, f64), and prints the side-by-side throughput: MuJoCo's `rollout` over 64 copies of the
exported occupant at its step, and ridesweep's sweep of 64 ANSUR II men at its 1 ms RK4 step and at
that ROS34PW2 step (its "stepping" figure, variant set-up excluded, recording and reductions
included), both on two threads of this machine.
"""

import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
import pyarrow.parquet as pq
from scipy import signal

TOLERANCE = 0.02
BAND_HZ = (0.5, 20.0)
SENSORS = ["head", "chest", "pelvis"]

SWEEP = """schema_version = 1
name = "mujoco_check"

[population]
subjects = ["M50"]

[seat]
postures = ["erect_high"]

[model]
features = ["no_head_in_space"]
parameters = "no_integral.toml"

[excitation]
kind = "random_wideband"
axis = "z"
band_hz = [0.5, 20.0]
rms_mps2 = 0.1
settling_s = 2.0
phase_in_s = 2.0
duration_s = 60.0
seed = 7

[solver]
time_step_s = 0.001
precision = "f64"

[output]
sample_rate_hz = 1000.0
welch_segment_s = 10.24
timeseries = true

[output.spectra]
sensors = ["head", "chest", "pelvis"]
methods = ["welch_h1"]
"""
ANALYSIS_START_S = 4.0
SEGMENT = 10240


def run_ridesweep(binary: str, folder: Path) -> None:
    (folder / "no_integral.toml").write_text(
        'source = "mujoco check: integral action off"\n[parameters]\nintegral_rate_per_s = 0.0\n'
    )
    (folder / "sweep.toml").write_text(SWEEP)
    for args in (
        ["run", "sweep.toml", "--out", "run", "--backend", "cpu"],
        ["export", "sweep.toml", "--variant", "0", "--mjcf", "occupant.xml"],
    ):
        done = subprocess.run([binary, "--quiet", *args], cwd=folder, capture_output=True, text=True)
        if done.returncode != 0:
            sys.exit(f"ridesweep {' '.join(args)} failed:\n{done.stderr}")


def run_mujoco(xml: Path, seat_accel: np.ndarray, step_s: float | None = None,
               integrator: str = "RK4") -> dict[str, np.ndarray]:
    """Absolute accelerations (seat axes) of each sensor site, one row per step of `seat_accel` (at the
    model's step, or at `step_s` with `integrator`)."""
    model = mujoco.MjModel.from_xml_path(str(xml))
    if step_s is not None:
        model.opt.timestep = step_s
        model.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    g = model.opt.gravity.copy()
    sites = {s: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, s) for s in SENSORS}
    sensors = {s: model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, f"{s}_accel")] for s in SENSORS}
    out = {s: np.empty((len(seat_accel), 3)) for s in SENSORS}
    for k, a in enumerate(seat_accel):
        model.opt.gravity[:] = g - a
        mujoco.mj_step(model, data)
        for s in SENSORS:
            rot = data.site_xmat[sites[s]].reshape(3, 3)
            out[s][k] = rot @ data.sensordata[sensors[s] : sensors[s] + 3] + g
    return out


BENCH_POPULATION = """schema_version = 1
name = "bench_men"
[sample]
source = "ansur2"
count = 64
female_fraction = 0.0
design = "latin_hypercube"
seed = 3
truncate = ["M05", "M95"]
"""


def with_step(sweep: str, step_s: float, integrator: str, rate_hz: float) -> str:
    """`sweep` at solver step `step_s` with `integrator`, recording at `rate_hz`."""
    return (
        sweep.replace("time_step_s = 0.001", f'time_step_s = {step_s!r}\nintegrator = "{integrator}"')
        .replace("sample_rate_hz = 1000.0", f"sample_rate_hz = {rate_hz!r}")
    )


def record_rate(step_s: float, at_most_hz: float) -> float:
    """The highest rate at most `at_most_hz` that divides the solver rate 1/`step_s`."""
    steps = round(1.0 / (step_s * at_most_hz))
    return 1.0 / (step_s * max(steps, 1))


def ridesweep_throughput(binary: str, folder: Path, precision: str, step_s: float = 0.001,
                         integrator: str = "rk4") -> float:
    """ridesweep's stepping throughput (occupant-s/s, two threads) over 64 men and 5.76 s of input (a
    whole number of steps at every step searched)."""
    (folder / "men.toml").write_text(BENCH_POPULATION)
    sweep = (
        with_step(SWEEP, step_s, integrator, record_rate(step_s, 200.0))
        .replace('subjects = ["M50"]', 'file = "men.toml"')
        .replace("settling_s = 2.0", "settling_s = 0.0")
        .replace("phase_in_s = 2.0", "phase_in_s = 0.64")
        .replace("duration_s = 60.0", "duration_s = 5.12")
        .replace('precision = "f64"', f'precision = "{precision}"')
        .replace("welch_segment_s = 10.24", "welch_segment_s = 2.56")
        .replace("timeseries = true", "timeseries = false")
    )
    name = f"bench_{precision}_{integrator}_{step_s}"
    (folder / f"{name}.toml").write_text(sweep)
    done = subprocess.run(
        [binary, "--threads", "2", "run", f"{name}.toml", "--out", name, "--backend", "cpu"],
        cwd=folder, capture_output=True, text=True,
    )
    found = re.search(r"\(([0-9.]+) occupant-s/s", done.stderr)
    if done.returncode != 0 or not found:
        sys.exit(f"ridesweep bench failed:\n{done.stderr}")
    return float(found.group(1))


def mujoco_throughput(xml: Path, step_s: float, integrator: str, batch: int = 64, seconds: float = 5.0) -> float:
    """MuJoCo's rollout throughput (occupant-s/s, two threads) from the equilibrium, slightly disturbed."""
    from mujoco import rollout

    model = mujoco.MjModel.from_xml_path(str(xml))
    model.opt.timestep = step_s
    model.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
    datas = [mujoco.MjData(model) for _ in range(2)]
    mujoco.mj_resetDataKeyframe(model, datas[0], 0)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, datas[0], state0, spec)
    rng = np.random.default_rng(1)
    initial = np.tile(state0, (batch, 1))
    initial[:, 1 + model.nq : 1 + model.nq + model.nv] += 0.01 * rng.standard_normal((batch, model.nv))
    nstep = int(round(seconds / model.opt.timestep))
    started = time.perf_counter()
    rollout.rollout(model, datas, initial, nstep=nstep)
    return batch * seconds / (time.perf_counter() - started)


def resampled(x: np.ndarray, rate_hz: float, step_s: float) -> np.ndarray:
    """`x` (sampled at `rate_hz`) at every `step_s`, linearly interpolated (the input holds nothing above
    20 Hz: the error is below 0.1 % there at a 1 ms grid)."""
    t = np.arange(len(x)) / rate_hz
    t_new = np.arange(0.0, t[-1], step_s)
    return np.stack([np.interp(t_new, t, x[:, a]) for a in range(x.shape[1])], axis=1)


def mujoco_step_search(xml: Path, seat: np.ndarray, rate_hz: float) -> list[tuple[str, float, float]]:
    """For RK4 and implicitfast at steps 0.5-8 ms: the largest difference of the head, chest and pelvis
    transmissibility from MuJoCo's own converged reference (RK4 at 0.25 ms), or inf where it is unstable."""
    def response(step_s: float, integrator: str) -> dict[str, np.ndarray] | None:
        x = resampled(seat, rate_hz, step_s)
        out = run_mujoco(xml, x, step_s, integrator)
        start = int(round(ANALYSIS_START_S / step_s))
        segment = int(round(SEGMENT / rate_hz / step_s))
        curves = {}
        for s in SENSORS:
            if not np.all(np.isfinite(out[s])):
                return None
            f, pxy = signal.csd(x[start:, 2], out[s][start:, 2], fs=1 / step_s, nperseg=segment)
            _, pxx = signal.welch(x[start:, 2], fs=1 / step_s, nperseg=segment)
            band = (f >= BAND_HZ[0]) & (f <= BAND_HZ[1])
            curves[s] = np.abs(pxy / pxx)[band]
        return curves

    reference = response(0.00025, "RK4")
    rows = []
    for integrator in ("RK4", "implicitfast"):
        for step_s in (0.0005, 0.001, 0.002, 0.004, 0.008):
            got = response(step_s, integrator)
            error = np.inf if got is None else max(np.abs(got[s] / reference[s] - 1).max() for s in SENSORS)
            rows.append((integrator, step_s, error))
    return rows


def ridesweep_step_search(binary: str, folder: Path) -> list[tuple[str, float, float]]:
    """ridesweep's own converged reference (RK4 at 0.1 ms, f64) and the largest difference of the head,
    chest and pelvis transmissibility from it of RK4 at 1 ms and ROS34PW2 at 2-10 ms, over 0.5-20 Hz."""
    def response(step_s: float, integrator: str) -> dict[str, np.ndarray] | None:
        name = f"step_{integrator}_{step_s}"
        rate = record_rate(step_s, 1000.0)
        (folder / f"{name}.toml").write_text(with_step(SWEEP, step_s, integrator, rate))
        done = subprocess.run([binary, "--quiet", "run", f"{name}.toml", "--out", name, "--backend", "cpu"],
                              cwd=folder, capture_output=True, text=True)
        if done.returncode != 0:
            sys.exit(f"ridesweep {name} failed:\n{done.stderr}")
        series = pq.read_table(next((folder / name / "timeseries").glob("*.parquet")))
        x = np.asarray(series.column("seat.accel_z_mps2"))
        start, segment = int(round(ANALYSIS_START_S * rate)), int(round(SEGMENT / 1000.0 * rate))
        curves = {}
        for s in SENSORS:
            y = np.asarray(series.column(f"{s}.accel_z_mps2"))
            if not np.all(np.isfinite(y)):
                return None
            f, pxy = signal.csd(x[start:], y[start:], fs=rate, nperseg=segment)
            _, pxx = signal.welch(x[start:], fs=rate, nperseg=segment)
            band = (f >= BAND_HZ[0]) & (f <= BAND_HZ[1])
            curves[s] = np.abs(pxy / pxx)[band]
        return curves

    reference = response(0.0001, "rk4")
    rows = []
    for integrator, step_s in [("rk4", 0.001)] + [("ros34pw2", h) for h in (0.002, 0.004, 0.005, 0.0064, 0.008, 0.01)]:
        got = response(step_s, integrator)
        error = np.inf if got is None else max(np.abs(got[s] / reference[s] - 1).max() for s in SENSORS)
        rows.append((integrator, step_s, error))
    return rows


def h1(x: np.ndarray, y: np.ndarray, rate_hz: float, segment: int = SEGMENT) -> tuple[np.ndarray, np.ndarray]:
    """|H1| = |Pxy / Pxx| by Welch (scipy's defaults) over segments of `segment` samples."""
    f, pxy = signal.csd(x, y, fs=rate_hz, nperseg=segment)
    _, pxx = signal.welch(x, fs=rate_hz, nperseg=segment)
    return f, np.abs(pxy / pxx)


def main() -> int:
    binary = str(Path(sys.argv[1]).resolve()) if len(sys.argv) > 1 else "ridesweep"
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        run_ridesweep(binary, folder)
        series = pq.read_table(next((folder / "run" / "timeseries").glob("*.parquet")))
        time_s = np.asarray(series.column("time_s"))
        rate = 1.0 / (time_s[1] - time_s[0])
        seat = np.stack([np.asarray(series.column(f"seat.accel_{a}_mps2")) for a in "xyz"], axis=1)
        mj = run_mujoco(folder / "occupant.xml", seat)
        start = int(round(ANALYSIS_START_S * rate))
        worst = 0.0
        print(f"{'sensor':<8} {'f (Hz)':>7} {'ridesweep':>10} {'MuJoCo':>10} {'diff %':>7}")
        for s in SENSORS:
            rs_out = np.asarray(series.column(f"{s}.accel_z_mps2"))
            f, t_rs = h1(seat[start:, 2], rs_out[start:], rate)
            _, t_mj = h1(seat[start:, 2], mj[s][start:, 2], rate)
            band = (f >= BAND_HZ[0]) & (f <= BAND_HZ[1])
            diff = np.abs(t_mj[band] / t_rs[band] - 1.0)
            worst = max(worst, diff.max())
            for target in (0.5, 1.0, 2.0, 4.0, 5.0, 8.0, 12.0, 20.0):
                i = np.argmin(np.abs(f - target))
                print(f"{s:<8} {f[i]:7.2f} {t_rs[i]:10.4f} {t_mj[i]:10.4f} {100 * (t_mj[i] / t_rs[i] - 1):7.2f}")
            print(f"{s}: largest difference {100 * diff.max():.2f} % at {f[band][np.argmax(diff)]:.2f} Hz")
        ok = worst <= TOLERANCE
        print(f"MuJoCo {mujoco.__version__} against ridesweep: largest difference {100 * worst:.2f} % "
              f"({'within' if ok else 'outside'} {100 * TOLERANCE:.0f} %)")
        if "--bench" in sys.argv:
            rows = mujoco_step_search(folder / "occupant.xml", seat, rate)
            print("MuJoCo's step against its own converged reference (RK4, 0.25 ms), largest difference:")
            for integrator, step_s, error in rows:
                shown = "unstable (diverges)" if not error <= 1.0 else f"{100 * error:.2f} %"
                print(f"  {integrator:<13} {1000 * step_s:4.1f} ms  {shown}")
            fine = [r for r in rows if r[2] <= 0.01]
            integrator, step_s, _ = max(fine, key=lambda r: r[1])
            mj = mujoco_throughput(folder / "occupant.xml", step_s, integrator)
            print(f"{'engine':<34} {'occupant-s/s':>12} {'ratio':>7}   (2 threads, batch 64)")
            print(f"{f'MuJoCo {mujoco.__version__}, {integrator} {1000 * step_s:g} ms':<34} {mj:12.1f} {1.0:7.2f}")
            ours = ridesweep_step_search(binary, folder)
            print("ridesweep's step against its own converged reference (RK4, 0.1 ms), largest difference:")
            for integrator, step_s, error in ours:
                shown = "unstable (diverges)" if not error <= 1.0 else f"{100 * error:.2f} %"
                print(f"  {integrator:<13} {1000 * step_s:4.1f} ms  {shown}")
            best_integrator, best_step, _ = max((r for r in ours if r[2] <= 0.01), key=lambda r: r[1])
            table = []
            for precision in ("f64", "f32"):
                for integrator, step_s in (("rk4", 0.001), (best_integrator, best_step)):
                    rs = ridesweep_throughput(binary, folder, precision, step_s, integrator)
                    table.append((f"ridesweep cpu {precision}, {integrator} {1000 * step_s:g} ms", rs))
            for label, rs in table:
                print(f"{label:<34} {rs:12.1f} {rs / mj:7.2f}")
        return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
