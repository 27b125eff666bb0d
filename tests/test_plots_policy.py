"""visgail.plots.policy: the numbers behind Figs. 5-7 on cases checkable by hand, and
plot functions that draw what they say without touching global state."""

from __future__ import annotations

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest

from visgail.env.datasets import generate_dataset
from visgail.plots.policy import (
    moving_average,
    plot_action_field,
    plot_action_vs_bearing,
    plot_direction_roses,
    plot_expert_coverage,
    plot_gail_history,
    plot_step_distributions,
)
from visgail.studies.action_field import (
    REGIONS,
    action_field,
    agreement,
    angle_gap,
    cosines,
    expert_directions,
    expert_field,
    field_agreement,
    field_cosines,
    mean_actions_per_cell,
    region_of,
    visited_mask,
)


def toward_goal(obs):
    """Reads the many-hot state: a unit step from the agent to Goal0 (the expert, noiseless)."""
    agent = np.argwhere(obs[..., 0])[:, [2, 1]]
    goal = np.argwhere(obs[..., 1])[:, [2, 1]]
    d = (goal - agent).astype(float)
    return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1.0)


def away_from_goal(obs):
    return -toward_goal(obs)


@pytest.fixture(scope="module")
def field():
    return action_field(toward_goal, 1, obs_type="manyhot", continuous=True, seed=0)


@pytest.fixture(scope="module")
def demos():
    return generate_dataset(
        1, 40, obs_type="manyhot", action_type="continuous", seed=0, goal_pos=(5, 5), spawn_radius=3, noise_std=0.0
    )


def test_expert_field_points_at_the_goal_with_unit_steps(field):
    e = expert_field(field)
    cells = [tuple(c) for c in field.cells]
    assert np.allclose(e[cells.index((5, 5))], 0.0)
    np.testing.assert_allclose(e[cells.index((2, 5))], [1.0, 0.0])  # left of the goal: step right
    np.testing.assert_allclose(e[cells.index((5, 9))], [0.0, -1.0])  # below (y down): step up
    np.testing.assert_allclose(e[cells.index((4, 4))], [np.sqrt(0.5), np.sqrt(0.5)])
    assert (np.linalg.norm(e, axis=1) <= 1.0 + 1e-6).all()  # float32 actions


def test_cosines_by_hand():
    a = np.array([[1.0, 0.0], [0.0, 2.0], [1.0, 1.0], [0.0, 0.0]])
    b = np.array([[3.0, 0.0], [0.0, -1.0], [1.0, 0.0], [1.0, 0.0]])
    np.testing.assert_allclose(cosines(a, b)[:3], [1.0, -1.0, np.sqrt(0.5)])
    assert np.isnan(cosines(a, b)[3])
    with pytest.raises(ValueError, match="two"):
        cosines(a, b[:2])


def test_field_cosines_are_one_for_the_expert_and_nan_on_the_goal(field):
    cos = field_cosines(field)
    goal = [tuple(c) for c in field.cells].index((5, 5))
    assert np.isnan(cos[goal]) and np.isfinite(np.delete(cos, goal)).all()
    np.testing.assert_allclose(np.delete(cos, goal), 1.0)


def test_visited_mask_reads_arrays_as_y_x(field):
    visited = np.zeros((10, 10), int)
    visited[7, 2] = 3  # row y = 7, column x = 2
    mask = visited_mask(field, visited)
    assert mask.sum() == 1 and tuple(field.cells[mask][0]) == (2, 7)
    with pytest.raises(ValueError, match="visited"):
        visited_mask(field, np.zeros((9, 10)))


def test_agreement_by_hand():
    cos = np.array([1.0, 0.5, -1.0, np.nan, 0.9, -0.2])
    vis = np.array([True, True, True, True, False, False])
    out = agreement(cos, vis)
    assert out["visited"] == pytest.approx(
        {"mean_cos": 0.5 / 3, "frac_toward": 2 / 3, "frac_within_45": 1 / 3, "n_cells": 3}
    )
    assert out["unvisited"] == pytest.approx(
        {"mean_cos": 0.35, "frac_toward": 0.5, "frac_within_45": 0.5, "n_cells": 2}
    )
    with pytest.raises(ValueError, match="one shape"):
        agreement(cos, vis[:3])


