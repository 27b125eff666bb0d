"""Every registered game, with both observation and both action types (Minigrid's
tests/test_envs.py is the model: check_env and a same-seed determinism rollout)."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import visgail
from visgail.env.constants import GRID_SIZE, IMAGE_SIZE

COMBOS = [(n, o, a) for n in visgail.GAMES for o in ("image", "manyhot") for a in ("continuous", "discrete")]


def make(n, obs_type="image", action_type="continuous", **kw):
    return gym.make(visgail.GAMES[n], obs_type=obs_type, action_type=action_type, **kw)


def make_vec(n, num, obs_type="image", action_type="continuous", **kw):
    return gym.make_vec(
        visgail.GAMES[n],
        num_envs=num,
        vectorization_mode="vector_entry_point",
        obs_type=obs_type,
        action_type=action_type,
        **kw,
    )


@pytest.mark.parametrize("n,obs_type,action_type", COMBOS)
def test_check_env(n, obs_type, action_type):
    env = make(n, obs_type, action_type)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=0)
    channels = len(visgail.get_game(n).objects)
    shape = (IMAGE_SIZE, IMAGE_SIZE, 3) if obs_type == "image" else (GRID_SIZE, GRID_SIZE, channels)
    assert obs.shape == shape and obs.dtype == np.uint8
    assert isinstance(info["mission"], str) and info["mission"].startswith(("Go to", "If"))
    assert info["success"] is False


def rollout(env, seed, steps=40):
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [obs, info["mission"]]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        out += [obs, r, term, trunc]
        if term or trunc:
            obs, info = env.reset()
            out.append(obs)
    return out


@pytest.mark.parametrize("n,obs_type,action_type", COMBOS)
def test_same_seed_same_trajectory(n, obs_type, action_type):
    a = rollout(make(n, obs_type, action_type), seed=3)
    b = rollout(make(n, obs_type, action_type), seed=3)
    c = rollout(make(n, obs_type, action_type), seed=4)
    same = lambda x, y: all(np.array_equal(u, v) for u, v in zip(x, y, strict=True))  # noqa: E731
    assert same(a, b)
    assert not same(a, c)


def test_paper_world_sizes():
    # Section 4.1 runs Game 1 on a 10x10x3 many-hot world
    assert make(1, "manyhot").observation_space.shape == (10, 10, 3)
    assert make(1).observation_space.shape == (53, 53, 3)
    assert make(1).action_space.shape == (2,)
    assert make(1, action_type="discrete").action_space.n == 4


def test_vector_world_i_matches_single_env_seed_plus_i():
    venv = make_vec(4, 5, obs_type="manyhot", action_type="discrete")
    vobs, vinfo = venv.reset(seed=10)
    for i in range(5):
        obs, info = make(4, "manyhot", "discrete").reset(seed=10 + i)
        assert np.array_equal(obs, vobs[i])
        assert info["mission"] == vinfo["mission"][i]


def test_vector_env_autoresets_in_the_same_step():
    venv = make_vec(1, 8, action_type="discrete", max_steps=5)
    obs, _ = venv.reset(seed=0)
    rng = np.random.default_rng(0)
    seen_done = False
    for _ in range(12):
        obs, r, term, trunc, info = venv.step(rng.integers(0, 4, size=8))
        assert obs.shape == (8, 53, 53, 3)
        assert (info["steps"] <= 5).all()
        assert np.array_equal(r, term.astype(float))
        if (term | trunc).any():
            seen_done = True
            done = term | trunc
            assert np.array_equal(info["_final_obs"], done)
            assert all(f.shape == obs.shape[1:] for f in info["final_obs"][done])
            assert all(f is None for f in info["final_obs"][~done])
            assert np.array_equal(info["final_info"]["success"][done], term[done])
    assert seen_done


def test_truncation_at_the_cap():
    env = make(1, action_type="discrete", max_steps=7)
    env.reset(seed=1)
    world = env.unwrapped.world
    x, y = world.agent[0].astype(int)
    # shuttle between the start and a neighbour that is not the goal: never succeeds
    for a, back, (dx, dy) in (  # noqa: B007 (a and back are used after the break)
        (0, 2, (-1, 0)),
        (2, 0, (1, 0)),
        (1, 3, (0, -1)),
        (3, 1, (0, 1)),
    ):
        if 0 <= x + dx < 10 and 0 <= y + dy < 10 and not world.region[0, y + dy, x + dx]:
            break
    for t in range(7):
        obs, r, term, trunc, info = env.step(a if t % 2 == 0 else back)
        assert not term and r == 0.0
        assert trunc == (t == 6)
    assert info["steps"] == 7


def test_default_cap_is_300():
    env = make(7, action_type="discrete")
    env.reset(seed=0)
    assert env.unwrapped.world.max_steps == 300


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(obs_type="pixels"), "obs_type"),
        (dict(action_type="joystick"), "action_type"),
        (dict(max_steps=0), "max_steps"),
        (dict(goal_pos=(10, 2)), "goal_pos"),
        (dict(spawn_radius=float("nan")), "spawn_radius"),
    ],
)
def test_bad_options_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make(1, **kwargs)


def test_goal_options_refused_where_there_is_no_goal0():
    with pytest.raises(ValueError, match="Goal0"):
        make(9, goal_pos=(5, 5))


@pytest.mark.parametrize(
    "action,match",
    [
        (np.array([0.5, np.nan], dtype=np.float32), "NaN"),
        (np.array([1.5, 0.0], dtype=np.float32), r"\[-1, 1\]"),
        (np.zeros(3, dtype=np.float32), "shape"),
    ],
)
def test_bad_continuous_actions(action, match):
    env = make(1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)


@pytest.mark.parametrize("action,match", [(4, "0..3"), (-1, "0..3"), (1.5, "integers"), ("up", "dtype")])
def test_bad_discrete_actions(action, match):
    env = make(1, action_type="discrete")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)


def test_bad_vector_actions():
    venv = make_vec(1, 4)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="NaN"):
        venv.step(np.full((4, 2), np.nan))


def test_fixed_goal_and_spawn_radius():
    venv = make_vec(1, 200, obs_type="manyhot", goal_pos=(5, 5), spawn_radius=3)
    obs, _ = venv.reset(seed=0)
    goal = np.argwhere(obs[:, :, :, 1])  # (b, y, x)
    assert (goal[:, 1:] == [5, 5]).all() and len(goal) == 200
    agent = np.argwhere(obs[:, :, :, 0])
    d2 = (agent[:, 1] - 5) ** 2 + (agent[:, 2] - 5) ** 2
    assert (d2 <= 9).all() and (d2 > 0).all()


def test_continuous_position_stays_in_grid():
    env = make(7, action_type="continuous")  # Game 7: the target corner may be (0, 0)
    for seed in range(5):
        env.reset(seed=seed)
        world = env.unwrapped.world
        for _ in range(12):
            _, _, term, _, _ = env.step(np.array([-1.0, -1.0], dtype=np.float32))
            assert (world.agent >= 0).all() and (world.agent <= 9).all()
            if term:
                break
        assert term == bool(world.region[0, 0, 0])
        assert np.allclose(world.agent, 0.0)
