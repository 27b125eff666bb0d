"""Notebook 05 (Section 4.2's steps-to-goal table) in quick mode, on the models that
notebook 04 saved into the same ``output_dir`` (04 runs first, once per session)."""

from __future__ import annotations

import json
import shutil

import numpy as np
import papermill
import pytest
from notebook_runner import run_notebook
from PIL import Image
from test_notebook_04 import committed_outputs, quick_04

from visgail.learn.evaluate import PAPER_STEPS

NAME = "05_step_count_comparison"
AGENTS = ("expert", "random", "bc", "infogail")
KEYS = {"mean", "std", "success_rate", "n"}


@pytest.fixture(scope="module")
def run05(tmp_path_factory):
    _, out04, _ = quick_04(tmp_path_factory)
    out = tmp_path_factory.mktemp("nb05")
    for sub in ("results", "runs"):  # only what notebook 04 leaves for 05
        shutil.copytree(out04 / sub, out / sub)
    before = committed_outputs()
    nb = run_notebook(NAME, {"quick": True, "seed": 0, "output_dir": str(out), "budget": "paper"}, timeout=180)
    res = json.loads((out / "results" / "paper" / f"{NAME}.json").read_text())
    res04 = json.loads((out04 / "results" / "paper" / "04_generalization_quiver.json").read_text())
    return nb, out, before, res, res04


@pytest.mark.notebook
def test_quick_run_leaves_committed_outputs_alone(run05):
    assert committed_outputs() == run05[2]


@pytest.mark.notebook
def test_figure_is_a_valid_png(run05):
    path = run05[1] / "figures" / "paper" / "05_step_distributions.png"
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        pixels = np.asarray(im.convert("RGB"))
    assert pixels.shape[1] >= 800 and len(np.unique(pixels[::4, ::4].reshape(-1, 3), axis=0)) > 8


@pytest.mark.notebook
def test_table_schema_and_sane_values(run05):
    res = run05[3]
    assert {"notebook", "parameters", "precision", "fixed_goal", "paper", "settings", *AGENTS} == set(res)
    assert res["precision"] == "fp32"
    assert res["parameters"]["n_layouts"] == res["parameters"]["n_fixed_layouts"] == 20
    for table in (res, res["fixed_goal"]):
        for name in AGENTS:
            row = table[name]
            assert set(row) == KEYS and row["n"] == 20, (name, row)
            assert 0.0 <= row["success_rate"] <= 1.0 and 1 <= row["mean"] <= 300 and row["std"] >= 0
        assert table["expert"]["success_rate"] == 1.0
        assert table["expert"]["mean"] < table["random"]["mean"]
    assert res["paper"] == {n: {"mean": m, "std": s} for n, (m, s) in PAPER_STEPS.items()}
    assert res["paper"]["bc"] == {"mean": 64.70, "std": 117.68}


@pytest.mark.notebook
def test_it_evaluates_the_models_notebook_04_saved(run05):
    """Same layouts, seeds and weights: the fixed-goal rows must equal notebook 04's
    own evaluation of the models it trained (the checkpoints round-trip exactly)."""
    res, res04 = run05[3], run05[4]
    assert res["settings"]["checkpoints"] == res04["checkpoints"]
    assert res["settings"]["infogail_iterations"] == 2
    for name in AGENTS:
        assert res["fixed_goal"][name] == res04["evaluation"]["spawn_anywhere"][name], name


@pytest.mark.notebook
def test_refuses_to_run_without_notebook_04(tmp_path):
    with pytest.raises(papermill.PapermillExecutionError, match="run notebook 04_generalization_quiver first"):
        run_notebook(NAME, {"quick": True, "output_dir": str(tmp_path)}, timeout=60)


@pytest.mark.notebook
def test_paper_budget_reads_only_the_paper_run_of_04(run05):
    """04's paper-budget run (the fixture) lies under results/paper/; a CPU-budget 05 on
    the same folder finds no CPU run of 04 and says so instead of mixing the two."""
    out = run05[1]
    assert run05[3]["parameters"]["budget"] == "paper"
    assert not (out / "results" / "04_generalization_quiver.json").exists()
    with pytest.raises(papermill.PapermillExecutionError, match="with the same output_dir and budget"):
        run_notebook(NAME, {"quick": True, "output_dir": str(out)}, timeout=60)
