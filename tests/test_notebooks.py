"""The notebooks run from top to bottom (coarse grids: NOTEBOOK_FAST=1), through the same runner as
``make notebooks`` (notebooks/execute.py)."""
import importlib.util
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location(
    "execute_notebooks", Path(__file__).resolve().parent.parent / "notebooks" / "execute.py")
runner = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(runner)
NOTEBOOKS = runner.notebooks()


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path, tmp_path):
    pytest.importorskip("nbformat")
    pytest.importorskip("nbclient")
    nb = runner.execute(path, tmp_path, fast=True, timeout=900)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
    assert any(tmp_path.glob("*.png"))


def test_a_relative_out_folder_is_not_nested(tmp_path, monkeypatch):
    """``make notebooks`` passes a relative ``--out``; the kernel runs inside that folder, so the
    figures' NOTEBOOK_OUT must be absolute (it was out/notebooks/out/notebooks)."""
    nbformat = pytest.importorskip("nbformat")
    pytest.importorskip("nbclient")
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(
        "import os, pathlib\npathlib.Path(os.environ['NOTEBOOK_OUT'], 'figure.png').write_text('x')")])
    path = tmp_path / "tiny.ipynb"
    nbformat.write(nb, path)
    monkeypatch.chdir(tmp_path)
    runner.execute(path, Path("out/notebooks"), timeout=120)
    assert (tmp_path / "out" / "notebooks" / "figure.png").is_file()
    assert not (tmp_path / "out" / "notebooks" / "out").exists()
