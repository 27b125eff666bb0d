"""Demonstrations with a mistake and its repair, for Games 2 and 4 (beyond the paper; notebook 08).

Notebook 08's agent loses most of its Game 2 steps in a minority of episodes that go to a
goal out of turn and walk back (``tools/detours.py``); the expert's demonstrations go in
order and never show a recovery. ``recoveries`` builds one from each Game 2 trajectory
``S -> A -> B -> C`` (``A`` and ``B`` the waypoints, ``C`` the last goal), with one of two
mistakes drawn:

- ``"second"``: ``S -> A`` as recorded; ``A -> C``, a walk to the last goal (shown, not
  trained); ``C -> B``, the recorded ``B -> C`` leg walked backwards (trained); ``B -> C`` as
  recorded (trained);
- ``"first"``: ``S -> B``, a walk to the second goal (shown, not trained); ``B -> A``, the
  recorded ``A -> B`` leg walked backwards (trained); ``A -> B -> C`` as recorded (trained).

Game 4's agent, told by a red indicator to pass the corner farthest from Goal0 first, loses
its steps in episodes that go to another corner (where Goal0 is on a middle row or column,
the far corner turns on one cell) and do not walk on (``tools/detours.py``). From each red
trajectory ``S -> F -> G`` (``F`` the far corner, ``G`` Goal0) ``recoveries`` builds
``S -> W``, a walk to the corner ``W`` next farthest from ``G`` (shown, not trained);
``W -> F``, the walk along the grid's edge between them (trained: the only shortest path,
so the expert's own moves from ``W``); ``F -> G`` as recorded (trained). Green trajectories
(no corner to visit) stay as they are. That is the ``"corner"`` mistake
(``CORNER_MISTAKES``); an agent that takes a wrong corner for the far one walks on to Goal0,
which does not end its episode, and may stay about it until the 300-step cap, so the
``"goal0"`` mistake goes on from ``W`` to Goal0: ``S -> W`` and ``W -> G``, walks (shown, not
trained); ``G -> F``, the recorded ``F -> G`` leg walked backwards (trained); ``F -> G`` as
recorded (trained). With both named, one is drawn per trajectory.

A walk goes along one axis, then the other (the order drawn), and may not stand on the
waypoint due next on its way (it would count as visited); a trajectory with no such walk is
kept as it is. Labels: a recorded leg walked backwards is a shortest path the other way,
each move the opposite of a recorded one. The noisy expert walks shortest paths to its
current target on these obstacle-free grids (its noise only picks among them), so these are
moves it makes; the construction uses that property of the expert, not a query of it. The
walk's moves are inputs only: the memory steps through them, the loss does not see them
(``Episodes.trained``). Frames come from replaying the moves in the game's own world, as in
``visgail.learn.translate``, and an episode that does not end exactly at its last move is
not used.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from visgail.env.constants import ACTION_DELTAS
from visgail.env.datasets import ExpertDataset
from visgail.env.games import CORNERS, Layout
from visgail.learn.translate import replay, replay_world

RECOVERABLE_GAMES: tuple[int, ...] = (2, 4)
"""Games whose demonstrations ``recoveries`` takes: Game 2 (two waypoints and a one-cell last
goal) and Game 4 (a corner to visit when red), neither with an obstacle."""
MISTAKES: tuple[str, ...] = ("second", "first")
CORNER_MISTAKES: tuple[str, ...] = ("corner", "goal0")
"""Game 4's mistakes (the module docstring): a wrong corner, then on to the far one; or a
wrong corner and Goal0, then back to the far corner."""
Cell = tuple[int, int]


def _action(delta: Sequence[int]) -> int:
    return next(a for a, d in enumerate(ACTION_DELTAS) if tuple(int(v) for v in d) == tuple(delta))


def walk(start: Cell, end: Cell, x_first: bool) -> tuple[list[Cell], list[int]]:
    """The cells stood on before each move, and the moves, of a walk from ``start`` to ``end``
    along x then y (``x_first``) or y then x."""
    cells, moves, (x, y) = [], [], start
    for axis in (0, 1) if x_first else (1, 0):
        while (x, y)[axis] != end[axis]:
            step = [0, 0]
            step[axis] = int(np.sign(end[axis] - (x, y)[axis]))
            cells.append((x, y))
            moves.append(_action(step))
            x, y = x + step[0], y + step[1]
    return cells, moves


def backwards(cells: Sequence[Cell], moves: Sequence[int], end: Cell) -> tuple[list[Cell], list[int]]:
    """The leg that stood on ``cells`` before ``moves`` and arrived at ``end``, walked from
    ``end`` back to ``cells[0]``: the cells before each move, and the moves (each the opposite
    of a recorded one, in reverse order)."""
    there = [*cells[1:], end]
    return [there[j] for j in reversed(range(len(moves)))], [
        _action(-np.asarray(ACTION_DELTAS[m])) for m in reversed(moves)
    ]


def _goal_cell(layout: Layout) -> Cell:
    """The (x, y) of a one-cell last goal (``layout.region``'s only cell)."""
    ys, xs = np.nonzero(layout.region)
    return int(xs[0]), int(ys[0])


def _join(parts: Sequence[tuple[Sequence[int], bool]]) -> tuple[np.ndarray, np.ndarray]:
    """(moves, trained) of an episode made of ``parts``, each (its moves, whether they are trained)."""
    return (np.array([m for ms, _ in parts for m in ms], dtype=np.int64),
            np.array([t for ms, t in parts for _ in ms], dtype=bool))  # fmt: skip


def _recover(layout: Layout, path: np.ndarray, moves: np.ndarray, mistake: str, x_first: bool):
    """(moves, trained) of ``mistake``'s episode on one trajectory, or None where its walk
    stands on the goal due next."""
    (a, b), c = (tuple(int(v) for v in w) for w in layout.waypoints), _goal_cell(layout)
    cells = [tuple(int(v) for v in p) for p in path]
    ia = cells.index(a)
    ib = cells.index(b, ia)
    legs = {1: (cells[:ia], list(moves[:ia])), 2: (cells[ia:ib], list(moves[ia:ib])), 3: (cells[ib:], list(moves[ib:]))}
    if mistake == "second":
        wrong, wrong_moves = walk(a, c, x_first)
        if b in wrong[1:]:
            return None
        _, back = backwards(*legs[3], c)
        parts = [(legs[1][1], True), (wrong_moves, False), (back, True), (legs[3][1], True)]
    else:
        wrong, wrong_moves = walk(cells[0], b, x_first)
        if a in wrong[1:]:
            return None
        _, back = backwards(*legs[2], b)
        parts = [(wrong_moves, False), (back, True), (legs[2][1] + legs[3][1], True)]
    return _join(parts)


def next_corner(far: Cell, goal: Cell) -> Cell:
    """The corner next farthest (Manhattan) from ``goal`` after ``far``: one of ``far``'s two
    neighbours along the grid's edges (the first of ``CORNERS``' order where they tie)."""
    near = [c for c in CORNERS.values() if (c[0] == far[0]) != (c[1] == far[1])]
    return max(near, key=lambda c: abs(c[0] - goal[0]) + abs(c[1] - goal[1]))


def _corner_detour(layout: Layout, path: np.ndarray, moves: np.ndarray, mistake: str, x_first: bool):
    """(moves, trained) of Game 4's episode with ``mistake`` (``CORNER_MISTAKES``) on one red
    trajectory, or None where a walk stands on the far corner."""
    far, goal = tuple(int(v) for v in layout.waypoints[0]), _goal_cell(layout)
    cells = [tuple(int(v) for v in p) for p in path]
    wrong = next_corner(far, goal)
    cells_to, to_moves = walk(cells[0], wrong, x_first)
    if far in cells_to[1:]:  # the start is never the corner: the layout takes it
        return None
    f = cells.index(far)
    if mistake == "corner":
        _, on = walk(wrong, far, True)  # along one edge: either order is the same walk
        return _join([(to_moves, False), (on, True), (list(moves[f:]), True)])
    to_goal, goal_moves = walk(wrong, goal, x_first)
    if far in to_goal:
        return None
    _, back = backwards(cells[f:], list(moves[f:]), goal)
    return _join([(to_moves + goal_moves, False), (back, True), (list(moves[f:]), True)])


def _attempts(game: int, layout: Layout, path: np.ndarray, moves: np.ndarray, rng: np.random.Generator,
              corner_mistakes: Sequence[str]):  # fmt: skip
    """The (moves, trained) candidates for one successful trajectory, in the order tried
    (None where a walk stands on the waypoint due next); draws from ``rng`` only where there
    is a mistake to make (Game 4's mistake only where ``corner_mistakes`` names more than one)."""
    if game == 2:
        first, order = int(rng.integers(len(MISTAKES))), bool(rng.integers(2))
        for mistake, x_first in [(MISTAKES[first], order), (MISTAKES[first], not order),
                                 (MISTAKES[1 - first], order), (MISTAKES[1 - first], not order)]:  # fmt: skip
            yield _recover(layout, path, moves, mistake, x_first)
    elif layout.waypoints:  # Game 4, red
        first = int(rng.integers(len(corner_mistakes))) if len(corner_mistakes) > 1 else 0
        kinds = [*corner_mistakes[first:], *corner_mistakes[:first]]
        order = bool(rng.integers(2))
        for mistake in kinds:
            for x_first in (order, not order):
                yield _corner_detour(layout, path, moves, mistake, x_first)


def recoveries(
    dataset: ExpertDataset,
    layouts: Sequence[Layout],
    rng: np.random.Generator,
    *,
    corner_mistakes: Sequence[str] = ("corner",),
) -> tuple[ExpertDataset, np.ndarray]:
    """``dataset`` with each successful trajectory replaced by a recovery episode (the module
    docstring; the mistake and the walk's axis order drawn from ``rng``, the other tried where
    the first walk stands on the goal due next), and ``trained`` ``(rows,)`` bool: whether each
    row's action is trained. A trajectory without one stays as it is, all trained.
    ``corner_mistakes``: Game 4's mistakes to draw from (a non-empty subset of
    ``CORNER_MISTAKES``; the others tried, in turn, where a walk stands on the far corner).

    ``layouts[i]``: the layout trajectory ``i`` started from. ``dataset``: an image dataset of a
    game in ``RECOVERABLE_GAMES`` with discrete moves that are the moves taken; anything else
    raises a ``ValueError``."""
    if dataset.meta.game not in RECOVERABLE_GAMES:
        raise ValueError(f"recoveries takes only games {list(RECOVERABLE_GAMES)}, got game {dataset.meta.game}")
    corner_mistakes = check_corner_mistakes(corner_mistakes)
    world = replay_world(dataset, layouts, "recoveries")
    obs, acts, pos, trained, starts = [], [], [], [], [0]
    for i, layout in enumerate(layouts):
        rows = slice(dataset.episode_starts[i], dataset.episode_starts[i + 1])
        path, moves = dataset.positions[rows], dataset.actions[rows]
        built = None
        if dataset.successes[i]:
            for out in _attempts(dataset.meta.game, layout, path, moves, rng, corner_mistakes):
                if out is None:
                    continue
                cells = _cells(layout.agent, out[0])
                frames = replay(world, layout, cells, out[0], True)
                if frames is not None:
                    built = (frames, out[0], cells, out[1])
                    break
        if built is None:
            built = (dataset.observations[rows], moves, path, np.ones(len(moves), dtype=bool))
        obs.append(built[0]), acts.append(built[1]), pos.append(built[2]), trained.append(built[3])
        starts.append(starts[-1] + len(built[1]))
    out = replace(dataset, observations=np.concatenate(obs), actions=np.concatenate(acts).astype(dataset.actions.dtype),
                  positions=np.concatenate(pos).astype(dataset.positions.dtype),
                  episode_starts=np.asarray(starts, dtype=dataset.episode_starts.dtype))  # fmt: skip
    return out, np.concatenate(trained)


def check_corner_mistakes(corner_mistakes) -> tuple[str, ...]:
    """``corner_mistakes`` as a tuple, or a ``ValueError`` naming ``CORNER_MISTAKES`` where it
    is not a non-empty tuple of them without repeats."""
    kinds = (corner_mistakes,) if isinstance(corner_mistakes, str) else tuple(corner_mistakes)
    if (
        isinstance(corner_mistakes, str)
        or not kinds
        or len(set(kinds)) < len(kinds)
        or not set(kinds) <= set(CORNER_MISTAKES)
    ):
        raise ValueError(
            f"corner_mistakes must be a non-empty tuple of distinct mistakes from {list(CORNER_MISTAKES)}, "
            f"got {corner_mistakes!r}"
        )
    return kinds


def _cells(start: Cell, moves: np.ndarray) -> np.ndarray:
    """``(T, 2)`` float32: the cells stood on before each of ``moves`` from ``start``."""
    steps = np.asarray(ACTION_DELTAS)[moves]
    return (np.asarray(start) + np.concatenate([[[0, 0]], np.cumsum(steps, axis=0)[:-1]])).astype(np.float32)
