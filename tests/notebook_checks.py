"""What a committed notebook must satisfy, as functions that return the problems found
(an empty list: clean). ``test_notebooks_clean`` applies them to ``notebooks/``; the
browser test applies them to a notebook JupyterLab has just saved, once stripped.

- ``clean_problems``: no outputs, no execution counts, no papermill leftovers, one
  ``parameters`` cell of literals, the ``python3`` kernelspec (imitation's
  ``ci/clean_notebooks.py`` is the model; RECIPES: custom kernel names fail in papermill).
- ``twin_problems``: the ``py:percent`` twin beside the notebook is what jupytext makes
  of it (``notebooks/jupytext.toml`` pairs them), up to the header's jupytext version.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import jupytext

STRIP_KEYS = "metadata.papermill cell.metadata.papermill cell.metadata.execution"
"""What nbstripout removes besides outputs and counts (RECIPES: papermill's records)."""
VERSION_LINE = re.compile(r"^#\s+jupytext_version: .*$", re.M)


def load(path: Path) -> dict:
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def clean_problems(path: Path) -> list[str]:
    nb, problems = load(path), []
    cells = nb["cells"]
    dirty = [
        i
        for i, c in enumerate(cells)
        if c["cell_type"] == "code" and (c.get("outputs") or c.get("execution_count") is not None)
    ]
    if dirty:
        problems.append(f"{path.name}: cells {dirty} have outputs or execution counts (strip them)")
    if "papermill" in nb["metadata"]:
        problems.append(f"{path.name}: notebook metadata holds a papermill record")
    for i, cell in enumerate(cells):
        meta = cell.get("metadata", {})
        leftovers = {"papermill", "execution"} & set(meta)
        if leftovers:
            problems.append(f"{path.name}: cell {i} metadata holds {sorted(leftovers)}")
        if "injected-parameters" in meta.get("tags", []):
            problems.append(f"{path.name}: cell {i} is a papermill injected-parameters cell (an executed copy)")
    tagged = [c for c in cells if "parameters" in c.get("metadata", {}).get("tags", [])]
    if len(tagged) != 1 or tagged[0]["cell_type"] != "code":
        problems.append(f"{path.name}: need exactly one code cell tagged 'parameters', found {len(tagged)}")
    else:
        source = "".join(tagged[0]["source"])
        lines = [ln for ln in source.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
        if not lines or not all("=" in ln for ln in lines):
            problems.append(f"{path.name}: the 'parameters' cell should hold only 'name = literal' lines:\n{source}")
    name = nb["metadata"].get("kernelspec", {}).get("name")
    if name != "python3":
        problems.append(f"{path.name}: kernelspec name is {name!r}, need 'python3'")
    return problems


def twin_text(path: Path) -> str:
    """The ``py:percent`` text jupytext makes of the notebook at ``path``."""
    return jupytext.writes(jupytext.read(path), fmt="py:percent")


def twin_problems(path: Path) -> list[str]:
    twin = path.with_suffix(".py")
    if not twin.is_file():
        return [f"{path.name} has no py:percent twin {twin.name}: run `jupytext --sync {path}`"]
    want, got = (VERSION_LINE.sub("", t) for t in (twin_text(path), twin.read_text(encoding="utf-8")))
    if want != got:
        return [
            f"{twin.name} is out of sync with {path.name}: run `jupytext --sync {path}` "
            "(it updates the older file of the pair from the newer)"
        ]
    return []


def strip(*notebooks: Path) -> None:
    """Strip outputs the way the README says (``make strip`` runs the same nbstripout)."""
    subprocess.run(
        [
            str(Path(sys.executable).with_name("nbstripout")),
            "--keep-id",
            "--extra-keys",
            STRIP_KEYS,
            *map(str, notebooks),
        ],
        check=True,
    )
