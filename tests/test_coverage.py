"""Coverage variants and the headline-target recipe at the quick budget."""

import json
import math

import numpy as np
import pytest
import torch

from visgail.studies.coverage import (
    COVERAGE_BUDGETS,
    VARIANTS,
    coverage_reference,
    field_from_dict,
    field_to_dict,
    run_coverage_variant,
)
from visgail.studies.results import jsonable
from visgail.studies.target_agent import load_target_policy, run_target_agent

torch.set_num_threads(1)


def test_unknown_names_raise_listing_the_allowed_ones():
    with pytest.raises(ValueError, match="spawn_anywhere"):
        run_coverage_variant("dropout", 0, budget="quick")
    with pytest.raises(ValueError, match="quick"):
        run_coverage_variant("bc", 0, budget="tiny")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = str(tmp_path_factory.mktemp("data"))
    return {v: run_coverage_variant(v, 0, budget="quick", data_dir=d) for v in ("bc", "spawn_anywhere", "dagger")}


def test_variant_results(runs):
    dag = COVERAGE_BUDGETS["quick"].dagger
    for v, r in runs.items():
        assert r["variant"] == v and r["eval"]["n"] == COVERAGE_BUDGETS["quick"].n_eval
        assert np.shape(r["field"]["actions"]) == (100, 2) and np.shape(r["visited"]) == (10, 10)
        assert set(r["agreement"]) == {"visited", "unvisited"} and r["cpu_s"] > 0
        assert json.loads(json.dumps(r, allow_nan=False)) == r  # the sweep caches results as JSON
        assert r["n_dagger_labels"] == (dag.rounds * dag.num_envs * dag.n_steps if v == "dagger" else 0)
    assert runs["dagger"]["n_frames"] == runs["bc"]["n_frames"] + runs["dagger"]["n_dagger_labels"]
    # the same radius-3 reference cells for every variant
    np.testing.assert_array_equal(runs["bc"]["visited"], runs["spawn_anywhere"]["visited"])


def test_spawn_anywhere_covers_more_of_the_grid(runs):
    own = {v: int((np.array(r["visited_own"]) > 0).sum()) for v, r in runs.items()}
    assert own["spawn_anywhere"] > own["bc"] + 20
    assert own["dagger"] > own["bc"]


def test_field_dict_round_trips_and_plots(runs):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from visgail.plots.policy import plot_action_field
    from visgail.studies.action_field import action_field, field_cosines

    d = runs["dagger"]["field"]
    f = field_from_dict(json.loads(json.dumps(d)))
    assert f.goal == (5, 5) and f.cells.shape == (100, 2) and f.actions.shape == (100, 2)
    np.testing.assert_allclose(f.actions, np.array(d["actions"]))
    # the redrawn layout is the one action_field drew: same objects, same expert field
    ref = action_field(lambda obs: np.zeros((len(obs), 2)), 1, continuous=True, seed=d["seed"], goal_pos=(5, 5))
    assert f.world.layouts[0].objects == ref.world.layouts[0].objects
    np.testing.assert_array_equal(f.cells, ref.cells)
    assert field_to_dict(f, game=1, seed=d["seed"], continuous=True, goal_pos=(5, 5)) == d
    assert np.isfinite(field_cosines(f)).sum() == 99  # every cell but the goal
    fig, ax = plt.subplots()
    plot_action_field(f, ax, visited=np.array(runs["dagger"]["visited"]))
    assert len(ax.collections) >= 2  # expert and policy quivers
    plt.close(fig)
    with pytest.raises(ValueError, match="goal"):
        field_from_dict({**d, "goal": [0, 0]})


def test_jsonable_turns_nan_into_none_and_arrays_into_lists():
    out = jsonable({"a": np.float32(np.nan), "b": np.arange(3), "c": (np.int64(2), math.inf), "d": np.bool_(True)})
    assert out == {"a": None, "b": [0, 1, 2], "c": [2, None], "d": True}
    json.dumps(out, allow_nan=False)
    with pytest.raises(TypeError, match="JSON"):
        jsonable({"t": torch.zeros(2)})


