"""ridesweep from Python: build a sweep from a file or a dict, run it (with a progress bar in a notebook,
stopped by Ctrl-C with its finished batches kept), read a finished run's tables lazily as polars
frames, study and report it, evaluate a record by ISO 2631-1 (with the daily exposure of Directive
2002/44/EC), expand a population, inspect the assembled model, calibrate, diagnose the sim-to-real gap
and score the occupant against the literature's data.

An input file that does not validate raises :class:`ValidationError` (a ``ValueError`` with ``.file``
and ``.problems``); anything else that fails raises ``RuntimeError`` with the command line's text. The
``ridesweep`` command of this package is the same program."""

from __future__ import annotations

import array
import json
import os
import pathlib
import sys
import threading
from typing import Any, Iterable, Mapping, Sequence, Union

import polars as pl

from . import _ridesweep

__version__: str = _ridesweep.__version__
ValidationError = _ridesweep.ValidationError
__all__ = [
    "Sweep", "Run", "ValidationError", "run", "open_run", "merge", "validate", "study", "report",
    "calibrate", "diagnose", "biofidelity", "iso2631", "population", "model", "cli",
]

PathLike = Union[str, os.PathLike]

#: The tables of a finished run, by name (files in the run's folder).
RUN_TABLES = ("variants", "metrics", "spectra", "effort")


def cli(*args: str) -> None:
    """Runs a command line in this process: ``cli("validate", "sweeps/quickstart.toml")``."""
    _ridesweep.cli(["ridesweep", *map(str, args)])


class Run:
    """A finished run's folder: its tables as lazy polars frames (``scan_parquet``: nothing is read until
    ``.collect()``), its ``manifest`` and ``summary``. ``run["metrics"]`` collects a table."""

    def __init__(self, folder: PathLike):
        self.folder = pathlib.Path(folder)
        manifest = self.folder / "manifest.json"
        if not manifest.exists() and any(self.folder.glob("shard-*-of-*")):
            raise RuntimeError(f"{self.folder}: a sharded run, not merged: merge(out) (ridesweep merge) writes it as one run")
        if not manifest.exists():
            raise RuntimeError(f"{self.folder}: no manifest.json: not a finished run (resume it with run(..., resume=True))")
        self.manifest: dict[str, Any] = json.loads(manifest.read_text())
        summary = self.folder / "summary.json"
        self.summary: list[dict[str, Any]] = json.loads(summary.read_text()) if summary.exists() else []

    def table(self, name: str) -> pl.LazyFrame:
        """The table ``name`` (one of :data:`RUN_TABLES`) as a lazy frame."""
        if name not in RUN_TABLES:
            raise ValueError(f"table {name!r}: valid: {', '.join(RUN_TABLES)}")
        path = self.folder / f"{name}.parquet"
        if not path.exists():
            raise RuntimeError(f"{path}: not in this run")
        return pl.scan_parquet(path)

    @property
    def variants(self) -> pl.LazyFrame:
        return self.table("variants")

    @property
    def metrics(self) -> pl.LazyFrame:
        return self.table("metrics")

    @property
    def spectra(self) -> pl.LazyFrame:
        return self.table("spectra")

    @property
    def effort(self) -> pl.LazyFrame:
        return self.table("effort")

    def __getitem__(self, key: str) -> Any:
        if key == "manifest":
            return self.manifest
        if key == "summary":
            return self.summary
        return self.table(key).collect()

    def __contains__(self, key: str) -> bool:
        return key in ("manifest", "summary") or (key in RUN_TABLES and (self.folder / f"{key}.parquet").exists())

    def study(self, kind: str, metrics: Sequence[str] = ()) -> list[pathlib.Path]:
        """A study of this run (see :func:`study`)."""
        return study(self.folder, kind, metrics)

    def report(self, output: PathLike | None = None) -> pathlib.Path:
        """This run's HTML report (see :func:`report`)."""
        return report(self.folder, output)

    def __repr__(self) -> str:
        counts = self.manifest.get("status_counts", {})
        return f"Run({str(self.folder)!r}, {self.manifest.get('sweep_name')!r}, {counts})"


