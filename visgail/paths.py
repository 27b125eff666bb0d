"""Every path the project writes to, from one place (never the current directory)."""

from __future__ import annotations

from pathlib import Path

ROOT: Path = Path(__file__).resolve().parent.parent
"""The repository root."""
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


def output_dirs(output_dir: str | Path = "") -> tuple[Path, Path, Path]:
    """``(figures, results, runs)`` folders for a notebook's ``output_dir`` parameter:
    the repository's own for ``""``, else subfolders of ``output_dir`` (the tests send
    quick-mode outputs there so the committed full-run files are never overwritten)."""
    if not output_dir:
        return FIGURES, RESULTS, RUNS
    base = Path(output_dir)
    return base / "figures", base / "results", base / "runs"
