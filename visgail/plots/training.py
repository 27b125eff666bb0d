"""Training-curve and embedding plots for notebooks 02 and 03 (the paper's Figs. 3 and 4).

``rows`` are the per-iteration metric dicts of ``visgail.learn.gail.train_gail`` (or
``visgail.learn.cartpole.train_cartpole_gail``): ``iteration``, ``disc_acc`` /
``disc_acc_expert`` / ``disc_acc_policy``, ``disc_loss``, ``episodes``, ``mean_length``,
``success_rate``, ... ; a missing value (no episode ended in that iteration) is None and
is drawn as a gap.

Accuracy is the discriminator's on its own training minibatches, averaged over the
iteration's steps (``visgail.learn.adversarial``: GAN, logit > 0 means "expert"; WGAN, above
the midpoint of the two batch means). Loss is what the discriminator minimises: for the
WGAN critic ``mean f(policy) - mean f(expert)`` (more negative = better separated), for
the GAN the binary cross-entropy (log 2 ~ 0.69 at chance).

Each function takes data and ``ax=None``, returns the Axes it drew on, and never writes
a file or touches ``rcParams`` (save with ``visgail.plots.frames.save_figure``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from visgail.studies.embeddings import GROUP_NAMES

GROUP_COLOURS: tuple[str, str] = ("tab:green", "tab:purple")
"""Expert and policy colours (the paper's Fig. 2: green expert, purple generator paths)."""


def _new_axes(ax: Axes | None, size: tuple[float, float] = (4.5, 3.2)) -> Axes:
    if ax is not None:
        return ax
    _, ax = plt.subplots(figsize=size, layout="constrained")
    return ax


def metric_series(rows: Sequence[Mapping], key: str) -> tuple[np.ndarray, np.ndarray]:
    """``(iterations, values)``, both ``(len(rows),)`` float64, of metric ``key``; None
    becomes NaN. Raises ``KeyError`` naming the metric if no row has it."""
    if not rows:
        raise ValueError("rows is empty: no iterations to plot")
    if not any(key in r for r in rows):
        raise KeyError(f"no row has the metric {key!r}; the rows have {sorted(rows[0])}")
    it = np.array([r.get("iteration", i) for i, r in enumerate(rows)], dtype=np.float64)
    val = np.array([np.nan if r.get(key) is None else r[key] for r in rows], dtype=np.float64)
    return it, val


def goals_per_layout(rows: Sequence[Mapping], num_envs: int) -> tuple[np.ndarray, np.ndarray]:
    """``(iterations, goals)``: successful episodes per layout in each iteration's
    rollout, ``episodes * success_rate / num_envs`` (0 where no episode ended). With a
    rollout window shorter than the episode cap every finished episode is a success, so
    this is the rollout's success throughput."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
        raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
    it, episodes = metric_series(rows, "episodes")
    _, rate = metric_series(rows, "success_rate")
    return it, np.where(episodes > 0, episodes * np.nan_to_num(rate), 0.0) / num_envs


def plot_disc_accuracy(rows: Sequence[Mapping], ax: Axes | None = None, *, title: str | None = None) -> Axes:
    """Overall, expert and policy accuracy per iteration, with chance (0.5) dashed."""
    ax = _new_axes(ax)
    styles = (
        ("disc_acc", "overall", "black", 1.6),
        ("disc_acc_expert", "on expert pairs", GROUP_COLOURS[0], 1.0),
        ("disc_acc_policy", "on policy pairs", GROUP_COLOURS[1], 1.0),
    )
    for key, label, colour, width in styles:
        it, val = metric_series(rows, key)
        ax.plot(it, val, color=colour, linewidth=width, label=label)
    ax.axhline(0.5, color="0.5", linestyle="--", linewidth=0.8, label="chance")
    ax.set_ylim(-0.02, 1.05)
    ax.set_xlabel("iteration")
    ax.set_ylabel("discriminator accuracy")
    ax.legend(fontsize=7, loc="lower right")
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def plot_disc_loss(
    rows: Sequence[Mapping], ax: Axes | None = None, *, title: str | None = None, ylabel: str = "discriminator loss"
) -> Axes:
    """The discriminator's loss per iteration (its sign convention in the module docstring)."""
    ax = _new_axes(ax)
    it, val = metric_series(rows, "disc_loss")
    ax.plot(it, val, color="tab:red", linewidth=1.4)
    ax.set_xlabel("iteration")
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean of the last ``window`` values at each position (fewer at the start),
    skipping NaNs; NaN where a window holds no number. ``(T,)`` float64 in and out."""
    if isinstance(window, bool) or not isinstance(window, int) or window < 1:
        raise ValueError(f"window must be a positive integer, got {window!r}")
    v = np.asarray(values, dtype=np.float64)
    ok = ~np.isnan(v)
    sums = np.concatenate([[0.0], np.cumsum(np.where(ok, v, 0.0))])
    counts = np.concatenate([[0], np.cumsum(ok)])
    hi = np.arange(1, len(v) + 1)
    lo = np.maximum(hi - window, 0)
    n = counts[hi] - counts[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, (sums[hi] - sums[lo]) / n, np.nan)


def _plot_series(
    ax: Axes, it: np.ndarray, val: np.ndarray, *, label: str | None, colour: str | None, smooth: int
) -> None:
    """Raw points and line; with ``smooth > 1`` the raw series faint and its
    ``moving_average`` bold (the label goes to the bold line)."""
    if smooth <= 1:
        ax.plot(it, val, marker=".", markersize=3, linewidth=1.0, label=label, color=colour)
        return
    (raw,) = ax.plot(it, val, marker=".", markersize=2, linewidth=0.6, alpha=0.35, color=colour)
    ax.plot(
        it,
        moving_average(val, smooth),
        linewidth=1.8,
        color=raw.get_color(),
        label=f"{label}, mean of {smooth}" if label else f"mean of last {smooth}",
    )


def plot_episode_length(
    rows: Sequence[Mapping],
    ax: Axes | None = None,
    *,
    label: str | None = None,
    title: str | None = None,
    colour: str | None = None,
    smooth: int = 1,
) -> Axes:
    """Mean length of the episodes that ended in each iteration's rollout (gaps where
    none did); ``smooth > 1`` adds a trailing mean over that many iterations."""
    ax = _new_axes(ax)
    it, val = metric_series(rows, "mean_length")
    _plot_series(ax, it, val, label=label, colour=colour, smooth=smooth)
    ax.set_xlabel("iteration")
    ax.set_ylabel("steps per finished episode")
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def plot_goals_per_layout(
    rows: Sequence[Mapping],
    num_envs: int,
    ax: Axes | None = None,
    *,
    label: str | None = None,
    title: str | None = None,
    colour: str | None = None,
    smooth: int = 1,
) -> Axes:
    """``goals_per_layout`` per iteration; ``smooth`` as in ``plot_episode_length``."""
    ax = _new_axes(ax)
    it, val = goals_per_layout(rows, num_envs)
    _plot_series(ax, it, val, label=label, colour=colour, smooth=smooth)
    ax.set_xlabel("iteration")
    ax.set_ylabel("goals reached per layout")
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def plot_embedding_map(
    points: np.ndarray,
    labels: np.ndarray,
    ax: Axes | None = None,
    *,
    title: str | None = None,
    names: Sequence[str] = GROUP_NAMES,
) -> Axes:
    """A 2-D scatter of ``(N, 2)`` points coloured by ``(N,)`` labels 0 (expert) / 1
    (policy); t-SNE axes carry no units, so no ticks."""
    points, labels = np.asarray(points), np.asarray(labels)
    if points.ndim != 2 or points.shape[1] != 2 or labels.shape != (len(points),):
        raise ValueError(f"points must be (N, 2) and labels (N,), got {points.shape} and {labels.shape}")
    ax = _new_axes(ax, (4.0, 4.0))
    for group, (name, colour) in enumerate(zip(names, GROUP_COLOURS)):
        sel = labels == group
        ax.scatter(
            points[sel, 0],
            points[sel, 1],
            s=6,
            alpha=0.6,
            color=colour,
            linewidths=0,
            label=f"{name} ({int(sel.sum())})",
        )
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8, loc="best", markerscale=2.5)
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def plot_steps_comparison(
    ours: Mapping[str, Mapping[str, float]],
    paper: Mapping[str, tuple[float, float]] | None = None,
    ax: Axes | None = None,
    *,
    title: str | None = None,
    cap: float | None = 300.0,
) -> Axes:
    """Bars of mean steps to the goal (error bars: one std) per agent, the paper's value
    beside ours where ``paper`` has the agent.

    ``ours`` maps an agent's name to ``EvalResult.to_dict()`` (``mean``, ``std``,
    ``success_rate``); its success rate is written above the bar. ``paper`` maps names
    to ``(mean, std)``. ``cap``: the episode cap, dashed."""
    if not ours:
        raise ValueError("ours is empty: no agents to compare")
    ax = _new_axes(ax, (5.0, 3.4))
    paper = paper or {}
    names = list(ours)
    x = np.arange(len(names), dtype=np.float64)
    has_paper = any(n in paper for n in names)
    width = 0.38 if has_paper else 0.6
    shift = width / 2 if has_paper else 0.0
    means = [ours[n]["mean"] for n in names]
    stds = [ours[n]["std"] for n in names]
    ax.bar(x - shift, means, width, yerr=stds, capsize=3, color="tab:blue", label="ours")
    for xi, n in zip(x, names):
        ax.text(
            xi - shift,
            ours[n]["mean"] + ours[n]["std"] + 4,
            f"{100 * ours[n]['success_rate']:.0f}%",
            ha="center",
            va="bottom",
            fontsize=7,
        )
    known = [(xi, paper[n]) for xi, n in zip(x, names) if n in paper]
    if known:
        ax.bar(
            [xi + shift for xi, _ in known],
            [m for _, (m, _) in known],
            width,
            yerr=[s for _, (_, s) in known],
            capsize=3,
            color="0.7",
            label="paper",
        )
    if cap is not None:
        ax.axhline(cap, color="0.4", linestyle="--", linewidth=0.8, label=f"cap ({cap:.0f})")
    ax.set_xticks(x, names, fontsize=8)
    ax.set_ylabel("steps to goal (mean ± std)")
    ax.set_ylim(0, (cap or max(means)) * 1.25)
    ax.legend(fontsize=7, loc="upper left")
    if title:
        ax.set_title(title, fontsize=9)
    return ax
