"""Plot functions for the notebooks, and one deterministic way to save a figure.

Every ``plot_*`` function takes data and ``ax=None`` (or ``axes=None``), draws on the
axes it was given (or on a new figure), returns what it drew on, and never writes a
file or touches the global ``rcParams`` (google-research/rliable ``plot_utils.py`` is the
model). ``save_figure`` is the only function that writes.

Frames are ``(S, S, 3)`` uint8 RGB images of the ``10 x 10`` grid (``S = 53 * scale``,
``visgail.env.render``); world position ``(x, y)`` (cell centres at integers, ``y`` down) sits
at pixel ``(x + 0.5) * S / 10 - 0.5``.
"""

from __future__ import annotations

import os
import textwrap
from collections.abc import Sequence
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from visgail.atomic import atomic_write
from visgail.env.constants import ACTION_DELTAS, BACKGROUND, COLOURS, DRAW_ORDER, GRID_SIZE, OBJ_NAMES, Action, Obj

_METADATA: dict[str, dict[str, None]] = {
    "png": {"Software": None},
    "pdf": {"CreationDate": None},
    "svg": {"Date": None},
}
SVG_HASHSALT: str = "visgail"
"""Fixed salt for SVG element ids, so two saves of one figure give the same bytes."""


def save_figure(fig: Figure, path: str | os.PathLike, *, dpi: int = 150) -> Path:
    """Save ``fig`` to ``path`` (PNG, PDF or SVG, from the suffix) so that the bytes
    depend only on the figure: no software version or date in the metadata, a fixed
    SVG hash salt. Writes a temporary file in the same folder, then ``os.replace``, so
    a reader never sees half a figure. Returns the path."""
    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in _METADATA:
        raise ValueError(f"unknown figure format {path.suffix!r} in {path}: choose one of {sorted(_METADATA)}")
    with matplotlib.rc_context({"svg.hashsalt": SVG_HASHSALT}), atomic_write(path) as f:  # scoped, not global
        fig.savefig(f, format=fmt, dpi=dpi, metadata=_METADATA[fmt], bbox_inches="tight", pad_inches=0.05)
    return path


def _new_axes(ax: Axes | None, size: tuple[float, float] = (3.0, 3.0)) -> Axes:
    if ax is not None:
        return ax
    _, ax = plt.subplots(figsize=size, layout="constrained")
    return ax


def _bare(ax: Axes) -> None:
    ax.set_xticks([])
    ax.set_yticks([])


def wrap(text: str, width: int = 30) -> str:
    """Each line of ``text`` broken into lines of at most ``width`` characters (words
    kept whole; a longer word stays on a line of its own)."""
    return "\n".join(textwrap.fill(line, width, break_long_words=False) for line in text.splitlines())


def to_pixels(positions: np.ndarray, frame_size: int) -> np.ndarray:
    """World positions ``(..., 2)`` -> pixel coordinates in a ``frame_size`` frame."""
    return (np.asarray(positions, dtype=np.float64) + 0.5) * frame_size / GRID_SIZE - 0.5


def format_action(action: np.ndarray | int | None) -> str:
    """A continuous ``(dx, dy)`` as ``"(+0.71, -0.71)"``, a discrete one by its name
    (``"RIGHT"``), and ``None`` (no action after the last frame) as ``"-"``."""
    if action is None:
        return "-"
    arr = np.asarray(action)
    if arr.ndim == 0:
        return Action(int(arr)).name
    return f"({arr[0]:+.2f}, {arr[1]:+.2f})"


def action_vector(action: np.ndarray | int) -> np.ndarray:
    """``(dx, dy)`` float of a continuous or discrete action (``y`` down)."""
    arr = np.asarray(action)
    return ACTION_DELTAS[int(arr)].astype(np.float64) if arr.ndim == 0 else arr.astype(np.float64)


