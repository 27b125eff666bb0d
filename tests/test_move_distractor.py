"""visgail.learn.augment.move_distractor: Game 1's Goal1 redrawn in demonstrations, the
frames exactly the moved layouts' frames, the expert's moves kept (notebook 07)."""

from __future__ import annotations

import numpy as np
import pytest

from visgail.env.constants import GRID_SIZE, Obj
from visgail.env.datasets import expert_dataset
from visgail.env.render import draw_agents, pixel_grid, render_static
from visgail.learn.augment import _object_cell, move_distractor


@pytest.fixture(scope="module", params=["continuous", "discrete"])
def demos(request, tmp_path_factory):
    return expert_dataset(1, 40, obs_type="image", action_type=request.param, seed=3, progress=False,
                          directory=str(tmp_path_factory.mktemp("data")))  # fmt: skip


def _render(goal0, goal1, positions):
    """Frames of Game 1 rendered afresh: Goal0 and Goal1 at their cells, the agent at each position."""
    static = np.zeros((GRID_SIZE, GRID_SIZE, 3), np.uint8)
    static[goal0[1], goal0[0], 1] = static[goal1[1], goal1[0], 2] = 1
    frames = np.repeat(render_static(static, (Obj.AGENT, Obj.GOAL0, Obj.GOAL1))[None], len(positions), axis=0)
    draw_agents(frames, positions.astype(np.float64))
    return frames


def test_each_moved_frame_is_the_moved_layout_rendered_afresh_and_the_moves_stay(demos):
    moved = move_distractor(demos, np.random.default_rng(0))
    cell = pixel_grid(1)[0]
    changed = 0
    for i in range(demos.n_trajectories):
        rows = slice(demos.episode_starts[i], demos.episode_starts[i + 1])
        goal0 = _object_cell(demos.observations[rows][0], Obj.GOAL0, cell)
        old = _object_cell(demos.observations[rows][0], Obj.GOAL1, cell)
        new = _object_cell(moved.observations[rows][0], Obj.GOAL1, cell)
        start = tuple(int(v) for v in np.rint(demos.positions[rows][0]))
        assert new not in (goal0, start)
        assert np.array_equal(demos.observations[rows], _render(goal0, old, demos.positions[rows]))
        assert np.array_equal(moved.observations[rows], _render(goal0, new, demos.positions[rows]))
        changed += new != old
    assert changed >= demos.n_trajectories - 2  # 1 in 98 keeps its cell
    for name in ("actions", "positions", "episode_starts", "successes", "missions"):
        assert np.array_equal(np.asarray(getattr(moved, name)), np.asarray(getattr(demos, name)))


def test_the_new_cells_spread_over_the_grid_and_follow_the_seed(demos):
    cell = pixel_grid(1)[0]
    first = lambda d: [_object_cell(d.observations[s], Obj.GOAL1, cell) for s in d.episode_starts[:-1]]  # noqa: E731
    a, b = (first(move_distractor(demos, np.random.default_rng(s))) for s in (0, 0))
    assert a == b and len(set(a)) >= 25  # 40 draws from 98 cells
    assert first(move_distractor(demos, np.random.default_rng(1))) != a


def test_games_without_a_distractor_and_state_datasets_are_refused(tmp_path):
    ds = expert_dataset(2, 2, obs_type="image", action_type="discrete", seed=0, progress=False, directory=str(tmp_path))
    with pytest.raises(ValueError, match=r"game 2 has no distractor: move_distractor takes only games \[1\]"):
        move_distractor(ds, np.random.default_rng(0))
    ds = expert_dataset(
        1, 2, obs_type="manyhot", action_type="discrete", seed=0, progress=False, directory=str(tmp_path)
    )
    with pytest.raises(ValueError, match="obs_type must be 'image', got 'manyhot'"):
        move_distractor(ds, np.random.default_rng(0))
