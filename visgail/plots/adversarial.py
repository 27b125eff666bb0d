"""Plots for notebook 07 (adversarial imitation at real budgets).

Every function takes results of ``visgail.studies.adversarial.run_adversarial`` (JSON-ready
dicts, one per (variant, seed)) and ``ax=None``, draws on the given axes (or a new figure)
and returns the *Figure*; none writes a file. The x-axis of a budget curve is policy
env-steps; a group of seeds is drawn as its mean with a 95% percentile-bootstrap band
(``visgail.studies.stats``; no band for one seed) and every seed as a thin line.
Colours are the Okabe-Ito palette (``visgail.plots.beyond``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from visgail.env.constants import GRID_SIZE
from visgail.plots.beyond import _references, colour
from visgail.plots.training import _new_axes
from visgail.studies.stats import bootstrap_ci

CURVE_METRICS: dict[str, str] = {
    "success_rate": "success rate",
    "mean": "steps to the goal (capped episodes: 300)",
    "disc_acc": "discriminator accuracy",
    "mean_reward": "mean reward paid per step",
}
"""Metrics a budget curve can show, with their axis labels: the evaluation's ``success_rate``
and ``mean`` steps, and the training window's ``disc_acc`` and ``mean_reward``."""


def curve_values(run: Mapping, metric: str) -> tuple[np.ndarray, np.ndarray]:
    """``(env_steps, values)`` of one run's budget curve; ``metric`` is a ``CURVE_METRICS``
    key (``ValueError`` otherwise). Points without the value are left out."""
    if metric not in CURVE_METRICS:
        raise ValueError(f"unknown metric {metric!r}: choose one of {list(CURVE_METRICS)}")
    xs, ys = [], []
    for point in run["curve"]:
        value = point["eval"][metric] if metric in ("success_rate", "mean") else point[metric]
        if value is not None:
            xs.append(point["env_steps"])
            ys.append(value)
    return np.asarray(xs, np.float64), np.asarray(ys, np.float64)


def plot_budget_curves(
    groups: Mapping[str, Sequence[Mapping]],
    metric: str,
    *,
    reference_lines: Mapping[str, float] | None = None,
    title: str | None = None,
    log_y: bool = False,
    ax: Axes | None = None,
) -> Figure:
    """One line per group (``{label: [runs]}``): ``metric`` against policy env-steps.

    ``reference_lines``: ``{label: value}`` in grey, e.g. the BC start's and the expert's
    mean over the same seeds."""
    ax = _new_axes(ax, (5.0, 3.4))
    for i, (label, runs) in enumerate(groups.items()):
        curves = [curve_values(r, metric) for r in runs]
        curves = [c for c in curves if len(c[0])]
        if not curves:
            continue
        n = min(len(c[0]) for c in curves)
        x = curves[0][0][:n]
        ys = np.stack([c[1][:n] for c in curves])
        style = "-" if i < 8 else "--"  # past the 8 palette colours, dashed
        for y in ys:
            ax.plot(x, y, color=colour(i), linewidth=0.6, alpha=0.35, linestyle=style)
        mean = ys.mean(axis=0)
        ax.plot(
            x, mean, color=colour(i), linewidth=1.8, linestyle=style, label=f"{label} (n={len(ys)})", marker="o",
            markersize=3,
        )  # fmt: skip
        if len(ys) > 1:
            bands = [bootstrap_ci(ys[:, j], n_resamples=2000) for j in range(n)]
            ax.fill_between(x, [b["lo"] for b in bands], [b["hi"] for b in bands], color=colour(i), alpha=0.18, lw=0)
    _references(ax, reference_lines)
    if log_y:
        ax.set_yscale("log")
    ax.set_xlabel("policy env-steps")
    ax.set_ylabel(CURVE_METRICS[metric])
    ax.grid(color="0.92", zorder=0)
    ax.legend(fontsize=7, loc="best")
    if title:
        ax.set_title(title, fontsize=9)
    return ax.figure


def plot_reward_field(
    field: Mapping,
    *,
    visited: np.ndarray | None = None,
    title: str | None = None,
    ax: Axes | None = None,
) -> Figure:
    """The learned reward over the grid of one layout (``reward_field``'s dict), as a heat map
    per cell; Goal0 as a star; cells in ``visited`` (``(H, W)`` counts, e.g.
    ``visgail.studies.action_field.visited_cells`` of the demonstrations) marked with a dot
    where the expert went."""
    ax = _new_axes(ax, (3.6, 3.2))
    grid = np.full((GRID_SIZE, GRID_SIZE), np.nan)
    for (x, y), r in zip(field["cells"], field["reward"]):
        grid[y, x] = r
    image = ax.imshow(grid, cmap="viridis", origin="upper")
    ax.figure.colorbar(image, ax=ax, fraction=0.046, pad=0.04, label=f"reward ({field['reward_kind']})")
    if visited is not None:
        ys, xs = np.nonzero(np.asarray(visited) > 0)
        ax.scatter(xs, ys, s=4, color="white", edgecolors="none", label="expert visited")
    if field.get("goal") is not None:
        gx, gy = field["goal"]
        ax.scatter([gx], [gy], marker="*", s=140, color=colour(5), edgecolors="black", label="Goal0")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.legend(fontsize=6, loc="upper right", framealpha=0.7)
    if title:
        ax.set_title(title, fontsize=9)
    return ax.figure


def plot_reward_vs_success(
    groups: Mapping[str, Sequence[Mapping]], *, title: str | None = None, ax: Axes | None = None
) -> Figure:
    """Exploitation check: each run's path through (mean reward paid, success) over its
    budget curve, an arrow from its first point to its last. A path that goes right (more
    reward) and down (less success) is a policy exploiting its discriminator."""
    ax = _new_axes(ax, (4.6, 3.4))
    for i, (label, runs) in enumerate(groups.items()):
        for k, run in enumerate(runs):
            _, reward = curve_values(run, "mean_reward")
            _, success = curve_values(run, "success_rate")
            n = min(len(reward), len(success))
            if n == 0:
                continue
            ax.plot(reward[:n], success[:n], color=colour(i), linewidth=0.8, alpha=0.7, label=label if k == 0 else None)
            if n > 1:
                ax.annotate(
                    "",
                    xy=(reward[n - 1], success[n - 1]),
                    xytext=(reward[n - 2], success[n - 2]),
                    arrowprops={"arrowstyle": "->", "color": colour(i), "lw": 0.8},
                )
    ax.set_xlabel(CURVE_METRICS["mean_reward"])
    ax.set_ylabel(CURVE_METRICS["success_rate"])
    ax.grid(color="0.92", zorder=0)
    ax.legend(fontsize=7, loc="best")
    if title:
        ax.set_title(title, fontsize=9)
    return ax.figure
