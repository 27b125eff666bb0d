"""Every notebook is committed clean (``notebook_checks.clean_problems``) and paired with
its ``py:percent`` twin (``notebook_checks.twin_problems``); no twin lacks its notebook."""

from __future__ import annotations

import pytest
from notebook_checks import clean_problems, twin_problems

from visgail import paths

NOTEBOOKS = sorted(paths.NOTEBOOKS.glob("*.ipynb"))


def test_there_are_notebooks():
    assert NOTEBOOKS, f"no notebooks in {paths.NOTEBOOKS}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_committed_clean(path):
    problems = clean_problems(path)
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_py_percent_twin_in_sync(path):
    problems = twin_problems(path)
    assert not problems, "\n".join(problems)


def test_every_twin_has_its_notebook():
    orphans = [p.name for p in paths.NOTEBOOKS.glob("*.py") if not p.with_suffix(".ipynb").is_file()]
    assert not orphans, f"py:percent twins without a notebook: {orphans}"


def test_a_changed_twin_is_caught(tmp_path):
    nb = NOTEBOOKS[0]
    (tmp_path / nb.name).write_bytes(nb.read_bytes())
    twin = tmp_path / nb.with_suffix(".py").name
    twin.write_text(nb.with_suffix(".py").read_text() + "\n# %%\nx = 1\n")
    assert twin_problems(tmp_path / nb.name) and not twin_problems(nb)


def test_outputs_are_caught_and_stripped(tmp_path):
    import json

    from notebook_checks import strip

    nb = json.loads(NOTEBOOKS[0].read_text())
    code = next(c for c in nb["cells"] if c["cell_type"] == "code")
    code["execution_count"] = 3
    code["outputs"] = [{"output_type": "stream", "name": "stdout", "text": ["hi\n"]}]
    code["metadata"]["execution"] = {"iopub.status.busy": "2026-12-15T00:00:00Z"}
    path = tmp_path / NOTEBOOKS[0].name
    path.write_text(json.dumps(nb, indent=1))
    assert len(clean_problems(path)) == 2
    strip(path)
    assert clean_problems(path) == []
    stripped = json.loads(path.read_text())
    # the cell ids stay (nbstripout --keep-id), so a stripped notebook diffs only where it was edited
    assert [c["id"] for c in stripped["cells"]] == [c["id"] for c in json.loads(NOTEBOOKS[0].read_text())["cells"]]
