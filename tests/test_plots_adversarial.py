"""visgail.plots.adversarial on small hand-made runs: budget curves with seed bands and
reference lines, the reward field heat map and the reward-against-success paths."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest

from visgail.plots.adversarial import curve_values, plot_budget_curves, plot_reward_field, plot_reward_vs_success


def fake_run(seed: int, success: list[float]) -> dict:
    curve = [
        {
            "iteration": i + 1,
            "env_steps": 2048 * (i + 1),
            "eval": {"success_rate": s, "mean": 300 * (1 - s) + 6, "n": 100},
            "disc_acc": 0.5 + 0.1 * i,
            "mean_reward": -0.7 - 0.1 * i * seed,
        }
        for i, s in enumerate(success)
    ]
    return {"seed": seed, "curve": curve}


def test_curve_values_reads_eval_and_training_metrics():
    run = fake_run(1, [0.5, 0.9])
    x, y = curve_values(run, "success_rate")
    assert x.tolist() == [2048, 4096] and y.tolist() == [0.5, 0.9]
    assert curve_values(run, "disc_acc")[1] == pytest.approx([0.5, 0.6])
    with pytest.raises(ValueError, match="unknown metric 'acc': choose one of"):
        curve_values(run, "acc")


def test_budget_curves_draw_a_mean_line_per_group_with_a_band_and_references():
    runs = [fake_run(0, [0.5, 0.9, 1.0]), fake_run(1, [0.7, 0.8, 1.0])]
    fig = plot_budget_curves({"log D": runs, "one seed": runs[:1]}, "success_rate", reference_lines={"expert": 1.0})
    ax = fig.axes[0]
    means = [line for line in ax.get_lines() if line.get_label().startswith("log D")]
    assert len(means) == 1 and means[0].get_ydata().tolist() == pytest.approx([0.6, 0.85, 1.0])
    assert len(ax.collections) == 1  # a band for the two-seed group only
    assert "expert" in [t.get_text() for t in ax.get_legend().get_texts()]
    plt.close(fig)


def test_reward_field_puts_each_cell_where_it_belongs():
    cells = [[x, y] for y in range(10) for x in range(10)]
    field = {"cells": cells, "reward": [float(x - y) for x, y in cells], "goal": [3, 4], "reward_kind": "log_d"}
    visited = np.zeros((10, 10), np.int64)
    visited[4, 3] = 2
    fig = plot_reward_field(field, visited=visited)
    grid = fig.axes[0].get_images()[0].get_array()
    assert grid[2, 7] == 5.0 and grid[7, 2] == -5.0  # row y, column x
    plt.close(fig)


def test_reward_vs_success_draws_one_path_per_run():
    fig = plot_reward_vs_success({"a": [fake_run(1, [1.0, 0.5, 0.2]), fake_run(2, [1.0, 1.0, 1.0])]})
    lines = fig.axes[0].get_lines()
    assert len(lines) == 2 and lines[0].get_ydata().tolist() == [1.0, 0.5, 0.2]
    plt.close(fig)
