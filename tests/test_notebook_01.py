"""Notebook 01 (the environment, rendered) and the library pieces it stands on.

The notebook runs in quick mode with ``output_dir`` set to a temporary folder, so the
committed full-run figures and results are never overwritten by a test; the test then
checks what it wrote (cleanrl's and imitation's notebook/example tests are the model).
"""

from __future__ import annotations

import json

import gymnasium as gym
import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest
from notebook_runner import assert_valid_png, run_notebook, stream_text
from notebook_runner import committed_outputs as shared_committed_outputs

import visgail
from visgail.plots.frames import (
    format_action,
    plot_frame,
    plot_game_gallery,
    plot_manyhot,
    plot_rollout_strip,
    save_figure,
    strip_steps,
    wrap,
)
from visgail.studies.gallery import PAPER_GAME1_EXPERT_STEPS, episode_steps, evaluate_expert, sample_game, save_json

NAME = "01_environment_rendering"
FIGURES = ("01_game_gallery.png", "01_manyhot_channels.png", "01_expert_rollout.png")
RESULT = f"{NAME}.json"


# -- the notebook, quick mode ---------------------------------------------------------
def committed_outputs():
    return shared_committed_outputs(FIGURES, RESULT)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("nb01")
    before = committed_outputs()
    nb = run_notebook(NAME, {"quick": True, "seed": 0, "output_dir": str(out)}, timeout=120)
    return nb, out, before


@pytest.mark.notebook
def test_quick_run_leaves_committed_outputs_alone(quick_run):
    _, _, before = quick_run
    assert committed_outputs() == before


@pytest.mark.notebook
@pytest.mark.parametrize("name", FIGURES)
def test_figures_are_valid_pngs(quick_run, name):
    _, out, _ = quick_run
    path = out / "figures" / name
    assert_valid_png(path, min_width=800, min_height=300)


@pytest.mark.notebook
def test_results_json(quick_run):
    _, out, _ = quick_run
    res = json.loads((out / "results" / RESULT).read_text())
    assert set(res) == {"notebook", "parameters", "missions", "expert", "game1_continuous_steps", "rollout"}
    assert res["parameters"]["quick"] is True and res["parameters"]["n_layouts"] == 20
    assert sorted(map(int, res["missions"])) == list(visgail.GAMES)
    rows = res["expert"]
    assert len(rows) == len(visgail.GAMES) * 2 * 2
    assert {(r["game"], r["action_type"], r["noise_std"]) for r in rows} == {
        (n, a, s) for n in visgail.GAMES for a in ("continuous", "discrete") for s in (0.0, 0.1)
    }
    for r in rows:
        assert r["n_layouts"] == 20 and 0.0 <= r["success_rate"] <= 1.0
        if r["noise_std"] == 0.0:
            assert r["success_rate"] == 1.0, r
        if r["action_type"] == "discrete" and r["noise_std"] == 0.0:
            assert r["steps_mean"] == r["optimal_mean"], r  # the noiseless discrete expert is optimal
        if r["action_type"] == "continuous":
            assert r["steps_mean"] <= r["optimal_mean"] + 1e-9, r  # diagonal steps never cost more
    g1 = res["game1_continuous_steps"]
    assert g1["paper"] == {"mean": 5.39, "std": 1.87}
    assert [o["noise_std"] for o in g1["ours"]] == [0.0, 0.1]
    assert all(3.0 < o["mean"] < 8.0 and 1.0 < o["std"] < 4.0 for o in g1["ours"])
    assert res["rollout"]["game"] == 2 and res["rollout"]["success"] is True and res["rollout"]["steps"] > 3


@pytest.mark.notebook
def test_notebook_prints_game1_beside_the_paper_and_shows_the_viewer(quick_run):
    nb, _, _ = quick_run
    text = stream_text(nb)
    assert "paper                : 5.39 \u00b1 1.87" in text
    assert "ours, noise std 0.10:" in text
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    assert any("application/vnd.jupyter.widget-view+json" in o.get("data", {}) for o in outputs)


# -- the library it uses ---------------------------------------------------------------
def test_episode_steps_match_single_envs():
    """World ``i`` of the vector run is ``MazeEnv`` reset with ``seed + i``: replay each
    layout alone and count the expert's steps by hand."""
    steps, success, optimal = episode_steps(5, 4, action_type="discrete", noise_std=0.0, seed=7)
    for i in range(4):
        env = gym.make(visgail.GAMES[5], action_type="discrete")
        env.reset(seed=7 + i)
        expert, n, done = visgail.Expert(0.0), 0, False
        while not done:
            _, _, term, trunc, _ = env.step(expert(env))
            n, done = n + 1, term or trunc
        assert (steps[i], success[i]) == (n, term)
    np.testing.assert_array_equal(steps, optimal)


def test_episode_steps_count_capped_episodes_as_failures():
    steps, success, _ = episode_steps(1, 20, noise_std=0.0, seed=0, max_steps=2)
    assert (steps >= 1).all() and (steps <= 2).all()
    # 2 unit steps reach Goal0 only from close by: some layouts must be cut off, at the cap
    assert success.any() and not success.all()
    assert (steps[~success] == 2).all()


