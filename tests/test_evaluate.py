"""Steps-to-goal evaluation: one episode per layout, the cap, determinism, policy helpers."""

import gymnasium as gym
import numpy as np
import pytest
import torch

import visgail
from visgail.learn.evaluate import EnvPolicy, EvalResult, evaluate, expert_policy, random_policy, torch_policy
from visgail.learn.nets import ImageEncoder, ManyHotEncoder, Policy


def test_expert_solves_every_layout_much_faster_than_random():
    expert = evaluate(expert_policy(0.1, seed=0), 1, 200)
    rand = evaluate(random_policy("continuous", seed=0), 1, 200)
    assert expert.success_rate == 1.0 and expert.mean < 10  # paper: 5.39 +- 1.87
    assert rand.mean > 100 and rand.success_rate < 0.9  # paper: 155.18 +- 90.90
    assert rand.mean > 10 * expert.mean
    assert expert.n == rand.n == 200 and expert.steps.shape == (200,)
    assert expert.to_dict() == {"mean": expert.mean, "std": expert.std, "success_rate": 1.0, "n": 200}
    assert expert.mean == pytest.approx(expert.steps.mean()) and expert.std == pytest.approx(expert.steps.std())
    discrete = evaluate(expert_policy(0.1, seed=0), 1, 100, action_type="discrete", obs_type="manyhot")
    assert discrete.success_rate == 1.0 and discrete.mean < 12


@pytest.mark.parametrize("game", [1, 2])
def test_steps_are_each_worlds_first_episode(game):
    """Compare with one ``MazeEnv`` per layout (world i of the vector env is seed + i)."""
    res = evaluate(expert_policy(0.0), game, 12, seed=100)
    for i in range(12):
        env = gym.make(visgail.GAMES[game], obs_type="image", action_type="continuous")
        env.reset(seed=100 + i)
        expert, steps, done, info = visgail.Expert(noise_std=0.0), 0, False, {}
        while not done:
            _, _, terminated, truncated, info = env.step(expert(env))
            steps, done = steps + 1, terminated or truncated
        assert res.steps[i] == steps == info["steps"] and res.successes[i] == terminated


def test_capped_episodes_count_as_the_cap_and_resets_are_not_counted_twice():
    calls = []

    def stand_still(obs):
        calls.append(len(obs))
        return np.zeros((len(obs), 2), np.float32)

    res = evaluate(stand_still, 1, 30, max_steps=7)
    assert calls == [30] * 7  # exactly max_steps calls, on every world each time
    assert (res.steps == 7).all() and res.success_rate == 0.0 and res.mean == 7.0 and res.std == 0.0
    # worlds that finish early are reset by the env but only their first episode counts
    sizes = []

    class Counting(EnvPolicy):
        def __init__(self):
            self.inner = expert_policy(0.1, seed=3)

        def act(self, env, index):
            sizes.append(len(index))
            return self.inner.act(env, index)

    res = evaluate(Counting(), 1, 50, max_steps=300)
    assert len(sizes) == res.steps.max() and sizes[0] == 50
    assert [sum(res.steps > t) for t in range(len(sizes))] == sizes


def test_deterministic_given_seed_and_layout_options_pass_through():
    a = evaluate(random_policy("discrete", seed=4), 1, 40, action_type="discrete", obs_type="manyhot", seed=9)
    b = evaluate(random_policy("discrete", seed=4), 1, 40, action_type="discrete", obs_type="manyhot", seed=9)
    c = evaluate(random_policy("discrete", seed=4), 1, 40, action_type="discrete", obs_type="manyhot", seed=10)
    assert np.array_equal(a.steps, b.steps) and a == b
    assert not np.array_equal(a.steps, c.steps)
    anywhere = evaluate(expert_policy(0.0), 1, 100)
    near = evaluate(expert_policy(0.0), 1, 100, goal_pos=(5, 5), spawn_radius=1.5)
    assert near.success_rate == 1.0 and near.steps.max() <= 2 < anywhere.steps.max()


def test_torch_policy_wrapper():
    torch.manual_seed(0)
    obs = gym.make_vec(
        visgail.GAMES[1],
        num_envs=6,
        vectorization_mode="vector_entry_point",
        obs_type="manyhot",
        action_type="discrete",
    ).reset(seed=0)[0]
    disc = Policy(ManyHotEncoder(obs.shape[-1]), discrete=True)
    det = torch_policy(disc, deterministic=True)(obs)
    assert det.dtype == np.int64 and det.shape == (6,)
    assert np.array_equal(det, disc(torch.from_numpy(obs)).probs.argmax(-1).numpy())
    s1, s2 = torch_policy(disc, deterministic=False, seed=1), torch_policy(disc, deterministic=False, seed=1)
    assert all(np.array_equal(s1(obs), s2(obs)) for _ in range(3))
    wide = Policy(ImageEncoder(), discrete=False, log_std_init=1.0)
    img = np.full((40, 53, 53, 3), 245, np.uint8)
    acts = torch_policy(wide, deterministic=False, seed=0, batch_size=16)(img)
    assert acts.dtype == np.float32 and acts.shape == (40, 2)
    assert np.abs(acts).max() == 1.0 and (np.abs(acts) == 1.0).any()  # clipped into the action box
    res = evaluate(
        torch_policy(disc, deterministic=False), 1, 5, obs_type="manyhot", action_type="discrete", max_steps=10
    )
    assert isinstance(res, EvalResult) and res.n == 5 and (res.steps <= 10).all()


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="n_layouts"):
        evaluate(random_policy("continuous"), 1, 0)
    with pytest.raises(ValueError, match="game"):
        evaluate(random_policy("continuous"), 12, 3)
    with pytest.raises(ValueError, match=r"shape \(3,\) for 4 observations, expected \(4, 2\)"):
        evaluate(lambda obs: np.zeros(3), 1, 4)
    with pytest.raises(ValueError, match="action_type"):
        random_policy("joystick")
    with pytest.raises(ValueError, match="noise_std"):
        expert_policy(-1.0)
