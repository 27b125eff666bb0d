"""Episodes that go on across GAIL iterations (``GAILConfig.rollout="episodes"``): the
config refuses rollouts too short for it, episode lengths are counted across
iterations, the worlds' snapshot continues them exactly, and an interrupted run
resumes where the uninterrupted one goes."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch

import visgail
from visgail.env.datasets import generate_dataset
from visgail.learn.adversarial import GANConfig
from visgail.learn.checkpoint import arrays_to_tensors, tensors_to_arrays
from visgail.learn.gail import GAILConfig, train_gail
from visgail.learn.ppo import PPOConfig

pytestmark = pytest.mark.usefixtures("one_thread")

EPISODES = GAILConfig(
    obs_type="manyhot",
    action_type="discrete",
    discriminator="gan",
    policy_optimizer="ppo",
    ppo=PPOConfig(epochs=1, minibatch_size=512),
    gan=GANConfig(batch_size=64),
    rollout="episodes",
    num_envs=16,
    n_steps=128,
    max_steps=300,
    iterations=3,
    checkpoint_every=2,
)


@pytest.fixture(scope="module")
def expert():
    return generate_dataset(1, 10, obs_type="manyhot", action_type="discrete", seed=0)


@pytest.mark.parametrize(
    "kwargs",
    [{"num_envs": 10, "n_steps": 300}, {"num_envs": 16, "n_steps": 100}],
)
def test_a_rollout_too_short_for_whole_episodes_is_refused(kwargs):
    with pytest.raises(ValueError, match="rollout='episodes' needs num_envs >= 16 and num_envs \\* n_steps >= 2048"):
        dataclasses.replace(EPISODES, **kwargs)
    with pytest.raises(ValueError, match="unknown rollout 'long': choose one of \\['fresh', 'episodes'\\]"):
        GAILConfig(rollout="long")


def test_world_snapshot_continues_every_episode_exactly():
    def make():
        return gym.make_vec(
            visgail.GAMES[2],
            num_envs=6,
            vectorization_mode="vector_entry_point",
            obs_type="image",
            action_type="discrete",
            max_steps=15,
        )

    a, b = make(), make()
    a.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(10):
        a.step(rng.integers(0, 4, 6))
    saved = arrays_to_tensors(a.unwrapped.state_dict())  # as a checkpoint holds it
    b.reset(seed=99)  # other layouts, overwritten by the snapshot
    b.unwrapped.load_state_dict(tensors_to_arrays(saved))
    assert np.array_equal(a.unwrapped.observe(), b.unwrapped.observe())
    resets = 0
    for _ in range(40):  # past the cap, so worlds reset from their restored generators
        act = rng.integers(0, 4, 6)
        oa, ra, ta, ua, ia = a.step(act)
        ob, rb, tb, ub, ib = b.step(act)
        assert np.array_equal(oa, ob) and np.array_equal(ra, rb) and np.array_equal(ta | ua, tb | ub)
        assert list(ia["mission"]) == list(ib["mission"])
        resets += int((ta | ua).sum())
    assert resets >= 6
    with pytest.raises(ValueError, match="world state is of game 2 x 6, not game 2 x 3"):
        gym.make_vec(visgail.GAMES[2], num_envs=3, vectorization_mode="vector_entry_point").unwrapped.load_state_dict(
            a.unwrapped.state_dict()
        )


@pytest.fixture(scope="module")
def full_run(expert, tmp_path_factory):
    """The uninterrupted run, on one thread like the tests (thread counts change float sums)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return train_gail(EPISODES, expert, tmp_path_factory.mktemp("full"), seed=1, progress=False)
    finally:
        torch.set_num_threads(before)


def test_episode_lengths_are_counted_across_iterations(full_run):
    _, rows = full_run
    lengths = [r["mean_length"] for r in rows if r["mean_length"] is not None]
    # an untrained policy rarely finds Goal0: most episodes run to the 300-step cap,
    # which no fresh 128-step rollout could ever report
    assert max(lengths) > EPISODES.n_steps
    assert rows[-1]["env_steps"] == 3 * 16 * 128


def test_an_interrupted_episodes_run_resumes_exactly(expert, full_run, tmp_path):
    drop = lambda r: {k: v for k, v in r.items() if not k.endswith("_s")}  # noqa: E731 (timings differ)
    full, full_rows = full_run
    train_gail(EPISODES, expert, tmp_path, seed=1, stop_after=2, progress=False)
    resumed, resumed_rows = train_gail(EPISODES, expert, tmp_path, seed=1, progress=False)
    assert [drop(r) for r in resumed_rows] == [drop(r) for r in full_rows]
    for x, y in zip(full.policy.parameters(), resumed.policy.parameters()):
        assert torch.equal(x, y)
