"""Write the generated notebooks from their cell sources, clean.

    python tools/build_notebooks.py            # all of them
    python tools/build_notebooks.py 06_beyond_the_dagger_problem

Each notebook's cells are ``(kind, source)`` pairs in a module of tools/ (``SOURCES``):
kind ``"md"``, ``"code"`` or ``"params"`` (the papermill ``parameters`` cell). The
notebooks are written without outputs or execution counts, with the ``python3``
kernelspec and stable cell ids (``<prefix>-<index>``), so regenerating an unchanged
notebook gives the same bytes (tests/test_notebooks_clean.py checks the result). Edit the
sources, not the .ipynb files.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

KERNELSPEC = {"display_name": "Python 3 (ipykernel)", "language": "python", "name": "python3"}
SOURCES: dict[str, tuple[str, str]] = {
    "02_manyhot_baseline": ("notebook_cells_02", "nb02"),
    "03_image_model_training": ("notebook_cells_03", "nb03"),
    "04_generalization_quiver": ("nb04_cells", "04"),
    "05_step_count_comparison": ("nb05_cells", "05"),
    "06_beyond_the_dagger_problem": ("nb06_cells", "06"),
}
"""Notebook name -> (module of tools/ holding ``CELLS``, cell-id prefix)."""


def build(cells: list[tuple[str, str]], prefix: str) -> nbformat.NotebookNode:
    """A validated notebook of ``(kind, source)`` cells with ids ``<prefix>-<index>``."""
    nb = nbformat.v4.new_notebook()
    nb.metadata = {"kernelspec": KERNELSPEC, "language_info": {"name": "python"}}
    for kind, source in cells:
        text = source.strip("\n")
        if kind == "md":
            cell = nbformat.v4.new_markdown_cell(text)
        elif kind in ("code", "params"):
            cell = nbformat.v4.new_code_cell(text)
            if kind == "params":
                cell.metadata["tags"] = ["parameters"]
        else:
            raise ValueError(f"unknown cell kind {kind!r}: choose 'md', 'code' or 'params'")
        cell.id = f"{prefix}-{len(nb.cells):02d}"
        nb.cells.append(cell)
    nbformat.validate(nb)
    return nb


def main(argv: list[str] | None = None) -> int:
    names = (sys.argv[1:] if argv is None else argv) or list(SOURCES)
    unknown = [n for n in names if n not in SOURCES]
    if unknown:
        raise SystemExit(f"unknown notebook(s) {unknown}: choose from {list(SOURCES)}")
    for name in names:
        module, prefix = SOURCES[name]
        path = ROOT / "notebooks" / f"{name}.ipynb"
        nbformat.write(build(importlib.import_module(module).CELLS, prefix), str(path))
        print("wrote", path.relative_to(ROOT))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
