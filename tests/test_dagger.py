"""DAgger: each round adds exactly the visited states with the expert's labels, and it
improves on the BC policy it starts from."""

import numpy as np
import pytest
import torch

from visgail.env.datasets import generate_dataset
from visgail.learn.bc import BCConfig, train_bc
from visgail.learn.dagger import DAggerConfig, collect_labelled, concat_datasets, train_dagger
from visgail.learn.evaluate import evaluate, torch_policy
from visgail.learn.keypoints import CellKeypointEncoder
from visgail.learn.nets import Policy

torch.set_num_threads(1)
GOAL = (5, 5)


def _demos(n, action_type, **kw):
    return generate_dataset(1, n, obs_type="image", action_type=action_type, seed=0, **kw)


def test_collect_labels_every_visited_state_with_the_expert():
    """Goal0 fixed at (5, 5) in Game 1: the clean continuous label at position p is
    (g - p) / max(1, |g - p|), so every stored row can be checked against its position."""
    demos = _demos(5, "continuous", goal_pos=GOAL)
    torch.manual_seed(0)
    policy = Policy(CellKeypointEncoder(), discrete=False)
    new = collect_labelled(
        policy,
        demos,
        game=1,
        obs_type="image",
        action_type="continuous",
        num_envs=6,
        n_steps=7,
        beta=0.5,
        seed=123,
        rng=np.random.default_rng(0),
        goal_pos=GOAL,
    )
    assert len(new.actions) == 6 * 7 == len(new.observations) == new.episode_starts[-1]
    d = np.array(GOAL, np.float64) - new.positions
    want = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1.0)
    np.testing.assert_allclose(new.actions, want, atol=1e-5)
    assert new.n_trajectories == len(new.missions) == len(new.successes) >= 6
    agg = concat_datasets(demos, new)
    assert (
        len(agg.actions) == len(demos.actions) + 42 and agg.n_trajectories == demos.n_trajectories + new.n_trajectories
    )
    np.testing.assert_array_equal(agg.observations[len(demos.actions) :], new.observations)


def test_train_dagger_adds_exactly_its_labels_each_round():
    demos = _demos(10, "discrete")
    torch.manual_seed(0)
    policy = Policy(CellKeypointEncoder(), discrete=True)
    cfg = DAggerConfig(rounds=2, num_envs=4, n_steps=3, bc=BCConfig(epochs=1, batch_size=32), eval_layouts=0)
    res = train_dagger(policy, demos, cfg, game=1, obs_type="image", action_type="discrete", seed=0, progress=False)
    assert [h["n_labels"] for h in res.history] == [0, 12, 12]
    assert [h["n_frames"] for h in res.history] == [len(demos.actions) + k for k in (0, 12, 24)]
    assert res.n_labels == 24 and len(res.dataset.actions) == len(demos.actions) + 24
    assert [h["beta"] for h in res.history[1:]] == [cfg.beta(1), cfg.beta(2)] == [0.5, 0.25]


def test_dagger_improves_on_bc():
    """20 demonstrations, a short BC, then 3 DAgger rounds on random layouts: fewer steps
    to the goal than the BC policy it started from (fixed seeds)."""
    demos = _demos(20, "discrete")
    torch.manual_seed(0)
    policy = Policy(CellKeypointEncoder(), discrete=True)
    train_bc(policy, demos, BCConfig(epochs=40, batch_size=64, lr=1e-3, lr_decay=1.0), seed=0, progress=False)
    before = evaluate(torch_policy(policy, deterministic=False, seed=0), 1, 100, action_type="discrete")
    cfg = DAggerConfig(
        rounds=3, num_envs=30, n_steps=20, bc=BCConfig(epochs=20, batch_size=64, lr=1e-3, lr_decay=1.0), eval_layouts=0
    )
    train_dagger(policy, demos, cfg, game=1, obs_type="image", action_type="discrete", seed=0, progress=False)
    after = evaluate(torch_policy(policy, deterministic=False, seed=0), 1, 100, action_type="discrete")
    assert after.mean < 0.5 * before.mean and after.success_rate >= before.success_rate


@pytest.mark.parametrize("bad", [dict(rounds=-1), dict(num_envs=0), dict(beta0=1.5), dict(label_noise_std=-1.0)])
def test_bad_config_raises(bad):
    demos = _demos(3, "discrete")
    policy = Policy(CellKeypointEncoder(), discrete=True)
    with pytest.raises(ValueError, match="DAggerConfig"):
        train_dagger(policy, demos, DAggerConfig(**bad), game=1, obs_type="image", action_type="discrete", seed=0)