# -- frames --------------------------------------------------------------------------
def plot_frame(frame: np.ndarray, ax: Axes | None = None, title: str | None = None, *, grid: bool = False) -> Axes:
    """Show one ``(S, S, 3)`` uint8 frame with square pixels and no ticks; ``grid``
    draws faint lines between the 10 x 10 cells (to count tiles by eye)."""
    ax = _new_axes(ax)
    ax.imshow(frame, interpolation="nearest")
    if grid:
        edges = np.arange(1, GRID_SIZE) * frame.shape[1] / GRID_SIZE - 0.5
        for e in edges:
            ax.axvline(e, color="0.6", linewidth=0.4, alpha=0.5)
            ax.axhline(e, color="0.6", linewidth=0.4, alpha=0.5)
    _bare(ax)
    if title is not None:
        ax.set_title(title, fontsize=9)
    return ax


def plot_object_legend(objects: Sequence[Obj] = DRAW_ORDER, ax: Axes | None = None) -> Axes:
    """A key of every object's colour, in an otherwise empty axes."""
    ax = _new_axes(ax)
    handles = [Patch(facecolor=np.array(COLOURS[o]) / 255, edgecolor="0.3", label=OBJ_NAMES[o]) for o in objects]
    ax.legend(handles=handles, loc="center", frameon=False, fontsize=9, title="Objects", title_fontsize=10)
    ax.set_axis_off()
    return ax


def plot_game_gallery(
    frames: Sequence[np.ndarray], titles: Sequence[str], *, ncols: int = 4, width: float = 12.0, wrap_at: int = 36
) -> Figure:
    """A grid of frames, one per game, each titled (every title line wrapped at
    ``wrap_at`` characters) with faint cell lines; a spare cell, if any, holds the
    object colour key. Returns the figure."""
    if len(frames) != len(titles) or not frames:
        raise ValueError(f"frames and titles must be non-empty and of one length, got {len(frames)} and {len(titles)}")
    nrows = -(-len(frames) // ncols)
    side = width / ncols
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, nrows * side * 1.2), layout="constrained")
    axes = np.atleast_1d(axes).ravel()
    for ax, frame, title in zip(axes, frames, titles):
        plot_frame(frame, ax, wrap(title, wrap_at), grid=True)
    spare = axes[len(frames) :]
    for ax in spare:
        ax.set_axis_off()
    if len(spare):
        plot_object_legend(ax=spare[0])
    return fig


# -- many-hot state -----------------------------------------------------------------
def plot_channel(channel: np.ndarray, obj: Obj, ax: Axes | None = None) -> Axes:
    """One ``(10, 10)`` many-hot channel: cells holding ``obj`` in its colour, a light
    grid between cells, the object's name and count as the title."""
    ax = _new_axes(ax)
    cmap = ListedColormap([np.array(BACKGROUND) / 255, np.array(COLOURS[obj]) / 255])
    ax.imshow(channel != 0, cmap=cmap, vmin=0, vmax=1, interpolation="nearest")
    ticks = np.arange(GRID_SIZE + 1) - 0.5
    ax.set_xticks(ticks, minor=True)
    ax.set_yticks(ticks, minor=True)
    ax.grid(which="minor", color="0.8", linewidth=0.5)
    ax.tick_params(which="both", length=0)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(f"{OBJ_NAMES[obj]} ({int(np.count_nonzero(channel))})", fontsize=9)
    return ax


def plot_manyhot(
    state: np.ndarray, objects: Sequence[Obj], *, image: np.ndarray | None = None, axes: Sequence[Axes] | None = None
) -> list[Axes]:
    """The ``(10, 10, O)`` many-hot state channel by channel, after the rendered
    ``image`` of the same state if one is given. ``axes`` needs ``O`` (or ``O + 1``
    with an image) axes; returns the axes drawn on."""
    if state.ndim != 3 or state.shape[:2] != (GRID_SIZE, GRID_SIZE) or state.shape[2] != len(objects):
        raise ValueError(f"state must have shape ({GRID_SIZE}, {GRID_SIZE}, {len(objects)}), got {state.shape}")
    need = len(objects) + (image is not None)
    if axes is None:
        _, new = plt.subplots(1, need, figsize=(2.0 * need, 2.3), layout="constrained")
        axes = list(np.atleast_1d(new))
    if len(axes) < need:
        raise ValueError(f"axes must hold at least {need} axes for {len(objects)} channels, got {len(axes)}")
    used = list(axes[:need])
    if image is not None:
        plot_frame(image, used[0], "Rendered image", grid=True)
    for ax, k in zip(used[image is not None :], range(len(objects))):
        plot_channel(state[:, :, k], objects[k], ax)
    return used


