"""The tutorial notebooks: jupytext scripts paired with committed, executed ``.ipynb`` files.

Each notebook's source is ``notebooks/NN_name.py`` (jupytext percent format: the file to edit
and review); its pair ``notebooks/NN_name.ipynb`` is committed with outputs, so a code host
shows the figures. After editing a script (or when the package's results change), re-sync and
re-execute every pair from the repository root with the command in ``SYNC``.
Execution here runs an in-memory copy of each committed notebook in a fresh kernel, in a
temporary working directory: the committed files are never rewritten.
"""

from __future__ import annotations

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
jupytext = pytest.importorskip("jupytext")
pytest.importorskip("ipykernel")

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
NAMES = ("01_kinematics", "02_dynamics", "03_sliding_mode", "04_any_mechanism",
         "05_your_own_platform")
FORMATS = "ipynb,py:percent"
SYNC = ("jupytext --update --to ipynb notebooks/0*.py && "
        "jupyter execute --inplace --timeout=600 notebooks/0*.ipynb")
RESYNC = f"re-sync from the repository root with `{SYNC}` (notebooks/README.md)"


def _committed(name: str):
    path = NOTEBOOKS / f"{name}.ipynb"
    assert path.is_file(), f"{path} is missing; {RESYNC}"
    return nbformat.read(path, as_version=4)


def _script(name: str):
    path = NOTEBOOKS / f"{name}.py"
    assert path.is_file(), f"{path} (the notebook's jupytext source) is missing"
    return jupytext.read(path)


def _code_cells(nb) -> list:
    return [c for c in nb.cells if c.cell_type == "code"]


def _errors(nb) -> list[str]:
    return [f"{o.get('ename')}: {o.get('evalue')}" for c in _code_cells(nb) for o in c.outputs
            if o.output_type == "error"]


def _images(nb) -> int:
    return sum("image/png" in o.get("data", {}) for c in _code_cells(nb) for o in c.outputs)


def test_every_notebook_is_a_pair():
    scripts = sorted(p.stem for p in NOTEBOOKS.glob("*.py"))
    notebooks = sorted(p.stem for p in NOTEBOOKS.glob("*.ipynb"))
    assert scripts == notebooks == list(NAMES), (
        f"notebooks/ holds scripts {scripts} and notebooks {notebooks}; expected the pairs "
        f"{list(NAMES)} (add a new one to NAMES, then {RESYNC})")


@pytest.mark.parametrize("name", NAMES)
def test_committed_notebook_was_executed(name):
    nb = _committed(name)
    cells = _code_cells(nb)
    assert cells, f"{name} has no code cells"
    counts = [c.execution_count for c in cells]
    assert counts == list(range(1, len(cells) + 1)), (
        f"{name} was not executed top to bottom in one kernel (execution counts {counts}); "
        f"{RESYNC}")
    assert any(c.outputs for c in cells), f"{name} has no outputs; {RESYNC}"
    assert not _errors(nb), f"{name} was committed with errors: {_errors(nb)}"
    assert _images(nb) >= 1, f"{name} has no image output; {RESYNC}"


@pytest.mark.parametrize("name", NAMES)
def test_committed_notebook_matches_its_script(name):
    script, committed = _script(name), _committed(name)
    for label, nb in (("script", script), ("notebook", committed)):
        formats = nb.metadata.get("jupytext", {}).get("formats")
        assert formats == FORMATS, (
            f"{name}'s {label} is paired as {formats!r}, expected {FORMATS!r}; {RESYNC}")
    expected = [(c.cell_type, c.source) for c in script.cells]
    found = [(c.cell_type, c.source) for c in committed.cells]
    stale = [i for i, (a, b) in enumerate(zip(found, expected, strict=False)) if a != b]
    assert found == expected, (
        f"{name}.ipynb is out of date with {name}.py ({len(found)} cells vs {len(expected)}; "
        f"first differing cell {stale[0] if stale else min(len(found), len(expected))}); "
        f"{RESYNC}")


@pytest.mark.parametrize("name", NAMES)
def test_notebook_executes(name, tmp_path):
    nb = _committed(name)  # an in-memory copy: the committed file is left alone
    for cell in _code_cells(nb):
        cell.outputs = []
        cell.execution_count = None
    client = nbclient.NotebookClient(
        nb, timeout=600, kernel_name="python3", record_timing=False,
        resources={"metadata": {"path": str(tmp_path)}})
    client.execute()  # raises CellExecutionError, with the cell and traceback, on any error
    assert not _errors(nb)
    assert _images(nb) >= 1, f"{name} produced no figure"
