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
