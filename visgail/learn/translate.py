"""Demonstrations moved across the grid by whole cells (beyond the paper; notebook 08).

Games 1, 2 and 3 play the same wherever their layout sits (``TRANSLATABLE_GAMES``): no rule
and no mission names a cell, a side or a corner, and nothing but the grid's edge blocks a
move. So a demonstration of one of them with every object, the start and the whole path
moved by the same ``(dx, dy)`` cells is a demonstration of the moved layout, as long as
nothing leaves the grid: the same moves pass the same waypoints at the same steps, under
the same mission. The policy reads each cell's ``(x, y)`` (``visgail.learn.keypoints``), so a
moved copy is a new input with the same moves. The idea is the random shifts of image-based
RL (RAD, Laskin et al. 2020; DrQ, Kostrikov et al. 2020), made exact for the grid: whole cells,
and only where the rules do not see the move.

``translate`` makes such copies by replaying each trajectory's recorded moves from its moved
layout in the game's own world (``visgail.env.world.World``, the one implementation of the
rules): the frames are the environment's own, pixel for pixel (a cell spans 5.3 pixels, so
shifting a frame's pixels would not be), and a shift under which the replay does not retrace
the path (a move against the grid's edge that the shift frees) is not used. Replaying the
moves needs the moves taken: discrete datasets without DART's relabelling.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from visgail.env.constants import GRID_SIZE, IMAGE_SIZE
from visgail.env.datasets import ExpertDataset
from visgail.env.games import Layout, get_game
from visgail.env.world import World

TRANSLATABLE_GAMES: tuple[int, ...] = (1, 2, 3)
"""Games whose rules and missions are the same under any move of the whole layout."""

Shift = tuple[int, int]


def shift_layout(layout: Layout, shift: Shift) -> Layout:
    """``layout`` with every object, the start, the waypoints and the region moved by
    ``shift = (dx, dy)`` cells; ``ValueError`` if any of them would leave the grid."""
    dx, dy = shift
    ys, xs = np.nonzero(layout.region)
    cells = [(x, y) for _, x, y in layout.objects] + [layout.agent, *layout.waypoints, *zip(xs, ys)]
    if not all(0 <= x + dx < GRID_SIZE and 0 <= y + dy < GRID_SIZE for x, y in cells):
        raise ValueError(f"shift {shift} moves part of the layout off the {GRID_SIZE}x{GRID_SIZE} grid")
    region = np.zeros_like(layout.region)
    region[ys + dy, xs + dx] = True
    return Layout(
        objects=tuple((o, x + dx, y + dy) for o, x, y in layout.objects),
        agent=(layout.agent[0] + dx, layout.agent[1] + dy),
        waypoints=tuple((x + dx, y + dy) for x, y in layout.waypoints),
        region=region,
        mission=layout.mission,
    )


def shifts(layout: Layout, positions: np.ndarray) -> list[Shift]:
    """Every shift other than ``(0, 0)`` that keeps ``layout`` and the agent's ``positions``
    ``(T, 2)`` (its path) inside the grid, in row-major order of ``(dy, dx)``."""
    ys, xs = np.nonzero(layout.region)
    fixed = [(x, y) for _, x, y in layout.objects] + [layout.agent, *layout.waypoints, *zip(xs, ys)]
    path = np.rint(np.asarray(positions)).astype(np.int64).reshape(-1, 2)
    cells = np.concatenate([np.asarray(fixed, dtype=np.int64).reshape(-1, 2), path])
    lo, hi = cells.min(axis=0), cells.max(axis=0)
    return [(dx, dy) for dy in range(-lo[1], GRID_SIZE - hi[1]) for dx in range(-lo[0], GRID_SIZE - hi[0])
            if (dx, dy) != (0, 0)]  # fmt: skip


def replay(
    world: World, layout: Layout, positions: np.ndarray, actions: np.ndarray, success: bool
) -> np.ndarray | None:
    """The frames ``(T, S, S, 3)`` of ``actions`` ``(T,)`` replayed from ``layout`` in world 0
    of ``world``, or None unless the agent stands at ``positions[t]`` before move ``t``, the
    episode does not end before the last move, and it ends there exactly when ``success``."""
    world.place([0], [layout])
    frames = []
    for t, action in enumerate(actions):
        if not np.array_equal(world.agent[0], positions[t]):
            return None
        frames.append(world.images()[0])
        done = bool(world.move(np.asarray([action]))[0])
        if done != (success and t == len(actions) - 1):
            return None
    return np.stack(frames)


def replay_world(dataset: ExpertDataset, layouts: Sequence[Layout], what: str) -> World:
    """A one-world ``World`` of ``dataset``'s game to ``replay`` its trajectories in; a
    ``ValueError`` naming ``what`` unless ``dataset`` is an image dataset of discrete moves that
    are the moves taken (no DART labels) with one of ``layouts`` per trajectory."""
    meta = dataset.meta
    if meta.obs_type != "image" or meta.action_type != "discrete" or meta.clean_labels:
        got = f"{meta.obs_type!r}, {meta.action_type!r}, clean_labels={meta.clean_labels}"
        need = "obs_type 'image', action_type 'discrete' and no DART labels"
        raise ValueError(f"{what} replays the moves taken: it needs {need}, got {got}")
    if len(layouts) != dataset.n_trajectories:
        raise ValueError(f"{what} needs one layout per trajectory: {dataset.n_trajectories}, got {len(layouts)}")
    return World(get_game(meta.game), 1, continuous=False, max_steps=meta.max_steps,
                 image_scale=dataset.observations.shape[1] // IMAGE_SIZE)  # fmt: skip


def translate(dataset: ExpertDataset, layouts: Sequence[Layout], rng: np.random.Generator) -> ExpertDataset:
    """``dataset`` with trajectory ``i`` moved by a shift drawn from ``rng`` among those of
    ``shifts(layouts[i], its positions)`` under which its replay retraces its path (``replay``),
    tried in a random order; a trajectory with no such shift stays where it is. Actions,
    successes and missions stay; positions and frames are the moved ones.

    ``layouts[i]``: the layout trajectory ``i`` started from. ``dataset``: an image dataset of
    a game in ``TRANSLATABLE_GAMES`` with discrete moves that are the moves taken
    (``meta.clean_labels`` False); anything else raises a ``ValueError``."""
    allowed = list(TRANSLATABLE_GAMES)
    if dataset.meta.game not in TRANSLATABLE_GAMES:
        raise ValueError(
            f"game {dataset.meta.game} changes under a move of its layout: translate takes only games {allowed}"
        )
    world = replay_world(dataset, layouts, "translate")
    obs, positions = dataset.observations.copy(), dataset.positions.copy()
    for i, layout in enumerate(layouts):
        rows = slice(dataset.episode_starts[i], dataset.episode_starts[i + 1])
        path, moves, success = dataset.positions[rows], dataset.actions[rows], bool(dataset.successes[i])
        if not np.array_equal(path[0], layout.agent):
            raise ValueError(f"trajectory {i} starts at {tuple(path[0])}, not at its layout's start {layout.agent}")
        options = shifts(layout, path)
        for k in rng.permutation(len(options)):
            frames = replay(world, shift_layout(layout, options[k]), path + np.asarray(options[k]), moves, success)
            if frames is not None:
                obs[rows], positions[rows] = frames, path + np.asarray(options[k], dtype=positions.dtype)
                break
    return replace(dataset, observations=obs, positions=positions)
