"""A gap-diagnosis case measured outside ridesweep (issue 16, item 5): MuJoCo is the "real" rig.

The truth is eight ANSUR II men (stature P30-P70) exported by `ridesweep export` as MJCF with one
library effect on at a value that is not the model's default (EFFECTS below: the axial spine's
compliance, `gain.t12.axial.kp` 24 kN/m against 48 by default; or the cushion's shear restraint,
25 kN/m against 10), without head-in-space feedback and without integral action (what MuJoCo can
express, as in scripts/mujoco_check.py). MuJoCo (development tool, never a
dependency of the binary) steps each man with RK4 at 1 ms under four conditions: fore-aft and
vertical random vibration at 0.5 m/s^2 r.m.s., vertical at 0.2 m/s^2, and vertical with the low back
support. The excitation is this script's own multi-sine (flat acceleration lines 0.5-20 Hz on the
record's frequency grid, random phases, a 2 s raised-cosine phase-in), applied as gravity g - a_seat(t).
Head, chest and pelvis accelerations go through Welch H1 (scipy's defaults, 4 s segments) after 5 s;
the "measured" data are the mean over the eight men with their between-subject standard deviation,
as a study would report them.

ridesweep then diagnoses these data with a base model that lacks the effect (`no_spine_compression`:
the spine axially rigid; `no_seat_shear`: the cushion holds the buttocks by friction alone), fitting one occupant (ansur_M50) to the vertical and fore-aft conditions at
the high back support and holding out the low-back-support condition. The MuJoCo occupant differs from
ridesweep's in more than the effect: its seat contacts are linear springs about the equilibrium (no
lift-off, no stiffening), its friction is the sticking branch's damper, so the diagnosis has to name
the effect through a background that no candidate models.

    python3 scripts/mujoco_gap_case.py RIDESWEEP_BINARY [--effect spine_compression|seat_shear] [--out DIR]

It prints the verdict, the ranking and the fitted parameters, writes the case (diag.toml,
measured.csv, diagnosis/) into DIR (default a temporary folder), and exits 1 unless the verdict names
the effect.
"""

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mujoco_check import h1, run_mujoco  # noqa: E402

# The effect MuJoCo's occupant has and the base lacks: its parameter and the truth's value.
EFFECTS = {
    "spine_compression": ("gain.t12.axial.kp", 24_000.0),
    "seat_shear": ("seat.cushion_shear_stiffness_n_per_m", 25_000.0),
}
SUBJECTS = [f"ansur_M{p}" for p in (30, 36, 41, 47, 53, 59, 64, 70)]
STEP_S = 0.001
PHASE_IN_S = 2.0
SETTLE_S = 5.0
RECORD_S = 40.0
SEGMENT_S = 4.0
BAND_HZ = (0.5, 20.0)
REPORTED_HZ = (0.75, 20.0)
# (id, input axis, r.m.s. m/s^2, posture, seed)
CONDITIONS = [
    ("x_hi", "x", 0.5, "erect_high", 11),
    ("z_hi", "z", 0.5, "erect_high", 12),
    ("z_lo", "z", 0.2, "erect_high", 13),
    ("z_low_support", "z", 0.5, "erect_low", 14),
]
HOLDOUT = "z_low_support"
# Output axes per input axis: the in-line response everywhere, and the head's cross-axis one.
CHANNELS = {"x": [("head", "x"), ("head", "z"), ("chest", "x"), ("pelvis", "x")],
            "z": [("head", "z"), ("head", "x"), ("chest", "z"), ("pelvis", "z")]}
FIT_PARAMETERS = """
[[parameters]]
name = "seat.buttock_stiffness_n_per_m"
group = "intrinsic"
min = 10000.0
max = 150000.0
scale = "log"

[[parameters]]
name = "seat.buttock_damping_n_s_per_m"
group = "intrinsic"
min = 20.0
max = 2000.0
scale = "log"

[[parameters]]
name = "seat.backrest_stiffness_n_per_m"
group = "intrinsic"
min = 5000.0
max = 150000.0
scale = "log"

[[parameters]]
name = "gain.t12.pitch.kp"
group = "intrinsic"
min = 50.0
max = 3000.0
scale = "log"

[[parameters]]
name = "gain.lower_neck.pitch.kp"
group = "intrinsic"
min = 100.0
max = 8000.0
scale = "log"
"""


