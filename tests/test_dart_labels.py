"""tools/dart_labels.py: discrete DART's extra moves and its labels' disagreement with the
moves taken. The noisy expert at its own noise takes the fewest moves, and labels kept
where the move shortened the way agree with the moves far more often than noise-free ones."""

from __future__ import annotations

import pytest
from tool_support import load_tool

dart_labels = load_tool("dart_labels")


def test_the_expert_takes_the_fewest_moves_and_kept_labels_agree_with_them():
    own = dart_labels.label_rows(2, 20, 0, 0.1)
    assert own["extra_moves"] == 0.0 and own["kept_disagree"] == 0.0 < own["clean_disagree"]
    dart = dart_labels.label_rows(4, 20, 0, 0.3)
    assert dart["extra_moves"] >= 0.0 and dart["kept_disagree"] < 0.05 < dart["clean_disagree"]


def test_the_command_prints_a_row_per_setting_and_refuses_bad_input(capsys):
    assert dart_labels.main(["--games", "3", "--n", "5", "--starts", "0", "7", "--noise", "0.3"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 3 and lines[1].split()[:3] == ["3", "0", "0.30"]
    for bad in (["--games", "12"], ["--n", "0"], ["--starts", "-1"], ["--noise", "0"]):
        with pytest.raises(SystemExit) as e:
            dart_labels.main(bad)
        assert e.value.code == 2
