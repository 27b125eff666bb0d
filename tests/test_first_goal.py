"""tools/first_goal.py: which of Game 2's goals an agent stands on first. The noisy expert
goes to the named goal first far more often than chance; a random walker does not."""

from __future__ import annotations

import pytest
from tool_support import RandomMoves, load_tool

from visgail.learn.evaluate import expert_policy

first_goal = load_tool("first_goal")


def test_the_expert_reads_the_order_and_a_random_walk_does_not():
    expert = first_goal.first_goal_shares(expert_policy(seed=0), 100)
    walk = first_goal.first_goal_shares(RandomMoves(), 100)
    assert expert["success"] == 1.0 and expert["no_goal"] == 0
    assert expert["named_first"] >= 0.8
    touched = walk["n"] - walk["no_goal"]
    assert touched >= 50  # 300 random moves reach some goal on most layouts
    assert walk["named_first"] * walk["n"] / touched < 0.55  # about a third among those


def test_the_continuous_expert_reads_the_order_too():
    expert = first_goal.first_goal_shares(expert_policy(seed=0), 50, action_type="continuous")
    assert expert["success"] == 1.0 and expert["named_first"] >= 0.8


def test_bad_n_is_refused_and_the_cli_needs_something_to_measure(capsys):
    with pytest.raises(ValueError, match="n must be a positive integer"):
        first_goal.first_goal_shares(expert_policy(seed=0), 0)
    with pytest.raises(ValueError, match="unknown action_type 'diagonal'"):
        first_goal.first_goal_shares(expert_policy(seed=0), 10, action_type="diagonal")
    with pytest.raises(SystemExit):
        first_goal.main([])
    assert "at least one weights file or --expert" in capsys.readouterr().err
