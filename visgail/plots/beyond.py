"""Plots for notebook 06 (beyond the paper): metrics over seeds with 95% intervals.

Every function takes a table and ``ax=None``, draws on the given axes (or a new
figure) and returns the *Figure* (the notebook saves it with
``visgail.plots.frames.save_figure``); none writes a file or touches ``rcParams``.

Tables are lists of dicts, in one of two forms:

- *per-seed rows* (tidy): one dict per (variant, seed[, game | round]) holding the
  metric, e.g. ``{"variant": "BC", "seed": 0, "mean_steps": 7.9}`` or the ``rows`` of
  ``visgail.studies.probes.run_probes``; the plot groups them and summarises each group;
- *summary rows* from ``visgail.studies.stats.ci_table`` / ``summarise`` (they have ``mean``,
  ``lo``, ``hi``, ``values``), drawn as they are.

``plot_ci_bars`` also takes ``{variant: [per-seed values]}``. Bars are the mean over
seeds, error bars the 95% percentile-bootstrap interval of that mean (``visgail.studies.stats``;
omitted for a group of one seed), dots the seeds themselves. Colours are the Okabe-Ito
palette (Okabe & Ito 2008), distinguishable with the common colour-vision deficiencies.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from visgail.plots.frames import wrap
from visgail.plots.training import _new_axes
from visgail.studies.stats import bootstrap_ci

OKABE_ITO: tuple[str, ...] = ("#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00", "#F0E442", "#000000")
"""Okabe-Ito colours (blue, orange, green, purple, sky, vermillion, yellow, black)."""
REFERENCE_STYLES: tuple[str, ...] = ("--", ":", "-.", (0, (5, 1, 1, 1)))
"""Line styles of reference lines, in order (all grey, told apart by style and label)."""
PROBE_TARGET_NAMES: dict[str, str] = {
    "r2_agent": "agent (x, y)",
    "r2_goal": "Goal0 (x, y)",
    "cell_acc_agent": "agent cell",
    "cell_acc_goal": "Goal0 cell",
    "cell_error_agent": "agent (x, y)",
    "cell_error_goal": "Goal0 (x, y)",
}
"""Legend names of ``visgail.studies.probes`` metrics."""


def colour(i: int) -> str:
    """The ``i``-th Okabe-Ito colour (cycling)."""
    return OKABE_ITO[i % len(OKABE_ITO)]


def _summary(values: Sequence[float], *, n_resamples: int = 10_000) -> dict:
    """Mean, bounds and values of one group; no interval for a single value."""
    vals = [float(v) for v in values if v is not None and np.isfinite(v)]
    if not vals:
        return {"mean": np.nan, "lo": np.nan, "hi": np.nan, "n": 0, "values": []}
    if len(vals) == 1:
        return {"mean": vals[0], "lo": vals[0], "hi": vals[0], "n": 1, "values": vals}
    return {**bootstrap_ci(vals, n_resamples=n_resamples), "values": vals}


def _group(rows: Sequence[Mapping], keys: Sequence[str], metric: str, *, n_resamples: int = 10_000) -> list[dict]:
    """Summary rows (``keys`` + ``mean``/``lo``/``hi``/``values``) of per-seed ``rows``,
    or the summary rows themselves (those of ``metric``) when they are summaries."""
    if not rows:
        raise ValueError("the table is empty: nothing to plot")
    if all("mean" in r for r in rows):
        picked = [dict(r) for r in rows if r.get("metric", metric) == metric]
        if not picked:
            raise KeyError(f"no summary row has metric {metric!r}; it has {sorted({r.get('metric') for r in rows})}")
        return picked
    groups: dict[tuple, list] = {}
    for r in rows:
        if metric not in r:
            raise KeyError(f"a row lacks the metric {metric!r}; its keys are {sorted(r)}")
        groups.setdefault(tuple(r.get(k) for k in keys), []).append(r[metric])
    return [{**dict(zip(keys, g)), "metric": metric, **_summary(v, n_resamples=n_resamples)} for g, v in groups.items()]


def _ordered(values: Sequence, order: Sequence | None) -> list:
    seen = list(dict.fromkeys(values))
    if order is None:
        return seen
    missing = [v for v in seen if v not in order]
    return [v for v in order if v in seen] + missing


def _bars(
    ax: Axes,
    x: np.ndarray,
    rows: Sequence[dict],
    width: float,
    colours: Sequence[str],
    *,
    label: str | None = None,
    scale: float = 1.0,
) -> None:
    """Bars at ``x`` (mean), interval error bars where ``n >= 2``, and each seed's dot."""
    means = np.array([r["mean"] for r in rows]) * scale
    lo = np.array([r["lo"] for r in rows]) * scale
    hi = np.array([r["hi"] for r in rows]) * scale
    ax.bar(x, np.nan_to_num(means), width, color=colours, edgecolor="0.2", linewidth=0.5, label=label, zorder=2)
    err = np.array([r.get("n", 0) >= 2 for r in rows])
    if err.any():
        ax.errorbar(
            x[err],
            means[err],
            yerr=[means[err] - lo[err], hi[err] - means[err]],
            fmt="none",
            ecolor="black",
            elinewidth=1.0,
            capsize=3,
            zorder=3,
        )
    for xi, r in zip(x, rows):
        vals = np.asarray(r.get("values", []), dtype=np.float64) * scale
        if len(vals):
            jitter = np.linspace(-0.22, 0.22, len(vals)) * width if len(vals) > 1 else np.zeros(1)
            ax.scatter(xi + jitter, vals, s=9, color="white", edgecolors="black", linewidths=0.6, zorder=4)


