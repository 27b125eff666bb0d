"""Bootstrap intervals over seeds: they hold the mean, shrink with more seeds, are
reproducible, cover the true mean about as often as they claim, and name bad input."""

import json

import numpy as np
import pytest

import visgail.studies.stats as stats
from visgail.studies.stats import bootstrap_ci, ci_table, format_ci, summarise


def test_interval_contains_the_mean_and_is_reproducible():
    values = [6.1, 7.4, 5.9, 8.2, 6.6]
    ci = bootstrap_ci(values, seed=3)
    assert ci["n"] == 5 and ci["mean"] == pytest.approx(np.mean(values))
    assert min(values) <= ci["lo"] < ci["mean"] < ci["hi"] <= max(values)
    assert bootstrap_ci(values, seed=3) == ci
    assert bootstrap_ci(values, seed=4) != ci  # the seed drives the resampling


def test_interval_shrinks_with_more_seeds():
    """Same spread, 4x and 16x the seeds (the sample repeated): the interval of a mean
    narrows like 1 / sqrt(n), to about a half and a quarter."""
    values = np.random.default_rng(0).normal(10.0, 2.0, size=8)
    widths = [(lambda c: c["hi"] - c["lo"])(bootstrap_ci(np.tile(values, k), n_resamples=4000)) for k in (1, 4, 16)]
    assert widths[0] > widths[1] > widths[2] > 0
    assert 0.4 < widths[1] / widths[0] < 0.6 and 0.4 < widths[2] / widths[1] < 0.6


def test_interval_covers_the_true_mean_about_as_often_as_claimed():
    rng = np.random.default_rng(1)
    hits = [
        (lambda c: c["lo"] <= 0.0 <= c["hi"])(bootstrap_ci(rng.normal(0.0, 1.0, 30), n_resamples=1000, seed=i))
        for i in range(200)
    ]
    # percentile intervals undercover a little at small n; nominal 0.95
    assert 0.88 <= np.mean(hits) <= 0.99


def test_wider_confidence_gives_a_wider_interval_and_no_spread_gives_a_point():
    values = [1.0, 2.0, 4.0, 3.0, 2.5, 3.5]
    c80, c99 = bootstrap_ci(values, confidence=0.8), bootstrap_ci(values, confidence=0.99)
    assert c99["lo"] < c80["lo"] and c99["hi"] > c80["hi"]
    assert bootstrap_ci([2.0, 2.0, 2.0]) == {"mean": 2.0, "lo": 2.0, "hi": 2.0, "n": 3}


def test_numpy_fallback_agrees_with_scipy(monkeypatch):
    values = np.random.default_rng(2).exponential(3.0, 12)
    via_scipy = bootstrap_ci(values, n_resamples=20_000)
    monkeypatch.setattr(stats, "BACKEND", "numpy")
    via_numpy = bootstrap_ci(values, n_resamples=20_000)
    assert stats.BACKEND == "numpy" and via_numpy["mean"] == via_scipy["mean"]
    width = via_scipy["hi"] - via_scipy["lo"]
    assert abs(via_numpy["lo"] - via_scipy["lo"]) < 0.05 * width
    assert abs(via_numpy["hi"] - via_scipy["hi"]) < 0.05 * width


@pytest.mark.parametrize(
    ("values", "match"),
    [
        ([1.0], "at least 2"),
        ([], "at least 2"),
        ([1.0, float("nan")], "finite"),
        ([1.0, np.inf], "finite"),
        ([[1.0, 2.0]], "1-D"),
    ],
)
def test_bad_values_are_named(values, match):
    with pytest.raises(ValueError, match=f"values.*{match}|{match}.*values"):
        bootstrap_ci(values)


def test_bad_options_are_named():
    with pytest.raises(ValueError, match="confidence"):
        bootstrap_ci([1.0, 2.0], confidence=95)
    with pytest.raises(ValueError, match="n_resamples"):
        bootstrap_ci([1.0, 2.0], n_resamples=0)


def test_ci_table_is_tidy_and_json_ready():
    rows = ci_table({"BC": [7.9, 8.4, 7.1], "GAIL": [150.0, 170.0, 190.0]}, metric="mean_steps")
    assert [r["variant"] for r in rows] == ["BC", "GAIL"]
    assert rows[1]["metric"] == "mean_steps" and rows[1]["values"] == [150.0, 170.0, 190.0]
    assert rows[1]["std"] == pytest.approx(20.0)
    assert json.loads(json.dumps(rows)) == rows
    assert format_ci(rows[1], 1).startswith("170.0 [") and format_ci(rows[1]).endswith("(n=3)")
    with pytest.raises(ValueError, match="variant 'one'.*at least 2"):
        ci_table({"one": [1.0]})


def test_summarise_groups_per_seed_rows():
    rows = [
        {"variant": v, "game": g, "seed": s, "success_rate": 0.1 * s + g}
        for v in ("a", "b")
        for g in (1, 2)
        for s in range(4)
    ]
    rows.append({"variant": "a", "game": 1, "seed": 9, "success_rate": None})  # not measured: skipped
    out = summarise(rows, ("variant", "game"), "success_rate")
    assert [(r["variant"], r["game"], r["n"]) for r in out] == [("a", 1, 4), ("a", 2, 4), ("b", 1, 4), ("b", 2, 4)]
    assert out[1]["mean"] == pytest.approx(2.15)
    with pytest.raises(KeyError, match="steps"):
        summarise(rows, "variant", "steps")
