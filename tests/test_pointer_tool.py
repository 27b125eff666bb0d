"""tools/pointer.py: where a pointer policy's mission pointer points, by the goals passed."""

from __future__ import annotations

import pytest
import torch
from tool_support import load_tool

from visgail.learn.mission_policy import MissionPolicy, MissionPolicyConfig

pointer = load_tool("pointer")


def _pinned(position: int) -> MissionPolicy:
    """A position-pointer policy whose pointer sits on token ``position`` whatever its state."""
    torch.manual_seed(0)
    policy = MissionPolicy(MissionPolicyConfig(memory=8, film_memory="positions"), discrete=True)
    with torch.no_grad():
        policy.word_query.weight.zero_()
        policy.word_query.bias.zero_()
        policy.word_query.bias[0] = 10.0
        policy.word_key.weight.copy_(torch.eye(policy.config.embed))
        policy.word_key.bias.zero_()
        policy.positions.weight.zero_()
        policy.positions.weight[position, 0] = 10.0
    return policy.eval()


def test_a_pointer_pinned_to_the_second_goal_is_on_the_goal_due_only_after_the_first():
    s = pointer.pointer_shares(_pinned(7), 6)  # token 7: the second goal's digit
    assert s["n"] == 6 and set(s["due"]) == {0, 1}  # a random walk passes one goal on some layouts
    for passed, share in s["due"].items():
        assert s["positions"][passed] == {7: 1.0}
        assert share == (1.0 if passed == 1 else 0.0)


def test_a_policy_without_a_pointer_and_bad_n_are_refused(capsys):
    with pytest.raises(ValueError, match=r"no mission pointer: film_memory must be one of \['words', 'positions'\]"):
        pointer.pointer_shares(MissionPolicy(MissionPolicyConfig(), discrete=True), 5)
    with pytest.raises(ValueError, match="n must be a positive integer"):
        pointer.pointer_shares(_pinned(3), 0)
    with pytest.raises(SystemExit):
        pointer.main(["no_such_file.pt"])
    assert "no_such_file.pt is not a file" in capsys.readouterr().err
