"""Write notebook 06 (beyond the paper, issue 5) from tools/nb06_cells.py, clean.

    python tools/build_notebook_06.py

Same conventions as tools/build_notebooks_04_05.py (whose ``build`` it uses): committed
without outputs, one ``parameters`` cell, stable cell ids. Edit the sources, not the .ipynb.
"""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

from build_notebooks_04_05 import build  # noqa: E402
from nb06_cells import CELLS  # noqa: E402

NAME = "06_beyond_the_dagger_problem"


def main() -> int:
    path = ROOT / "notebooks" / f"{NAME}.ipynb"
    nbformat.write(build(CELLS, NAME[:2]), str(path))
    print("wrote", path.relative_to(ROOT))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
