"""Every notebook runs top to bottom at the tiny scale (the public API they use keeps working)."""

import glob
import os

import pytest

#: End-to-end runs: CI runs them on its required interpreters only (see .ci/run).
pytestmark = pytest.mark.slow

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
NOTEBOOKS = sorted(glob.glob(os.path.join(ROOT, "notebooks", "*.ipynb")))


def test_there_is_one_notebook_per_part_of_the_paper():
    names = [os.path.basename(p) for p in NOTEBOOKS]
    assert names == ["01_delta_maps.ipynb", "02_event_based_learning.ipynb", "03_affordance_gradients.ipynb",
                     "04_bimanual_peg_in_hole.ipynb", "05_body_change.ipynb",
                     "06_explauto_tutorial_motor_vs_goal.ipynb"]


def test_notebooks_are_generated_from_make_notebooks(tmp_path):
    """The committed notebooks are what ``notebooks/make_notebooks.py`` writes (no hand edits drift)."""
    import importlib.util

    import nbformat

    spec = importlib.util.spec_from_file_location("make_notebooks", os.path.join(ROOT, "notebooks",
                                                                                 "make_notebooks.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.HERE = str(tmp_path)
    mod.build()
    for path in NOTEBOOKS:
        fresh = nbformat.read(str(tmp_path / os.path.basename(path)), as_version=4)
        committed = nbformat.read(path, as_version=4)
        assert [c.source for c in fresh.cells] == [c.source for c in committed.cells], path


@pytest.mark.parametrize("path", NOTEBOOKS, ids=os.path.basename)
def test_notebook_executes(path, tmp_path, monkeypatch):
    import nbformat
    from nbclient import NotebookClient

    monkeypatch.setenv("EXPLAUTO_BIMANUAL_NOTEBOOK_SCALE", "tiny")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "scale: tiny" in text
