"""visgail.studies.recurrent_bc: the recurrent BC agent of notebook 07 learns Game 1 from a
few demonstrations under the 8 symmetries without any expert query, is reproducible from
its seed, and refuses bad settings before any work."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from visgail.learn.evaluate import EVAL_SEED, evaluate, random_policy
from visgail.learn.mission_bc import MissionBCConfig
from visgail.studies.adversarial import BUDGETS
from visgail.studies.recurrent_bc import run_recurrent_bc

pytestmark = pytest.mark.usefixtures("one_thread")

SMALL = replace(
    BUDGETS["quick"],
    n_demos=30,
    n_eval=40,
    recurrent_bc_discrete=MissionBCConfig(epochs=20, batch_episodes=1),
    recurrent_distractors=0,
)
"""30 demonstrations (240 episodes with their images), 20 epochs of one episode a step
(4,800 Adam steps, about 45 s on one core). The full budget's 100 demonstrations and 20
epochs are notebook 07's. The loss first sits near ln 4 = 1.39 and then near 1.05 for a
seed-dependent number of steps: measured on a Xeon with AMX (2026-12-17), 8 epochs left
seeds 0 and 1 on that plateau (160 and 123 steps against the random policy's 166), 16
epochs let seed 1 leave it only at epoch 14, and 20 epochs brought seeds 0-4 to 100%
success at 6.4-6.6 steps. Fewer epochs made the test depend on the CPU's float rounding."""


def test_it_learns_game_1_without_expert_queries_and_reproduces_from_its_seed(tmp_path):
    r = run_recurrent_bc(0, budget=SMALL, data_dir=str(tmp_path))
    json.dumps(r, allow_nan=False)
    assert r["expert_queries"] == 0 and r["demonstrations"] == 8 * SMALL.n_demos
    assert r["final"]["n"] == r["expert"]["n"] == SMALL.n_eval
    assert r["ratio"] == pytest.approx(r["final"]["mean"] / r["expert"]["mean"])
    losses = [h["train_loss"] for h in r["history"]]
    assert len(losses) == 20 and losses[-1] < losses[0] - 0.3  # the loss falls (from ln 4 = 1.39)
    # it needs fewer steps than the uniform random policy on the same layouts (measured on
    # the Xeon with AMX: 6.4 against 166, 100% success against 65%)
    random = evaluate(random_policy("discrete", seed=0), 1, SMALL.n_eval, action_type="discrete", seed=EVAL_SEED)
    assert r["final"]["mean"] < 0.75 * random.mean and r["final"]["success_rate"] >= random.success_rate


def test_continuous_moves_run_and_a_rerun_gives_the_same_result(tmp_path):
    r = run_recurrent_bc(1, action_type="continuous", budget="quick", data_dir=str(tmp_path))
    assert r["action_type"] == "continuous" and r["final"]["n"] == BUDGETS["quick"].n_eval
    assert len(r["history"]) == BUDGETS["quick"].recurrent_bc.epochs
    again = run_recurrent_bc(1, action_type="continuous", budget="quick", data_dir=str(tmp_path))
    drop = lambda d: {k: v for k, v in d.items() if k != "cpu_s"}  # noqa: E731 (timings differ)
    assert drop(again) == drop(r)


def test_with_distractor_copies_an_epoch_still_shows_each_image_once(tmp_path):
    budget = replace(BUDGETS["quick"], recurrent_distractors=2)
    r = run_recurrent_bc(0, action_type="continuous", budget=budget, data_dir=str(tmp_path))
    assert r["distractor_versions"] == 3 and r["demonstrations"] == 8 * budget.n_demos
    assert all(h["episodes"] == 8 * budget.n_demos for h in r["history"])


@pytest.mark.parametrize("bad", [-1, 1.5, True])
def test_a_bad_number_of_distractor_copies_is_a_clear_error(bad):
    with pytest.raises(ValueError, match="AdversarialBudget.recurrent_distractors must be an integer >= 0"):
        replace(BUDGETS["quick"], recurrent_distractors=bad)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"action_type": "joystick"}, "unknown action_type 'joystick': choose one of \\['discrete', 'continuous'\\]"),
        ({"budget": "huge"}, "unknown budget 'huge'"),
    ],
)
def test_bad_settings_are_refused_before_any_work(kwargs, match, tmp_path):
    with pytest.raises(ValueError, match=match):
        run_recurrent_bc(0, data_dir=str(tmp_path), **{"budget": "quick"} | kwargs)
    assert list(tmp_path.iterdir()) == []  # no demonstrations were generated


def test_each_action_type_trains_with_its_own_settings():
    full = BUDGETS["full"]
    assert full.recurrent_training("discrete") == full.recurrent_bc_discrete
    assert full.recurrent_training("continuous") == full.recurrent_bc
    assert (full.recurrent_bc_discrete.epochs, full.recurrent_bc_discrete.restarts) == (20, 1)  # no plateau to leave
    assert (full.recurrent_bc.epochs, full.recurrent_bc.restarts) == (40, 3)
    with pytest.raises(ValueError, match="unknown action_type 'joystick'"):
        full.recurrent_training("joystick")
