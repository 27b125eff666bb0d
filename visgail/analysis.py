"""Policy analysis for Section 4.2: a policy's action at every cell of one layout.

The quiver plots of Figs. 6 and 7 show, for one layout (Goal0 at (5, 5)), the action a
policy takes with the agent placed in each of the 100 cells. ``action_field`` builds
those 100 observations and queries the policy once, batched.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from visgail.constants import ACTION_DELTAS, GRID_SIZE
from visgail.datasets import ExpertDataset
from visgail.games import Cell, get_game
from visgail.world import World, cell_of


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
    world, obs = layout_with_agent_everywhere(game, obs_type=obs_type, continuous=continuous, seed=seed,
                                              goal_pos=goal_pos)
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
