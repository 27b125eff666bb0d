"""visgail.studies.adversarial at its quick budget: a run's budget curve and evaluations,
no expert queries, a JSON-ready result, resuming from its run folder, and every bad
setting refused before any work starts."""

from __future__ import annotations

import json

import pytest

from visgail.studies.adversarial import BUDGETS, run_adversarial

pytestmark = pytest.mark.usefixtures("one_thread")


def test_a_bc_start_run_reports_its_curve_and_evaluations(tmp_path):
    r = run_adversarial("log_d", 0, budget="quick", run_dir=tmp_path / "run", data_dir=str(tmp_path))
    q = BUDGETS["quick"]
    json.dumps(r, allow_nan=False)
    assert r["expert_queries"] == 0 and r["start"] == "bc" and r["bc_start"]["n"] == q.n_eval
    assert [p["iteration"] for p in r["curve"]] == [1, 2]
    assert [p["env_steps"] for p in r["curve"]] == [q.num_envs * q.n_steps, 2 * q.num_envs * q.n_steps]
    assert r["curve"][0]["eval"]["n"] == q.n_eval_curve and r["final"]["n"] == q.n_eval
    assert r["ratio"] == pytest.approx(r["final"]["mean"] / r["expert"]["mean"])
    assert len(r["reward_field"]["reward"]) == 100 and r["reward_field"]["reward_kind"] == "log_d"
    again = run_adversarial("log_d", 0, budget="quick", run_dir=tmp_path / "run", data_dir=str(tmp_path))
    drop = lambda d: {k: v for k, v in d.items() if k != "cpu_s"}  # noqa: E731 (timings differ)
    assert drop(again) == drop(r)  # the finished checkpoint is resumed, nothing retrained


@pytest.mark.parametrize("variant", ["airl", "absorbing"])
def test_other_variants_run_from_scratch(variant, tmp_path):
    r = run_adversarial(variant, 1, start="scratch", budget="quick", data_dir=str(tmp_path))
    assert r["bc_start"] is None and len(r["curve"]) == 2 and r["final"]["n"] == BUDGETS["quick"].n_eval


def test_the_many_hot_yardstick_runs_on_the_many_hot_world(tmp_path):
    r = run_adversarial("log_d", 0, obs="manyhot", budget="quick", data_dir=str(tmp_path))
    assert r["obs"] == "manyhot" and r["config"]["obs_type"] == "manyhot" and r["config"]["encoder"] == "paper"
    assert r["final"]["n"] == BUDGETS["quick"].n_eval and len(r["reward_field"]["reward"]) == 100


def test_the_discriminator_has_its_own_encoder_except_in_the_shared_variant():
    from visgail.env.constants import IMAGE_SIZE
    from visgail.learn.gail_config import build_models
    from visgail.studies.adversarial import adversarial_config

    for variant, shared in (("log_d", False), ("log_d+shared", True)):
        config = adversarial_config(variant, action_type="discrete", optimizer="ppo", budget=BUDGETS["quick"])
        models = build_models(config, (IMAGE_SIZE, IMAGE_SIZE, 3), seed=0)
        assert config.shared_encoder is shared
        assert (models.disc.encoder is models.policy.encoder) is shared


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"variant": "wail"}, "unknown variant 'wail': choose one of"),
        ({"start": "dagger"}, "unknown start 'dagger': choose one of \\['bc', 'scratch'\\]"),
        ({"optimizer": "sac"}, "unknown optimizer 'sac': choose one of \\['ppo', 'trpo'\\]"),
        ({"action_type": "joystick"}, "unknown action_type 'joystick'"),
        ({"obs": "pixels"}, "unknown obs 'pixels': choose one of \\['image', 'manyhot'\\]"),
        ({"budget": "huge"}, "unknown budget 'huge'"),
    ],
)
def test_bad_settings_are_refused_before_any_work(kwargs, match, tmp_path):
    args = {"variant": "log_d", "budget": "quick"} | kwargs
    with pytest.raises(ValueError, match=match):
        run_adversarial(args.pop("variant"), 0, data_dir=str(tmp_path), **args)
    assert list(tmp_path.iterdir()) == []  # no demonstrations were generated


def test_a_non_positive_budget_is_named():
    from visgail.studies.adversarial import AdversarialBudget

    with pytest.raises(ValueError, match="AdversarialBudget.iterations must be a positive integer"):
        AdversarialBudget(iterations=0)
