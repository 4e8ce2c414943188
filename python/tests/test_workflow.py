"""The Python workflow: a sweep from a dict gives the same run as its file, a run's tables are lazy
frames, a bad sweep raises ValidationError with every problem, numpy arrays go into ISO 2631-1, a run
shows its progress and stops on Ctrl-C with its finished batches kept, and the commands for studies,
reports, validation and biofidelity."""

import _thread
import math
import pathlib
import threading
import time
import tomllib

import numpy as np
import polars as pl
import pytest

import ridesweep

ROOT = pathlib.Path(__file__).resolve().parents[2]
QUICKSTART = ROOT / "sweeps" / "quickstart.toml"


def short_quickstart() -> dict:
    """The quickstart's tables with a shorter record (the same sweep otherwise)."""
    sweep = tomllib.loads(QUICKSTART.read_text())
    sweep["excitation"]["duration_s"] = 6.0
    sweep["excitation"]["settling_s"] = 1.0
    sweep["excitation"]["phase_in_s"] = 1.0
    sweep["output"]["welch_segment_s"] = 2.0
    return sweep


def test_a_sweep_from_a_dict_runs_as_its_file_does(tmp_path):
    tables = short_quickstart()
    from_dict = ridesweep.Sweep.from_dict(tables, folder=ROOT / "sweeps")
    assert "3 variant(s)" in from_dict.description
    run = from_dict.run(tmp_path / "d", progress=False)
    assert isinstance(run, ridesweep.Run) and isinstance(run.metrics, pl.LazyFrame)
    # The same sweep written as a file by hand (tomllib read it; the tables are the file's).
    text = QUICKSTART.read_text()
    for old, new in [("duration_s = ", "duration_s = 6.0 #"), ("settling_s = ", "settling_s = 1.0 #"), ("phase_in_s = ", "phase_in_s = 1.0 #"),
                     ("welch_segment_s = ", "welch_segment_s = 2.0 #")]:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    (tmp_path / "f.toml").write_text(text)
    by_file = ridesweep.Sweep.from_file(tmp_path / "f.toml").run(tmp_path / "f", progress=False)
    cols = ["variant_id", "head_aw_z_mps2", "pelvis_vibration_total_value_mps2", "seat_transmissibility_z_pelvis"]
    a = run.metrics.select(cols).collect()
    b = by_file.metrics.select(cols).collect()
    assert a.equals(b)
    # Lazy: a filter reads only what it needs, and the sweep it ran is kept in the folder.
    heads = run.spectra.filter((pl.col("sensor") == "head") & (pl.col("method") == "welch_h1")).collect()
    assert heads.height > 0 and set(heads["sensor"].unique()) == {"head"}
    assert tomllib.loads((tmp_path / "d" / "sweep.toml").read_text()) == tables
    assert run["summary"] == run.summary and run["manifest"]["variants_in_sweep"] == 3


def test_a_bad_sweep_raises_validation_error_with_every_problem(tmp_path):
    tables = short_quickstart()
    tables["seat"]["postures"] = ["erect_high", "lounging"]
    tables["solver"]["time_step_s"] = -1.0
    with pytest.raises(ridesweep.ValidationError) as caught:
        ridesweep.Sweep.from_dict(tables)
    problems = caught.value.problems
    assert len(problems) >= 2, problems
    assert any("lounging" in p and "erect_high" in p for p in problems), problems
    assert any("time_step_s" in p for p in problems), problems
    assert isinstance(caught.value, ValueError)
    with pytest.raises(ridesweep.ValidationError, match="missing field"):
        ridesweep.Sweep("schema_version = 1\n")
    bad = tmp_path / "bad.toml"
    bad.write_text("schema_version = 1\n")
    with pytest.raises(ridesweep.ValidationError) as caught:
        ridesweep.validate(bad)
    assert caught.value.file == str(bad)
    assert "3 variant(s)" in ridesweep.validate(QUICKSTART)