def test_evaluate_expert_summary_and_errors():
    s = evaluate_expert(1, 30, action_type="continuous", noise_std=0.0, seed=0)
    steps, _, _ = episode_steps(1, 30, action_type="continuous", noise_std=0.0, seed=0)
    assert s.success_rate == 1.0 and s.steps_mean == pytest.approx(steps.mean())
    assert s.steps_std == pytest.approx(steps.std(ddof=0))
    assert set(s.as_dict()) == {
        "game",
        "action_type",
        "noise_std",
        "n_layouts",
        "success_rate",
        "steps_mean",
        "steps_std",
        "optimal_mean",
    }
    assert PAPER_GAME1_EXPERT_STEPS == (5.39, 1.87)
    with pytest.raises(ValueError, match="action_type"):
        evaluate_expert(1, 3, action_type="diagonal")
    with pytest.raises(ValueError, match="n_layouts"):
        evaluate_expert(1, 0)


def test_sample_game_renders_at_scale():
    s = sample_game(3, seed=0, scale=2)
    assert s.frame.shape == (106, 106, 3) and s.manyhot.shape == (10, 10, len(s.objects))
    assert s.manyhot[:, :, 0].sum() == 1 and s.mission.startswith("If the indicator")
    with pytest.raises(ValueError, match="scale"):
        sample_game(3, seed=0, scale=0)


def test_save_json_is_sorted_and_atomic(tmp_path):
    path = save_json({"b": 1, "a": [1.5]}, tmp_path / "sub" / "r.json")
    assert path.read_text() == '{\n  "a": [\n    1.5\n  ],\n  "b": 1\n}\n'
    with pytest.raises(ValueError):
        save_json({"x": float("nan")}, path)
    assert json.loads(path.read_text()) == {"a": [1.5], "b": 1}  # the old file survives a failed write
    assert sorted(p.name for p in path.parent.iterdir()) == ["r.json"]


@pytest.mark.parametrize("suffix", [".png", ".svg", ".pdf"])
def test_save_figure_is_deterministic(tmp_path, suffix):
    rc = dict(matplotlib.rcParams)
    frame = sample_game(1, seed=0, scale=1).frame
    blobs = []
    for i in range(2):
        fig, ax = plt.subplots(figsize=(2, 2))
        plot_frame(frame, ax, "Game 1", grid=True)
        blobs.append(save_figure(fig, tmp_path / f"f{i}{suffix}").read_bytes())
        plt.close(fig)
    assert blobs[0] == blobs[1] and len(blobs[0]) > 1000
    assert dict(matplotlib.rcParams) == rc, "plotting must not change global rcParams"
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"f0{suffix}", f"f1{suffix}"]


def test_save_figure_refuses_unknown_formats(tmp_path):
    fig = plt.figure()
    with pytest.raises(ValueError, match="png"):
        save_figure(fig, tmp_path / "f.jpg")
    plt.close(fig)


def test_plot_helpers():
    assert strip_steps(19, 8).tolist() == [0, 3, 5, 8, 10, 13, 15, 18]
    assert strip_steps(3, 8).tolist() == [0, 1, 2]
    assert format_action(np.array([0.5, -1.0])) == "(+0.50, -1.00)"
    assert format_action(2) == "RIGHT" and format_action(None) == "-"
    assert wrap("Go to Goal0, then Goal2, then Goal1", 12) == "Go to Goal0,\nthen Goal2,\nthen Goal1"
    assert wrap("a\nb c", 1) == "a\nb\nc"
    samples = [sample_game(n, seed=n, scale=1) for n in (1, 2, 3)]
    fig = plot_game_gallery([s.frame for s in samples], [s.mission for s in samples], ncols=2)
    axes = fig.get_axes()
    assert len(axes) == 4 and [a.get_title() for a in axes[:3]] == [wrap(s.mission, 36) for s in samples]
    assert axes[3].get_legend() is not None  # the spare cell holds the colour key
    plt.close(fig)
    s = samples[2]
    used = plot_manyhot(s.manyhot, s.objects, image=s.frame)
    assert len(used) == 1 + len(s.objects) and used[1].get_title() == "Agent (1)"
    plt.close(used[0].figure)
    with pytest.raises(ValueError, match="state must have shape"):
        plot_manyhot(s.manyhot[:, :, :2], s.objects)
    frames = np.zeros((4, 53, 53, 3), dtype=np.uint8)
    axes = plot_rollout_strip(frames, np.zeros((3, 2)), positions=np.zeros((4, 2)), final_note="goal reached")
    assert [a.get_title() for a in axes] == [
        "t = 0\na = (+0.00, +0.00)",
        "t = 1\na = (+0.00, +0.00)",
        "t = 2\na = (+0.00, +0.00)",
        "t = 3\ngoal reached",
    ]
    plt.close(axes[0].figure)
    with pytest.raises(ValueError, match="one more frame"):
        plot_rollout_strip(frames, np.zeros((4, 2)))
