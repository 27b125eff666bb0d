"""Run a notebook of ``notebooks/`` through papermill, for the notebook tests.

``run_notebook("01_environment_rendering", {"quick": True, ...}, timeout=120)`` executes
``notebooks/01_environment_rendering.ipynb`` with the ``python3`` kernel, from the
notebooks folder (so a notebook sees the same working directory as in JupyterLab), and
writes the executed copy to ``build/notebooks/`` (ignored by git); the source notebook
is never written. Papermill's own cell timeout is off by default, so one is always set.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import nbformat
import papermill

from visgail import paths

NOTEBOOK_DIR: Path = paths.NOTEBOOKS
OUT_DIR: Path = paths.BUILD / "notebooks"


def run_notebook(name: str, parameters: dict[str, Any], timeout: int = 120) -> nbformat.NotebookNode:
    """Execute ``notebooks/<name>.ipynb`` with ``parameters`` injected after its
    ``parameters`` cell; ``timeout`` (seconds) bounds each cell. Returns the executed
    notebook (also saved as ``build/notebooks/<name>.ipynb``); a failing cell raises
    ``papermill.PapermillExecutionError``."""
    src = NOTEBOOK_DIR / f"{name}.ipynb"
    if not src.is_file():
        known = sorted(p.stem for p in NOTEBOOK_DIR.glob("*.ipynb"))
        raise ValueError(f"no notebook {name!r} in {NOTEBOOK_DIR}: choose one of {known}")
    OUT_DIR.mkdir(parents=True, exist_ok=True)
    out = OUT_DIR / f"{name}.ipynb"
    return papermill.execute_notebook(
        str(src),
        str(out),
        parameters=parameters,
        kernel_name="python3",
        cwd=str(NOTEBOOK_DIR),
        progress_bar=False,
        execution_timeout=timeout,
        start_timeout=60,
    )


def stream_text(nb: nbformat.NotebookNode) -> str:
    """Everything the executed notebook printed (stdout and stderr streams), joined."""
    return "".join(
        out.get("text", "")
        for cell in nb.cells
        if cell.cell_type == "code"
        for out in cell.get("outputs", [])
        if out.get("output_type") == "stream"
    )


PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def committed_outputs(figures: tuple[str, ...] | list[str], result: str) -> dict:
    """``{path: (mtime_ns, size) or None}`` of a notebook's committed figures and results
    JSON, to check before and after a quick run that they were left alone."""
    files = [paths.FIGURES / f for f in figures] + [paths.RESULTS / result]
    return {p: (p.stat().st_mtime_ns, p.stat().st_size) if p.exists() else None for p in files}


def assert_ci_row(entry: dict, n: int) -> None:
    """``entry`` is a ``visgail.studies.stats.ci_row`` over ``n`` per-seed values whose
    mean is their mean and lies inside its interval."""
    import pytest

    assert len(entry["values"]) == n and entry["lo"] <= entry["mean"] <= entry["hi"]
    assert entry["mean"] == pytest.approx(sum(entry["values"]) / n)


def assert_valid_png(path: Path, *, min_width: int, min_height: int, min_bytes: int = 10_000) -> None:
    """``path`` is a complete, decodable PNG of at least this size, and not blank."""
    import numpy as np
    from PIL import Image

    data = Path(path).read_bytes()
    assert data[:8] == PNG_SIGNATURE and len(data) > min_bytes, f"{path} is not a PNG of > {min_bytes} bytes"
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        width, height = im.size
        pixels = np.asarray(im.convert("RGB"))
    assert width >= min_width and height >= min_height, f"{path} is only {width}x{height}"
    assert len(np.unique(pixels[::4, ::4].reshape(-1, 3), axis=0)) > 8, f"{path} is blank"


def quick_run(name: str, figures: tuple[str, ...], out: Path, timeout: int = 600) -> tuple:
    """Run ``name`` in quick mode (seed 0, 2 workers) into ``out`` and return ``(executed
    notebook, out, the committed outputs as they were before, the results JSON)``: the
    fixture of the sweep notebooks' tests."""
    import json

    before = committed_outputs(figures, f"{name}.json")
    nb = run_notebook(name, {"quick": True, "seed": 0, "output_dir": str(out), "workers": 2}, timeout=timeout)
    return nb, out, before, json.loads((Path(out) / "results" / f"{name}.json").read_text())


def rerun_from_cache(name: str, out: Path, min_files: int) -> dict:
    """Run the quick notebook again into ``out`` and check that it recomputed nothing: at
    least ``min_files`` sweep cache files, none rewritten. Returns the new results JSON."""
    import json

    cache = Path(out) / "runs" / name / "sweeps"
    stamps = {p: p.stat().st_mtime_ns for p in cache.rglob("*.json")}
    assert len(stamps) >= min_files
    run_notebook(name, {"quick": True, "seed": 0, "output_dir": str(out), "workers": 2}, timeout=300)
    assert {p: p.stat().st_mtime_ns for p in cache.rglob("*.json")} == stamps
    return json.loads((Path(out) / "results" / f"{name}.json").read_text())