class Sweep:
    """A sweep's text and the file name it is read as (whose folder resolves the files it names, such
    as a population file). Validated when made: a bad sweep raises :class:`ValidationError`."""

    def __init__(self, text: str, name: PathLike = "sweep.toml"):
        self.text = text
        self.name = str(name)
        self.description = _ridesweep.validate_text(self.name, self.text)

    @classmethod
    def from_file(cls, path: PathLike) -> "Sweep":
        path = pathlib.Path(path)
        return cls(path.read_text(), path)

    @classmethod
    def from_dict(cls, sweep: Mapping[str, Any], folder: PathLike = ".") -> "Sweep":
        """A sweep from the tables of a sweep file as a dict (``{"population": {"subjects": [...]}, ...}``),
        its relative paths read from ``folder``."""
        text = _ridesweep.toml_text(json.dumps(sweep, default=_plain))
        return cls(text, pathlib.Path(folder) / "sweep-from-dict.toml")

    def run(self, out: PathLike, *, backend: str = "cpu", resume: bool = False, force: bool = False,
            allow_unstable: bool = False, progress: bool = True) -> Run:
        """Runs the sweep into ``out`` and returns the :class:`Run`. A folder that holds another run is
        refused unless ``resume`` continues it or ``force`` clears it first. ``progress`` shows a bar
        (tqdm, where installed: in a notebook its widget). Ctrl-C stops the run before its next batch,
        keeping the finished ones (``resume=True`` finishes it), and raises ``KeyboardInterrupt``."""
        _with_control(lambda: _ridesweep.run_text(self.name, self.text, str(out), backend, resume, force,
                                                  allow_unstable), progress)
        return Run(out)

    def __repr__(self) -> str:
        return f"Sweep({self.name!r}: {self.description})"


def _plain(value: Any) -> Any:
    """A numpy scalar or array as the Python value JSON takes (for ``Sweep.from_dict``)."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"a sweep value of type {type(value).__name__} ({value!r}): valid: str, int, float, bool, lists and dicts of them")


def _with_control(call, progress: bool) -> None:
    """Runs ``call`` on a worker thread while this one shows its progress and turns Ctrl-C into a stop
    request (the run ends at its next batch with its finished batches kept)."""
    _ridesweep.reset_control()
    outcome: dict[str, BaseException] = {}
    # The worker says it is done through an Event: Thread.join interrupted by Ctrl-C can mark a thread
    # that is still running as stopped (CPython before 3.13, the bpo-45274 handling).
    finished = threading.Event()

    def work():
        try:
            call()
        except BaseException as e:  # handed to the caller's thread
            outcome["error"] = e
        finally:
            finished.set()

    worker = threading.Thread(target=work, name="ridesweep-run", daemon=True)
    bar = _bar() if progress else None
    started = False
    try:
        worker.start()
        started = True
        while not finished.wait(0.2):
            if bar is not None:
                done, total = _ridesweep.run_counts()
                if total:
                    bar.total = total
                    bar.n = done
                    bar.refresh()
        if bar is not None:
            bar.n = _ridesweep.run_counts()[0]
            bar.refresh()
    except KeyboardInterrupt:
        # The run stops at its next batch; wait for it, so that no run goes on writing its folder.
        while (started or worker.ident is not None) and not finished.wait(0.2):
            _ridesweep.request_stop()
        raise
    finally:
        if bar is not None:
            bar.close()
    if "error" in outcome:
        raise outcome["error"]


def _bar():
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm(total=0, unit="variant", desc="ridesweep run", file=sys.stderr)


def run(sweep: "PathLike | Sweep | Mapping[str, Any] | None", out: PathLike, *, backend: str = "cpu",
        resume: bool = False, force: bool = False, quiet: bool = True, progress: bool = False) -> Run:
    """Runs ``sweep`` (a file, a :class:`Sweep`, a dict of a sweep file's tables, or None: the built-in
    quickstart) into ``out`` and returns the :class:`Run`. A folder that holds another run is refused
    unless ``resume`` continues it or ``force`` clears it first."""
    if isinstance(sweep, Sweep):
        return sweep.run(out, backend=backend, resume=resume, force=force, progress=progress)
    if isinstance(sweep, Mapping):
        return Sweep.from_dict(sweep).run(out, backend=backend, resume=resume, force=force, progress=progress)
    args = ["--quiet"] if quiet else []
    args += ["run"] + ([str(sweep)] if sweep is not None else []) + ["--out", str(out), "--backend", backend]
    if resume:
        args.append("--resume")
    if force:
        args.append("--force")
    _with_control(lambda: cli(*args), progress)
    return Run(out)


def open_run(out: PathLike) -> Run:
    """A finished run (see :class:`Run`); refuses a folder without a manifest (a run that did not finish)."""
    return Run(out)


def merge(out: PathLike) -> Run:
    """Merges the shards of the sharded run in ``out`` into one run there (``ridesweep merge``: refuses
    shards not done or of different inputs) and returns it."""
    cli("--quiet", "merge", str(out))
    return Run(out)


def validate(file: PathLike) -> str:
    """What ``ridesweep validate`` says of a sweep, population, calibration, diagnosis or benchmark
    file; raises :class:`ValidationError` with every problem."""
    path = pathlib.Path(file)
    return _ridesweep.validate_text(str(path), path.read_text())


def study(out: PathLike, kind: str, metrics: Sequence[str] = ()) -> list[pathlib.Path]:
    """``ridesweep study KIND OUT``: ``comfort`` (one metric), ``design`` or ``sensitivity``; returns the
    files written into ``OUT/study_<kind>/``."""
    if kind not in ("comfort", "design", "sensitivity"):
        raise ValueError(f"study {kind!r}: valid: comfort, design, sensitivity")
    folder = pathlib.Path(out)
    args = ["--quiet", "study", kind, str(folder)]
    for m in metrics:
        args += ["--metric", m] if kind == "comfort" else ["--metrics", m]
    cli(*args)
    return sorted((folder / f"study_{kind}").glob("*"))


def report(out: PathLike, output: PathLike | None = None) -> pathlib.Path:
    """``ridesweep report OUT``: the run's self-contained HTML page; returns its path."""
    target = pathlib.Path(output) if output is not None else pathlib.Path(out) / "report.html"
    cli("--quiet", "report", str(out), "--output", str(target))
    return target