def test_field_agreement_separates_a_good_policy_from_a_bad_one(demos):
    from visgail.studies.action_field import visited_cells

    visited = visited_cells(demos)
    good = field_agreement(toward_goal, visited, [0, 1], obs_type="manyhot")
    bad = field_agreement(away_from_goal, visited, [0, 1], obs_type="manyhot")
    for part in ("visited", "unvisited"):
        assert good[part]["mean_cos"] == pytest.approx(1.0) and good[part]["frac_within_45"] == 1.0
        assert bad[part]["mean_cos"] == pytest.approx(-1.0) and bad[part]["frac_toward"] == 0.0
    # two layouts of 99 non-goal cells each, split by the expert's visited cells
    n_vis = int((visited > 0).sum())
    assert good["visited"]["n_cells"] == 2 * n_vis and good["unvisited"]["n_cells"] == 2 * (99 - n_vis)
    with pytest.raises(ValueError, match="seeds"):
        field_agreement(toward_goal, visited, [], obs_type="manyhot")


def test_expert_directions_match_the_bearing_without_noise(demos):
    angles, bearings = expert_directions(demos)
    assert angles.shape == bearings.shape == (len(demos.actions),)
    assert angle_gap(angles, bearings).max() < 1e-5
    free = generate_dataset(1, 3, obs_type="manyhot", action_type="continuous", seed=0)
    with pytest.raises(ValueError, match="goal_pos"):
        expert_directions(free)


def test_regions_and_angle_gaps_by_hand():
    pos = np.array([[2.0, 5.0], [8.0, 4.0], [5.0, 1.0], [4.0, 9.0], [5.0, 5.0], [3.0, 3.0]])
    assert region_of(pos, (5, 5)).tolist() == [0, 1, 2, 3, -1, 0]  # a diagonal tie goes to x
    assert REGIONS[0] == "left of goal"
    np.testing.assert_allclose(
        angle_gap(np.radians([179.0, 10.0]), np.radians([-179.0, -10.0])), np.radians([2.0, 20.0])
    )


def test_mean_actions_per_cell(demos):
    counts, mean = mean_actions_per_cell(demos)
    assert counts.sum() == len(demos.actions) and counts[5, 5] == 0
    cells = np.floor(demos.positions + 0.5).astype(int)
    y, x = 4, 4
    rows = (cells[:, 0] == x) & (cells[:, 1] == y)
    assert rows.any()
    np.testing.assert_allclose(mean[y, x], demos.actions[rows].mean(0), rtol=1e-6)
    assert np.allclose(mean[counts == 0], 0.0)


def test_moving_average_skips_missing_values():
    y = np.array([1.0, np.nan, 3.0, 5.0, np.nan])
    np.testing.assert_allclose(moving_average(y, 2), [1.0, 1.0, 3.0, 4.0, 5.0])
    assert np.isnan(moving_average(np.array([np.nan, 2.0]), 3)[0])


def test_plots_draw_and_leave_rcparams_alone(field, demos):
    rc = dict(matplotlib.rcParams)
    visited = np.zeros((10, 10), int)
    visited[4:7, 4:7] = 1
    ax = plot_action_field(field, visited=visited, title="t")
    assert len(ax.collections) >= 2 and ax.get_title() == "t" and len(ax.figure.axes) == 2  # + colour bar
    assert ax.get_ylim()[0] > ax.get_ylim()[1]  # y grows downwards, as in the frames
    plt.close(ax.figure)
    ax = plot_action_field(field, show_expert=False, colorbar=False)
    assert len(ax.collections) == 1 and len(ax.figure.axes) == 1
    plt.close(ax.figure)
    ax = plot_expert_coverage(demos)
    assert len(ax.images) == 1 and len(ax.texts) == int((mean_actions_per_cell(demos)[0] > 0).sum())
    plt.close(ax.figure)
    angles, bearings = expert_directions(demos)
    ax = plot_direction_roses(angles, region_of(demos.positions, (5, 5)))
    assert ax.name == "polar" and len(ax.get_legend().get_texts()) == 4
    plt.close(ax.figure)
    ax = plot_action_vs_bearing(angles, bearings)
    assert len(ax.collections[0].get_offsets()) == len(angles)
    plt.close(ax.figure)
    steps = {"expert": np.array([4, 6]), "random": np.array([100, 300, 200])}
    ax = plot_step_distributions(steps, paper={"expert": (5.39, 1.87)}, cap=300)
    assert [t.get_text() for t in ax.get_xticklabels()] == ["expert", "random"]
    assert len(ax.containers) == 3  # two of ours, one of the paper's
    plt.close(ax.figure)
    rows = [
        {
            "iteration": float(i),
            "episodes": 4.0,
            "success_rate": None if i == 1 else 0.5,
            "mean_length": 5.0,
            "disc_acc": 0.6,
            "disc_gap": 0.1 * i,
        }
        for i in range(5)
    ]
    axes = plot_gail_history(rows)
    assert len(axes) == 3 and len(axes[0].lines) == 2
    np.testing.assert_allclose(axes[0].lines[0].get_ydata(), [2.0, 0.0, 2.0, 2.0, 2.0])
    plt.close(axes[0].figure)
    assert dict(matplotlib.rcParams) == rc
