"""Executes a notebook with nbclient from the repository's root (as `.ci/run` does) and fails on the
first cell that raises; prints how many code cells ran."""

import pathlib
import sys

import nbclient
import nbformat

path = pathlib.Path(sys.argv[1])
root = pathlib.Path(__file__).resolve().parents[2]
notebook = nbformat.read(path, as_version=4)
nbclient.NotebookClient(notebook, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(root)}}).execute()
cells = sum(1 for c in notebook.cells if c.cell_type == "code")
print(f"{path.name}: {cells} code cells ran")
