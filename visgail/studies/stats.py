"""Confidence intervals over seeds, and tidy tables of them (issue 5, notebook 06).

Every experiment of notebook 06 runs for several seeds and reports, per variant, the
mean of a metric over seeds with a 95% confidence interval. The interval is the
*percentile bootstrap of the mean*: resample the ``n`` per-seed values with
replacement ``n_resamples`` times, take each resample's mean, and report the
``(1 - confidence) / 2`` and ``(1 + confidence) / 2`` quantiles of those means (Efron &
Tibshirani 1993, ch. 13; rliable's ``get_interval_estimates`` does the same over runs).
``scipy.stats.bootstrap(..., method="percentile")`` computes it when scipy is installed
(it is, in this project's environment); otherwise the same computation runs in numpy
(``BACKEND`` says which). The two use different random streams, so their bounds agree
only to Monte-Carlo error.

Caveat, stated where the numbers are used: with 5 seeds the percentile interval is too
narrow (it cannot be wider than the range of the seeds, and its coverage is below the
nominal 95%); read it as "the spread of the seeds' mean", not as a guarantee.

Tables are lists of plain dicts (JSON-ready: str keys, Python floats and lists), one per
variant, so ``json.dumps`` and ``pandas.DataFrame(rows)`` both take them as they are.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

try:
    from scipy import stats as _scipy_stats
except ImportError:  # pragma: no cover - scipy is installed in the project's venv
    _scipy_stats = None

BACKEND: str = "scipy" if _scipy_stats is not None else "numpy"
"""Which implementation ``bootstrap_ci`` uses: ``"scipy"`` (``scipy.stats.bootstrap``,
percentile method) or ``"numpy"`` (the same resampling written out)."""


def _check_values(values: Sequence[float] | np.ndarray, name: str = "values") -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-D sequence of per-seed numbers, got shape {arr.shape}")
    if len(arr) < 2:
        raise ValueError(f"{name} needs at least 2 values (one per seed) for a confidence interval, got {len(arr)}")
    if not np.isfinite(arr).all():
        bad = [float(v) for v in arr[~np.isfinite(arr)]]
        raise ValueError(f"{name} must be finite, got {bad} among {len(arr)} values")
    return arr


def bootstrap_ci(
    values: Sequence[float] | np.ndarray,
    *,
    confidence: float = 0.95,
    n_resamples: int = 10_000,
    seed: int = 0,
) -> dict[str, float | int]:
    """Mean of ``values`` (one number per seed) and its percentile-bootstrap interval.

    Args:
        values: ``(n,)`` finite numbers, ``n >= 2``.
        confidence: the interval's nominal coverage, in ``(0, 1)``.
        n_resamples: bootstrap resamples (each a draw of ``n`` values with replacement).
        seed: seeds the resampling, so the bounds are reproducible.

    Returns ``{"mean", "lo", "hi", "n"}``; ``lo <= mean <= hi`` up to Monte-Carlo error
    (equal when all values are equal).
    """
    arr = _check_values(values)
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    if isinstance(n_resamples, bool) or not isinstance(n_resamples, int) or n_resamples < 1:
        raise ValueError(f"n_resamples must be a positive integer, got {n_resamples!r}")
    mean = float(arr.mean())
    if np.all(arr == arr[0]):  # no spread: every resample has the same mean
        return {"mean": mean, "lo": mean, "hi": mean, "n": len(arr)}
    rng = np.random.default_rng(seed)
    if BACKEND == "scipy":
        res = _scipy_stats.bootstrap(
            (arr,),
            np.mean,
            n_resamples=n_resamples,
            confidence_level=confidence,
            method="percentile",
            vectorized=True,
            rng=rng,
        )
        lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
    else:  # pragma: no cover - exercised only without scipy
        means = arr[rng.integers(0, len(arr), size=(n_resamples, len(arr)))].mean(axis=1)
        lo, hi = (float(q) for q in np.quantile(means, [(1 - confidence) / 2, (1 + confidence) / 2]))
    # the quantiles of resampled means can miss the sample mean by float rounding only
    return {"mean": mean, "lo": min(lo, mean), "hi": max(hi, mean), "n": len(arr)}


def ci_row(values: Sequence[float] | np.ndarray, **ci_options) -> dict:
    """``bootstrap_ci`` plus ``std`` (ddof 1) and the ``values`` themselves (a list)."""
    arr = _check_values(values)
    row = bootstrap_ci(arr, **ci_options)
    row["std"] = float(arr.std(ddof=1))
    row["values"] = [float(v) for v in arr]
    return row


def ci_table(
    per_variant: Mapping[str, Sequence[float]],
    *,
    metric: str = "value",
    confidence: float = 0.95,
    n_resamples: int = 10_000,
    seed: int = 0,
) -> list[dict]:
    """``{variant: [per-seed metric]}`` -> one row per variant, in the mapping's order:
    ``{"variant", "metric", "mean", "lo", "hi", "n", "std", "values"}``. Every variant
    is resampled with the same ``seed``."""
    if not per_variant:
        raise ValueError("per_variant is empty: no variants to summarise")
    rows = []
    for variant, values in per_variant.items():
        try:
            row = ci_row(values, confidence=confidence, n_resamples=n_resamples, seed=seed)
        except ValueError as err:
            raise ValueError(f"variant {variant!r}: {err}") from None
        rows.append({"variant": str(variant), "metric": metric, **row})
    return rows


def summarise(
    rows: Sequence[Mapping],
    by: str | Sequence[str],
    metric: str,
    *,
    confidence: float = 0.95,
    n_resamples: int = 10_000,
    seed: int = 0,
) -> list[dict]:
    """Group tidy per-seed ``rows`` (dicts, e.g. ``{"variant", "seed", "success_rate"}``)
    by the key(s) ``by`` and summarise ``metric`` in each group with ``ci_row``.

    Returns one dict per group, in order of first appearance: the ``by`` keys, then
    ``metric``, ``mean``, ``lo``, ``hi``, ``n``, ``std``, ``values``. Rows whose
    ``metric`` is None (not measured) are skipped; a group left with fewer than 2
    values raises ``ValueError`` naming the group."""
    keys = (by,) if isinstance(by, str) else tuple(by)
    if not rows:
        raise ValueError("rows is empty: nothing to summarise")
    groups: dict[tuple, list[float]] = {}
    for r in rows:
        missing = [k for k in (*keys, metric) if k not in r]
        if missing:
            raise KeyError(f"row {dict(r)!r} lacks {missing}; summarise(by={keys}, metric={metric!r})")
        group = groups.setdefault(tuple(r[k] for k in keys), [])
        if r[metric] is not None:
            group.append(float(r[metric]))
    out = []
    for group, values in groups.items():
        try:
            row = ci_row(values, confidence=confidence, n_resamples=n_resamples, seed=seed)
        except ValueError as err:
            raise ValueError(f"group {dict(zip(keys, group))}: {metric}: {err}") from None
        out.append({**dict(zip(keys, group)), "metric": metric, **row})
    return out


def format_ci(row: Mapping, digits: int = 2) -> str:
    """``"6.49 [5.90, 7.10] (n=5)"`` for a row of ``ci_table`` / ``summarise``."""
    fmt = f"{{:.{digits}f}}"
    if any(not math.isfinite(row[k]) for k in ("mean", "lo", "hi")):
        raise ValueError(f"row has non-finite mean or bounds: {row!r}")
    return f"{fmt.format(row['mean'])} [{fmt.format(row['lo'])}, {fmt.format(row['hi'])}] (n={row['n']})"
