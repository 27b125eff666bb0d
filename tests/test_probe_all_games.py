"""tools/probe_all_games.py: notebook 08's agent with budget or network fields changed, resumable."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from visgail.studies.all_games import BUDGETS, VARIANTS, load_mission_policy, run_all_games

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import probe_all_games as tool  # noqa: E402 (a script beside the library)


def test_settings_change_the_named_fields_and_nothing_else():
    base = BUDGETS["full"]
    b = tool.apply_settings(base, ["bc.tbptt=64", "n_eval=50", "dart=[]", "every_renaming=false", "dart_games=[3,4]"])
    assert (b.bc.tbptt, b.n_eval, b.dart, b.every_renaming, b.dart_games) == (64, 50, (), False, (3, 4))
    assert tool.apply_settings(base, []) == base
    assert b.bc.epochs == base.bc.epochs and b.n_demos == base.n_demos


def test_fields_checked_together_can_change_together():
    """The full budget shows every renaming; turning the renaming off needs both fields at once
    (``every_renaming`` without ``rename_goals`` is refused), in either order."""
    for settings in (["rename_goals=false", "every_renaming=false"], ["every_renaming=false", "rename_goals=false"]):
        b = tool.apply_settings(BUDGETS["full"], settings)
        assert (b.rename_goals, b.every_renaming) == (False, False)
    with pytest.raises(ValueError, match="every_renaming=True needs rename_goals=True"):
        tool.apply_settings(BUDGETS["full"], ["rename_goals=false"])
    assert tool.apply_settings(BUDGETS["full"], ["bc.tbptt=8", "bc.tbptt=16"]).bc.tbptt == 16  # the last one wins


@pytest.mark.parametrize(
    "setting,match",
    [
        ("bc.tbtt=64", "unknown MissionBCConfig field 'tbtt': choose one of .*'tbptt'"),
        ("epochs=3", "unknown AllGamesBudget field 'epochs': choose one of .*or bc.<field>"),
        ("tbptt", "--set takes FIELD=VALUE, bc.FIELD=VALUE or policy.FIELD=VALUE, got 'tbptt'"),
        ("bc.tbptt=0", "tbptt must be a positive integer, got 0"),
    ],
)
def test_a_bad_setting_is_a_clear_error(setting, match):
    with pytest.raises(ValueError, match=match):
        tool.apply_settings(BUDGETS["quick"], [setting])


def test_policy_settings_change_the_variants_network_and_nothing_else():
    settings = ["policy.memory=32", "bc.tbptt=64", "policy.conditioning=concat", "policy.frame_context=false"]
    config = tool.policy_config("film", settings)
    assert config == replace(VARIANTS["film"], memory=32, conditioning="concat", frame_context=False)
    assert tool.apply_settings(BUDGETS["full"], settings) == replace(
        BUDGETS["full"], bc=replace(BUDGETS["full"].bc, tbptt=64)
    )
    assert tool.policy_config("no_memory", ["bc.tbptt=64"]) is None  # the variant's own network
    assert tool.policy_config("no_memory", ["policy.keypoints=8"]) == replace(VARIANTS["no_memory"], keypoints=8)


@pytest.mark.parametrize(
    "setting,match",
    [
        ("policy.memry=32", "unknown MissionPolicyConfig field 'memry': choose one of .*'memory'"),
        ("policy.keypoints=0", "keypoints must be >= 1, got 0"),
        ("policy.conditioning=attention", "unknown conditioning 'attention'"),
    ],
)
def test_a_bad_policy_setting_is_a_clear_error(setting, match):
    with pytest.raises(ValueError, match=match):
        tool.policy_config("film", [setting])


def test_run_all_games_refuses_a_foreign_policy_config():
    with pytest.raises(ValueError, match="policy_config must be a MissionPolicyConfig or None, got dict"):
        run_all_games("film", 0, budget="quick", policy_config={"memory": 32})


@pytest.mark.parametrize(
    "args,match",
    [
        (["--set", "policy.nope=1"], "unknown MissionPolicyConfig field 'nope'"),
        (["--set", "bc.nope=1"], "unknown MissionBCConfig field 'nope'"),
        (["--workers", "0"], "--workers must be >= 1"),
        (["--games", "2", "12"], "unknown --games [2, 12]: choose among [1, 2"),
    ],
)
def test_the_command_rejects_bad_input_before_any_run(tmp_path, args, match):
    cmd = [sys.executable, str(ROOT / "tools" / "probe_all_games.py"), *args, "--out", str(tmp_path)]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and match in out.stderr
    assert not any(tmp_path.iterdir())


def test_a_quick_probe_prints_every_game_and_resumes_from_its_cache(tmp_path, capsys, one_thread):
    argv = ["--budget", "quick", "--set", "bc.tbptt=2", "--set", "policy.memory=4", "--workers", "1",
            "--out", str(tmp_path / "cache"), "--data-dir", str(tmp_path / "data")]  # fmt: skip
    assert tool.main(argv) == 0
    first = capsys.readouterr().out
    assert "seed 0: final BC loss" in first and "bc.tbptt=2" in first
    bc_line = next(line for line in first.splitlines() if line.strip().startswith("bc:"))
    assert all(f" {g} " in f" {bc_line} " for g in range(1, 12))
    assert "dagger:" in first and "heldout:" in first  # the film variant's rows
    files = {p: p.stat().st_mtime_ns for p in (tmp_path / "cache").rglob("*.json")}
    assert len(files) == 1
    assert json.loads(next(iter(files)).read_text())["result"]["config"]["memory"] == 4  # the network changed
    assert tool.main(argv) == 0  # read from the cache, not recomputed
    assert capsys.readouterr().out.split("CPU-s")[0] == first.split("CPU-s")[0]
    assert {p: p.stat().st_mtime_ns for p in (tmp_path / "cache").rglob("*.json")} == files


def test_save_weights_keeps_each_runs_policy_where_it_says(tmp_path, capsys, one_thread):
    argv = ["--budget", "quick", "--workers", "1", "--save-weights", "--out", str(tmp_path / "cache"),
            "--data-dir", str(tmp_path / "data")]  # fmt: skip
    assert tool.main(argv) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.strip().startswith("weights:"))
    path = Path(line.split("weights:")[1].strip())
    assert path == tool.weights_dir((tmp_path / "cache").resolve(), "film", "discrete", "quick", [], 0) / "bc.pt"
    assert load_mission_policy(path).discrete and (path.parent / "dagger.pt").is_file()
    other = tool.weights_dir(tmp_path, "film", "discrete", "quick", ["bc.tbptt=2"], 0)
    assert other != tool.weights_dir(tmp_path, "film", "discrete", "quick", [], 0)  # settings apart


def test_games_trains_and_evaluates_those_games_alone(tmp_path, capsys, one_thread):
    argv = ["--budget", "quick", "--games", "2", "4", "--workers", "1", "--out", str(tmp_path / "cache"),
            "--data-dir", str(tmp_path / "data")]  # fmt: skip
    assert tool.main(argv) == 0
    out = capsys.readouterr().out
    assert "games 2 4" in out
    bc_line = next(line for line in out.splitlines() if line.strip().startswith("bc:"))
    assert [cell.split()[0] for cell in bc_line.split(":", 1)[1].split(",")] == ["2", "4"]
    heldout = next(line for line in out.splitlines() if line.strip().startswith("heldout:"))
    assert [cell.split()[0] for cell in heldout.split(":", 1)[1].split(",")] == ["2"]  # Game 2's held-out order
    assert tool.weights_dir(tmp_path, "film", "discrete", "quick", [], 0, [2, 4]) != tool.weights_dir(
        tmp_path, "film", "discrete", "quick", [], 0
    )


def test_restarts_train_on_the_best_initialisation_and_the_probe_says_which(tmp_path, one_thread):
    b = tool.apply_settings(BUDGETS["quick"], ["bc.epochs=2", "bc.restarts=2", "bc.restart_epochs=1", "n_eval=2"])
    result = run_all_games("no_memory", 0, budget=b, games=(1, 5), data_dir=str(tmp_path / "data"))
    fit = result["restarts"]
    assert len(fit["losses"]) == 2 and fit["losses"][0] != fit["losses"][1]  # two different starts
    assert fit["chosen"] == min(range(2), key=fit["losses"].__getitem__)
    history = [h for h in result["history"] if h["phase"] == "bc"]
    assert len(history) == 2 and history[0]["train_loss"] == min(fit["losses"])  # the chosen one's epochs
    assert f"initialisation {fit['chosen']} of 2" in tool.summary(result)
    plain = run_all_games("no_memory", 0, budget=BUDGETS["quick"], games=(1, 5), data_dir=str(tmp_path / "data"))
    assert "restarts" not in plain and "initialisation" not in tool.summary(plain)
