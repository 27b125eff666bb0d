"""The reward ablation's entry point at its quick budget: one call per (variant, seed)
trains from a cached BC start, evaluates, records curves and resumes."""

import json

import pytest

from visgail.studies.reward_ablation import BUDGETS, VARIANTS, run_reward_variant, summarise, variant_config

pytestmark = pytest.mark.usefixtures("one_thread")


def test_variants_set_the_config_they_name():
    assert variant_config("infogail+absorbing").absorbing and variant_config("infogail+absorbing").reward == "infogail"
    assert variant_config("airl", "quick").reward_kind == "airl"
    assert variant_config("log_d").reward_kind == "log_d" and not variant_config("log_d").absorbing
    for name in VARIANTS:
        cfg = variant_config(name, "full")
        assert cfg.goal_pos == (5, 5) and cfg.spawn_radius is None and cfg.iterations == BUDGETS["full"].iterations
    with pytest.raises(ValueError, match="variant"):
        variant_config("bonus")
    with pytest.raises(ValueError, match="budget"):
        variant_config("log_d", "huge")


@pytest.mark.parametrize("variant", ["infogail+absorbing", "airl"])
def test_quick_run_returns_curves_and_resumes(tmp_path, variant):
    data = tmp_path / "data"
    out = run_reward_variant(variant, 0, budget="quick", out_dir=tmp_path, data_dir=data)
    b = BUDGETS["quick"]
    assert out["variant"] == variant and out["n_eval"] == b.n_eval
    assert 0.0 <= out["success_rate"] <= 1.0 and 1 <= out["steps_mean"] <= 300
    assert out["curves"]["iteration"] == list(range(b.iterations))
    assert len(out["curves"]["goals_per_env"]) == b.iterations
    assert ("reward_absorbing" in out["curves"]) == variant.endswith("+absorbing")
    assert out["bc"]["eval"]["n"] == b.n_eval
    run_dir = tmp_path / "quick" / variant / "seed0"
    assert json.loads((run_dir / "result.json").read_text())["steps_mean"] == out["steps_mean"]
    bc_file = next(tmp_path.glob("bc_quick_seed0.pt"))
    stamp = bc_file.stat().st_mtime_ns
    again = run_reward_variant(variant, 0, budget="quick", out_dir=tmp_path, data_dir=data)
    assert bc_file.stat().st_mtime_ns == stamp  # BC start reused, not retrained
    assert again["steps_mean"] == out["steps_mean"] and again["curves"] == out["curves"]
    table = summarise([out, again])
    assert table[variant]["seeds"] == 2 and table[variant]["steps_sd"] == 0.0