def _references(ax: Axes, reference_lines: Mapping[str, float] | None, scale: float = 1.0) -> None:
    for k, (name, value) in enumerate((reference_lines or {}).items()):
        ax.axhline(
            value * scale,
            color="0.35",
            linestyle=REFERENCE_STYLES[k % len(REFERENCE_STYLES)],
            linewidth=1.0,
            label=name,
            zorder=1,
        )


def plot_ci_bars(
    table: Mapping[str, Sequence[float]] | Sequence[Mapping],
    metric: str,
    *,
    reference_lines: Mapping[str, float] | None = None,
    title: str | None = None,
    ylabel: str | None = None,
    label_key: str = "variant",
    order: Sequence[str] | None = None,
    colours: Mapping[str, str] | None = None,
    ax: Axes | None = None,
) -> Figure:
    """One bar per variant: mean of ``metric`` over seeds, 95% interval, seed dots.

    ``table``: ``{variant: [per-seed values]}``, per-seed rows or summary rows keyed by
    ``label_key``. ``reference_lines``: ``{label: value}`` drawn as grey horizontal
    lines (e.g. ``{"expert": 6.49, "uniform random": 190}``). ``ylabel`` should carry
    the unit (default: the metric's name). ``colours``: ``{variant: matplotlib colour}``
    for bars that belong together (e.g. a learner and its start); the others take the
    Okabe-Ito colours in turn."""
    if isinstance(table, Mapping):
        table = [{label_key: k, "seed": i, metric: v} for k, vals in table.items() for i, v in enumerate(vals)]
    rows = _group(table, [label_key], metric)
    names = _ordered([r[label_key] for r in rows], order)
    by_name = {r[label_key]: r for r in rows}
    rows = [by_name[n] for n in names]
    ax = _new_axes(ax, (max(3.2, 0.9 * len(rows) + 1.5), 3.4))
    x = np.arange(len(rows), dtype=np.float64)
    _bars(ax, x, rows, 0.65, [(colours or {}).get(n, colour(i)) for i, n in enumerate(names)])
    _references(ax, reference_lines)
    labels = [wrap(str(n), 14) for n in names]
    tilt = len(labels) > 3 and max(len(t) for t in labels) > 9  # long names side by side would overlap
    ax.set_xticks(
        x, labels, fontsize=8, rotation=30 if tilt else 0, ha="right" if tilt else "center", rotation_mode="anchor"
    )
    ax.set_ylabel(ylabel or metric)
    ax.grid(axis="y", color="0.9", zorder=0)
    if reference_lines:
        ax.legend(fontsize=7, loc="best")
    if title:
        ax.set_title(title, fontsize=9)
    return ax.figure


def plot_per_game(
    per_game_table: Sequence[Mapping],
    *,
    metric: str = "success_rate",
    threshold: float | None = 0.95,
    percent: bool = True,
    title: str | None = None,
    ylabel: str | None = None,
    variant_key: str = "variant",
    ax: Axes | None = None,
) -> Figure:
    """Bars of ``metric`` per game (``"game"`` key, 1..11), grouped by variant when the
    rows have ``variant_key``; 95% intervals and seed dots; ``threshold`` dashed (the
    "solved" line, 95% success). ``percent``: show a rate in ``[0, 1]`` as %."""
    has_variant = any(variant_key in r for r in per_game_table)
    rows = _group(per_game_table, [variant_key, "game"] if has_variant else ["game"], metric)
    games = sorted({int(r["game"]) for r in rows})
    variants = _ordered([r.get(variant_key) for r in rows], None) if has_variant else [None]
    scale = 100.0 if percent else 1.0
    ax = _new_axes(ax, (min(8.0, max(5.0, 0.3 * len(games) * len(variants) + 2.0)), 3.2))
    width = 0.8 / len(variants)
    for v, variant in enumerate(variants):
        mine = {int(r["game"]): r for r in rows if r.get(variant_key) == variant}
        gx = np.array([g for g in games if g in mine], dtype=np.float64)
        x = np.array([games.index(int(g)) for g in gx], dtype=np.float64) + (v - (len(variants) - 1) / 2) * width
        _bars(ax, x, [mine[int(g)] for g in gx], width, [colour(v)] * len(gx), label=variant, scale=scale)
    if threshold is not None:
        ax.axhline(
            threshold * scale,
            color="0.35",
            linestyle="--",
            linewidth=1.0,
            label=f"{threshold * scale:g}{'%' if percent else ''} line",
            zorder=1,
        )
    ax.set_xticks(np.arange(len(games)), [str(g) for g in games])
    ax.set_xlabel("game")
    ax.set_ylabel(ylabel or (f"{metric.replace('_', ' ')} (%)" if percent else metric))
    if percent:
        ax.set_ylim(0, 105)
    ax.grid(axis="y", color="0.9", zorder=0)
    if has_variant or threshold is not None:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    if title:
        ax.set_title(title, fontsize=9)
    return ax.figure


