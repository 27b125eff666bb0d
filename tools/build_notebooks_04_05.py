"""Write notebooks 04 and 05 (Section 4.2) from the cell sources below, clean.

    python tools/build_notebooks_04_05.py

The notebooks are generated so that they are committed without outputs or execution
counts, with one ``parameters`` cell and the ``python3`` kernelspec
(tests/test_notebooks_clean.py). Edit the sources here, not the .ipynb files.
"""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from nb04_cells import CELLS as CELLS_04  # noqa: E402
from nb05_cells import CELLS as CELLS_05  # noqa: E402

KERNELSPEC = {"display_name": "Python 3 (ipykernel)", "language": "python", "name": "python3"}


def build(cells: list[tuple[str, str]], prefix: str) -> nbformat.NotebookNode:
    """A notebook of ``(kind, source)`` cells: kind ``"md"``, ``"code"`` or ``"params"``
    (the papermill ``parameters`` cell). Cell ids are ``<prefix>-<index>``, so that
    regenerating an unchanged notebook gives the same bytes."""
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
    return nb


def main() -> int:
    for name, cells in (("04_generalization_quiver", CELLS_04), ("05_step_count_comparison", CELLS_05)):
        path = ROOT / "notebooks" / f"{name}.ipynb"
        nbformat.write(build(cells, name[:2]), str(path))
        print("wrote", path.relative_to(ROOT))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
