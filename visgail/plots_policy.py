"""What a policy does over the grid (Section 4.2, Figs. 5-7), and step-count plots.

Data helpers (numpy only; no files, no plotting):

- ``expert_field(field)``: the noiseless heading expert's action in every cell of an
  ``ActionField``'s layout (``visgail.analysis``), the reference arrows of Figs. 6-7.
- ``field_cosines(field)``: per cell, the cosine between the policy's and the expert's
  action (NaN where either is the zero vector, e.g. on Goal0 itself).
- ``agreement(cosines, visited)``: those cosines summarised on the cells the expert's
  data visits and on the others: Section 4.2's test of generalisation;
  ``field_agreement`` pools it over several layouts.
- ``expert_directions(dataset)``: per expert state, the action's direction and the
  bearing from the agent to Goal0 (angles in radians, ``y`` down as everywhere).

Plot functions take data and ``ax=None``, draw on the axes they were given (or on a new
figure) and return them; they never write files or touch ``rcParams``.

Coordinates: cells ``(x, y)`` with ``y`` growing downwards; arrays by cell are
``[y, x]``. Quiver axes are drawn with ``y`` inverted so that the picture matches the
rendered frames (``dy > 0`` points down the page).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import LinearSegmentedColormap

from visgail.analysis import ActionField, action_field, visited_cells
from visgail.constants import GRID_SIZE
from visgail.datasets import ExpertDataset
from visgail.expert import heading_actions
from visgail.world import cell_of

ARROW_CELLS: float = 0.42
"""Drawn length, in cells, of a unit action (so neighbouring arrows do not touch)."""
TOWARD_45: float = float(np.cos(np.pi / 4))
"""Cosine threshold for "within 45 degrees of the expert's action"."""
REGIONS: tuple[str, ...] = ("left of goal", "right of goal", "above goal", "below goal")
"""The four quadrants (by the larger axis of agent - goal) used for Fig. 5's roses."""


# -- data ------------------------------------------------------------------------------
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
    ``(10, 10)`` ``visited`` array (``visgail.analysis.visited_cells``, indexed ``[y, x]``)."""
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
    """``agreement`` of ``policy``'s action fields (``visgail.analysis.action_field``)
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
    ax.quiver(xy[:, 0], xy[:, 1], uv[:, 0] * ARROW_CELLS, uv[:, 1] * ARROW_CELLS,
              angles="xy", scale_units="xy", scale=1.0, **kw)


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
        ax.imshow(shade, cmap="Oranges", vmin=0, vmax=4, extent=(-0.5, GRID_SIZE - 0.5, GRID_SIZE - 0.5, -0.5),
                  interpolation="nearest", zorder=0)
    for obj, x, y in field.world.layouts[0].objects:
        if (x, y) != field.goal:
            ax.add_patch(plt.Rectangle((x - 0.4, y - 0.4), 0.8, 0.8, fill=False, ec="0.4", lw=1.0, ls="--", zorder=1))
    if show_expert:
        _arrows(ax, field.cells, expert_field(field), color="0.55", width=0.003, headwidth=4, headlength=4,
                zorder=2)
    cos = field_cosines(field)
    q = ax.quiver(field.cells[:, 0], field.cells[:, 1], field.actions[:, 0] * ARROW_CELLS,
                  field.actions[:, 1] * ARROW_CELLS, np.where(np.isfinite(cos), cos, 0.0), cmap=AGREEMENT_CMAP,
                  clim=(-1, 1), angles="xy", scale_units="xy", scale=1.0, width=0.008, zorder=3)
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
    ax.imshow(shade, cmap="Oranges", vmin=-1.5, vmax=max(float(np.nanmax(shade)) + 1.0, 1.0),
              extent=(-0.5, GRID_SIZE - 0.5, GRID_SIZE - 0.5, -0.5), interpolation="nearest", zorder=0)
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
        ax.bar(edges[:-1], hist / len(a), width=np.diff(edges), align="edge", color=colour, alpha=0.55,
               label=f"agent {name} ({len(a)})")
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
        ax.errorbar(p - 0.08, d.mean(), yerr=d.std(), fmt="o", color="black", ms=4, capsize=3,
                    label="ours: mean \u00b1 std" if p == 0 else None)
    shown = False
    for p, n in zip(pos, names):
        if paper is not None and n in paper:
            m, s = paper[n]
            ax.errorbar(p + 0.08, m, yerr=s, fmt="s", color="tab:red", ms=4, capsize=3,
                        label=None if shown else "paper: mean \u00b1 std")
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
