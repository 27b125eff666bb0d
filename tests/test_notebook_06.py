"""Notebook 06 (beyond the paper, issue 5) in quick mode: it runs end to end on 2 seeds and
2 workers into a temporary ``output_dir``, writes every figure and a results file with
intervals for every experiment, resumes from its sweep cache, and leaves the committed
full-run outputs alone."""

from __future__ import annotations

import pytest
from notebook_runner import assert_valid_png, committed_outputs, quick_run, rerun_from_cache

NAME = "06_beyond_the_dagger_problem"
FIGURES = (
    "06_reward_ablation.png",
    "06_reward_curves.png",
    "06_coverage_quivers.png",
    "06_coverage.png",
    "06_probes.png",
    "06_target_agent.png",
    "06_multitask.png",
)
SECTIONS = ("reward_bias", "coverage", "probes", "target", "multitask")


@pytest.fixture(scope="module")
def run06(tmp_path_factory):
    return quick_run(NAME, FIGURES, tmp_path_factory.mktemp("nb06"))


@pytest.mark.notebook
def test_quick_run_leaves_committed_outputs_alone(run06):
    assert committed_outputs(FIGURES, f"{NAME}.json") == run06[2]


@pytest.mark.notebook
@pytest.mark.parametrize("figure", FIGURES)
def test_figures_are_valid_pngs(run06, figure):
    assert_valid_png(run06[1] / "figures" / figure, min_width=500, min_height=250, min_bytes=5_000)


@pytest.mark.notebook
def test_every_experiment_has_two_seeds_and_intervals(run06):
    res = run06[3]
    assert {"notebook", "parameters", "seeds", *SECTIONS, "targets", "timing_s", "settings"} <= set(res)
    assert res["seeds"] == [0, 1] and res["parameters"]["quick"] is True and res["precision"] == "fp32"
    for section in SECTIONS:
        for metric, rows in res[section]["ci"].items():
            assert rows, (section, metric)
            for row in rows:
                assert row["n"] == 2 and row["lo"] <= row["mean"] <= row["hi"], (section, metric, row)
    variants = {r["variant"] for r in res["reward_bias"]["ci"]["success_rate"]}
    assert {"BC start", "infogail", "log_d", "infogail+absorbing", "airl"} <= variants
    assert {r["encoder"] for r in res["probes"]["rows"]} >= {"CNN (paper), GAIL", "many-hot 1x1, GAIL"}
    assert {r["game"] for r in res["multitask"]["rows"]} == set(range(1, 12))
    assert set(res["targets"]["game1"]) == {"discrete", "continuous"}
    for row in res["coverage"]["rows"]:
        assert 0.0 <= row["success_rate"] <= 1.0 and 1.0 <= row["steps"] <= 300.0


@pytest.mark.notebook
def test_expert_beats_random_in_the_coverage_reference(run06):
    rows = run06[3]["coverage"]["rows"]
    mean = {name: sum(r["steps"] for r in rows if r["variant"] == name) / 2 for name in ("expert", "random")}
    assert mean["expert"] < mean["random"]


@pytest.mark.notebook
def test_a_rerun_resumes_from_the_sweep_cache(run06):
    """Every sweep's results are cached per (variant, seed): a second run recomputes
    nothing (no cache file is rewritten) and gives the same numbers."""
    again = rerun_from_cache(NAME, run06[1], min_files=30)
    for key in (*SECTIONS, "targets"):
        assert again[key] == run06[3][key], key
