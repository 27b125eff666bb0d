"""Data augmentation by the grid's symmetries: beyond the paper (issue 5).

``dihedral_augment`` turns a dataset of a symmetric game into 8 datasets, one per
symmetry of the square (identity, the flips and the transposes), with frames, positions
and the expert's actions transformed together. No new expert labels are drawn.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from visgail.env.constants import GRID_SIZE as GRID
from visgail.env.datasets import ExpertDataset

SYMMETRIC_GAMES: tuple[int, ...] = (1,)
"""Games whose rules are invariant under the square's 8 symmetries ("go to Goal0");
games with compass words in the mission ("the north half") are not."""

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
    obs, act, pos = dataset.observations, dataset.actions, dataset.positions
    discrete = act.ndim == 1
    parts = []
    for t in (False, True):
        for fx in (False, True):
            for fy in (False, True):
                o, a, p = obs, act.copy(), pos.copy()
                if t:
                    o, p = o.transpose(0, 2, 1, 3), p[:, ::-1]
                    a = _DISCRETE_MAPS["transpose"][a] if discrete else a[:, ::-1]
                if fx:
                    o, p = o[:, :, ::-1], p * np.array([-1, 1], np.float32) + np.array([GRID - 1, 0], np.float32)
                    a = _DISCRETE_MAPS["flip_x"][a] if discrete else a * np.array([-1, 1], np.float32)
                if fy:
                    o, p = o[:, ::-1], p * np.array([1, -1], np.float32) + np.array([0, GRID - 1], np.float32)
                    a = _DISCRETE_MAPS["flip_y"][a] if discrete else a * np.array([1, -1], np.float32)
                parts.append((np.ascontiguousarray(o), np.ascontiguousarray(a), np.ascontiguousarray(p)))
    n, rows = dataset.n_trajectories, len(act)
    return ExpertDataset(
        observations=np.concatenate([q[0] for q in parts]),
        actions=np.concatenate([q[1] for q in parts]),
        positions=np.concatenate([q[2] for q in parts]),
        episode_starts=np.concatenate([dataset.episode_starts[:-1] + k * rows for k in range(8)] + [[8 * rows]]),
        successes=np.tile(dataset.successes, 8),
        missions=dataset.missions * 8,
        meta=replace(dataset.meta, n_trajectories=8 * n),
    )
