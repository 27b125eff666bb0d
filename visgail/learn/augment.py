"""Data augmentation by the grid's symmetries: beyond the paper (issue 5).

``dihedral_augment`` turns a dataset of a symmetric game into 8 datasets, one per
symmetry of the square (identity, the flips and the transposes), with frames, positions
and the expert's actions transformed together. ``mirror_augment`` (issue 10) takes the
four flips, or with ``transpose=True`` all eight symmetries, for any game, and mirrors the
mission text with them (``mirror_mission``: "left" <-> "right", "north" <-> "south", Game
8's cell, ...; ``transpose_mission``: "left" <-> "up", "west" <-> "north", "x,y" ->
"y,x", ...). ``rename_goals`` permutes the goals' identities instead (Goal0, Goal1 and
Goal2 recoloured in the frames and renamed in the mission together): Game 2's ordered
sequence is the same game under any renaming. ``swap_cues`` exchanges the two values of
a game's cue (Game 3's indicator with its two goals, Game 9's tile types with the
mission's word), so that each layout is also seen with the other value of the cue and
the same moves. ``move_distractor`` redraws the cell of an object nothing depends on (Game
1's Goal1). No new expert labels are drawn.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from visgail.env.constants import BACKGROUND, COLOURS, IMAGE_SIZE, SHAPES, Obj
from visgail.env.constants import GRID_SIZE as GRID
from visgail.env.datasets import ExpertDataset
from visgail.env.games import cell_mission, corner_mission, half_mission, offset_mission, side_mission
from visgail.env.render import pixel_grid

SYMMETRIC_GAMES: tuple[int, ...] = (1,)
"""Games whose rules are invariant under the square's 8 symmetries ("go to Goal0");
games with compass words in the mission ("the north half") are not."""

GOALS: tuple[Obj, ...] = (Obj.GOAL0, Obj.GOAL1, Obj.GOAL2)
"""The goals ``rename_goals`` permutes: ``Goal<k>`` is ``GOALS[k]``."""
RENAMEABLE_GAMES: tuple[int, ...] = (2,)
"""Games whose layouts and rules are the same under any renaming of the goals: Game 2 draws
its three goals' cells alike and its order uniformly, so a renamed layout (and the
expert's path through it) is as likely as the original. Not Games 1 and 3: their missions
name fixed goals ("Go to Goal0"), and a renamed copy would carry a mission the game never
gives."""
_GOAL_NAME = re.compile(r"Goal([0-2])")

CUE_SWAPS: dict[int, tuple[tuple[Obj, Obj], ...]] = {
    3: ((Obj.INDICATOR_RED, Obj.INDICATOR_GREEN), (Obj.GOAL0, Obj.GOAL1)),
    9: ((Obj.WATER, Obj.GRASS),),
}
"""Games whose layouts and rules are the same with each pair of objects exchanged (their
cells, so their colours in a frame), the mission's words for them exchanged too: a
layout and its swapped copy are equally likely and have the same target cells, so the
expert's moves are the same. Game 3: the red indicator with Goal0 on the target becomes
the green one with Goal1 on it ("If the indicator is red, go to Goal0, otherwise Goal1"
names both, and stays). Game 9: Water and Grass, and "a Water tile" and "a Grass tile".
Not Game 4: its indicator's colour changes the route, hence the moves."""
_CUE_WORDS: dict[int, dict[str, str]] = {3: {}, 9: {"Water": "Grass", "Grass": "Water"}}

_DISCRETE_MAPS = {
    "transpose": np.array([1, 0, 3, 2]),
    "flip_x": np.array([2, 1, 0, 3]),
    "flip_y": np.array([0, 3, 2, 1]),
}  # LEFT, UP, RIGHT, DOWN -> image of each move


