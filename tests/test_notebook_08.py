"""Notebook 08 (one policy for all 11 games from pixels and the mission text, issue 10) in
quick mode: it runs end to end on 2 seeds into a temporary ``output_dir``, writes every
figure and a results file of the issue's shape, and leaves the committed outputs alone."""

from __future__ import annotations

import pytest
from notebook_runner import assert_ci_row, assert_valid_png, committed_outputs, quick_run

NAME = "08_all_games_from_pixels_and_text"
FIGURES = ("08_per_game.png", "08_heldout.png", "08_ablations.png", "08_gallery.png", "08_gallery_continuous.png")
GAMES = {str(g) for g in range(1, 12)}


@pytest.fixture(scope="module")
def run08(tmp_path_factory):
    return quick_run(NAME, FIGURES, tmp_path_factory.mktemp("nb08"))


@pytest.mark.notebook
def test_quick_run_leaves_committed_outputs_alone(run08):
    assert committed_outputs(FIGURES, f"{NAME}.json") == run08[2]


@pytest.mark.notebook
@pytest.mark.parametrize("figure", FIGURES)
def test_figures_are_valid_pngs(run08, figure):
    assert_valid_png(run08[1] / "figures" / figure, min_width=500, min_height=250, min_bytes=5_000)


@pytest.mark.notebook
def test_results_hold_every_game_in_the_issue_shape(run08):
    res = run08[3]
    assert res["seeds"] == [0, 1] and res["parameters"]["quick"] is True and res["precision"] == "fp32"
    for table in (res["per_game"], *res["per_game_by_action_type"].values()):
        assert set(table) == GAMES
        for g, entry in table.items():
            want = {"bc", "dagger"} | ({"heldout", "dagger_heldout"} if g in {"2", "6", "8"} else set())
            assert set(entry) == want
            for row in entry.values():
                assert_ci_row(row["success"], 2)
                assert_ci_row(row["ratio"], 2)
                assert all(0.0 <= s <= 1.0 for s in row["success"]["values"]) and row["ratio"]["mean"] > 0
    assert set(res["per_game_by_action_type"]) == set(res["action_types"]) == {"discrete", "continuous"}
    assert res["per_game"] == res["per_game_by_action_type"]["discrete"] and res["per_game_action_type"] == "discrete"
    assert res["expert_queries"]["bc"] == 0
    for a in res["action_types"]:
        assert all(v > 0 for v in res["expert_queries"][f"dagger_{a}"]["values"])
    assert set(res["ablations"]) == {"no_memory", "concat", "image_only"}
    assert all(set(t) == GAMES for t in res["ablations"].values())
    assert set(res["heldout_missions"]) == {"2", "6", "8"} and len(res["heldout_missions"]["8"]) == 20