def export(binary: str, folder: Path, effect: str, subject: str, posture: str) -> Path:
    """`subject` in `posture` with the truth's `effect`, as MJCF (ridesweep export)."""
    name, value = EFFECTS[effect]
    (folder / "truth.toml").write_text(
        f'source = "mujoco gap case: integral action off, {effect} at {value}"\n'
        f'[parameters]\nintegral_rate_per_s = 0.0\n"{name}" = {value}\n'
    )
    sweep = folder / f"{subject}_{posture}.toml"
    sweep.write_text(
        f'schema_version = 1\nname = "truth"\n[population]\nsubjects = ["{subject}"]\n'
        f'[seat]\npostures = ["{posture}"]\n[model]\nfeatures = ["no_head_in_space"]\nparameters = "truth.toml"\n'
        '[excitation]\nkind = "random_wideband"\naxis = "z"\nband_hz = [0.5, 20.0]\nrms_mps2 = 0.1\n'
        'settling_s = 0.0\nphase_in_s = 1.0\nduration_s = 5.0\nseed = 1\n'
        f'[solver]\ntime_step_s = {STEP_S}\nprecision = "f64"\n[output]\nsample_rate_hz = 200.0\nwelch_segment_s = 4.0\ntimeseries = false\n'
    )
    xml = folder / f"{subject}_{posture}.xml"
    if xml.exists():
        return xml
    done = subprocess.run([binary, "--quiet", "export", sweep.name, "--mjcf", xml.name], cwd=folder,
                          capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"ridesweep export {sweep.name} failed:\n{done.stderr}")
    return xml


