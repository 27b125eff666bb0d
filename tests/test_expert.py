"""The heading-following expert (Section 3.5) solves every game."""

import gymnasium as gym
import numpy as np
import pytest

import visgail
from visgail.env.expert import DEFAULT_NOISE_STD, Expert, find_world

N_LAYOUTS = 1000


def first_episodes(n, action_type, noise_std, num=N_LAYOUTS, seed=0, **kw):
    """Optimal moves, steps taken and success of the first episode of each world."""
    venv = gym.make_vec(
        visgail.GAMES[n],
        num_envs=num,
        vectorization_mode="vector_entry_point",
        obs_type="manyhot",
        action_type=action_type,
        **kw,
    )
    venv.reset(seed=seed)
    world = find_world(venv)
    optimal = np.array([layout.optimal_moves() for layout in world.layouts])
    expert = Expert(noise_std=noise_std, seed=seed)
    steps = np.zeros(num, dtype=int)
    success = np.zeros(num, dtype=bool)
    done = np.zeros(num, dtype=bool)
    while not done.all():
        _, _, term, trunc, info = venv.step(expert(venv))
        new = (term | trunc) & ~done
        steps[new], success[new] = info["steps"][new], term[new]
        done |= new
    return optimal, steps, success


@pytest.mark.parametrize("n", list(visgail.GAMES))
def test_noise_free_discrete_expert_is_optimal(n):
    optimal, steps, success = first_episodes(n, "discrete", 0.0)
    assert success.all()
    assert np.array_equal(steps, optimal)
    assert (optimal >= 1).all()


@pytest.mark.parametrize("n", list(visgail.GAMES))
@pytest.mark.parametrize("action_type", ["discrete", "continuous"])
def test_noisy_expert_succeeds_within_the_cap(n, action_type):
    _, steps, success = first_episodes(n, action_type, DEFAULT_NOISE_STD)
    assert success.mean() >= 0.99
    assert (steps <= 300).all()


@pytest.mark.parametrize("n", list(visgail.GAMES))
def test_noise_free_continuous_expert_succeeds(n):
    optimal, steps, success = first_episodes(n, "continuous", 0.0)
    assert success.all()
    # a unit Euclidean step can never beat the Chebyshev distance, nor need more than Manhattan
    assert (steps <= optimal).all()


def test_game1_continuous_steps_beside_the_paper(capsys):
    _, steps, success = first_episodes(1, "continuous", DEFAULT_NOISE_STD)
    with capsys.disabled():
        print(
            f"\nGame 1 continuous expert (noise {DEFAULT_NOISE_STD}), {N_LAYOUTS} layouts: "
            f"{steps.mean():.2f} +- {steps.std():.2f} steps (paper: 5.39 +- 1.87), success {success.mean():.3f}"
        )
    assert success.all()
    assert 3.0 < steps.mean() < 8.0


def test_expert_for_single_env_and_wrapped_env():
    env = gym.make(visgail.GAMES[2], obs_type="image", action_type="discrete")
    env.reset(seed=5)
    a = Expert(noise_std=0.0)(env)
    assert isinstance(a, int) and 0 <= a < 4
    env = gym.make(visgail.GAMES[2], obs_type="image", action_type="continuous")
    env.reset(seed=5)
    a = Expert(noise_std=0.0)(env)
    assert a.shape == (2,) and a.dtype == np.float32 and np.abs(a).max() <= 1


def test_expert_noise_is_seeded():
    def actions(seed):
        venv = gym.make_vec(visgail.GAMES[1], num_envs=16, vectorization_mode="vector_entry_point")
        venv.reset(seed=0)
        return Expert(noise_std=0.3, seed=seed)(venv)

    assert np.array_equal(actions(1), actions(1))
    assert not np.array_equal(actions(1), actions(2))


def test_expert_refuses_foreign_envs_and_bad_noise():
    with pytest.raises(TypeError, match="not a visgail environment"):
        Expert()(gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match="noise_std"):
        Expert(noise_std=-1.0)


def test_conditional_rules_long_route_visits_the_far_corner():
    venv = gym.make_vec(
        visgail.GAMES[4],
        num_envs=200,
        vectorization_mode="vector_entry_point",
        obs_type="manyhot",
        action_type="discrete",
    )
    venv.reset(seed=0)
    world = find_world(venv)
    red = world.n_waypoints == 1
    assert 0.3 < red.mean() < 0.7
    corners = {(0, 0), (9, 0), (0, 9), (9, 9)}
    for i in np.nonzero(red)[0]:
        layout = world.layouts[i]
        g0 = next((x, y) for o, x, y in layout.objects if o == visgail.Obj.GOAL0)
        corner = layout.waypoints[0]
        assert corner in corners
        assert abs(corner[0] - g0[0]) + abs(corner[1] - g0[1]) == max(
            abs(c[0] - g0[0]) + abs(c[1] - g0[1]) for c in corners
        )
