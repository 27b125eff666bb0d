"""Write notebooks/02_manyhot_baseline.ipynb and notebooks/03_image_model_training.ipynb.

    python tools/build_notebooks_02_03.py

The cells live in tools/notebook_cells_02.py and tools/notebook_cells_03.py. The
notebooks are generated so that their text lives in one reviewable place; they are
written clean (no outputs, no execution counts) with stable cell ids, so running this
twice gives the same bytes. Edit the cells here, not in JupyterLab.
"""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))

from notebook_cells_02 import CELLS as CELLS_02  # noqa: E402
from notebook_cells_03 import CELLS as CELLS_03  # noqa: E402

METADATA = {
    "kernelspec": {"display_name": "Python 3 (ipykernel)", "language": "python", "name": "python3"},
    "language_info": {"name": "python"},
}


def build(cells: list[tuple[str, str]], prefix: str) -> nbformat.NotebookNode:
    """A notebook from ``(kind, source)`` pairs: kind ``"md"``, ``"code"`` or
    ``"parameters"`` (a code cell tagged for papermill)."""
    nb = new_notebook(metadata=METADATA)
    for i, (kind, source) in enumerate(cells):
        source = source.strip("\n")
        if kind == "md":
            cell = new_markdown_cell(source)
        elif kind in ("code", "parameters"):
            cell = new_code_cell(source)
            if kind == "parameters":
                cell.metadata["tags"] = ["parameters"]
        else:
            raise ValueError(f"unknown cell kind {kind!r}: choose 'md', 'code' or 'parameters'")
        cell.id = f"{prefix}-{i:02d}"
        nb.cells.append(cell)
    nbformat.validate(nb)
    return nb


def main() -> int:
    for name, cells, prefix in (
        ("02_manyhot_baseline", CELLS_02, "nb02"),
        ("03_image_model_training", CELLS_03, "nb03"),
    ):
        path = ROOT / "notebooks" / f"{name}.ipynb"
        nbformat.write(build(cells, prefix), str(path))
        print("wrote", path.relative_to(ROOT))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
