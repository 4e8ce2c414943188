"""Type stubs of the compiled extension module (python/src/lib.rs)."""

from typing import Sequence

__version__: str

class ValidationError(ValueError):
    """An input file that does not validate."""

    file: str
    problems: list[str]

def cli(args: Sequence[str]) -> None: ...
def validate_text(name: str, text: str) -> str: ...
def toml_text(json: str) -> str: ...
def run_text(
    name: str,
    text: str,
    out: str,
    backend: str = "cpu",
    resume: bool = False,
    force: bool = False,
    allow_unstable: bool = False,
) -> None: ...
def run_counts() -> tuple[int, int]: ...
def request_stop() -> None: ...
def reset_control() -> None: ...
def iso2631_json(
    axes: Sequence[tuple[str, bytes]],
    rate_hz: float,
    point: str,
    exposure_h: float | None = None,
    unit: str = "mps2",
) -> str: ...
def write_population(path: str, out: str) -> int: ...
def model_json(subject: str = "M50", posture: str = "erect_high", features: Sequence[str] = ()) -> str: ...
