"""Demonstrations moved across the grid (``visgail.learn.translate``) and notebook 08's use of
them (``demonstrations(translations=...)``, ``AllGamesBudget.translate``)."""

from dataclasses import replace

import numpy as np
import pytest
import torch
from gymnasium.utils import seeding

from visgail.env.datasets import expert_dataset
from visgail.env.games import get_game
from visgail.env.world import World
from visgail.learn.mission_policy import MissionPolicy, MissionPolicyConfig
from visgail.learn.translate import TRANSLATABLE_GAMES, replay, shift_layout, shifts, translate
from visgail.studies.all_games import AllGamesBudget
from visgail.studies.all_games_data import demonstrations

SMALL = MissionPolicyConfig(keypoints=4, anchors=2, cell_hidden=8, embed=8, mission_hidden=16, mix_hidden=32, memory=4)


def _data(game: int, n: int, tmp_path, **kw):
    ds = expert_dataset(game, n, obs_type="image", action_type="discrete", seed=0, directory=str(tmp_path),
                        progress=False, **kw)  # fmt: skip
    layouts = [get_game(game).sample(seeding.np_random(i)[0]) for i in range(n)]  # seed 0's layout i has seed i
    return ds, layouts


def _rows(ds, i):
    return slice(ds.episode_starts[i], ds.episode_starts[i + 1])


@pytest.mark.parametrize("game", TRANSLATABLE_GAMES)
def test_moved_demonstrations_are_the_moved_layouts_episodes_frame_for_frame(game, tmp_path):
    n = 12
    ds, layouts = _data(game, n, tmp_path)
    world = World(get_game(game), 1, continuous=False)
    for i in range(n):  # the replay of the recorded moves is the recording
        r = _rows(ds, i)
        frames = replay(world, layouts[i], ds.positions[r], ds.actions[r], bool(ds.successes[i]))
        np.testing.assert_array_equal(frames, ds.observations[r])
    out = translate(ds, layouts, np.random.default_rng(0))
    np.testing.assert_array_equal(out.actions, ds.actions)
    assert out.missions == ds.missions and np.array_equal(out.successes, ds.successes)
    moved = 0
    for i in range(n):
        r = _rows(ds, i)
        delta = out.positions[r] - ds.positions[r]
        assert (delta == delta[0]).all()  # one shift for the whole path
        dx, dy = (int(v) for v in delta[0])
        moved += (dx, dy) != (0, 0)
        # the moved layout drawn independently: every static channel and the agent moved in the arrays
        want = World(get_game(game), 1, continuous=False)
        want.place([0], [layouts[i]])
        static = np.zeros_like(want.static)
        ys, xs = np.nonzero(want.static[0].any(-1))
        static[0, ys + dy, xs + dx] = want.static[0, ys, xs]
        want.static = static
        for t in range(r.stop - r.start):
            want.agent[0] = ds.positions[r][t] + (dx, dy)
            np.testing.assert_array_equal(out.observations[r][t], want.images()[0])
        # still the expert's solution: as many moves as the fewest, which the move leaves as they are
        shifted = shift_layout(layouts[i], (dx, dy))
        assert shifted.optimal_moves() == layouts[i].optimal_moves() and shifted.mission == layouts[i].mission
    assert moved >= n - 1


def test_shifts_keep_the_layout_and_the_path_on_the_grid_and_shift_layout_refuses_the_rest(tmp_path):
    ds, layouts = _data(2, 4, tmp_path)
    for i, lay in enumerate(layouts):
        path = ds.positions[_rows(ds, i)]
        options = shifts(lay, path)
        assert (0, 0) not in options and options
        for s in options:
            moved = shift_layout(lay, s)
            assert np.all((path + s >= 0) & (path + s <= 9))
            assert moved.region.sum() == lay.region.sum()
        cells = [(x, y) for _, x, y in lay.objects]
        off = (-min(x for x, _ in cells) - 1, 0)  # one cell too far left for the leftmost object
        with pytest.raises(ValueError, match="off the 10x10 grid"):
            shift_layout(lay, off)


def test_translate_names_bad_input(tmp_path):
    ds, layouts = _data(2, 3, tmp_path)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match=r"translate takes only games \[1, 2, 3\]"):
        translate(replace(ds, meta=replace(ds.meta, game=4)), layouts, rng)
    with pytest.raises(ValueError, match="action_type 'discrete'"):
        translate(replace(ds, meta=replace(ds.meta, action_type="continuous")), layouts, rng)
    with pytest.raises(ValueError, match="no DART labels"):
        translate(replace(ds, meta=replace(ds.meta, clean_labels=True)), layouts, rng)
    with pytest.raises(ValueError, match="one layout per trajectory: 3, got 2"):
        translate(ds, layouts[:2], rng)
    with pytest.raises(ValueError, match="starts at"):
        translate(ds, layouts[1:] + layouts[:1], rng)


def test_moved_versions_form_groups_one_shown_an_epoch(tmp_path):
    policy = MissionPolicy(SMALL, discrete=True)
    kw = dict(action_type="discrete", seed=0, policy=policy, mirror=True, transpose=True, data_dir=str(tmp_path))
    every = dict(rename=True, every_renaming=True)
    plain, moved = demonstrations(2, 6, **kw, **every), demonstrations(2, 6, translations=3, **kw, **every)
    assert plain.groups is None and len(moved) == 3 * len(plain)
    np.testing.assert_array_equal(moved.groups, np.tile(np.arange(len(plain)), 3))
    assert torch.equal(moved.cells[: len(plain.cells)], plain.cells)  # the originals come first, as they were
    for e in (0, 17, len(plain) - 1):  # an episode's versions: its moves and mission, other frames
        members = np.nonzero(moved.groups == e)[0]
        acts = [moved.actions[moved.starts[m] : moved.starts[m + 1]] for m in members]
        assert all(torch.equal(a, acts[0]) for a in acts) and len({moved.missions[m] for m in members}) == 1
        assert not torch.equal(moved.cells[moved.starts[members[1]] : moved.starts[members[1] + 1]],
                               moved.cells[moved.starts[e] : moved.starts[e + 1]])  # fmt: skip
    draw = moved.draw(np.random.default_rng(0))
    assert len(draw) == len(plain) and sorted(moved.groups[draw]) == list(range(len(plain)))
    one = demonstrations(2, 6, translations=2, rename=True, **kw)  # one renaming drawn: its renamings join the group
    assert len(set(one.groups)) == 8 * 6 and len(one) == 2 * 5 * 8 * 6
    with pytest.raises(ValueError, match="translations must be an integer >= 1"):
        demonstrations(2, 2, translations=0, **kw)


def test_the_budget_moves_only_what_it_names():
    b = AllGamesBudget(translate=("discrete",), translate_games=(2, 3), translations=4)
    assert b.versions(2, "discrete") == 4 and b.versions(3, "discrete") == 4
    assert b.versions(4, "discrete") == 1 and b.versions(2, "continuous") == 1
    assert AllGamesBudget().versions(2, "discrete") == 1
    with pytest.raises(ValueError, match=r"translate must be \(\) or \('discrete',\)"):
        AllGamesBudget(translate=("continuous",))
    with pytest.raises(ValueError, match=r"translate_games must be a tuple of games from \[1, 2, 3\]"):
        AllGamesBudget(translate=("discrete",), translate_games=(4,))
    with pytest.raises(ValueError, match="translations must be an integer >= 1"):
        AllGamesBudget(translations=0)
