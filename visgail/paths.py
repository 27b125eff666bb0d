"""Every path the project writes to, from one place.

The root is, in this order: ``$VISGAIL_ROOT`` when it is set; the checkout this package
lives in (``pip install -e .``, or the source tree on ``sys.path``); otherwise, for a copy
installed by ``pip install .`` into site-packages, the working directory at import time
(an installed package has no repository of its own to write into).
"""

from __future__ import annotations

import os
from pathlib import Path

from visgail.budgets import budget_subdir


def find_root(env: dict[str, str] | os._Environ = os.environ, package_dir: Path | None = None) -> Path:
    """The project root by the rule in this module's docstring."""
    if env.get("VISGAIL_ROOT"):
        return Path(env["VISGAIL_ROOT"]).expanduser().resolve()
    checkout = (package_dir or Path(__file__).resolve().parent).parent
    if (checkout / "pyproject.toml").is_file() and (checkout / "notebooks").is_dir():
        return checkout
    return Path.cwd().resolve()


ROOT: Path = find_root()
"""The repository root (or ``$VISGAIL_ROOT``, or the working directory of an installed copy)."""
NOTEBOOKS: Path = ROOT / "notebooks"
FIGURES: Path = ROOT / "figures"
RESULTS: Path = ROOT / "results"
PAPER: Path = ROOT / "paper"
DATA: Path = ROOT / "data"
"""Generated expert datasets (ignored by git; rebuilt from their seeds)."""
RUNS: Path = ROOT / "runs"
"""Training runs: metrics and checkpoints (ignored by git)."""
BUILD: Path = ROOT / "build"
"""Executed notebook copies (ignored by git)."""


def output_dirs(output_dir: str | Path = "", budget: str = "cpu") -> tuple[Path, Path, Path]:
    """``(figures, results, runs)`` folders for a notebook's ``output_dir`` and ``budget``
    parameters: the repository's own for ``""``, else subfolders of ``output_dir`` (the
    tests send quick-mode outputs there so the committed full-run files are never
    overwritten); a ``"paper"`` budget writes into a ``paper/`` subfolder of each
    (``visgail.budgets.budget_subdir``), so the committed CPU-budget files stay."""
    sub = budget_subdir(budget)
    base = Path(output_dir) if output_dir else None
    dirs = (FIGURES, RESULTS, RUNS) if base is None else (base / "figures", base / "results", base / "runs")
    return tuple(d / sub if sub else d for d in dirs)