def excitation(axis: str, rms_mps2: float, seed: int) -> np.ndarray:
    """Seat acceleration (one row per step, seat axes): flat lines over BAND_HZ on the grid 1/T with
    random phases, scaled to `rms_mps2`, phased in by a raised cosine."""
    total_s = SETTLE_S + RECORD_S
    n = int(round(total_s / STEP_S))
    t = np.arange(n) * STEP_S
    freqs = np.arange(1, n // 2) / total_s
    lines = freqs[(freqs >= BAND_HZ[0]) & (freqs <= BAND_HZ[1])]
    phases = np.random.default_rng(seed).uniform(0.0, 2 * np.pi, len(lines))
    a = np.zeros(n)
    for f, p in zip(lines, phases):
        a += np.cos(2 * np.pi * f * t + p)
    a *= rms_mps2 / np.sqrt(len(lines) / 2.0)
    ramp = t < PHASE_IN_S
    a[ramp] *= 0.5 * (1 - np.cos(np.pi * t[ramp] / PHASE_IN_S))
    out = np.zeros((n, 3))
    out[:, "xyz".index(axis)] = a
    return out


def measure(binary: str, folder: Path, effect: str) -> list[str]:
    """The measured CSV's rows: per condition, channel and frequency, the mean over SUBJECTS of
    MuJoCo's H1 and the between-subject standard deviation."""
    rows = []
    start = int(round(SETTLE_S / STEP_S))
    for cid, axis, rms, posture, seed in CONDITIONS:
        seat = excitation(axis, rms, seed)
        gains = {ch: [] for ch in CHANNELS[axis]}
        for subject in SUBJECTS:
            xml = export(binary, folder, effect, subject, posture)
            response = run_mujoco(xml, seat)
            for sensor, out_axis in CHANNELS[axis]:
                x, y = seat[start:, "xyz".index(axis)], response[sensor][start:, "xyz".index(out_axis)]
                f, g = h1(x, y, 1.0 / STEP_S, int(round(SEGMENT_S / STEP_S)))
                gains[(sensor, out_axis)].append(g)
        keep = (f >= REPORTED_HZ[0]) & (f <= REPORTED_HZ[1])
        for (sensor, out_axis), g in gains.items():
            g = np.array(g)[:, keep]
            for fk, mean, sd in zip(f[keep], g.mean(axis=0), g.std(axis=0, ddof=1)):
                rows.append(f"{cid},{sensor},accel,{out_axis},{fk:g},{mean:.8e},{sd:.8e}")
        print(f"measured {cid}: {len(SUBJECTS)} men in MuJoCo", file=sys.stderr)
    return rows


def diagnosis_file(effect: str) -> str:
    conditions = []
    for cid, axis, rms, posture, seed in CONDITIONS:
        conditions.append(
            f'[[conditions]]\nid = "{cid}"\nposture = "{posture}"\nsubject = "ansur_M50"\n'
            f'features = ["no_head_in_space", "no_{effect}"]\n'
            "fixed_parameters = { integral_rate_per_s = 0.0 }\n"
            f'excitation = {{ kind = "random_wideband", axis = "{axis}", band_hz = [{BAND_HZ[0]}, {BAND_HZ[1]}], '
            f"rms_mps2 = {rms}, settling_s = 3.0, phase_in_s = {PHASE_IN_S}, duration_s = {RECORD_S}, seed = {seed} }}\n"
        )
    return (
        f'schema_version = 1\nname = "mujoco_{effect}"\nobjective = "log_gain"\nevaluation = "linearised"\n'
        f"welch_segment_s = {SEGMENT_S}\n\n[measured]\nfile = \"measured.csv\"\nkind = \"transfer_function\"\n\n"
        "[optimiser]\nkind = \"cmaes\"\nmax_generations = 80\nstall_generations = 15\nstarts = 1\nseed = 7\n\n"
        f'[diagnosis]\nholdout = ["{HOLDOUT}"]\nsubjects = {len(SUBJECTS)}.0\ndiscrepancy = 0.03\n'
        # The verdict and the ranking are the check: Laplace intervals (the profile intervals are
        # tests/calibration.rs's).
        'intervals = "laplace"\n\n'
        + "\n".join(conditions) + FIT_PARAMETERS
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("binary")
    parser.add_argument("--effect", choices=sorted(EFFECTS), default="spine_compression")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    binary = str(Path(args.binary).resolve())
    with tempfile.TemporaryDirectory() as tmp:
        folder = (args.out or Path(tmp)).resolve()
        folder.mkdir(parents=True, exist_ok=True)
        header = "# MuJoCo: mean over 8 ANSUR II men of Welch H1; spread = between-subject sd (scripts/mujoco_gap_case.py)"
        rows = measure(binary, folder, args.effect)
        (folder / "measured.csv").write_text(
            "\n".join([header, "condition_id,sensor,quantity,output_axis,freq_hz,gain,spread", *rows]) + "\n"
        )
        (folder / "diag.toml").write_text(diagnosis_file(args.effect))
        done = subprocess.run([binary, "--quiet", "diagnose", "diag.toml", "--out", "diagnosis"], cwd=folder,
                              capture_output=True, text=True)
        if done.returncode != 0:
            sys.exit(f"ridesweep diagnose failed:\n{done.stderr}")
        report = json.loads((folder / "diagnosis" / "diagnosis.json").read_text())
        print(f"verdict {report['verdict']} ({report.get('effect')}); base training chi2 "
              f"{report['base']['train_chi2']:.1f} on {report['base']['train_points']} points")
        for c in report["candidates"][:5]:
            fitted = ", ".join(f"{p['name']} {p['value']:.4g}" for p in c["parameters"])
            print(f"  {c['rank']}. {c['name']:<18} held-out gain {c['heldout_gain_nats']:9.1f} nats, "
                  f"closure {c['overall']['closure']:.2f}, accepted {c['accepted']}; {fitted}")
        name, value = EFFECTS[args.effect]
        print(f"truth: {args.effect}, {name} {value:g}; "
              f"{report['cost']['wall_s']:.0f} s, {report['cost']['model_evaluations']} evaluations")
        return 0 if report.get("effect") == args.effect else 1


if __name__ == "__main__":
    sys.exit(main())
