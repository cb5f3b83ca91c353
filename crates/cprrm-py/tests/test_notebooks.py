"""The notebooks of examples/python run: their code cells, in order, in one
namespace, from the repository root (matplotlib's Agg backend, when
matplotlib is installed). The 6-DOF notebook calls the CLI: it needs
CPRRM_BIN (or `cprrm` on PATH) and is skipped without it."""

import json
import os
import pathlib
import shutil

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
NOTEBOOKS = ROOT / "examples" / "python"


def run_notebook(name, monkeypatch):
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = json.loads((NOTEBOOKS / name).read_text())
    namespace = {"__name__": "__notebook__"}
    cells = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert cells, name
    for k, cell in enumerate(cells):
        source = "".join(cell["source"])
        code = compile(source, f"{name} cell {k + 1}", "exec")
        exec(code, namespace)
    return namespace


def test_point_mass_notebook(monkeypatch):
    ns = run_notebook("point_mass_4cable.ipynb", monkeypatch)
    assert ns["s"].n_cables == 4
    assert ns["tensions"].shape[1] == 4
    assert ns["rm"].summary["verdict"] in ("ok", "warnings")


def test_platform_notebook(monkeypatch):
    if not (os.environ.get("CPRRM_BIN") or shutil.which("cprrm")):
        pytest.skip("the 6-DOF notebook calls the cprrm CLI: set CPRRM_BIN=target/release/cprrm")
    ns = run_notebook("platform_6dof.ipynb", monkeypatch)
    assert ns["A"].shape == (8, 6)
    assert ns["err"].max() < 0.1
