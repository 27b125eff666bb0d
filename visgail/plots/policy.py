"""What a policy does over the grid (Section 4.2, Figs. 5-7), and step-count plots.

The numbers behind the arrows (cosines with the expert, agreement on visited and unvisited
cells, directions) are in ``visgail.studies.action_field``.

Plot functions take data and ``ax=None``, draw on the axes they were given (or on a new
figure) and return them; they never write files or touch ``rcParams``.

Coordinates: cells ``(x, y)`` with ``y`` growing downwards; arrays by cell are
``[y, x]``. Quiver axes are drawn with ``y`` inverted so that the picture matches the
rendered frames (``dy > 0`` points down the page).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import LinearSegmentedColormap

from visgail.env.constants import GRID_SIZE
from visgail.env.datasets import ExpertDataset
from visgail.studies.action_field import (
    REGIONS,
    ActionField,
    expert_field,
    field_cosines,
    mean_actions_per_cell,
)

ARROW_CELLS: float = 0.42
"""Drawn length, in cells, of a unit action (so neighbouring arrows do not touch)."""


# -- plots -----------------------------------------------------------------------------
def _new_axes(ax: Axes | None, size: tuple[float, float] = (4.2, 4.2), **kw) -> Axes:
    if ax is not None:
        return ax
    _, ax = plt.subplots(figsize=size, layout="constrained", subplot_kw=kw or None)
    return ax


def _grid_axes(ax: Axes, goal: Sequence[int] | None) -> None:
    """Cell grid with ``y`` down (as in the frames) and Goal0 as a navy square."""
    if goal is not None:
        ax.add_patch(plt.Rectangle((goal[0] - 0.4, goal[1] - 0.4), 0.8, 0.8, color="#1f2a6b", zorder=1))
    ax.set(xlim=(-0.5, GRID_SIZE - 0.5), ylim=(GRID_SIZE - 0.5, -0.5), aspect="equal")
    ax.set_xticks(range(GRID_SIZE))
    ax.set_yticks(range(GRID_SIZE))
    ax.set_xticks(np.arange(GRID_SIZE + 1) - 0.5, minor=True)
    ax.set_yticks(np.arange(GRID_SIZE + 1) - 0.5, minor=True)
    ax.grid(which="minor", color="0.85", linewidth=0.5)
    ax.tick_params(which="both", length=0, labelsize=7)
    ax.set_xlabel("x", fontsize=8)
    ax.set_ylabel("y", fontsize=8)


def _arrows(ax: Axes, xy: np.ndarray, uv: np.ndarray, **kw) -> None:
    ax.quiver(
        xy[:, 0],
        xy[:, 1],
        uv[:, 0] * ARROW_CELLS,
        uv[:, 1] * ARROW_CELLS,
        angles="xy",
        scale_units="xy",
        scale=1.0,
        **kw,
    )


AGREEMENT_CMAP = LinearSegmentedColormap.from_list("agreement", ["#c0392b", "#8e44ad", "#1f4e9c"])
"""Policy arrows by cosine with the expert: red (opposite), purple (across), blue (same)."""


def plot_action_field(
    field: ActionField,
    ax: Axes | None = None,
    *,
    visited: np.ndarray | None = None,
    show_expert: bool = True,
    colorbar: bool = True,
    title: str | None = None,
) -> Axes:
    """Quiver plot of ``field`` (Figs. 6-7): the policy's action in every cell, coloured
    by its cosine with the expert's (``AGREEMENT_CMAP``), the noiseless expert's action
    as a thin grey arrow under it, the cells with a nonzero count in ``visited``
    (``(10, 10)``, ``[y, x]``) shaded, Goal0 as a navy square and the layout's other
    objects as dashed squares."""
    ax = _new_axes(ax)
    if visited is not None:
        shade = np.where(np.asarray(visited) > 0, 1.0, np.nan)
        ax.imshow(
            shade,
            cmap="Oranges",
            vmin=0,
            vmax=4,
            extent=(-0.5, GRID_SIZE - 0.5, GRID_SIZE - 0.5, -0.5),
            interpolation="nearest",
            zorder=0,
        )
    for _obj, x, y in field.world.layouts[0].objects:
        if (x, y) != field.goal:
            ax.add_patch(plt.Rectangle((x - 0.4, y - 0.4), 0.8, 0.8, fill=False, ec="0.4", lw=1.0, ls="--", zorder=1))
    if show_expert:
        _arrows(ax, field.cells, expert_field(field), color="0.55", width=0.003, headwidth=4, headlength=4, zorder=2)
    cos = field_cosines(field)
    q = ax.quiver(
        field.cells[:, 0],
        field.cells[:, 1],
        field.actions[:, 0] * ARROW_CELLS,
        field.actions[:, 1] * ARROW_CELLS,
        np.where(np.isfinite(cos), cos, 0.0),
        cmap=AGREEMENT_CMAP,
        clim=(-1, 1),
        angles="xy",
        scale_units="xy",
        scale=1.0,
        width=0.008,
        zorder=3,
    )
    if colorbar:
        bar = ax.figure.colorbar(q, ax=ax, shrink=0.7, pad=0.02)
        bar.set_label("cosine with the expert's action", fontsize=8)
        bar.ax.tick_params(labelsize=7)
    _grid_axes(ax, field.goal)
    if title is not None:
        ax.set_title(title, fontsize=9)
    return ax


def plot_expert_coverage(dataset: ExpertDataset, ax: Axes | None = None, *, title: str | None = None) -> Axes:
    """Fig. 5, panel 1: how many expert states fall in each cell (log shading, numbers)
    and the expert's mean action there (arrows); empty cells stay white."""
    ax = _new_axes(ax)
    counts, mean = mean_actions_per_cell(dataset)
    shade = np.where(counts > 0, np.log10(np.maximum(counts, 1)), np.nan)
    ax.imshow(
        shade,
        cmap="Oranges",
        vmin=-1.5,
        vmax=max(float(np.nanmax(shade)) + 1.0, 1.0),
        extent=(-0.5, GRID_SIZE - 0.5, GRID_SIZE - 0.5, -0.5),
        interpolation="nearest",
        zorder=0,
    )
    ys, xs = np.nonzero(counts)
    for x, y in zip(xs, ys):
        ax.text(x + 0.46, y + 0.46, str(counts[y, x]), ha="right", va="bottom", fontsize=5.5, color="0.15")
    _arrows(ax, np.stack([xs, ys], 1).astype(float), mean[ys, xs], color="black", width=0.008, zorder=3)
    _grid_axes(ax, dataset.meta.goal_pos)
    if title is not None:
        ax.set_title(title, fontsize=9)
    return ax