def dihedral_augment(dataset: ExpertDataset) -> ExpertDataset:
    """The dataset under all 8 symmetries of the square (identity first): 8x the rows.

    Exact for our renderer: flipping a frame left-right, or transposing it, gives the
    frame of the mirrored layout pixel for pixel (checked in ``tests/test_coverage.py``),
    and the heading expert's action transforms with the layout (``x -> 9 - x`` negates
    ``dx``, LEFT <-> RIGHT; the transpose swaps ``dx`` and ``dy``, LEFT <-> UP, RIGHT <->
    DOWN). Discrete ties (``|dx| = |dy|``, which the expert breaks towards x) map to the
    other, equally short move. Each copy is a separate set of trajectories, so a copy of a
    training trajectory may land in ``train_bc``'s validation split.
    """
    if dataset.meta.game not in SYMMETRIC_GAMES:
        raise ValueError(
            f"game {dataset.meta.game} is not symmetric under the square's symmetries: "
            f"augment only games {list(SYMMETRIC_GAMES)}"
        )
    parts = [_transform(dataset, t, fx, fy) for t in (False, True) for fx in (False, True) for fy in (False, True)]
    return _stack(dataset, parts, [dataset.missions] * 8)


def _transform(dataset: ExpertDataset, t: bool, fx: bool, fy: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frames, actions and positions under the transpose (``t``), then ``x -> 9 - x``
    (``fx``), then ``y -> 9 - y`` (``fy``)."""
    o, a, p = dataset.observations, dataset.actions.copy(), dataset.positions.copy()
    discrete = a.ndim == 1
    if t:
        o, p = o.transpose(0, 2, 1, 3), p[:, ::-1]
        a = _DISCRETE_MAPS["transpose"][a] if discrete else a[:, ::-1]
    if fx:
        o, p = o[:, :, ::-1], p * np.array([-1, 1], np.float32) + np.array([GRID - 1, 0], np.float32)
        a = _DISCRETE_MAPS["flip_x"][a] if discrete else a * np.array([-1, 1], np.float32)
    if fy:
        o, p = o[:, ::-1], p * np.array([1, -1], np.float32) + np.array([0, GRID - 1], np.float32)
        a = _DISCRETE_MAPS["flip_y"][a] if discrete else a * np.array([1, -1], np.float32)
    return np.ascontiguousarray(o), np.ascontiguousarray(a), np.ascontiguousarray(p)


def rename_mission(mission: str, rename: Sequence[int]) -> str:
    """``mission`` with every ``Goal<k>`` named ``Goal<rename[k]>``."""
    return _GOAL_NAME.sub(lambda m: f"Goal{rename[int(m.group(1))]}", mission)


def rename_goals(dataset: ExpertDataset, renames: Sequence[Sequence[int]]) -> ExpertDataset:
    """Trajectory ``i`` of an image dataset with goal ``k`` made goal ``renames[i][k]``
    (``renames``: one permutation of ``(0, 1, 2)`` per trajectory): every pixel of Goal
    ``k``'s colour takes Goal ``renames[i][k]``'s, and the mission is renamed with it
    (``rename_mission``). Actions and positions are unchanged: the goals keep their cells.

    Exact for our renderer: goals are drawn in their own colours, which nothing else uses,
    and never share a cell, so a recoloured frame is the frame of the renamed layout pixel
    for pixel (checked in ``tests/test_rename_goals.py``); the agent drawn over a goal stays."""
    game, n = dataset.meta.game, dataset.n_trajectories
    if game not in RENAMEABLE_GAMES:
        raise ValueError(f"game {game}'s goals have roles beyond their names: rename only {list(RENAMEABLE_GAMES)}")
    if dataset.meta.obs_type != "image":
        raise ValueError(f"rename_goals recolours frames: obs_type must be 'image', got {dataset.meta.obs_type!r}")
    renames = [tuple(int(k) for k in r) for r in renames]
    if len(renames) != n or any(sorted(r) != [0, 1, 2] for r in renames):
        raise ValueError(f"renames must be {n} permutations of (0, 1, 2), one per trajectory, got {renames!r}")
    obs = dataset.observations.copy()
    for i, rename in enumerate(renames):
        if rename != (0, 1, 2):
            rows = slice(dataset.episode_starts[i], dataset.episode_starts[i + 1])
            _recolour(dataset.observations[rows], obs[rows], {GOALS[k]: GOALS[rename[k]] for k in range(3)})
    missions = tuple(rename_mission(m, r) for m, r in zip(dataset.missions, renames))
    return replace(dataset, observations=obs, missions=missions)


def _recolour(frames: np.ndarray, out: np.ndarray, objects: dict[Obj, Obj]) -> None:
    """Every pixel of ``frames`` (``(..., 3)`` uint8) in object ``a``'s colour takes object
    ``objects[a]``'s, written to ``out`` (same shape; read from ``frames``, so a swap is
    one mapping)."""
    for a, b in objects.items():
        out[np.all(frames == COLOURS[a], axis=-1)] = COLOURS[b]


def swap_cue_mission(game: int, mission: str) -> str:
    """``mission`` with the words of ``CUE_SWAPS[game]``'s objects exchanged."""
    words = _CUE_WORDS[game]
    return re.sub("|".join(words), lambda m: words[m.group(0)], mission) if words else mission


