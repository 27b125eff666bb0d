"""Notebook 03 (training the image model, Sections 3.2-3.3) in quick mode.

The notebook runs with ``output_dir`` set to a temporary folder, so the committed full-run
figures and results are never overwritten; the test then checks what it wrote, including
the checkpoint later notebooks read."""

from __future__ import annotations

import json

import pytest
import torch
from notebook_runner import assert_valid_png, run_notebook, stream_text
from notebook_runner import committed_outputs as shared_committed_outputs

from visgail.learn.gail import load_gail_policy

NAME = "03_image_model_training"
FIGURES = ("03_training_curves.png", "03_tsne.png", "03_evaluation.png")
RESULT = f"{NAME}.json"
KEYS = {
    "notebook",
    "parameters",
    "precision",
    "settings",
    "run",
    "expert_data",
    "training",
    "tsne",
    "evaluation",
    "paper",
}
TRAINING_KEYS = {
    "final_window",
    "first_disc_acc",
    "final_disc_acc",
    "final_disc_acc_expert",
    "final_disc_acc_policy",
    "final_disc_loss",
    "final_mean_length",
    "final_goals_per_layout",
    "max_disc_acc",
}


def committed_outputs():
    return shared_committed_outputs(FIGURES, RESULT)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("nb03")
    before = committed_outputs()
    nb = run_notebook(NAME, {"quick": True, "seed": 0, "output_dir": str(out)}, timeout=120)
    res = json.loads((out / "results" / RESULT).read_text())
    return nb, out, before, res


@pytest.mark.notebook
def test_quick_run_leaves_committed_outputs_alone(quick_run):
    assert committed_outputs() == quick_run[2]


@pytest.mark.notebook
@pytest.mark.parametrize("name", FIGURES)
def test_figures_are_valid_pngs(quick_run, name):
    path = quick_run[1] / "figures" / name
    assert_valid_png(path, min_width=600, min_height=400)


@pytest.mark.notebook
def test_results_keys_settings_and_training(quick_run):
    res = quick_run[3]
    assert set(res) == KEYS and res["notebook"] == NAME and res["precision"] == "fp32"
    p = res["parameters"]
    assert p["quick"] is True and p["game"] == 1 and p["iterations"] == 3 and p["eval_layouts"] == 20
    changed = {c["setting"]: c for c in res["settings"]["changed"]}
    assert changed["wgan.batch_size"]["ours"] == 16 and changed["wgan.batch_size"]["default"] == 500
    assert changed["iterations"]["default"] == 150 and all(c["why"] for c in changed.values())
    cfg = res["settings"]["gail_config"]
    assert (cfg["obs_type"], cfg["action_type"], cfg["discriminator"], cfg["shared_encoder"]) == (
        "image",
        "continuous",
        "wgan",
        True,
    )
    t = res["training"]
    assert set(t) == TRAINING_KEYS and t["final_window"] == 3
    for key in ("first_disc_acc", "final_disc_acc", "final_disc_acc_expert", "final_disc_acc_policy"):
        assert 0.0 <= t[key] <= 1.0, (key, t[key])
    assert t["final_goals_per_layout"] >= 0.0 and t["max_disc_acc"] >= t["final_disc_acc"] - 1e-9
    s = res["tsne"]
    assert s["embedding_dim"] == 9216 and s["n_policy"] == 60 and 0 < s["n_expert"] <= 60
    assert 0.0 <= s["agreement_map"] <= 1.0 and 0.0 <= s["agreement_features"] <= 1.0


@pytest.mark.notebook
def test_run_checkpoint_is_where_the_results_say_and_loads(quick_run):
    _, out, _, res = quick_run
    run = res["run"]
    assert run["run_dir"] == "runs/03_image_model_training" and run["iterations"] == 3 and run["game"] == 1
    assert run["checkpoint"] == "runs/03_image_model_training/checkpoint.pt"
    assert len((out / run["metrics"]).read_text().splitlines()) == 3
    policy, config = load_gail_policy(out / run["run_dir"])
    assert config.iterations == 3 and config.obs_type == "image"
    obs = torch.zeros((2, 53, 53, 3), dtype=torch.uint8)
    assert policy.act(obs, deterministic=True).shape == (2, 2)


@pytest.mark.notebook
def test_evaluation_beside_the_paper(quick_run):
    nb, _, _, res = quick_run
    ev = res["evaluation"]
    assert ev["n_layouts"] == 20 and ev["game"] == 1
    for name in ("expert", "random", "gail"):
        assert set(ev[name]) == {"mean", "std", "success_rate", "n"} and ev[name]["n"] == 20
        assert 1 <= ev[name]["mean"] <= 300 and 0.0 <= ev[name]["success_rate"] <= 1.0
    assert ev["expert"]["success_rate"] == 1.0 and ev["expert"]["mean"] < ev["random"]["mean"] / 5
    assert res["paper"]["steps"]["expert"] == {"mean": 5.39, "std": 1.87}
    assert res["paper"]["steps"]["infogail"] == {"mean": 172.0, "std": 146.42}
    text = stream_text(nb)
    assert "(paper 5.39 \u00b1 1.87)" in text and "(paper 172.00 \u00b1 146.42)" in text
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