def test_iso2631_takes_numpy_arrays():
    # A 4 Hz sine of 1 m/s² amplitude: a_w = |Wk(4 Hz)|/√2 (ISO 2631-1 Table 3: Wk = 0.967 at 4 Hz).
    rate = 500.0
    t = np.arange(int(20 * rate)) / rate
    sine = np.sin(2 * np.pi * 4.0 * t)
    row = ridesweep.iso2631(sine, rate)
    assert abs(row["aw_z_mps2"][0] - 0.967 / math.sqrt(2)) < 0.01
    assert row.equals(ridesweep.iso2631(sine.tolist(), rate))
    # Any real dtype and a strided view are taken as their f64 values.
    single = sine.astype(np.float32)
    assert ridesweep.iso2631(single, rate).equals(ridesweep.iso2631(single.astype(np.float64), rate))
    assert ridesweep.iso2631(sine[::2], rate / 2).equals(ridesweep.iso2631(sine[::2].copy(), rate / 2))
    both = ridesweep.iso2631({"x": sine[::-1].copy(), "z": sine[::2].repeat(2)}, rate)
    assert both.height == 1 and both.to_numpy().shape[0] == 1


def many_batches() -> dict:
    sweep = short_quickstart()
    sweep["population"]["subjects"] = ["ansur_F05", "ansur_F50", "ansur_F95", "M50", "ansur_M05", "ansur_M95"]
    sweep["solver"]["batch_variants"] = 1
    return sweep


def test_a_run_shows_its_progress(tmp_path, capsys):
    pytest.importorskip("tqdm")
    ridesweep.Sweep.from_dict(many_batches()).run(tmp_path / "p", progress=True)
    err = capsys.readouterr().err
    assert "ridesweep run" in err and "6/6" in err, err


def test_ctrl_c_stops_a_run_and_resume_finishes_it(tmp_path):
    sweep = ridesweep.Sweep.from_dict(many_batches())

    def interrupt_after_the_first_batch():
        end = time.time() + 120
        while time.time() < end:
            done, total = ridesweep._ridesweep.run_counts()
            if total == 6 and done >= 1:
                break
            time.sleep(0.005)
        _thread.interrupt_main()

    ridesweep._ridesweep.reset_control()  # the previous run's counts
    threading.Thread(target=interrupt_after_the_first_batch, daemon=True).start()
    with pytest.raises(KeyboardInterrupt):
        sweep.run(tmp_path / "c", progress=False)
    done, total = ridesweep._ridesweep.run_counts()
    assert 1 <= done < total == 6, (done, total)
    assert not (tmp_path / "c" / "manifest.json").exists() and (tmp_path / "c" / ".parts").exists()
    finished = sweep.run(tmp_path / "c", resume=True, progress=False)
    assert finished["metrics"].height == 6 and finished.manifest["resumed"] is True
    whole = sweep.run(tmp_path / "w", progress=False)
    cols = ["variant_id", "head_aw_z_mps2"]
    assert finished.metrics.select(cols).collect().equals(whole.metrics.select(cols).collect())


def test_studies_and_the_report(tmp_path):
    sweep = short_quickstart()
    sweep["seat"]["design"] = {"kind": "grid", "levels": 2, "variables": {
        "buttock_stiffness_n_per_m": {"values": [20000.0, 80000.0]},
        "backrest_angle_deg": {"values": [6.0, 20.0]}}}
    run = ridesweep.run(sweep, tmp_path / "r")
    written = run.study("design")
    assert any(p.suffix == ".svg" for p in written), written
    comfort = ridesweep.study(run.folder, "comfort")
    assert any(p.name == "comfort_classes.parquet" for p in comfort), comfort
    page = run.report()
    text = page.read_text()
    assert page == run.folder / "report.html" and "study_design__" in text and "study_comfort__" in text
    with pytest.raises(ValueError, match="valid: comfort, design, sensitivity"):
        run.study("astrology")


def test_biofidelity_from_python(tmp_path):
    result = ridesweep.biofidelity([ROOT / "references" / "iso5982_2001_seated_z_transmissibility.csv"],
                                   tmp_path / "b", duration_s=20)
    (curve,) = result["curves"]
    assert curve["id"] == "iso5982_2001_seated_z_transmissibility"
    assert 0.0 <= curve["rating"]["overall"] <= 1.0
    assert result["table"].height > 0