def plot_direction_roses(
    angles: np.ndarray, regions: np.ndarray, ax: Axes | None = None, *, bins: int = 36, title: str | None = None
) -> Axes:
    """Fig. 5, panel 2: on a polar axes, the histogram of expert action directions
    (fraction of each region's states per bin) for each of ``REGIONS``. Angles are
    drawn clockwise from +x so that "down" (``+y``) is at the bottom, as on the grid."""
    ax = _new_axes(ax, projection="polar")
    ax.set_theta_direction(-1)  # y down: positive angles turn clockwise on the page
    edges = np.linspace(-np.pi, np.pi, bins + 1)
    colours = ("tab:red", "tab:blue", "tab:green", "tab:purple")
    for k, (name, colour) in enumerate(zip(REGIONS, colours)):
        a = angles[regions == k]
        if not len(a):
            continue
        hist, _ = np.histogram(a, bins=edges)
        ax.bar(
            edges[:-1],
            hist / len(a),
            width=np.diff(edges),
            align="edge",
            color=colour,
            alpha=0.55,
            label=f"agent {name} ({len(a)})",
        )
    ax.set_yticklabels([])
    ax.set_xticks(np.radians([0, 90, 180, 270]), ["right", "down", "left", "up"])
    ax.tick_params(labelsize=7)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.06), ncols=2, fontsize=7, frameon=False)
    if title is not None:
        ax.set_title(title, fontsize=9, pad=12)
    return ax


