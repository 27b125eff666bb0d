"""Renderer pixel checks: objects appear where the world state puts them."""

import gymnasium as gym
import numpy as np
import pytest

import visgail
from visgail.env.constants import BACKGROUND, COLOURS, IMAGE_SIZE, Obj
from visgail.env.expert import find_world
from visgail.env.render import render_static


def cells_with_colour(frame, colour, scale=1):
    """Set of (x, y) cells containing at least one pixel of ``colour``."""
    ys, xs = np.nonzero((frame == np.array(colour, dtype=np.uint8)).all(-1))
    size = IMAGE_SIZE * scale
    cell = lambda p: np.minimum(((p + 0.5) * 10 / size).astype(int), 9)  # noqa: E731
    return set(zip(cell(xs).tolist(), cell(ys).tolist()))


@pytest.mark.parametrize("n", list(visgail.GAMES))
def test_every_object_is_drawn_in_its_cell_and_nowhere_else(n):
    venv = gym.make_vec(
        visgail.GAMES[n], num_envs=50, vectorization_mode="vector_entry_point", obs_type="image", action_type="discrete"
    )
    frames, _ = venv.reset(seed=n)
    world = find_world(venv)
    state = world.manyhot()
    for b in range(50):
        for c, obj in enumerate(world.game.objects):
            ys, xs = np.nonzero(state[b, :, :, c])
            where = set(zip(xs.tolist(), ys.tolist()))
            assert cells_with_colour(frames[b], COLOURS[obj]) == where, (obj, b)


def test_agent_disc_follows_the_continuous_position():
    env = gym.make(visgail.GAMES[1], obs_type="image", action_type="continuous")
    env.reset(seed=0)
    world = env.unwrapped.world
    for _ in range(5):
        frame, *_ = env.step(np.array([0.37, -0.61], dtype=np.float32) * (1 if world.agent[0, 0] < 5 else -1))
        x, y = world.agent[0]
        px = (x + 0.5) * IMAGE_SIZE / 10  # pixel coordinates of the agent's centre
        py = (y + 0.5) * IMAGE_SIZE / 10
        ys, xs = np.nonzero((frame == COLOURS[Obj.AGENT]).all(-1))
        assert abs(xs.mean() + 0.5 - px) < 0.8 and abs(ys.mean() + 0.5 - py) < 0.8
        assert frame[int(py), int(px)].tolist() == list(COLOURS[Obj.AGENT])


def test_objects_sharing_a_cell_stay_visible():
    state = np.zeros((10, 10, 3), dtype=np.uint8)
    state[4, 6, 0] = state[4, 6, 1] = 1  # agent standing on Goal0 at (6, 4)
    frame = render_static(state, (Obj.AGENT, Obj.GOAL0, Obj.GOAL1))
    assert cells_with_colour(frame, COLOURS[Obj.AGENT]) == {(6, 4)}
    assert cells_with_colour(frame, COLOURS[Obj.GOAL0]) == {(6, 4)}
    assert cells_with_colour(frame, BACKGROUND) >= {(0, 0), (9, 9)}


def test_batched_equals_one_by_one_and_scales():
    rng = np.random.default_rng(0)
    objects = (Obj.AGENT, Obj.WATER, Obj.GOAL0)
    states = (rng.random((6, 10, 10, 3)) < 0.1).astype(np.uint8)
    batch = render_static(states, objects)
    assert batch.shape == (6, 53, 53, 3) and batch.dtype == np.uint8
    for b in range(6):
        assert np.array_equal(batch[b], render_static(states[b], objects))
    big = render_static(states[0], objects, scale=4)
    assert big.shape == (212, 212, 3)
    assert cells_with_colour(big, COLOURS[Obj.GOAL0], scale=4) == cells_with_colour(batch[0], COLOURS[Obj.GOAL0])


def test_wrong_state_shape_is_refused():
    with pytest.raises(ValueError, match="shape"):
        render_static(np.zeros((2, 10, 10, 4)), (Obj.AGENT, Obj.GOAL0))


def test_incremental_frames_equal_a_fresh_render():
    """The vector env redraws only the agent's patch each step; it must equal a full render."""
    venv = gym.make_vec(
        visgail.GAMES[3],
        num_envs=32,
        vectorization_mode="vector_entry_point",
        obs_type="image",
        action_type="continuous",
        max_steps=6,
    )
    venv.reset(seed=1)
    world = find_world(venv)
    rng = np.random.default_rng(1)
    from visgail.env.render import draw_agents

    for _ in range(15):
        frames, *_ = venv.step(rng.uniform(-1, 1, size=(32, 2)))
        fresh = render_static(world.static, world.game.objects)
        draw_agents(fresh, world.agent)
        assert np.array_equal(frames, fresh)
