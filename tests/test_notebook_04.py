"""Notebook 04 (Section 4.2: BC, InfoGAIL from BC, quiver plots, generalisation numbers).

The notebook runs once per test run in quick mode into a temporary ``output_dir``
(``quick_04``, shared with tests/test_notebook_05.py, which evaluates the models it
saves, also from another pytest-xdist worker); the committed full-run figures and
results must stay untouched. It runs with ``budget="paper"``: quick mode keeps the
tests' sizes, and the outputs go into the ``paper/`` subfolders (``visgail.budgets``),
which 05 must then read.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from filelock import FileLock
from notebook_runner import run_notebook
from PIL import Image

from visgail import paths
from visgail.learn.checkpoint import load_checkpoint

NAME = "04_generalization_quiver"
FIGURES = ("04_expert_distribution.png", "04_quiver_bc.png", "04_quiver_infogail.png", "04_infogail_training.png")
POLICIES = {"expert", "random", "bc", "bc_mean_action", "infogail", "infogail_mean_action"}
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
QUICK = {"n_demos": 200, "gail_iterations": 2, "n_eval": 20, "n_field_layouts": 2}
_RUNS: dict = {}


def committed_outputs():
    """mtime and size of every committed output of notebooks 04 and 05 (None if absent)."""
    files = [paths.FIGURES / f for f in FIGURES] + [paths.FIGURES / "05_step_distributions.png"]
    files += [paths.RESULTS / f"{NAME}.json", paths.RESULTS / "05_step_count_comparison.json"]
    return {p: (p.stat().st_mtime_ns, p.stat().st_size) if p.exists() else None for p in files}


def quick_04(tmp_path_factory):
    """Run notebook 04 in quick mode once per test run; returns ``(nb, out, before)``.

    Under pytest-xdist the workers share it: the first to ask runs it into a folder of the
    run's common base directory, under a file lock, and records ``before``; the others
    wait for the lock and read that folder (``nb`` is then None: no test reads it)."""
    if "04" not in _RUNS:
        root = tmp_path_factory.getbasetemp()
        if os.environ.get("PYTEST_XDIST_WORKER"):
            root = root.parent  # this run's folder, above each worker's own
        out, record = root / "nb04-quick", root / "nb04-quick-before.json"
        with FileLock(str(root / "nb04-quick.lock")):
            if record.is_file():
                nb = None
                before = {Path(k): v if v is None else tuple(v) for k, v in json.loads(record.read_text()).items()}
            else:
                before = committed_outputs()
                out.mkdir(exist_ok=True)
                params = {"quick": True, "seed": 0, "output_dir": str(out), "budget": "paper"}
                nb = run_notebook(NAME, params, timeout=180)
                record.write_text(json.dumps({str(k): v for k, v in before.items()}))
        _RUNS["04"] = (nb, out, before)
    return _RUNS["04"]


@pytest.fixture(scope="module")
def run04(tmp_path_factory):
    return quick_04(tmp_path_factory)


@pytest.fixture(scope="module")
def res(run04):
    return json.loads((run04[1] / "results" / "paper" / f"{NAME}.json").read_text())


@pytest.mark.notebook
def test_quick_run_leaves_committed_outputs_alone(run04):
    assert committed_outputs() == run04[2]


@pytest.mark.notebook
@pytest.mark.parametrize("name", FIGURES)
def test_figures_are_valid_pngs(run04, name):
    path = run04[1] / "figures" / "paper" / name
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE and len(data) > 10_000
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        pixels = np.asarray(im.convert("RGB"))
    assert pixels.shape[1] >= 600 and pixels.shape[0] >= 300
    assert len(np.unique(pixels[::4, ::4].reshape(-1, 3), axis=0)) > 8, "the figure is blank"


@pytest.mark.notebook
def test_results_keys_and_quick_parameters(res):
    assert set(res) == {
        "notebook",
        "parameters",
        "precision",
        "settings",
        "data",
        "expert_distribution",
        "bc",
        "infogail",
        "quiver_cosines",
        "agreement",
        "evaluation",
        "checkpoints",
    }
    assert res["notebook"] == NAME and res["parameters"]["quick"] is True and res["precision"] == "fp32"
    assert res["parameters"]["budget"] == "paper"
    assert {k: res["parameters"][k] for k in QUICK} == QUICK
    changed = res["settings"]["differs_from_reference"]
    assert changed["critic_batch"] == {"ours": 64, "reference": 500, "source": "InfoGAIL models.py"}
    assert (
        res["settings"]["gail_config"]["goal_pos"] == [5, 5] and res["settings"]["gail_config"]["spawn_radius"] is None
    )
    assert len(res["infogail"]["history"]) == res["infogail"]["iterations"] == 2


@pytest.mark.notebook
def test_expert_data_stay_near_the_goal_and_are_peaked(res):
    d = res["data"]
    assert d["n_trajectories"] == 200 and d["n_states"] == sum(map(sum, d["visited_counts"]))
    counts = np.array(d["visited_counts"])
    assert counts[5, 5] == 0, "an episode ends on the goal, so the goal cell is never a state"
    ys, xs = np.nonzero(counts)
    assert np.hypot(xs - 5, ys - 5).max() <= 3.0 + 1e-9  # starts within radius 3, straight to the goal
    assert d["visited_cells"] == len(xs) < 40
    dist = res["expert_distribution"]
    assert dist["frac_within_15deg"] > 0.9 and dist["median_gap_deg"] < 10
    assert all(0.5 < r["resultant_length"] <= 1.0 for r in dist["regions"].values())


@pytest.mark.notebook
def test_agreement_numbers_are_consistent(res):
    visited = res["data"]["visited_cells"]
    for name in ("bc", "infogail", "random"):
        parts = res["agreement"][name]
        assert parts["visited"]["n_cells"] == 2 * visited
        assert parts["unvisited"]["n_cells"] == 2 * (99 - visited)
        for part in parts.values():
            assert -1.0 <= part["mean_cos"] <= 1.0
            assert 0.0 <= part["frac_within_45"] <= part["frac_toward"] <= 1.0
    assert set(res["quiver_cosines"]) == {"bc", "infogail"}


@pytest.mark.notebook
def test_evaluation_tables(res):
    ev = res["evaluation"]
    assert set(ev) == {"spawn_within_3", "spawn_anywhere"}
    for rows in ev.values():
        assert set(rows) == POLICIES
        for r in rows.values():
            assert set(r) == {"mean", "std", "success_rate", "n"} and r["n"] == 20
            assert 0.0 <= r["success_rate"] <= 1.0 and 1 <= r["mean"] <= 300
        assert rows["expert"]["success_rate"] == 1.0 and rows["expert"]["mean"] < rows["random"]["mean"]
    assert ev["spawn_within_3"]["expert"]["mean"] < ev["spawn_anywhere"]["expert"]["mean"]


@pytest.mark.notebook
def test_checkpoints_are_saved_where_the_results_say(res, run04):
    out = run04[1]
    bc = load_checkpoint(out / res["checkpoints"]["bc"], expect_kind="bc")
    assert bc.config["epochs"] == 4 and "policy" in bc.state
    run_dir = out / res["checkpoints"]["infogail_run_dir"]
    gail = load_checkpoint(run_dir / "checkpoint.pt", expect_kind="gail")
    assert gail.state["iteration"] == 2
    assert len((run_dir / "metrics.jsonl").read_text().splitlines()) == 2