def swap_cues(dataset: ExpertDataset) -> ExpertDataset:
    """Every trajectory of an image dataset of a game in ``CUE_SWAPS`` with each of its pairs
    of objects exchanged: the colours in every frame and the words in the mission
    (``swap_cue_mission``). Actions and positions are unchanged.

    Exact for our renderer, as ``rename_goals`` is: the two objects of a pair have one shape
    and their own colours, so a recoloured frame is the swapped layout's frame pixel for
    pixel (checked in ``tests/test_rename_goals.py``)."""
    game = dataset.meta.game
    if game not in CUE_SWAPS:
        raise ValueError(f"game {game} has no cue to swap: swap_cues takes only games {list(CUE_SWAPS)}")
    if dataset.meta.obs_type != "image":
        raise ValueError(f"swap_cues recolours frames: obs_type must be 'image', got {dataset.meta.obs_type!r}")
    obs = dataset.observations.copy()
    _recolour(dataset.observations, obs, {m: n for a, b in CUE_SWAPS[game] for m, n in ((a, b), (b, a))})
    missions = tuple(swap_cue_mission(game, m) for m in dataset.missions)
    return replace(dataset, observations=obs, missions=missions)


DISTRACTORS: dict[int, Obj] = {1: Obj.GOAL1}
"""Games with an object that nothing depends on, and the object. Game 1 (Section 4.1) draws
Goal0's cell, then Goal1's uniformly among the other cells, then the agent's start
uniformly off both; Goal1 neither blocks a move nor ends an episode, and the expert heads
for Goal0 alone. Given Goal0 and the start, Goal1 is uniform over the other 98 cells: a
layout with Goal1 redrawn so is as likely as the original, and the expert's moves are the
same."""


