"""The Python package as a notebook user meets it: the quickstart run and its tables, ISO 2631-1 on a
record, a population, the model, errors as exceptions, and the `ridesweep` command on the path."""

import math
import pathlib
import shutil
import subprocess

import polars as pl
import pytest

import ridesweep

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_the_quickstart_runs_and_its_tables_open(tmp_path):
    run = ridesweep.run(ROOT / "sweeps" / "quickstart.toml", tmp_path / "q")
    metrics, variants = run["metrics"], run["variants"]
    assert isinstance(metrics, pl.DataFrame) and metrics.height == 3
    assert variants["subject"].to_list() == ["ansur_F05", "M50", "ansur_M95"]
    assert (metrics["status"] == "ok").all()
    # The head's vertical a_w is a fraction of the seat's 1 m/s² r.m.s. input, weighted by Wk.
    assert metrics["head_aw_z_mps2"].is_between(0.1, 2.0).all()
    assert run["manifest"]["variants_in_sweep"] == 3
    reopened = ridesweep.open_run(tmp_path / "q")
    assert reopened["metrics"].equals(metrics)
    # The same sweep in three shards: open_run asks for the merge, which gives the same tables.
    for i in (1, 2, 3):
        ridesweep.cli("--quiet", "run", str(ROOT / "sweeps" / "quickstart.toml"), "--out", str(tmp_path / "s"),
                      "--backend", "cpu", "--shard", f"{i}/3")
    with pytest.raises(RuntimeError, match="a sharded run, not merged"):
        ridesweep.open_run(tmp_path / "s")
    merged = ridesweep.merge(tmp_path / "s")
    assert merged["metrics"].equals(metrics) and len(merged["manifest"]["shards"]) == 3


def test_iso2631_of_a_sine_is_the_weighting_factor(tmp_path):
    # A 4 Hz sine of 1 m/s² amplitude: a_w = |Wk(4 Hz)|/√2 (ISO 2631-1 Table 3: Wk = 0.967 at 4 Hz).
    rate = 500.0
    samples = [math.sin(2 * math.pi * 4.0 * i / rate) for i in range(int(20 * rate))]
    row = ridesweep.iso2631(samples, rate, axis="z", exposure_h=2.0)
    aw = row["aw_z_mps2"][0]
    assert abs(aw - 0.967 / math.sqrt(2)) < 0.01 * aw
    # Directive 2002/44/EC Annex B.1: A(8) = a_w·(2 h / 8 h)^½.
    assert abs(row["a8_mps2"][0] - aw / 2) < 1e-9
    assert row["directive_a8"][0] == "below_action_value"
    in_g = ridesweep.iso2631(samples, rate, unit="g")
    assert abs(in_g["aw_z_g"][0] - aw / 9.80665) < 1e-12


def test_a_population_and_the_model(tmp_path):
    table = ridesweep.population(ROOT / "populations" / "ansur_mixed.toml")
    assert table.height >= 1 and "seat_pan_static_load_n" in table.columns
    # The seat pan carries part of the body weight: more than none, less than all of it.
    weight = table["mass_kg"] * 9.81
    assert ((table["seat_pan_static_load_n"] > 0) & (table["seat_pan_static_load_n"] < weight)).all()
    m = ridesweep.model("M50", "rig_david")
    assert m["dof_count"] == 26
    assert abs(m["total_mass_kg"] - 75.3) < 1e-9
    assert abs(m["links"]["mass_kg"].sum() - 75.3) < 1e-9


def test_errors_are_exceptions_with_the_command_lines_text(tmp_path):
    with pytest.raises(ValueError, match="valid: seat, backrest, feet"):
        ridesweep.iso2631([0.0] * 1000, 100.0, point="knee")
    with pytest.raises(RuntimeError, match="at least 1 s"):
        ridesweep.iso2631([0.0, 1.0], 100.0)
    with pytest.raises(ValueError, match="0 samples"):
        ridesweep.iso2631([], 100.0)
    with pytest.raises(ValueError, match="rate_hz"):
        ridesweep.iso2631([0.0] * 1000, float("nan"))
    with pytest.raises(RuntimeError, match="every sample must be finite"):
        ridesweep.iso2631([0.0] * 999 + [float("inf")], 100.0)
    with pytest.raises(RuntimeError, match="not a known subject"):
        ridesweep.model("M51")
    bad = tmp_path / "bad.toml"
    bad.write_text("schema_version = 1\n[population]\nsubjects = []\n")
    with pytest.raises(ridesweep.ValidationError, match="bad.toml") as caught:
        ridesweep.run(bad, tmp_path / "out")
    assert caught.value.file.endswith("bad.toml") and caught.value.problems, caught.value
    with pytest.raises(RuntimeError, match="no manifest.json"):
        ridesweep.open_run(tmp_path / "nothing")


def test_the_command_is_on_the_path(tmp_path):
    exe = shutil.which("ridesweep")
    assert exe is not None
    done = subprocess.run([exe, "validate", str(ROOT / "sweeps" / "quickstart.toml")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    done = subprocess.run([exe, "iso2631", str(tmp_path / "missing.csv")], capture_output=True, text=True)
    assert done.returncode == 1 and "missing.csv" in done.stderr