def plot_probe_r2(
    probe_table: Sequence[Mapping],
    *,
    targets: Sequence[str] = ("r2_agent", "r2_goal"),
    encoder_key: str = "encoder",
    order: Sequence[str] | None = None,
    floor: float = -0.5,
    ylabel: str = "probe R² on held-out layouts",
    title: str | None = None,
    ax: Axes | None = None,
) -> Figure:
    """Grouped bars: for each encoder (the ``rows`` of ``run_probes``, any number of
    seeds), the test R^2 of the linear probe for each target (or another metric in
    ``[0, 1]``: ``targets=("cell_acc_agent", "cell_acc_goal"), ylabel="cells read
    exactly (fraction)"``). The y axis starts at 0, or lower if a bar is negative but
    not below ``floor``; a bar below it is cut there and its mean written at the foot."""
    summaries = {t: {r[encoder_key]: r for r in _group(probe_table, [encoder_key], t)} for t in targets}
    names = _ordered([r[encoder_key] for r in probe_table], order)
    ax = _new_axes(ax, (max(5.0, 0.75 * len(names) + 1.5), 3.6))
    width = 0.8 / len(targets)
    base = np.arange(len(names), dtype=np.float64)
    for k, t in enumerate(targets):
        x = base + (k - (len(targets) - 1) / 2) * width
        rows = [summaries[t][n] for n in names]
        _bars(ax, x, rows, width, [colour(k)] * len(rows), label=PROBE_TARGET_NAMES.get(t, t))
        for xi, r in zip(x, rows):
            if r["mean"] < floor:
                ax.text(xi, floor, f"{r['mean']:.1f}", ha="center", va="bottom", fontsize=6, rotation=90)
    ax.axhline(0.0, color="0.35", linewidth=0.8, zorder=1)
    ax.axhline(1.0, color="0.35", linestyle=":", linewidth=0.8, zorder=1)
    lowest = min(min(r["lo"] for r in summaries[t].values()) for t in targets)
    bottom = min(0.0, max(floor, lowest - 0.05))
    ax.set_ylim(bottom, 1.08)
    ax.set_xticks(base, [wrap(str(n), 16) for n in names], fontsize=7, rotation=30, ha="right")
    ax.set_ylabel(ylabel)
    ax.grid(axis="y", color="0.9", zorder=0)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0), title="target", title_fontsize=7)
    if title:
        ax.set_title(title, fontsize=9)
    return ax.figure


def plot_rounds(
    history_table: Sequence[Mapping],
    metric: str,
    *,
    x: str = "round",
    by: str = "variant",
    reference_lines: Mapping[str, float] | None = None,
    xlabel: str | None = None,
    ylabel: str | None = None,
    title: str | None = None,
    n_resamples: int = 2_000,
    ax: Axes | None = None,
) -> Figure:
    """``metric`` against ``x`` (a DAgger round, a GAIL iteration): per variant (rows'
    ``by`` key, if any) the mean over seeds as a line and its 95% interval as a band.
    ``history_table``: per-seed rows ``{by, "seed", x, metric}``; None / NaN values
    are skipped, a point with one seed gets no band."""
    if not history_table:
        raise ValueError("history_table is empty: nothing to plot")
    has_by = any(by in r for r in history_table)
    rows = _group(history_table, [by, x] if has_by else [x], metric, n_resamples=n_resamples)
    variants = _ordered([r.get(by) for r in rows], None) if has_by else [None]
    ax = _new_axes(ax, (4.8, 3.3))
    for v, variant in enumerate(variants):
        mine = sorted((r for r in rows if r.get(by) == variant and r["n"] > 0), key=lambda r: r[x])
        xs = np.array([r[x] for r in mine], dtype=np.float64)
        mean = np.array([r["mean"] for r in mine])
        band = np.array([r["n"] >= 2 for r in mine])
        ax.plot(xs, mean, color=colour(v), linewidth=1.6, marker="o", markersize=3, label=variant)
        ax.fill_between(
            xs,
            [r["lo"] for r in mine],
            [r["hi"] for r in mine],
            where=band,
            color=colour(v),
            alpha=0.25,
            linewidth=0,
            interpolate=True,
        )
    _references(ax, reference_lines)
    if all(float(r[x]).is_integer() for r in rows):
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel(xlabel or x)
    ax.set_ylabel(ylabel or metric)
    ax.grid(color="0.92", zorder=0)
    if has_by or reference_lines:
        ax.legend(fontsize=7, loc="best")
    if title:
        ax.set_title(title, fontsize=9)
    return ax.figure