def plot_manyhot_rows(
    states: Sequence[np.ndarray],
    objects: Sequence[Sequence[Obj]],
    images: Sequence[np.ndarray],
    titles: Sequence[str],
    *,
    panel: float = 1.9,
) -> Figure:
    """One row per example: its image then its channels (``plot_manyhot``), the row's
    title on the left. Rows with fewer channels leave their last cells empty."""
    ncols = 1 + max(len(o) for o in objects)
    fig, axes = plt.subplots(
        len(states), ncols, figsize=(panel * ncols, panel * 1.25 * len(states)), layout="constrained", squeeze=False
    )
    for row, state, objs, image, title in zip(axes, states, objects, images, titles):
        used = plot_manyhot(state, objs, image=image, axes=row)
        for ax in row[len(used) :]:
            ax.set_axis_off()
        row[0].set_ylabel(wrap(title, 22), fontsize=9)
    return fig


# -- rollouts -----------------------------------------------------------------------
def strip_steps(n_frames: int, max_panels: int = 8) -> np.ndarray:
    """At most ``max_panels`` frame indices, evenly spread, the first and last included."""
    if n_frames < 1 or max_panels < 2:
        raise ValueError(f"need n_frames >= 1 and max_panels >= 2, got {n_frames} and {max_panels}")
    return np.unique(np.round(np.linspace(0, n_frames - 1, min(n_frames, max_panels))).astype(np.int64))


def plot_rollout_strip(
    frames: np.ndarray,
    actions: np.ndarray,
    *,
    positions: np.ndarray | None = None,
    steps: Sequence[int] | None = None,
    max_panels: int = 8,
    final_note: str = "end",
    axes: Sequence[Axes] | None = None,
) -> list[Axes]:
    """Frames of one episode in a row, each titled with its step and the action taken
    there.

    Args:
        frames: ``(T + 1, S, S, 3)`` uint8, the states ``s_0 .. s_T``.
        actions: ``(T, 2)`` float or ``(T,)`` int, ``a_t`` taken in ``s_t``.
        positions: optional ``(T + 1, 2)`` agent positions ``(x, y)``: draws the path
            walked so far and an arrow for ``a_t`` (one action is one cell at most).
        steps: which frames to show (default ``strip_steps(T + 1, max_panels)``).
        final_note: the second title line of the last frame, which has no action.
        axes: one axes per shown frame (default: a new one-row figure).

    Returns the axes drawn on.
    """
    if len(frames) != len(actions) + 1:
        raise ValueError(f"need one more frame than actions, got {len(frames)} frames and {len(actions)} actions")
    steps = strip_steps(len(frames), max_panels) if steps is None else np.asarray(steps, dtype=np.int64)
    if axes is None:
        _, new = plt.subplots(1, len(steps), figsize=(1.8 * len(steps), 2.6), layout="constrained")
        axes = list(np.atleast_1d(new))
    size = frames.shape[1]
    for ax, t in zip(axes, steps):
        action = actions[t] if t < len(actions) else None
        note = final_note if action is None else f"a = {format_action(action)}"
        plot_frame(frames[t], ax, f"t = {t}\n{note}", grid=True)
        if positions is None:
            continue
        path = to_pixels(positions[: t + 1], size)
        ax.plot(path[:, 0], path[:, 1], color="0.25", linewidth=1.0, alpha=0.7)
        if action is not None:
            start = path[-1]
            delta = action_vector(action) * size / GRID_SIZE
            arrow = {"arrowstyle": "->", "color": "black", "lw": 1.5}
            ax.annotate("", xy=start + delta, xytext=start, arrowprops=arrow)
    return list(axes[: len(steps)])
