"""Every notebook is committed clean: no outputs, no execution counts, no papermill
leftovers, one ``parameters`` cell, and the ``python3`` kernelspec (imitation's
``ci/clean_notebooks.py`` is the model; RECIPES: custom kernel names fail in papermill)."""

from __future__ import annotations

import json

import pytest

from visgail import paths

NOTEBOOKS = sorted(paths.NOTEBOOKS.glob("*.ipynb"))


def load(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def test_there_are_notebooks():
    assert NOTEBOOKS, f"no notebooks in {paths.NOTEBOOKS}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_no_outputs_or_execution_counts(path):
    code = [c for c in load(path)["cells"] if c["cell_type"] == "code"]
    dirty = [i for i, c in enumerate(code) if c.get("outputs") or c.get("execution_count") is not None]
    assert not dirty, f"{path.name}: code cells {dirty} have outputs or execution counts (strip them)"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_no_papermill_or_execution_metadata(path):
    nb = load(path)
    assert "papermill" not in nb["metadata"], f"{path.name}: notebook metadata holds a papermill record"
    for i, cell in enumerate(nb["cells"]):
        leftovers = {"papermill", "execution"} & set(cell.get("metadata", {}))
        assert not leftovers, f"{path.name}: cell {i} metadata holds {sorted(leftovers)}"
        assert "injected-parameters" not in cell.get("metadata", {}).get("tags", []), (
            f"{path.name}: cell {i} is a papermill injected-parameters cell (an executed copy was saved)"
        )


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_one_parameters_cell_of_literals(path):
    cells = load(path)["cells"]
    tagged = [c for c in cells if "parameters" in c.get("metadata", {}).get("tags", [])]
    assert len(tagged) == 1, f"{path.name}: {len(tagged)} cells tagged 'parameters', need exactly one"
    assert tagged[0]["cell_type"] == "code", f"{path.name}: the 'parameters' cell must be a code cell"
    source = "".join(tagged[0]["source"])
    assignments = [line for line in source.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    assert assignments and all("=" in line for line in assignments), (
        f"{path.name}: the 'parameters' cell should hold only 'name = literal' lines, got:\n{source}"
    )


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_kernelspec_is_python3(path):
    spec = load(path)["metadata"].get("kernelspec", {})
    assert spec.get("name") == "python3", f"{path.name}: kernelspec name is {spec.get('name')!r}, need 'python3'"