def test_coverage_reference_is_json_ready():
    r = coverage_reference(0, budget="quick")
    json.dumps(r, allow_nan=False)
    assert r["expert"]["success_rate"] == 1.0 and r["random"]["mean"] > r["expert"]["mean"]


def test_target_agent_quick(tmp_path):
    from dataclasses import replace

    from visgail.studies.target_agent import TARGET_BUDGETS

    quick = replace(TARGET_BUDGETS["quick"], eval_mode="validated")
    r = run_target_agent(0, action_type="discrete", budget=quick, data_dir=str(tmp_path), save_dir=str(tmp_path))
    assert json.loads(json.dumps(r, allow_nan=False)) == r and "policy_state" not in r
    assert r["n_dagger_labels"] == 25 and r["sampled"]["n"] == 20 and r["expert"]["success_rate"] == 1.0
    assert r["eval_mode"] in ("sampled", "mode") and r["val"]["sampled"]["n"] == 10
    assert r["ratio"] == pytest.approx(r[r["eval_mode"]]["mean"] / r["expert"]["mean"]) and isinstance(r["met"], bool)
    assert r["ratio_sampled"] == pytest.approx(r["sampled"]["mean"] / r["expert"]["mean"])
    policy = load_target_policy(r["policy_path"])
    assert policy.discrete and "encoder.cell.0.weight" in policy.state_dict()
    assert list(VARIANTS) == ["bc", "dart", "spawn_anywhere", "dagger"]
    with pytest.raises(ValueError, match="validated"):
        run_target_agent(0, action_type="discrete", budget=replace(TARGET_BUDGETS["quick"], eval_mode="best"))


def _world(static=None, agent=None):
    from visgail.env.games import get_game
    from visgail.env.world import World

    w = World(get_game(1), 3, continuous=True)
    w.rngs = [np.random.default_rng(i) for i in range(3)]
    w.reset_worlds(np.arange(3))
    if static is not None:
        w.static, w.agent = static, agent
    return w


def test_grid_symmetries_are_exact_in_the_renderer():
    w = _world()
    w.agent = np.array([[2.0, 3.0], [4.3, 7.6], [9.0, 0.0]])
    img = w.images()
    flipped = w.agent * [-1, 1] + [9, 0]
    assert np.array_equal(_world(w.static[:, :, ::-1].copy(), flipped).images(), img[:, :, ::-1])
    swapped = w.agent[:, ::-1].copy()
    assert np.array_equal(_world(w.static.transpose(0, 2, 1, 3).copy(), swapped).images(), img.transpose(0, 2, 1, 3))


def test_dihedral_augment_transforms_labels_with_the_layout():
    """Noiseless continuous demos towards Goal0 at (5, 5): in every copy the action is the
    expert's heading towards the transformed goal from the transformed position."""
    from visgail.env.datasets import generate_dataset
    from visgail.learn.augment import dihedral_augment

    d = generate_dataset(1, 6, obs_type="image", action_type="continuous", seed=0, goal_pos=(5, 5), noise_std=0.0)
    a = dihedral_augment(d)
    n = len(d.actions)
    assert len(a.actions) == 8 * n and a.n_trajectories == 8 * d.n_trajectories and a.episode_starts[-1] == 8 * n
    k = 0
    for _transpose in (False, True):  # Goal0 at (5, 5) is its own transpose
        for fx in (False, True):
            for fy in (False, True):
                g = np.array([5.0, 5.0])
                g = np.array([9 - g[0] if fx else g[0], 9 - g[1] if fy else g[1]])
                rows = slice(k * n, (k + 1) * n)
                diff = g - a.positions[rows]
                want = diff / np.maximum(np.linalg.norm(diff, axis=1, keepdims=True), 1)
                np.testing.assert_allclose(a.actions[rows], want, atol=1e-5)
                k += 1
    np.testing.assert_array_equal(a.observations[n : 2 * n], d.observations[:, ::-1])  # copy 1: flip y
