"""Multi-task keypoint BC (visgail.studies.multitask): task vectors, errors, and a tiny run that
beats the random agent."""

from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
import pytest
import torch

import visgail
from visgail.env.expert import find_world
from visgail.learn.evaluate import evaluate, random_policy
from visgail.learn.multitask import (
    ALL_GAMES,
    TASK_DIM,
    MultiTaskConfig,
    MultiTaskPolicy,
    replay_dataset,
    task_features,
    train_multitask,
)
from visgail.studies.multitask import evaluate_multitask, run_multitask


def _world(game: int, n: int = 8, seed: int = 3):
    env = gym.make_vec(
        visgail.GAMES[game],
        num_envs=n,
        vectorization_mode="vector_entry_point",
        obs_type="image",
        action_type="discrete",
    )
    env.reset(seed=seed)
    return env, find_world(env)


@pytest.mark.parametrize("game", ALL_GAMES)
def test_task_features_shape_and_game_one_hot(game):
    _, world = _world(game)
    f = task_features(world)
    assert f.shape == (8, TASK_DIM) and f.dtype == np.float32
    assert (f[:, :11].argmax(1) == game - 1).all() and (f[:, :11].sum(1) == 1).all()
    assert (f[:, 28] == 1).all()  # nothing visited at the start
    assert not task_features(world, progress_input=False)[:, 28:].any()


def test_task_features_agree_with_mission_text():
    """The vector is built from the layout's fields; the text must say the same."""
    _, w = _world(2)
    for m, row in zip(w.missions, task_features(w)):
        order = [int(c) for c in re.findall(r"Goal(\d)", m)]
        assert row[11:20].reshape(3, 3).argmax(1).tolist() == order
    _, w = _world(6)
    for m, row in zip(w.missions, task_features(w)):
        (nx, hx), (ny, vy) = re.findall(r"(\d) tiles? (\w+)", m)
        dx, dy = int(nx) * (-1 if hx == "left" else 1), int(ny) * (-1 if vy == "up" else 1)
        assert np.allclose(row[20:22], [0.2 * dx, 0.2 * dy])
    _, w = _world(8)
    for m, row in zip(w.missions, task_features(w)):
        x, y = map(int, re.findall(r"(\d),(\d)", m)[0])
        assert np.allclose(row[22:24], [(x + 0.5) / 5 - 1, (y + 0.5) / 5 - 1])
    _, w = _world(9)
    for m, row in zip(w.missions, task_features(w)):
        assert row[24:26].tolist() == ([1, 0] if "Water" in m else [0, 1])
    _, w = _world(11, n=16)
    dirs = {"north": [0, -1], "south": [0, 1], "west": [-1, 0], "east": [1, 0]}
    for m, row in zip(w.missions, task_features(w)):
        assert row[26:28].tolist() == dirs[m.split()[3]]


def test_progress_slot_follows_waypoints():
    from visgail.env.constants import ACTION_DELTAS

    _, w = _world(2, n=1)
    assert task_features(w)[0, 28:].tolist() == [1, 0, 0]
    wp = w.waypoints[0, 0]
    a = next(a for a in range(4) if ((wp - ACTION_DELTAS[a] >= 0) & (wp - ACTION_DELTAS[a] <= 9)).all())
    w.agent[0] = wp - ACTION_DELTAS[a]  # one move before the first waypoint
    w.move(np.array([a]))
    assert w.progress[0] == 1 and task_features(w)[0, 28:].tolist() == [0, 1, 0]


def test_replay_matches_dataset_and_progress(tmp_path, monkeypatch):
    monkeypatch.setattr(visgail.paths, "DATA", tmp_path)
    images, task, actions = replay_dataset(2, 6, seed=0)
    assert images.shape[0] == task.shape[0] == actions.shape[0]
    # every Game 2 trajectory starts at progress 0, never goes back, and ends at 2
    from visgail.env.datasets import expert_dataset

    starts = expert_dataset(2, 6, obs_type="image", action_type="discrete", seed=0).episode_starts
    prog = task[:, 28:].argmax(1)
    assert (task[:, 28:].sum(1) == 1).all()
    for a, b in zip(starts[:-1], starts[1:]):
        assert prog[a] == 0 and prog[b - 1] == 2 and (np.diff(prog[a:b]) >= 0).all()


def test_errors_name_the_bad_value():
    with pytest.raises(ValueError, match="unknown games"):
        train_multitask(MultiTaskConfig(games=(1, 12)), seed=0, progress=False)
    with pytest.raises(ValueError, match="unknown games"):
        evaluate_multitask(MultiTaskPolicy(), (0,), 2, seed=0)
    with pytest.raises(ValueError, match="unknown budget"):
        run_multitask(0, budget="huge")


def test_policy_shapes():
    policy = MultiTaskPolicy(MultiTaskConfig(keypoints=4))
    obs = (torch.zeros(3, 53, 53, 3, dtype=torch.uint8), torch.zeros(3, TASK_DIM))
    assert policy(obs).probs.shape == (3, 4)
    assert policy.act(obs).shape == (3,)


def test_tiny_multitask_agent_beats_random(one_thread, tmp_path, monkeypatch):
    """Games 7 and 11 need the task vector (the corner, the half): one network, trained
    on both, must beat the random agent on each."""
    monkeypatch.setattr(visgail.paths, "DATA", tmp_path)
    config = MultiTaskConfig(
        games=(7, 11),
        n_trajectories=30,
        epochs=15,
        dagger_rounds=1,
        dagger_envs=8,
        dagger_steps=10,
        dagger_epochs=3,
        keypoints=4,
        batch_size=32,
    )
    policy, history = train_multitask(config, seed=0, progress=False)
    assert history[-1]["train_loss"] < history[0]["train_loss"]
    assert history[-1]["samples"] > history[0]["samples"]  # DAgger added labels
    results = evaluate_multitask(policy, (7, 11), 40, seed=0)
    for g, r in results.items():
        rnd = evaluate(random_policy("discrete", seed=0), g, 40, action_type="discrete")
        assert r.mean < 0.5 * rnd.mean and r.success_rate >= rnd.success_rate, (g, r, rnd)


def test_run_multitask_quick(one_thread, tmp_path, monkeypatch):
    monkeypatch.setattr(visgail.paths, "DATA", tmp_path)
    out = run_multitask(0, budget="quick", games=(1, 5))
    assert set(out["per_game"]) == set(out["expert"]) == {1, 5}
    assert out["dagger_labels"] > 0 and out["cpu_s"] > 0 and len(out["history"]) >= 2
