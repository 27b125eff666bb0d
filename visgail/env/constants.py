"""One table for the world's sizes, object types, colours and actions.

Coordinates are ``(x, y)`` with ``x`` the column (growing to the right) and ``y`` the
row (growing *downwards*, as in an image): "up" is ``-y``, "down" is ``+y``, the
top-left cell is ``(0, 0)`` and the bottom-right ``(9, 9)``. Arrays indexed by cell are
``[y, x]`` (row-major, like the rendered image). In the continuous version a position is
a real pair in ``[0, 9]^2`` and cell ``(x, y)`` is the set of positions that round to it,
so cell centres sit at integer coordinates.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

GRID_SIZE: int = 10
"""Width and height of every world (Section 3.1: random 10x10 games)."""

IMAGE_SIZE: int = 53
"""Side of the rendered RGB frame in pixels (Section 3.2)."""

MAX_STEPS: int = 300
"""Episode cap (Section 4.2: episodes that hit 300 count as 300 steps)."""


class Obj(IntEnum):
    """Object types of the many-hot world state; each game uses a subset as channels."""

    AGENT = 0
    GOAL0 = 1
    GOAL1 = 2
    GOAL2 = 3
    INDICATOR_RED = 4
    INDICATOR_GREEN = 5
    WATER = 6
    GRASS = 7


OBJ_NAMES: dict[Obj, str] = {
    Obj.AGENT: "Agent",
    Obj.GOAL0: "Goal0",
    Obj.GOAL1: "Goal1",
    Obj.GOAL2: "Goal2",
    Obj.INDICATOR_RED: "Indicator (red)",
    Obj.INDICATOR_GREEN: "Indicator (green)",
    Obj.WATER: "Water",
    Obj.GRASS: "Grass",
}

COLOURS: dict[Obj, tuple[int, int, int]] = {
    Obj.AGENT: (220, 20, 20),  # red circle (Fig. 1b)
    Obj.GOAL0: (0, 0, 128),  # navy square (Fig. 1b)
    Obj.GOAL1: (255, 140, 0),  # orange square
    Obj.GOAL2: (0, 150, 150),  # teal square
    Obj.INDICATOR_RED: (255, 105, 180),  # pinkish-red diamond, distinct from the agent
    Obj.INDICATOR_GREEN: (20, 160, 20),  # green diamond
    Obj.WATER: (120, 180, 240),  # light-blue full tile
    Obj.GRASS: (170, 215, 120),  # light-green full tile
}
"""RGB colour of each object type. Every colour is unique, so a pixel names its object."""

BACKGROUND: tuple[int, int, int] = (245, 245, 245)
"""Colour of an empty floor pixel."""


class Shape(IntEnum):
    """How an object is drawn inside its cell."""

    TILE = 0  # the whole cell
    SQUARE = 1  # an inset square
    DIAMOND = 2  # an inset diamond
    CIRCLE = 3  # a disc, drawn at the (possibly continuous) position


SHAPES: dict[Obj, Shape] = {
    Obj.AGENT: Shape.CIRCLE,
    Obj.GOAL0: Shape.SQUARE,
    Obj.GOAL1: Shape.SQUARE,
    Obj.GOAL2: Shape.SQUARE,
    Obj.INDICATOR_RED: Shape.DIAMOND,
    Obj.INDICATOR_GREEN: Shape.DIAMOND,
    Obj.WATER: Shape.TILE,
    Obj.GRASS: Shape.TILE,
}

DRAW_ORDER: tuple[Obj, ...] = (
    Obj.WATER,
    Obj.GRASS,
    Obj.GOAL0,
    Obj.GOAL1,
    Obj.GOAL2,
    Obj.INDICATOR_RED,
    Obj.INDICATOR_GREEN,
    Obj.AGENT,
)
"""Painter's order: tiles first, the agent last (on top of whatever it stands on)."""


class Action(IntEnum):
    """The discrete action set of Section 3.4."""

    LEFT = 0
    UP = 1
    RIGHT = 2
    DOWN = 3


ACTION_DELTAS: np.ndarray = np.array([[-1, 0], [0, -1], [1, 0], [0, 1]], dtype=np.int64)
"""``ACTION_DELTAS[a]`` is the ``(dx, dy)`` cell move of discrete action ``a``."""

OBS_TYPES: tuple[str, ...] = ("image", "manyhot")
ACTION_TYPES: tuple[str, ...] = ("continuous", "discrete")