def plot_action_vs_bearing(
    angles: np.ndarray, bearings: np.ndarray, ax: Axes | None = None, *, title: str | None = None
) -> Axes:
    """Fig. 5, panel 3: each expert state as a dot at (bearing to Goal0, action
    direction), in degrees: a sharply peaked conditional distribution puts them all on
    the diagonal."""
    ax = _new_axes(ax)
    ax.scatter(np.degrees(bearings), np.degrees(angles), s=3, alpha=0.25, color="tab:blue", rasterized=True)
    ax.plot([-180, 180], [-180, 180], color="0.4", lw=0.8, ls="--", label="action = bearing")
    ax.set_xlim(-185, 185)
    ax.set_ylim(-185, 185)
    ax.set_xticks(range(-180, 181, 90))
    ax.set_yticks(range(-180, 181, 90))
    ax.set_xlabel("bearing from agent to Goal0 (deg)", fontsize=8)
    ax.set_ylabel("expert action direction (deg)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=7, loc="upper left")
    if title is not None:
        ax.set_title(title, fontsize=9)
    return ax


def plot_step_distributions(
    steps: Mapping[str, np.ndarray],
    ax: Axes | None = None,
    *,
    paper: Mapping[str, tuple[float, float]] | None = None,
    cap: int = 300,
    title: str | None = None,
) -> Axes:
    """Violins of steps per episode for each policy (in ``steps``' order), our mean +-
    std as a black bar and, where ``paper`` has the policy, the paper's mean +- std as a
    red bar beside it; a dashed line at the episode cap."""
    ax = _new_axes(ax, size=(6.0, 3.6))
    names = list(steps)
    data = [np.asarray(steps[n], np.float64) for n in names]
    pos = np.arange(len(names), dtype=float)
    parts = ax.violinplot(data, positions=pos, widths=0.7, showextrema=False)
    for body in parts["bodies"]:
        body.set_alpha(0.35)
    for p, d in zip(pos, data):
        ax.errorbar(
            p - 0.08,
            d.mean(),
            yerr=d.std(),
            fmt="o",
            color="black",
            ms=4,
            capsize=3,
            label="ours: mean \u00b1 std" if p == 0 else None,
        )
    shown = False
    for p, n in zip(pos, names):
        if paper is not None and n in paper:
            m, s = paper[n]
            ax.errorbar(
                p + 0.08,
                m,
                yerr=s,
                fmt="s",
                color="tab:red",
                ms=4,
                capsize=3,
                label=None if shown else "paper: mean \u00b1 std",
            )
            shown = True
    ax.axhline(cap, color="0.5", ls="--", lw=0.8)
    ax.text(pos[-1] + 0.45, cap, f"cap {cap}", fontsize=7, va="bottom", ha="right", color="0.4")
    ax.set_xticks(pos, names)
    ax.set_ylabel("steps per episode", fontsize=9)
    ax.set_ylim(-20, cap + 180)
    ax.legend(fontsize=7, loc="upper left", ncols=2)
    if title is not None:
        ax.set_title(title, fontsize=10)
    return ax


def moving_average(y: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean of the last ``window`` finite values at each index (NaN before any)."""
    y = np.asarray(y, np.float64)
    ok = np.isfinite(y)
    csum = np.concatenate([[0.0], np.cumsum(np.where(ok, y, 0.0))])
    cnt = np.concatenate([[0], np.cumsum(ok)])
    lo = np.maximum(np.arange(len(y)) + 1 - window, 0)
    n = cnt[1:] - cnt[lo]
    return np.where(n > 0, (csum[1:] - csum[lo]) / np.maximum(n, 1), np.nan)


def plot_gail_history(
    rows: Sequence[Mapping[str, float | None]], axes: Sequence[Axes] | None = None, *, window: int = 10
) -> list[Axes]:
    """Three panels over GAIL iterations, each value faint with its ``window``-iteration
    moving average on top: rollout episodes that reached Goal0 (``episodes *
    success_rate``), the mean length of the episodes that ended (both count only the
    episodes that ended inside an iteration's rollout), and the critic's accuracy
    (``disc_acc``) with its gap (``disc_gap``, right axis)."""
    if axes is None:
        _, new = plt.subplots(1, 3, figsize=(11, 2.8), layout="constrained")
        axes = list(new)

    def col(key: str) -> np.ndarray:
        return np.array([np.nan if r.get(key) is None else r[key] for r in rows], float)

    def draw(ax: Axes, y: np.ndarray, colour: str, label: str) -> None:
        ax.plot(it, y, color=colour, lw=0.6, alpha=0.35, marker=".", ms=2)
        ax.plot(it, moving_average(y, window), color=colour, lw=1.6, label=label)

    it = col("iteration")
    draw(axes[0], np.nan_to_num(col("episodes") * col("success_rate")), "tab:blue", "reached")
    axes[0].set_ylabel("episodes reaching Goal0", fontsize=8)
    draw(axes[1], col("mean_length"), "tab:blue", "length")
    axes[1].set_ylabel("mean length of ended episodes", fontsize=8)
    draw(axes[2], col("disc_acc"), "tab:blue", "critic accuracy")
    axes[2].set_ylim(0.0, 1.05)
    twin = axes[2].twinx()
    draw(twin, col("disc_gap"), "tab:orange", "critic gap (right)")
    twin.tick_params(labelsize=7)
    axes[2].legend(handles=axes[2].lines[1::2] + twin.lines[1::2], fontsize=7, loc="lower right")
    for ax in axes:
        ax.set_xlabel("GAIL iteration", fontsize=8)
        ax.tick_params(labelsize=7)
    return list(axes)