def calibrate(file: PathLike, out: PathLike, *, backend: str = "cpu") -> dict[str, Any]:
    """``ridesweep calibrate FILE --out OUT``: the fitted parameters and their report
    (``calibration.json`` as a dict)."""
    cli("--quiet", "calibrate", str(file), "--out", str(out), "--backend", backend)
    return json.loads((pathlib.Path(out) / "calibration.json").read_text())


def diagnose(file: PathLike, out: PathLike, *, backend: str = "cpu") -> dict[str, Any]:
    """The gap diagnosis of a diagnosis file into ``out``: ``diagnosis`` (dict), ``gap_map`` and
    ``candidates`` (DataFrames)."""
    cli("--quiet", "diagnose", str(file), "--out", str(out), "--backend", backend)
    folder = pathlib.Path(out)
    return {
        "diagnosis": json.loads((folder / "diagnosis.json").read_text()),
        "gap_map": pl.read_parquet(folder / "gap_map.parquet"),
        "candidates": pl.read_parquet(folder / "candidates.parquet"),
    }


def biofidelity(references: Iterable[PathLike] = (), out: PathLike = "out/biofidelity", *,
                parameters: str | None = None, duration_s: float | None = None) -> dict[str, Any]:
    """``ridesweep biofidelity [REFERENCE…] --out OUT``: the occupant against the references (default
    every file of ``references/``): ``biofidelity.json`` as a dict and ``table``, its Parquet rows."""
    args = ["--quiet", "biofidelity", *map(str, references), "--out", str(out)]
    if parameters is not None:
        args += ["--parameters", parameters]
    if duration_s is not None:
        args += ["--duration-s", str(duration_s)]
    cli(*args)
    folder = pathlib.Path(out)
    result = json.loads((folder / "biofidelity.json").read_text())
    result["table"] = pl.read_parquet(folder / "biofidelity.parquet")
    return result


def _f64_bytes(values: Any) -> bytes:
    """A record's samples as little-endian f64 bytes: a numpy array's buffer (one copy), else the
    sequence through ``array('d')``."""
    if hasattr(values, "__array__"):
        import numpy as np

        return np.ascontiguousarray(values, dtype="<f8").tobytes()
    buffer = array.array("d", (float(v) for v in values))
    if sys.byteorder != "little":
        buffer.byteswap()
    return buffer.tobytes()


def iso2631(samples: Any, rate_hz: float, *, axis: str = "z", point: str = "seat",
            exposure_h: float | None = None, unit: str = "mps2") -> pl.DataFrame:
    """ISO 2631-1:1997 of a record: ``samples`` of one ``axis`` (m/s², rad/s² for rx, ry, rz; a numpy
    array or a sequence) or a mapping axis → samples, at ``rate_hz``; with ``exposure_h`` its daily
    exposure (A(8), daily VDV, Directive 2002/44/EC and Annex B bands). One row, the unit in each
    column's name (``.to_numpy()`` gives the values as an array)."""
    axes = dict(samples) if isinstance(samples, Mapping) else {axis: samples}
    pairs = [(name, _f64_bytes(values)) for name, values in axes.items()]
    text = _ridesweep.iso2631_json(pairs, float(rate_hz), point, exposure_h, unit)
    return pl.DataFrame([json.loads(text)])


def population(path: PathLike) -> pl.DataFrame:
    """A population file expanded: one row per subject with its body dimensions, the model's body
    masses and the static seat load."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / "population.parquet"
        _ridesweep.write_population(str(path), str(out))
        return pl.read_parquet(out)


def model(subject: str = "M50", posture: str = "erect_high", features: Sequence[str] = ()) -> dict[str, Any]:
    """The assembled model: ``links``, ``controllers``, ``head_in_space``, ``contacts`` and ``sensors``
    as polars DataFrames, and its ``dof_count``, ``total_mass_kg``, ``features``."""
    value = json.loads(_ridesweep.model_json(subject, posture, list(features)))
    out: dict[str, Any] = {}
    for key, item in value.items():
        if isinstance(item, list) and item and isinstance(item[0], dict):
            rows = [{k: (json.dumps(v) if isinstance(v, dict) else v) for k, v in row.items()} for row in item]
            out[key] = pl.DataFrame(rows, infer_schema_length=None)
        else:
            out[key] = item
    return out
