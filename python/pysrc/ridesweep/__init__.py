"""ridesweep from Python: run a sweep, read a finished run's tables as polars DataFrames, evaluate a
record by ISO 2631-1 (with the daily exposure of Directive 2002/44/EC), expand a population, inspect the
assembled model, and diagnose the sim-to-real gap. Errors raise RuntimeError with the command line's
text; the `ridesweep` command of this package is the same program."""

from __future__ import annotations

import json
import os
import pathlib
import tempfile
from typing import Mapping, Sequence, Union

import polars as pl

from . import _ridesweep

__version__ = _ridesweep.__version__
__all__ = ["run", "open_run", "merge", "iso2631", "population", "model", "diagnose", "cli"]

PathLike = Union[str, os.PathLike]

#: The tables of a finished run, by name (files in the run's folder).
RUN_TABLES = ("variants", "metrics", "spectra", "effort")


def cli(*args: str) -> None:
    """Runs a command line in this process: ``cli("validate", "sweeps/quickstart.toml")``."""
    _ridesweep.cli(["ridesweep", *map(str, args)])


def run(sweep: PathLike | None, out: PathLike, *, backend: str = "cpu", resume: bool = False,
        force: bool = False, quiet: bool = True) -> dict[str, object]:
    """Runs the sweep file ``sweep`` (None: the built-in quickstart) into ``out`` and returns its tables
    (see :func:`open_run`). A folder that holds another run is refused unless ``resume`` continues it
    or ``force`` clears it first."""
    args = ["--quiet"] if quiet else []
    args += ["run"] + ([str(sweep)] if sweep is not None else []) + ["--out", str(out), "--backend", backend]
    if resume:
        args.append("--resume")
    if force:
        args.append("--force")
    cli(*args)
    return open_run(out)


def open_run(out: PathLike) -> dict[str, object]:
    """A finished run's tables as polars DataFrames (``variants``, ``metrics``, ``spectra``,
    ``effort``), its ``summary`` and ``manifest`` as dicts; refuses a folder without a manifest (a run
    that did not finish)."""
    folder = pathlib.Path(out)
    manifest_path = folder / "manifest.json"
    if not manifest_path.exists() and any(folder.glob("shard-*-of-*")):
        raise RuntimeError(f"{folder}: a sharded run, not merged: merge(out) (ridesweep merge) writes it as one run")
    if not manifest_path.exists():
        raise RuntimeError(f"{folder}: no manifest.json: not a finished run (resume it with run(..., resume=True))")
    tables: dict[str, object] = {}
    for name in RUN_TABLES:
        path = folder / f"{name}.parquet"
        if path.exists():
            tables[name] = pl.read_parquet(path)
    tables["manifest"] = json.loads(manifest_path.read_text())
    summary = folder / "summary.json"
    if summary.exists():
        tables["summary"] = json.loads(summary.read_text())
    return tables


def merge(out: PathLike) -> dict[str, object]:
    """Merges the shards of the sharded run in ``out`` into one run there (``ridesweep merge``: refuses
    shards not done or of different inputs) and returns its tables (see :func:`open_run`)."""
    cli("--quiet", "merge", str(out))
    return open_run(out)


def iso2631(samples: Union[Sequence[float], Mapping[str, Sequence[float]]], rate_hz: float, *,
            axis: str = "z", point: str = "seat", exposure_h: float | None = None,
            unit: str = "mps2") -> pl.DataFrame:
    """ISO 2631-1:1997 of a record: ``samples`` of one ``axis`` (m/s², rad/s² for rx, ry, rz) or a
    mapping axis → samples, at ``rate_hz``; with ``exposure_h`` its daily exposure (A(8), daily VDV,
    Directive 2002/44/EC and Annex B bands). One row, the unit in each column's name."""
    axes = dict(samples) if isinstance(samples, Mapping) else {axis: samples}
    pairs = [(name, [float(v) for v in values]) for name, values in axes.items()]
    text = _ridesweep.iso2631_json(pairs, float(rate_hz), point, exposure_h, unit)
    return pl.DataFrame([json.loads(text)])


def population(path: PathLike) -> pl.DataFrame:
    """A population file expanded: one row per subject with its body dimensions, the model's body
    masses and the static seat load."""
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / "population.parquet"
        _ridesweep.write_population(str(path), str(out))
        return pl.read_parquet(out)


def model(subject: str = "M50", posture: str = "erect_high", features: Sequence[str] = ()) -> dict[str, object]:
    """The assembled model: ``links``, ``controllers``, ``head_in_space``, ``contacts`` and ``sensors``
    as polars DataFrames, and its ``dof_count``, ``total_mass_kg``, ``features``."""
    value = json.loads(_ridesweep.model_json(subject, posture, list(features)))
    out: dict[str, object] = {}
    for key, item in value.items():
        if isinstance(item, list) and item and isinstance(item[0], dict):
            rows = [{k: (json.dumps(v) if isinstance(v, dict) else v) for k, v in row.items()} for row in item]
            out[key] = pl.DataFrame(rows, infer_schema_length=None)
        else:
            out[key] = item
    return out


def diagnose(file: PathLike, out: PathLike, *, backend: str = "cpu") -> dict[str, object]:
    """The gap diagnosis of a diagnosis file into ``out``: ``diagnosis`` (dict), ``gap_map`` and
    ``candidates`` (DataFrames)."""
    cli("--quiet", "diagnose", str(file), "--out", str(out), "--backend", backend)
    folder = pathlib.Path(out)
    return {
        "diagnosis": json.loads((folder / "diagnosis.json").read_text()),
        "gap_map": pl.read_parquet(folder / "gap_map.parquet"),
        "candidates": pl.read_parquet(folder / "candidates.parquet"),
    }
