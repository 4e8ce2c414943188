"""The README's Python block works as written, on the results of its comfort-study block (run with the
package's own `ridesweep` command in a fresh folder beside the repository's data)."""

import os
import pathlib
import shutil
import subprocess

import polars as pl

ROOT = pathlib.Path(__file__).resolve().parents[2]


def block(readme: str, heading: str, fence: str) -> str:
    rest = readme[readme.index(heading):]
    start = rest.index(f"```{fence}\n") + len(fence) + 4
    return rest[start:rest.index("```\n", start)]


def test_the_readme_python_block_reads_the_study(tmp_path, monkeypatch, capsys):
    readme = (ROOT / "README.md").read_text()
    for folder in ("sweeps", "populations", "references", "data"):
        (tmp_path / folder).symlink_to(ROOT / folder)
    assert shutil.which("ridesweep"), "the package's command is on the PATH"
    done = subprocess.run(["sh", "-e", "-c", block(readme, "### A comfort study of your own seat", "sh")],
                          cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    exec(block(readme, "### The results in Python", "python"), scope)
    table = scope["per_design"]
    assert isinstance(table, pl.DataFrame) and table.height == 4  # two cushions × two sexes
    assert table["pelvis_vibration_total_value_mps2"].is_between(0.05, 20.0).all()
    assert "shape: (4, 3)" in capsys.readouterr().out
    assert os.path.exists(tmp_path / "out" / "my_seat" / "report.html")
