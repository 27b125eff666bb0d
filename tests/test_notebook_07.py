"""Notebook 07 (adversarial imitation at real budgets, issue 9) in quick mode: it runs end
to end on 2 seeds and 2 workers into a temporary ``output_dir``, writes every figure and a
results file of the issue's shape and leaves the committed full-run outputs alone (its
sweeps resume as notebook 06's do: ``tests/test_notebook_06.py``, ``tests/test_sweep.py``)."""

from __future__ import annotations

import pytest
from notebook_runner import assert_ci_row, assert_valid_png, committed_outputs, quick_run

NAME = "07_adversarial_imitation_at_scale"
FIGURES = (
    "07_budget_curves.png",
    "07_target.png",
    "07_comparisons.png",
    "07_reward_vs_success.png",
    "07_reward_fields.png",
    "07_beats_bc_start.png",
)
ACTION_TYPES = {"discrete", "continuous"}


@pytest.fixture(scope="module")
def run07(tmp_path_factory):
    return quick_run(NAME, FIGURES, tmp_path_factory.mktemp("nb07"))


@pytest.mark.notebook
def test_quick_run_leaves_committed_outputs_alone(run07):
    assert committed_outputs(FIGURES, f"{NAME}.json") == run07[2]


@pytest.mark.notebook
@pytest.mark.parametrize("figure", FIGURES)
def test_figures_are_valid_pngs(run07, figure):
    assert_valid_png(run07[1] / "figures" / figure, min_width=500, min_height=250, min_bytes=5_000)


@pytest.mark.notebook
def test_results_hold_the_targets_in_the_issue_shape(run07):
    res = run07[3]
    assert res["seeds"] == [0, 1] and res["parameters"]["quick"] is True and res["precision"] == "fp32"
    assert set(res["target"]) == ACTION_TYPES and set(res["beats_bc_start"]) == ACTION_TYPES
    for a in ACTION_TYPES:
        t = res["target"][a]
        for key in ("ratio", "success", "expert_queries"):
            assert_ci_row(t[key], 2)
        assert t["expert_queries"]["values"] == [0.0, 0.0]
        assert all(0.0 <= s <= 1.0 for s in t["success"]["values"]) and all(r > 0 for r in t["ratio"]["values"])
        b = res["beats_bc_start"][a]  # quick: the yardstick on 2 seeds is a candidate too
        assert set(b["candidates"]) == {"log_d", "log_d (many-hot MLP)"}
        for name, c in b["candidates"].items():
            assert c["variant"] == name and c["seeds"] == [0, 1] and isinstance(c["above"], bool)
            assert c["above"] == (c["success"]["lo"] > c["bc_success"]["hi"])
        margin = {k: (c["above"], c["success"]["lo"] - c["bc_success"]["hi"]) for k, c in b["candidates"].items()}
        assert b["variant"] == max(margin, key=margin.get)
        assert {k: v for k, v in b.items() if k != "candidates"} == b["candidates"][b["variant"]]
    yardstick = res["yardstick"]["rows"]
    assert {(r["action_type"], r["seed"], r["obs"]) for r in yardstick} == {
        (a, s, "manyhot") for a in ACTION_TYPES for s in (0, 1)
    }
    first = next(r for r in res["comparisons"]["rows"] if r["run"] == "log D, many-hot MLP")
    assert {k: v for k, v in first.items() if k != "run"} in yardstick  # seed 0's run is the comparison's
    rows = res["headline"]["rows"]
    assert {(r["action_type"], r["seed"]) for r in rows} == {(a, s) for a in ACTION_TYPES for s in (0, 1)}
    assert all(r["expert_queries"] == 0 for r in rows)
    recurrent = res["recurrent_bc"]
    assert {(r["action_type"], r["seed"]) for r in recurrent["rows"]} == {(a, s) for a in ACTION_TYPES for s in (0, 1)}
    assert all(r["expert_queries"] == 0 and r["ratio"] > 0 for r in recurrent["rows"])
    training = recurrent["training"]  # quick: 1 epoch; continuous tries 2 initialisations, discrete 1
    assert {a: (t["epochs"], t["restarts"]) for a, t in training.items()} == {"discrete": (1, 1), "continuous": (1, 2)}
    assert all(  # the best initialisation by training loss goes on
        len(r["init_losses"]) == training[r["action_type"]]["restarts"]
        and r["init_losses"][r["init"]] == min(r["init_losses"])
        for r in recurrent["rows"]
    )
    for a in ACTION_TYPES:  # the target is the candidate with the lowest mean ratio
        candidates = {
            "log D GAIL from the BC start": [r["ratio"] for r in rows if r["action_type"] == a],
            "BC start (100 demos + mirror images)": [r["bc_ratio"] for r in rows if r["action_type"] == a],
            recurrent["agent"]: [r["ratio"] for r in recurrent["rows"] if r["action_type"] == a],
        }
        best = min(candidates, key=lambda k: sum(candidates[k]))
        assert res["target"][a]["agent"] == best and res["target"][a]["ratio"]["values"] == candidates[best]


@pytest.mark.notebook
def test_every_comparison_has_a_curve_and_a_reward_field(run07):
    comp = run07[3]["comparisons"]
    names = [r["run"] for r in comp["rows"]]
    assert len(names) == 9 and set(comp["curves"]) == set(names) == set(comp["reward_fields"])
    assert {r["variant"] for r in comp["rows"]} == {
        "log_d", "infogail", "neg_log_1m_d", "absorbing", "airl", "log_d+shared"
    }  # fmt: skip
    assert {r["start"] for r in comp["rows"]} == {"bc", "scratch"}
    assert {r["optimizer"] for r in comp["rows"]} == {"ppo", "trpo"} and {r["obs"] for r in comp["rows"]} == {
        "image", "manyhot"
    }  # fmt: skip
