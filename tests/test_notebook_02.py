"""Notebook 02 (the many-hot baseline, Section 4.1, Figs. 3 and 4) in quick mode.

The notebook runs with ``output_dir`` set to a temporary folder, so the committed full-run
figures and results are never overwritten; the test then checks what it wrote."""

from __future__ import annotations

import json

import pytest
from notebook_runner import assert_valid_png, run_notebook, stream_text
from notebook_runner import committed_outputs as shared_committed_outputs

NAME = "02_manyhot_baseline"
FIGURES = ("02_fig3_discriminator.png", "02_episodes.png", "02_fig4_tsne.png", "02_evaluation.png")
RESULT = f"{NAME}.json"
KEYS = {"notebook", "parameters", "precision", "settings", "expert_data", "encoders", "cartpole", "evaluation", "paper"}
ENCODER_KEYS = {
    "manyhot_layers",
    "run_dir",
    "iterations",
    "final_window",
    "final_disc_acc",
    "final_disc_acc_expert",
    "final_disc_acc_policy",
    "final_disc_loss",
    "max_disc_acc",
    "tsne",
}
TSNE_KEYS = {"n_expert", "n_policy", "embedding_dim", "k", "agreement_map", "agreement_features"}
EVAL_KEYS = {"mean", "std", "success_rate", "n"}


def committed_outputs():
    return shared_committed_outputs(FIGURES, RESULT)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("nb02")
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
    assert_valid_png(path, min_width=800, min_height=400)


@pytest.mark.notebook
def test_results_keys_and_parameters(quick_run):
    res = quick_run[3]
    assert set(res) == KEYS and res["notebook"] == NAME and res["precision"] == "fp32"
    p = res["parameters"]
    assert p["quick"] is True and p["iterations"] == 3 and p["eval_layouts"] == 50 and p["tsne_states"] == 60
    changed = {c["setting"]: c for c in res["settings"]["changed"]}
    assert changed["wgan.batch_size"]["ours"] == 16 and changed["wgan.batch_size"]["default"] == 500
    assert changed["wgan.warmup_iters"]["default"] == 120 and all(c["why"] for c in changed.values())
    assert set(res["settings"]["gail_config"]) == {"1_layer", "2_layer"}
    assert res["settings"]["gail_config"]["2_layer"]["manyhot_layers"] == 2
    assert res["expert_data"]["n_trajectories"] == 10 and res["expert_data"]["success_rate"] == 1.0
    assert set(res["paper"]) >= {"performance", "fig3", "fig4"}


@pytest.mark.notebook
def test_results_encoders_and_their_runs(quick_run):
    _, out, _, res = quick_run
    assert set(res["encoders"]) == {"1_layer", "2_layer"}
    for layers, name in ((1, "1_layer"), (2, "2_layer")):
        e = res["encoders"][name]
        assert set(e) == ENCODER_KEYS and e["manyhot_layers"] == layers and e["iterations"] == 3
        assert e["run_dir"] == f"runs/02_manyhot_baseline/layers{layers}"
        assert (out / e["run_dir"] / "checkpoint.pt").is_file()
        assert len((out / e["run_dir"] / "metrics.jsonl").read_text().splitlines()) == 3
        for key in ("final_disc_acc", "final_disc_acc_expert", "final_disc_acc_policy", "max_disc_acc"):
            assert 0.0 <= e[key] <= 1.0, (name, key, e[key])
        assert e["max_disc_acc"] >= e["final_disc_acc"] - 1e-9
        t = e["tsne"]
        assert set(t) == TSNE_KEYS and t["n_policy"] == 60 and t["embedding_dim"] == 3200
        assert 0 < t["n_expert"] <= 60  # 10 demonstrations may hold fewer than 60 states
        assert 0.0 <= t["agreement_map"] <= 1.0 and 0.0 <= t["agreement_features"] <= 1.0


@pytest.mark.notebook
def test_results_evaluation_and_cartpole(quick_run):
    res = quick_run[3]
    ev = res["evaluation"]
    assert ev["n_layouts"] == 50 and (ev["obs_type"], ev["action_type"]) == ("manyhot", "discrete")
    for name in ("expert", "random", "gail_1_layer", "gail_2_layer"):
        assert set(ev[name]) == EVAL_KEYS and ev[name]["n"] == 50
        assert 1 <= ev[name]["mean"] <= 300 and 0.0 <= ev[name]["success_rate"] <= 1.0
    assert ev["expert"]["success_rate"] == 1.0 and ev["expert"]["mean"] < 10
    assert ev["expert"]["mean"] < ev["random"]["mean"] / 5
    cp = res["cartpole"]
    assert cp["iterations"] == 2 and cp["expert_mean_return"] == 500.0
    assert 0.0 <= cp["final_disc_acc"] <= 1.0 and cp["final_disc_loss"] > 0  # BCE is positive


@pytest.mark.notebook
def test_notebook_prints_ours_beside_the_paper(quick_run):
    nb = quick_run[0]
    text = stream_text(nb)
    assert "paper, fig4:" in text and "ours, 2_layer: final critic accuracy" in text
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
