"""Notebook 06's plots: the expected number of bars, error bars only where there are
two or more seeds, the reference lines, and a deterministic saved PNG."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.container import BarContainer, ErrorbarContainer  # noqa: E402

from visgail.plots.beyond import OKABE_ITO, plot_ci_bars, plot_per_game, plot_probe_r2, plot_rounds  # noqa: E402
from visgail.plots.frames import save_figure  # noqa: E402
from visgail.studies.stats import ci_table  # noqa: E402


def _bars(ax):
    return [p for c in ax.containers if isinstance(c, BarContainer) for p in c.patches]


def _errorbars(ax):
    return [c for c in ax.containers if isinstance(c, ErrorbarContainer)]


def test_ci_bars_from_values_and_from_a_table(tmp_path):
    values = {"BC": [7.9, 8.4, 7.1, 9.0, 8.0], "DAgger": [6.9, 7.0, 6.6, 7.2, 6.8], "GAIL": [170, 150, 190, 160, 180]}
    fig = plot_ci_bars(
        values,
        "mean_steps",
        reference_lines={"expert": 6.49, "uniform random": 190.0},
        title="Game 1",
        ylabel="steps to goal",
    )
    ax = fig.axes[0]
    bars = _bars(ax)
    assert len(bars) == 3
    np.testing.assert_allclose([b.get_height() for b in bars], [np.mean(v) for v in values.values()])
    assert len(_errorbars(ax)) == 1 and len(ax.collections) >= 3  # one error-bar set, seed dots per bar
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["expert", "uniform random"]
    assert ax.get_ylabel() == "steps to goal" and ax.get_title() == "Game 1"
    assert matplotlib.colors.to_hex(bars[0].get_facecolor()) == OKABE_ITO[0].lower()
    table = ci_table(values, metric="mean_steps")
    again = plot_ci_bars(table, "mean_steps", order=["GAIL", "BC", "DAgger"]).axes[0]
    assert [b.get_height() for b in _bars(again)] == pytest.approx([170.0, 8.08, 6.9])
    a, b = save_figure(fig, tmp_path / "a.png"), save_figure(fig, tmp_path / "b.png")
    assert a.read_bytes() == b.read_bytes()
    plt.close("all")


def test_per_game_bars_and_the_95_percent_line():
    rows = [
        {"variant": v, "game": g, "seed": s, "success_rate": min(1.0, 0.5 + 0.04 * g + 0.01 * s)}
        for v in ("BC", "DAgger")
        for g in range(1, 12)
        for s in range(5)
    ]
    ax = plot_per_game(rows, title="success per game").axes[0]
    bars = _bars(ax)
    assert len(bars) == 22
    assert bars[0].get_height() == pytest.approx(100 * (0.54 + 0.02))  # game 1, BC, in %
    assert any(np.allclose(line.get_ydata(), 95.0) for line in ax.get_lines())
    assert [t.get_text() for t in ax.get_xticklabels()] == [str(g) for g in range(1, 12)]
    assert ax.get_ylabel() == "success rate (%)" and ax.get_xlabel() == "game"
    single = plot_per_game([r for r in rows if r["variant"] == "BC" and r["seed"] == 0]).axes[0]
    assert len(_bars(single)) == 22 // 2 and not _errorbars(single)  # one seed: no interval
    plt.close("all")


def test_probe_bars_encoder_by_target():
    rows = [
        {"seed": s, "encoder": e, "r2_agent": a + 0.01 * s, "r2_goal": g}
        for s in range(3)
        for e, a, g in (("CNN, BC", 0.93, 0.99), ("pixels", 0.97, 0.97), ("noise", -3.0, 0.0))
    ]
    ax = plot_probe_r2(rows, title="probe").axes[0]
    bars = _bars(ax)
    assert len(bars) == 6
    heights = sorted(round(b.get_height(), 3) for b in bars)
    assert heights[0] == pytest.approx(-2.99)
    assert ax.get_ylim()[0] == -0.5  # the noise bar is cut at the floor and labelled
    assert any(t.get_text() == "-3.0" for t in ax.texts)
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["agent (x, y)", "Goal0 (x, y)"]
    plt.close("all")


def test_rounds_mean_line_and_band():
    rows = [
        {"variant": v, "seed": s, "round": r, "success_rate": (0.2 if v == "DAgger" else 0.1) * r + 0.02 * s}
        for v in ("DAgger", "BC + data")
        for s in range(5)
        for r in range(5)
    ]
    rows.append({"variant": "DAgger", "seed": 9, "round": 2, "success_rate": None})
    ax = plot_rounds(
        rows, "success_rate", xlabel="DAgger round", ylabel="success rate", reference_lines={"expert": 1.0}
    ).axes[0]
    lines = [line for line in ax.get_lines() if line.get_label() in ("DAgger", "BC + data")]
    assert len(lines) == 2
    np.testing.assert_allclose(lines[0].get_ydata(), 0.2 * np.arange(5) + 0.04)
    assert len(ax.collections) == 2  # one band per variant
    assert ax.get_xlabel() == "DAgger round"
    with pytest.raises(KeyError, match="mean_length"):
        plot_rounds(rows, "mean_length")
    plt.close("all")


def test_ci_bars_take_the_colours_given_by_name_and_okabe_ito_for_the_rest():
    from matplotlib.colors import to_rgba

    from visgail.plots.beyond import colour

    values = {"BC start": [0.9, 0.92], "GAIL": [1.0, 0.99], "DAgger": [0.95, 0.97]}
    fig = plot_ci_bars(values, "success", colours={"BC start": "0.75", "GAIL": "#d55e00"})
    faces = [b.get_facecolor() for b in _bars(fig.axes[0])]
    assert faces[0] == to_rgba("0.75") and faces[1] == to_rgba("#d55e00")
    assert faces[2] == to_rgba(colour(2))  # not named: the third bar's Okabe-Ito colour, as before