def move_distractor(dataset: ExpertDataset, rng: np.random.Generator) -> ExpertDataset:
    """Every trajectory of an image dataset of a game in ``DISTRACTORS`` with the distractor
    redrawn from ``rng``, uniformly among the cells that are neither Goal0's nor the agent's
    start (the game's own distribution given those two; it may draw the same cell). Frames
    are edited pixel for pixel: in the old cell the distractor's colour becomes the
    background, in the new cell its shape takes its colour where the background shows (not
    under the agent's disc, which is drawn on top). Actions, positions and missions stay.

    Exact for our renderer: a frame equals the moved layout's frame rendered afresh (checked
    in ``tests/test_move_distractor.py``)."""
    game = dataset.meta.game
    if game not in DISTRACTORS:
        raise ValueError(f"game {game} has no distractor: move_distractor takes only games {list(DISTRACTORS)}")
    if dataset.meta.obs_type != "image":
        raise ValueError(f"move_distractor edits frames: obs_type must be 'image', got {dataset.meta.obs_type!r}")
    obj, obs = DISTRACTORS[game], dataset.observations.copy()
    cell, _, shapes = pixel_grid(obs.shape[1] // IMAGE_SIZE)
    colour, shape = np.array(COLOURS[obj], np.uint8), shapes[SHAPES[obj]]
    for i in range(dataset.n_trajectories):
        rows = slice(dataset.episode_starts[i], dataset.episode_starts[i + 1])
        frames = obs[rows]
        taken = {_object_cell(frames[0], Obj.GOAL0, cell), tuple(int(v) for v in np.rint(dataset.positions[rows][0]))}
        old = _object_cell(frames[0], obj, cell)
        free = [(x, y) for y in range(GRID) for x in range(GRID) if (x, y) not in taken]
        new = free[int(rng.integers(len(free)))]
        here = lambda c: (cell[:, None] == c[1]) & (cell[None, :] == c[0])  # noqa: E731 (pixels of cell c)
        in_old = here(old)[None] & np.all(frames == colour, axis=-1)
        frames[in_old] = BACKGROUND
        in_new = (here(new) & shape)[None] & np.all(frames == np.array(BACKGROUND, np.uint8), axis=-1)
        frames[in_new] = colour
    return replace(dataset, observations=obs)


def _object_cell(frame: np.ndarray, obj: Obj, cell: np.ndarray) -> tuple[int, int]:
    """The ``(x, y)`` cell of the one ``obj`` in ``frame`` (the cell most of its pixels lie in)."""
    ys, xs = np.nonzero(np.all(frame == COLOURS[obj], axis=-1))
    if not len(ys):
        raise ValueError(f"no {obj.name} in a trajectory's first frame")
    counts = np.zeros((GRID, GRID), np.int64)
    np.add.at(counts, (cell[ys], cell[xs]), 1)
    y, x = np.unravel_index(np.argmax(counts), counts.shape)
    return int(x), int(y)


def _stack(dataset: ExpertDataset, parts: list, missions: list) -> ExpertDataset:
    """``len(parts)`` transformed copies of ``dataset`` as one dataset, copy ``k``'s
    trajectories after copy ``k - 1``'s, with ``missions[k]`` its missions."""
    k = len(parts)
    n, rows = dataset.n_trajectories, len(dataset.actions)
    return ExpertDataset(
        observations=np.concatenate([q[0] for q in parts]),
        actions=np.concatenate([q[1] for q in parts]),
        positions=np.concatenate([q[2] for q in parts]),
        episode_starts=np.concatenate([dataset.episode_starts[:-1] + j * rows for j in range(k)] + [[k * rows]]),
        successes=np.tile(dataset.successes, k),
        missions=tuple(m for ms in missions for m in ms),
        meta=replace(dataset.meta, n_trajectories=k * n),
    )


_MIRROR_WORDS = {
    "x": {"left": "right", "right": "left", "east": "west", "west": "east"},
    "y": {"up": "down", "down": "up", "above": "below", "below": "above", "north": "south", "south": "north",
          "top": "bottom", "bottom": "top"},
}  # fmt: skip
_CELL = re.compile(r"^Go to (\d),(\d)$")


def mirror_mission(game: int, mission: str, *, flip_x: bool, flip_y: bool) -> str:
    """The mission of the mirrored layout (``x -> 9 - x`` if ``flip_x``, ``y -> 9 - y`` if
    ``flip_y``): left/right, east/west swap under ``flip_x``; up/down, above/below,
    north/south and the corners' Top/Bottom under ``flip_y`` (capitals kept); Game 8's
    target cell ``"x,y"`` moves with the flips. Missions without such words stay."""
    swaps = {**(_MIRROR_WORDS["x"] if flip_x else {}), **(_MIRROR_WORDS["y"] if flip_y else {})}

    def swap(m: re.Match) -> str:
        word = m.group(0)
        new = swaps.get(word.lower(), word.lower())
        return new.capitalize() if word[0].isupper() else new

    out = re.sub(r"[A-Za-z]+", swap, mission)
    cell = _CELL.match(out) if game == 8 else None
    if cell:
        x, y = int(cell.group(1)), int(cell.group(2))
        out = cell_mission(GRID - 1 - x if flip_x else x, GRID - 1 - y if flip_y else y)
    return out


_TRANSPOSED_SIDES = {"left of": "above", "above": "left of", "right of": "below", "below": "right of"}
_TRANSPOSED_WORDS = {"north": "west", "west": "north", "south": "east", "east": "south"}
_TRANSPOSED_CORNERS = {"Top-Right": "Bottom-Left", "Bottom-Left": "Top-Right"}
_SIDE = re.compile(r"^Go to the tile (left of|right of|above|below) Goal0$")
_OFFSET = re.compile(r"^Go to (\d) tiles? (left|right), (\d) tiles? (up|down) from Goal0$")
_HALF = re.compile(r"^Go to the (north|south|east|west) half$")
_CORNER = re.compile(r"^Go to (Top-Right|Bottom-Left)$")


def transpose_mission(game: int, mission: str) -> str:
    """The mission of the transposed layout (``(x, y) -> (y, x)``): a move left becomes a
    move up, so Game 5's "left of" <-> "above" and "right of" <-> "below"; Game 6's
    offsets swap axes ("2 tiles left, 1 tile up" -> "1 tile left, 2 tiles up"); Game 7's
    Top-Right <-> Bottom-Left (the other corners stay); Game 8's ``x,y`` -> ``y,x``; Game
    11's north <-> west, south <-> east. Missions of the other games name no direction."""
    if game == 5 and (m := _SIDE.match(mission)):
        return side_mission(_TRANSPOSED_SIDES[m.group(1)])
    if game == 6 and (m := _OFFSET.match(mission)):
        dx = int(m.group(1)) * (-1 if m.group(2) == "left" else 1)
        dy = int(m.group(3)) * (-1 if m.group(4) == "up" else 1)
        return offset_mission(dy, dx)
    if game == 7 and (m := _CORNER.match(mission)):
        return corner_mission(_TRANSPOSED_CORNERS[m.group(1)])
    if game == 8 and (m := _CELL.match(mission)):
        return cell_mission(int(m.group(2)), int(m.group(1)))
    if game == 11 and (m := _HALF.match(mission)):
        return half_mission(_TRANSPOSED_WORDS[m.group(1)])
    return mission


def symmetry_count(*, mirror: bool, transpose: bool) -> int:
    """How many copies ``mirror_augment`` makes (1 without ``mirror``); ``ValueError`` for
    ``transpose`` without ``mirror`` (the transposes come with the flips)."""
    if transpose and not mirror:
        raise ValueError("transpose=True needs mirror=True: the transposes come with the flips")
    return 8 if transpose else 4 if mirror else 1


def mirror_augment(dataset: ExpertDataset, *, transpose: bool = False) -> ExpertDataset:
    """The dataset and its three mirror images (``x`` flipped, ``y`` flipped, both), in that
    order, missions mirrored with them (``mirror_mission``): 4x the rows, for any game; with
    ``transpose``, then the same four of the transposed dataset (missions through
    ``transpose_mission`` first): 8x the rows, every symmetry of the square.

    The symmetries are exact for the renderer, the moves and the missions of every game;
    the heading expert's choices transform with them except among equally short routes
    (its ties go to the x move, which the transpose turns into the y move, and Games 9 and
    11 break ties between region cells in row-major order), where the copy takes another
    equally short one."""
    flips = [(t, fx, fy) for t in ((False, True) if transpose else (False,))
             for fx, fy in ((False, False), (True, False), (False, True), (True, True))]  # fmt: skip
    parts = [_transform(dataset, t, fx, fy) for t, fx, fy in flips]
    game = dataset.meta.game
    missions = [
        [mirror_mission(game, transpose_mission(game, m) if t else m, flip_x=fx, flip_y=fy) for m in dataset.missions]
        for t, fx, fy in flips
    ]
    return _stack(dataset, parts, missions)
