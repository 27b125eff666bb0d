"""tools/compare_results.py: a changed number is caught, timings and module renames are not
counted as changes."""

from __future__ import annotations

import json

from tool_support import load_tool

compare_results = load_tool("compare_results")

OLD = {
    "a": {"mean": 1.5, "cpu_s": 3.0, "rows": [{"x": 1, "bc_cpu_s": 2.0}]},
    "timing_s": {"coverage": 212.6, "probes": 210.7},
    "load": "visgail.gail.load(run_dir)",
}


def write(folder, doc):
    folder.mkdir()
    (folder / "r.json").write_text(json.dumps(doc))
    return folder


def test_equal_up_to_timings_and_module_renames(tmp_path, capsys):
    new = json.loads(json.dumps(OLD))
    new["a"]["cpu_s"], new["a"]["rows"][0]["bc_cpu_s"] = 9.0, 7.0
    new["timing_s"]["coverage"] = 271.5  # under a timing key: not compared
    new["load"] = "visgail.learn.gail.load(run_dir)"
    assert compare_results.main([str(write(tmp_path / "o", OLD)), str(write(tmp_path / "n", new))]) == 0
    out = capsys.readouterr().out
    assert "r.json: same; 1 module renames; 4 timings not compared" in out


def test_a_changed_number_or_key_is_a_difference(tmp_path, capsys):
    new = json.loads(json.dumps(OLD))
    new["a"]["rows"][0]["x"] = 2
    new["a"]["extra"] = 1
    assert compare_results.main([str(write(tmp_path / "o", OLD)), str(write(tmp_path / "n", new))]) == 1
    out = capsys.readouterr().out
    assert "a.rows[0].x: 1 -> 2" in out and "a.extra: only in new" in out


def test_int_and_float_are_not_the_same_leaf():
    diffs, _, _ = compare_results.compare({"v": 1}, {"v": 1.0}, compare_results.re.compile("^$"))
    assert diffs == ["v: 1 -> 1.0"]
