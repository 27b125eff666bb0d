"""The paper's custom renderer (Section 3.1, Fig. 1b), in pure numpy and batched.

A ``10 x 10`` grid is drawn into an ``S x S`` RGB frame with ``S = 53 * scale``; a cell
spans ``S / 10`` pixels (5.3 at scale 1), so pixel ``p`` belongs to cell
``floor((p + 0.5) * 10 / S)``. Tiles fill their cell, goals are inset squares, the
indicator an inset diamond, and the agent a red disc of radius 0.32 cells centred on its
(possibly real-valued) position, drawn last so it shows on top of what it stands on.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from visgail.env.constants import BACKGROUND, COLOURS, DRAW_ORDER, GRID_SIZE, IMAGE_SIZE, SHAPES, Obj, Shape

AGENT_RADIUS: float = 0.32
"""Radius of the agent's disc, in cells."""


@lru_cache(maxsize=8)
def pixel_grid(scale: int) -> tuple[np.ndarray, np.ndarray, dict[Shape, np.ndarray]]:
    """Per pixel coordinate: its cell, its position in world units, and shape masks."""
    size = IMAGE_SIZE * scale
    u = (np.arange(size) + 0.5) * GRID_SIZE / size  # cell units, cell c spans [c, c+1)
    cell = np.minimum(np.floor(u).astype(np.int64), GRID_SIZE - 1)
    frac = u - cell - 0.5  # offset from the cell centre, in [-0.5, 0.5)
    fx, fy = frac[None, :], frac[:, None]
    shapes = {
        Shape.TILE: np.ones((size, size), dtype=bool),
        Shape.SQUARE: (np.abs(fx) <= 0.45) & (np.abs(fy) <= 0.45),
        Shape.DIAMOND: (np.abs(fx) + np.abs(fy)) <= 0.5,
    }
    world = u - 0.5  # world coordinate of each pixel centre (cell centres are integers)
    return cell, world, shapes


def render_static(
    manyhot: np.ndarray, objects: tuple[Obj, ...], *, scale: int = 1, draw_agent: bool = True
) -> np.ndarray:
    """Render a batch of many-hot states with every object at its cell.

    Args:
        manyhot: ``(B, H, W, O)`` (or ``(H, W, O)``) array, nonzero where an object is.
        objects: the object type of each of the ``O`` channels.
        scale: integer magnification; frames are ``53 * scale`` pixels square.
        draw_agent: draw the ``Obj.AGENT`` channel as a disc at its cell's centre.

    Returns:
        ``(B, S, S, 3)`` (or ``(S, S, 3)``) uint8 frames.
    """
    single = manyhot.ndim == 3
    states = manyhot[None] if single else manyhot
    if states.ndim != 4 or states.shape[1:3] != (GRID_SIZE, GRID_SIZE) or states.shape[3] != len(objects):
        raise ValueError(
            f"manyhot must have shape (B, {GRID_SIZE}, {GRID_SIZE}, {len(objects)}) for objects "
            f"{[o.name for o in objects]}, got {manyhot.shape}"
        )
    cell, _, shapes = pixel_grid(scale)
    size = IMAGE_SIZE * scale
    frames = np.empty((states.shape[0], size, size, 3), dtype=np.uint8)
    frames[...] = BACKGROUND
    for obj in DRAW_ORDER:
        if obj not in objects or obj is Obj.AGENT:
            continue
        present = states[:, :, :, objects.index(obj)][:, cell[:, None], cell[None, :]] != 0
        frames[present & shapes[SHAPES[obj]]] = COLOURS[obj]
    if draw_agent and Obj.AGENT in objects:
        b, ys, xs = np.nonzero(states[:, :, :, objects.index(Obj.AGENT)])
        positions = np.full((states.shape[0], 2), np.nan)
        positions[b] = np.stack([xs, ys], axis=1)
        draw_agents(frames, positions, scale=scale)
    return frames[0] if single else frames


def draw_agents(frames: np.ndarray, positions: np.ndarray, *, scale: int = 1) -> None:
    """Draw, in place, the agent's disc of frame ``b`` at ``positions[b] = (x, y)`` (world
    units, cell centres at integers). Rows of NaN are skipped."""
    _, world, _ = pixel_grid(scale)
    ok = np.isfinite(positions).all(axis=1)
    b = np.nonzero(ok)[0]
    pos = positions[ok]
    py, px = agent_patch(pos, scale=scale)
    dx = world[px] - pos[:, 0:1]
    dy = world[py] - pos[:, 1:2]
    inside = dx[:, None, :] ** 2 + dy[:, :, None] ** 2 <= AGENT_RADIUS**2  # (n, y, x)
    size = frames.shape[1]
    flat = (b[:, None, None] * size + py[:, :, None]) * size + px[:, None, :]  # (n, y, x) pixel numbers
    frames.reshape(-1, 3)[flat[inside]] = COLOURS[Obj.AGENT]


def agent_patch(positions: np.ndarray, *, scale: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Pixel rows and columns, ``(n, patch)`` each, of the square that holds each
    agent's disc."""
    size = IMAGE_SIZE * scale
    px_per_cell = size / GRID_SIZE
    patch = int(np.ceil(2 * AGENT_RADIUS * px_per_cell)) + 2
    origin = np.floor((positions + 0.5) * px_per_cell - patch / 2).astype(np.int64)
    offsets = np.arange(patch)
    return (
        np.clip(origin[:, 1:2] + offsets, 0, size - 1),
        np.clip(origin[:, 0:1] + offsets, 0, size - 1),
    )
