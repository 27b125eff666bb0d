"""The budget profiles (``visgail.budgets``): names, the paper's sizes, where they write."""

from __future__ import annotations

import subprocess
import sys

import papermill
import pytest

from visgail import paths
from visgail.budgets import BUDGETS, PAPER, budget_parameters, budget_subdir, check_budget, study_budget
from visgail.learn.adversarial import WGANConfig
from visgail.learn.bc import BCConfig
from visgail.learn.gail import GAILConfig
from visgail.learn.trpo import TRPOConfig
from visgail.studies import adversarial, all_games, coverage, multitask, probes, reward_ablation, target_agent

TRAINING = sorted(PAPER)


def notebook_parameters(name: str) -> dict:
    return papermill.inspect_notebook(str(paths.NOTEBOOKS / f"{name}.ipynb"))


def test_names_and_unknown_budgets():
    assert BUDGETS == ("cpu", "paper")
    for bad in ("gpu", "full", "", None, 1):
        with pytest.raises(ValueError, match=r"unknown budget .*\['cpu', 'paper'\]"):
            check_budget(bad)
    with pytest.raises(ValueError, match=r"unknown budget 'PAPER'"):
        budget_parameters("04_generalization_quiver", "PAPER")
    with pytest.raises(ValueError, match="01_environment_rendering.*has no budget profile"):
        budget_parameters("01_environment_rendering", "paper")


def test_cpu_and_quick_set_nothing():
    for name in TRAINING:
        assert budget_parameters(name, "cpu") == {}
        assert budget_parameters(name, "paper", quick=True) == {}
    assert study_budget("cpu") == "full" and study_budget("paper") == "paper"
    assert study_budget("paper", quick=True) == study_budget("cpu", quick=True) == "quick"
    assert budget_subdir("cpu") == "" and budget_subdir("paper") == "paper"


def test_every_training_notebook_takes_the_budget_and_every_profile_key_is_a_parameter():
    for name in TRAINING:
        params = notebook_parameters(name)
        assert params["budget"]["default"] == '"cpu"', name
        unknown = set(PAPER[name]) - set(params)
        assert not unknown, f"{name}: PAPER sets {sorted(unknown)}, which its parameters cell does not have"
    assert "budget" not in notebook_parameters("01_environment_rendering")


def test_paper_sizes_are_the_papers_and_infogails():
    """The profile's values equal the library defaults that cite the paper and InfoGAIL."""
    gail, wgan, trpo, bc = GAILConfig(), WGANConfig(), TRPOConfig(), BCConfig()
    p04 = PAPER["04_generalization_quiver"]
    assert p04["gail_iterations"] == gail.iterations == 150
    assert (p04["bc_epochs"], p04["bc_batch_size"], p04["bc_lr"]) == (bc.epochs, bc.batch_size, bc.lr)
    assert p04["critic_batch"] == wgan.batch_size == 500
    assert (p04["warmup_iters"], p04["warmup_decrement"], p04["warmup_iterations"]) == (
        wgan.warmup_iters,
        wgan.warmup_decrement,
        wgan.warmup_iterations,
    )
    assert p04["critic_iters"] == wgan.critic_iters == 10
    assert (p04["value_epochs"], p04["cg_iters"]) == (trpo.value_epochs, trpo.cg_iters)
    for name in ("02_manyhot_baseline", "03_image_model_training", "04_generalization_quiver"):
        assert (PAPER[name]["num_envs"], PAPER[name]["n_steps"]) == (gail.num_envs, gail.max_steps) == (10, 300)
    for name in ("02_manyhot_baseline", "03_image_model_training"):
        assert PAPER[name]["critic_batch_size"] == wgan.batch_size
        assert PAPER[name]["iterations"] == 75  # the paper's Fig. 4


def test_every_study_has_a_paper_budget():
    ra = reward_ablation.BUDGETS["paper"]
    assert (ra.iterations, ra.num_envs, ra.n_steps, ra.critic_batch, ra.bc_epochs) == (150, 10, 300, 500, 1000)
    assert reward_ablation.variant_config("infogail", "paper").wgan == WGANConfig()
    assert reward_ablation.variant_config("infogail", "full").wgan.warmup_decrement == 10  # the committed runs'
    assert probes.GAIL_BUDGETS["paper"]["critic_batch"] == 500
    steps = adversarial.BUDGETS["paper"].iterations * adversarial.BUDGETS["paper"].num_envs
    assert steps * adversarial.BUDGETS["paper"].n_steps >= 1_000_000
    for table in (target_agent.TARGET_BUDGETS, coverage.COVERAGE_BUDGETS, probes.BUDGETS, all_games.BUDGETS):
        assert table["paper"] == table["full"]
    assert multitask.BUDGETS["paper"] == multitask.BUDGETS["full"]


def test_output_dirs_keep_the_cpu_files_apart(tmp_path):
    assert paths.output_dirs("") == (paths.FIGURES, paths.RESULTS, paths.RUNS)
    assert paths.output_dirs("", "paper") == (paths.FIGURES / "paper", paths.RESULTS / "paper", paths.RUNS / "paper")
    assert paths.output_dirs(tmp_path, "paper")[1] == tmp_path / "results" / "paper"
    with pytest.raises(ValueError, match="unknown budget"):
        paths.output_dirs(tmp_path, "gpu")


def test_run_notebook_refuses_an_unknown_budget():
    cmd = [sys.executable, str(paths.ROOT / "tools" / "run_notebook.py"), "04_generalization_quiver", "--budget", "gpu"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "unknown budget 'gpu': choose one of ['cpu', 'paper']" in out.stderr


def test_make_refuses_an_unknown_budget():
    out = subprocess.run(
        ["make", "-n", "figures", "BUDGET=gpu"], cwd=paths.ROOT, capture_output=True, text=True, timeout=60
    )
    assert out.returncode != 0 and "unknown BUDGET 'gpu': choose one of cpu, paper" in out.stderr
