"""Policy analysis for Section 4.2: a policy's action at every cell of one layout.

The quiver plots of Figs. 6 and 7 show, for one layout (Goal0 at (5, 5)), the action a
policy takes with the agent placed in each of the 100 cells. ``action_field`` builds
those 100 observations and queries the policy once, batched.

Helpers on the fields (numpy only; no files, no plotting):

- ``expert_field(field)``: the noiseless heading expert's action in every cell of an
  ``ActionField``'s layout (``visgail.studies.action_field``), the reference arrows of Figs. 6-7.
- ``field_cosines(field)``: per cell, the cosine between the policy's and the expert's
  action (NaN where either is the zero vector, e.g. on Goal0 itself).
- ``agreement(cosines, visited)``: those cosines summarised on the cells the expert's
  data visits and on the others: Section 4.2's test of generalisation;
  ``field_agreement`` pools it over several layouts.
- ``expert_directions(dataset)``: per expert state, the action's direction and the
  bearing from the agent to Goal0 (angles in radians, ``y`` down as everywhere).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from visgail.env.constants import ACTION_DELTAS, GRID_SIZE
from visgail.env.datasets import ExpertDataset
from visgail.env.expert import heading_actions
from visgail.env.games import Cell, get_game
from visgail.env.world import World, cell_of


@dataclass(frozen=True)
class ActionField:
    """A policy's action at each cell.

    Attributes:
        cells: ``(100, 2)`` int ``(x, y)`` of each agent placement.
        actions: ``(100, 2)`` float ``(dx, dy)`` displacement the policy asks for (for a
            discrete policy, the move's unit vector; ``y`` grows downwards).
        goal: Goal0's cell.
        world: the layout (channel 0 holds the agent at the last placement).
    """

    cells: np.ndarray
    actions: np.ndarray
    goal: Cell
    world: World


def layout_with_agent_everywhere(
    game: int, *, obs_type: str, continuous: bool, seed: int, goal_pos: Cell | None = (5, 5)
) -> tuple[World, np.ndarray]:
    """100 copies of one layout (drawn from ``seed``), the agent in a different cell in
    each; returns the world and its observations, ``(100, *obs_shape)`` uint8."""
    world = World(get_game(game), GRID_SIZE * GRID_SIZE, continuous=continuous, goal_pos=goal_pos)
    world.rngs = [np.random.default_rng(seed) for _ in range(world.num_worlds)]
    world.reset_worlds(np.arange(world.num_worlds))
    ys, xs = np.mgrid[0:GRID_SIZE, 0:GRID_SIZE]
    world.agent = np.stack([xs.ravel(), ys.ravel()], axis=1).astype(np.float64)
    obs = world.images() if obs_type == "image" else world.manyhot()
    return world, obs


def action_field(
    policy: Callable[[np.ndarray], np.ndarray],
    game: int = 1,
    *,
    obs_type: str = "image",
    continuous: bool = True,
    seed: int = 0,
    goal_pos: Cell | None = (5, 5),
) -> ActionField:
    """Query ``policy`` (observations -> actions, batched numpy) at every cell."""
    world, obs = layout_with_agent_everywhere(
        game, obs_type=obs_type, continuous=continuous, seed=seed, goal_pos=goal_pos
    )
    actions = np.asarray(policy(obs))
    if continuous:
        moves = actions.astype(np.float64).reshape(len(obs), 2)
    else:
        moves = ACTION_DELTAS[actions.astype(np.int64).reshape(len(obs))].astype(np.float64)
    layout = world.layouts[0]
    goal = next(((x, y) for o, x, y in layout.objects if o.name == "GOAL0"), None)
    return ActionField(cell_of(world.agent), moves, goal, world)


def visited_cells(dataset: ExpertDataset) -> np.ndarray:
    """``(H, W)`` int64: how many of the dataset's states have the agent in each cell."""
    cells = cell_of(dataset.positions.astype(np.float64))
    counts = np.zeros((GRID_SIZE, GRID_SIZE), dtype=np.int64)
    np.add.at(counts, (cells[:, 1], cells[:, 0]), 1)
    return counts


TOWARD_45: float = float(np.cos(np.pi / 4))
"""Cosine threshold for "within 45 degrees of the expert's action"."""
REGIONS: tuple[str, ...] = ("left of goal", "right of goal", "above goal", "below goal")
"""The four quadrants (by the larger axis of agent - goal) used for Fig. 5's roses."""


def expert_field(field: ActionField) -> np.ndarray:
    """``(100, 2)`` float64: the noiseless expert's ``(dx, dy)`` at each of ``field``'s
    cells, same order as ``field.cells`` (Section 3.5: a step of length ``<= 1`` along
    the heading to Goal0; zero on Goal0)."""
    return heading_actions(field.world, None, 0.0).astype(np.float64)


def cosines(a: np.ndarray, b: np.ndarray, *, eps: float = 1e-6) -> np.ndarray:
    """Row-wise cosine of two ``(N, 2)`` arrays; NaN where either row is shorter than ``eps``."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if a.shape != b.shape or a.ndim != 2 or a.shape[1] != 2:
        raise ValueError(f"need two (N, 2) arrays of one shape, got {a.shape} and {b.shape}")
    na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    ok = (na > eps) & (nb > eps)
    out = np.full(len(a), np.nan)
    out[ok] = (a[ok] * b[ok]).sum(1) / (na[ok] * nb[ok])
    return np.clip(out, -1.0, 1.0)


def field_cosines(field: ActionField) -> np.ndarray:
    """``(100,)`` cosine between the policy's action and the expert's in each cell."""
    return cosines(field.actions, expert_field(field))


def visited_mask(field: ActionField, visited: np.ndarray) -> np.ndarray:
    """``(100,)`` bool: whether each of ``field``'s cells has a nonzero count in the
    ``(10, 10)`` ``visited`` array (``visgail.studies.action_field.visited_cells``, indexed ``[y, x]``)."""
    visited = np.asarray(visited)
    if visited.shape != (GRID_SIZE, GRID_SIZE):
        raise ValueError(f"visited must have shape ({GRID_SIZE}, {GRID_SIZE}), got {visited.shape}")
    return visited[field.cells[:, 1], field.cells[:, 0]] > 0


def agreement(cos: np.ndarray, visited: np.ndarray) -> dict[str, dict[str, float]]:
    """Summaries of per-cell cosines on ``visited`` (bool, same length) and unvisited
    cells: ``mean_cos``, ``frac_toward`` (cos > 0: the move shrinks the distance to the
    goal), ``frac_within_45`` and ``n_cells`` (cells with a defined cosine). NaN cells
    (the goal) are left out."""
    cos, visited = np.asarray(cos, np.float64), np.asarray(visited, bool)
    if cos.shape != visited.shape:
        raise ValueError(f"cos and visited must have one shape, got {cos.shape} and {visited.shape}")
    out = {}
    for name, mask in (("visited", visited), ("unvisited", ~visited)):
        c = cos[mask & np.isfinite(cos)]
        out[name] = {
            "mean_cos": float(c.mean()) if len(c) else float("nan"),
            "frac_toward": float((c > 0).mean()) if len(c) else float("nan"),
            "frac_within_45": float((c > TOWARD_45).mean()) if len(c) else float("nan"),
            "n_cells": int(len(c)),
        }
    return out


def field_agreement(
    policy: Callable[[np.ndarray], np.ndarray],
    visited: np.ndarray,
    seeds: Sequence[int],
    *,
    game: int = 1,
    obs_type: str = "image",
    goal_pos: tuple[int, int] = (5, 5),
) -> dict[str, dict[str, float]]:
    """``agreement`` of ``policy``'s action fields (``visgail.studies.action_field.action_field``)
    with the expert's, pooled over the layouts drawn from each of ``seeds`` (Goal0 at
    ``goal_pos``, the other objects moving with the seed)."""
    cos, mask = [], []
    for s in seeds:
        field = action_field(policy, game, obs_type=obs_type, continuous=True, seed=int(s), goal_pos=goal_pos)
        cos.append(field_cosines(field))
        mask.append(visited_mask(field, visited))
    if not cos:
        raise ValueError("seeds must name at least one layout")
    return agreement(np.concatenate(cos), np.concatenate(mask))


def expert_directions(dataset: ExpertDataset) -> tuple[np.ndarray, np.ndarray]:
    """``(action_angle, bearing)``, each ``(T,)`` float64 radians in ``(-pi, pi]``: the
    direction of each expert action and of Goal0 seen from the agent, ``atan2(dy, dx)``
    with ``y`` down. Needs a dataset generated with a fixed ``goal_pos`` (the data do not
    store each layout's goal otherwise)."""
    goal = dataset.meta.goal_pos
    if goal is None:
        raise ValueError("expert_directions needs a dataset generated with goal_pos set (Section 4.2: (5, 5))")
    if dataset.meta.action_type != "continuous":
        raise ValueError(f"expert_directions needs continuous actions, got {dataset.meta.action_type!r}")
    a = dataset.actions.astype(np.float64)
    d = np.asarray(goal, np.float64) - dataset.positions.astype(np.float64)
    return np.arctan2(a[:, 1], a[:, 0]), np.arctan2(d[:, 1], d[:, 0])


def region_of(positions: np.ndarray, goal: Sequence[int]) -> np.ndarray:
    """``(T,)`` int index into ``REGIONS`` of each ``(x, y)`` position relative to
    ``goal``, by the larger axis of the offset (ties to the x axis); -1 on the goal."""
    d = np.asarray(positions, np.float64) - np.asarray(goal, np.float64)
    horizontal = np.abs(d[:, 0]) >= np.abs(d[:, 1])
    out = np.where(horizontal, np.where(d[:, 0] < 0, 0, 1), np.where(d[:, 1] < 0, 2, 3))
    return np.where(np.abs(d).sum(1) < 1e-9, -1, out)


def angle_gap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Absolute angle between directions ``a`` and ``b`` (radians), in ``[0, pi]``."""
    return np.abs(np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b)))))


def mean_actions_per_cell(dataset: ExpertDataset) -> tuple[np.ndarray, np.ndarray]:
    """``(counts, mean)``: ``(10, 10)`` int64 states per cell and ``(10, 10, 2)`` mean
    action ``(dx, dy)`` of the states in each cell (zero where there are none)."""
    cells = cell_of(dataset.positions.astype(np.float64))
    counts = visited_cells(dataset)
    sums = np.zeros((GRID_SIZE, GRID_SIZE, 2))
    np.add.at(sums, (cells[:, 1], cells[:, 0]), dataset.actions.astype(np.float64).reshape(-1, 2))
    return counts, sums / np.maximum(counts, 1)[..., None]
