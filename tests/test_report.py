"""tools/make_report.py: the report's tables and verdicts come from the results files
(change a number, the verdict follows), missing files give "not yet run", unknown ones
"not recognised", figures are linked relative to the report, and the committed
paper/REPRODUCTION.md is what the script makes of the committed results/."""

from __future__ import annotations

import json
import shutil
import sys

from tool_support import load_tool

from visgail import paths

make_report = load_tool("make_report")
report_core = sys.modules["report_core"]  # imported by make_report from tools/

PAPER = {"expert": (5.39, 1.87), "random": (155.18, 90.90), "bc": (64.70, 117.68), "infogail": (172.00, 146.42)}


def row(mean, std=10.0, success=1.0, n=1000):
    return {"mean": mean, "std": std, "success_rate": success, "n": n}


def results_05(**means):
    """A notebook-05 results file: each agent at the paper's mean unless given."""
    m = {k: v[0] for k, v in PAPER.items()} | means
    return {
        "notebook": "05_step_count_comparison",
        "parameters": {"quick": False, "n_layouts": 1000, "n_fixed_layouts": 300},
        **{k: row(m[k], std=PAPER[k][1]) for k in PAPER},
        "fixed_goal": {k: row(m[k], std=PAPER[k][1], n=300) for k in PAPER},
        "paper": {k: {"mean": a, "std": b} for k, (a, b) in PAPER.items()},
        "settings": {"layout_seed": 1_000_000},
    }


def results_04(unvisited_cos=0.05, visited_cos=0.99, frac=0.97):
    part = lambda c: {"mean_cos": c, "frac_toward": 0.5, "frac_within_45": 0.25, "n_cells": 10}  # noqa: E731
    agree = {"visited": part(visited_cos), "unvisited": part(unvisited_cos)}
    ev = {k: row(5.0, n=200) for k in ("expert", "random", "bc", "infogail")}
    return {
        "parameters": {"quick": False, "n_field_layouts": 20},
        "expert_distribution": {"frac_within_15deg": frac, "median_gap_deg": 3.0},
        "agreement": {"bc": agree, "infogail": agree, "random": {"visited": part(0.0), "unvisited": part(0.0)}},
        "data": {"n_trajectories": 1000, "n_states": 2000, "visited_cells": 28},
        "infogail": {"iterations": 150},
        "evaluation": {"spawn_within_3": ev, "spawn_anywhere": ev},
        "settings": {"differs_from_reference": {"critic_batch": {"ours": 64, "reference": 500}}},
    }


def report(tmp_path, files: dict[str, dict]) -> str:
    results = tmp_path / "results"
    results.mkdir(exist_ok=True)
    for name, data in files.items():
        (results / f"{name}.json").write_text(json.dumps(data))
    return make_report.build_report(results, tmp_path / "figures", tmp_path / "paper" / "REPRODUCTION.md")


def line(text: str, start: str) -> str:
    """The first line starting with ``| start`` in the sections (after the summary)."""
    body = text.split("\n## 3.1", 1)[1]
    return next(x for x in body.splitlines() if x.startswith(f"| {start}"))


def test_without_results_every_section_is_not_yet_run(tmp_path):
    text = report(tmp_path, {})
    summary = text.split("## 3.1")[0]
    assert summary.count("| not yet run |") == 8
    assert "| 4.1 | Many-hot input (Figs. 3-4) | not yet run |" in summary
    assert "run `python tools/run_notebook.py 02_manyhot_baseline`" in text


def test_step_table_verdicts_follow_the_numbers(tmp_path):
    text = report(tmp_path, {"05_step_count_comparison": results_05()})
    assert "reproduced (mean within 25%: +0%)" in line(text, "expert, random layouts")
    assert (
        "| InfoGAIL needs more steps than random (random layouts) | 172.00 > 155.18 | 172.00 vs 155.18 | "
        "reproduced |" in text
    )
    assert line(text, "expert < BC < random (random layouts)").endswith("| reproduced |")
    assert "not yet run" in text.split("## 4.2")[0]  # the other notebooks

    text = report(tmp_path, {"05_step_count_comparison": results_05(bc=200.0, infogail=100.0)})
    bc = line(text, "BC, random layouts")
    assert "200.00 \u00b1 117.68" in bc and "differs: our mean is 209% higher" in bc
    assert "differs: our mean is 42% lower" in line(text, "InfoGAIL, random layouts")
    assert line(text, "InfoGAIL needs more steps than random (random layouts)").endswith("| differs |")
    assert line(text, "expert < BC < random (random layouts)").endswith("differs: BC needs more steps than random |")


def test_fixed_goal_rows_say_which_layouts_are_closer(tmp_path):
    res = results_05()
    res["fixed_goal"]["bc"]["mean"] = 70.0
    res["bc"]["mean"] = 250.0
    text = report(tmp_path, {"05_step_count_comparison": res})
    assert "closer to the paper on fixed-goal layouts" in line(text, "BC, Goal0 at (5, 5)")
    assert "its mean with Goal0 at (5, 5) is 70.00" in line(text, "BC, random layouts")


def test_generalisation_verdicts_use_the_cosine_thresholds(tmp_path):
    text = report(tmp_path, {"04_generalization_quiver": results_04()})
    assert line(text, "Fig. 7").endswith("reproduced: no generalisation; learned the expert's cells |")
    assert line(text, "Fig. 5").endswith("| reproduced |")
    text = report(tmp_path, {"04_generalization_quiver": results_04(unvisited_cos=0.8, visited_cos=0.3, frac=0.5)})
    assert line(text, "Fig. 6").endswith("differs: it generalises; did not fully learn the expert's cells |")
    assert "differs: below 90%" in line(text, "Fig. 5")
    assert "critic_batch 64 (was 500)" in text


def test_paper_budget_verdicts_stand_beside_the_cpu_ones(tmp_path):
    """A notebook-04 run at the paper's budget (results/paper/) gets its own Fig. 6 and 7
    rows in the CPU report, computed from its own numbers; without one there are none."""
    text = report(tmp_path, {"04_generalization_quiver": results_04()})
    assert "at the paper's budget" not in text
    paper_dir = tmp_path / "results" / "paper"
    paper_dir.mkdir()
    (paper_dir / "04_generalization_quiver.json").write_text(json.dumps(results_04(unvisited_cos=0.8)))
    text = report(tmp_path, {"04_generalization_quiver": results_04()})
    assert line(text, "Fig. 6: InfoGAIL after 150 iterations acts about randomly off the expert's cells |").endswith(
        "reproduced: no generalisation; learned the expert's cells |"
    )
    assert line(
        text, "Fig. 6: InfoGAIL after 150 iterations acts about randomly off the expert's cells, at the paper's budget"
    ).endswith("differs: it generalises; learned the expert's cells |")
    summary = text.split("\n## 3.1", 1)[0]
    assert summary.count("at the paper's budget") == 2  # Figs. 6 and 7
    paper_report = make_report.build_report(paper_dir, tmp_path / "figures", tmp_path / "paper" / "r.md")
    assert "at the paper's budget" not in paper_report  # the paper report itself has one set of rows


def test_headings_name_the_results_file_reported():
    """A paper-budget report names results/paper/<notebook>.json, the CPU one results/."""
    assert (
        report_core.results_name(paths.RESULTS, "04_generalization_quiver") == "results/04_generalization_quiver.json"
    )
    paper = report_core.results_name(paths.RESULTS / "paper", "04_generalization_quiver")
    assert paper == "results/paper/04_generalization_quiver.json"
    assert report_core.results_name(None, "05_step_count_comparison") == "results/05_step_count_comparison.json"


def test_a_paper_budget_report_says_how_to_run_what_is_missing(tmp_path):
    paper_dir = tmp_path / "results" / "paper"
    paper_dir.mkdir(parents=True)
    (paper_dir / "04_generalization_quiver.json").write_text(json.dumps(results_04()))
    text = make_report.build_report(paper_dir, tmp_path / "figures", tmp_path / "paper" / "r.md")
    assert "run `python tools/run_notebook.py 02_manyhot_baseline --budget paper`" in text
    assert "tools/run_notebook.py 04_generalization_quiver" not in text
    cpu = make_report.build_report(tmp_path / "results", tmp_path / "figures", tmp_path / "paper" / "r.md")
    assert "run `python tools/run_notebook.py 02_manyhot_baseline`." in cpu


def test_quick_results_are_flagged_and_unknown_layouts_not_recognised(tmp_path):
    quick = results_05()
    quick["parameters"]["quick"] = True
    broken = results_05()
    del broken["fixed_goal"]
    text = report(tmp_path, {"05_step_count_comparison": quick, "04_generalization_quiver": {"parameters": {}}})
    assert "quick-mode run" in text and "**Results file not recognised**" in text
    assert "| 4.2 | Generalisation (Figs. 5-7) | not recognised |" in text
    text = report(tmp_path, {"05_step_count_comparison": broken})
    assert "| 4.2 | Steps to the goal (the table) | not recognised |" in text


def test_notebook_01_row_and_relative_figure_links(tmp_path):
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "01_game_gallery.png").write_bytes(b"png")
    res = json.loads((paths.RESULTS / "01_environment_rendering.json").read_text())
    text = report(tmp_path, {"01_environment_rendering": res})
    g1 = next(o for o in res["game1_continuous_steps"]["ours"] if o["noise_std"] > 0)
    assert f"{g1['mean']:.2f} \u00b1 {g1['std']:.2f}" in line(text, "Expert steps, Game 1")
    assert "](../figures/01_game_gallery.png)" in text
    assert "`01_expert_rollout.png` not yet generated" in text


def test_committed_report_is_generated_from_committed_results():
    committed = paths.PAPER / "REPRODUCTION.md"
    assert committed.is_file(), "run `python tools/make_report.py` (make figures does)"
    fresh = make_report.build_report(paths.RESULTS, paths.FIGURES, committed)
    assert committed.read_text() == fresh, "paper/REPRODUCTION.md is stale: run `python tools/make_report.py`"


def test_main_writes_the_report(tmp_path, capsys):
    shutil.copytree(paths.RESULTS, tmp_path / "results")
    out = tmp_path / "sub" / "R.md"
    assert (
        make_report.main(["--results", str(tmp_path / "results"), "--figures", str(paths.FIGURES), "--out", str(out)])
        == 0
    )
    assert out.read_text().startswith("# Reproduction report") and "wrote" in capsys.readouterr().out
    assert [p.name for p in out.parent.iterdir()] == ["R.md"]


def test_manyhot_and_image_sections_read_notebooks_02_and_03(tmp_path):
    enc = {
        k: {"final_disc_acc": acc, "tsne": {"agreement_map": 0.97}} for k, acc in (("1_layer", 0.95), ("2_layer", 0.62))
    }
    res02 = {
        "parameters": {"quick": False},
        "evaluation": {"gail_1_layer": row(250.0, success=0.2), "gail_2_layer": row(20.0, success=0.95)},
        "encoders": enc,
        "cartpole": {"early_disc_acc": 0.9, "final_disc_acc": 0.55},
    }
    res03 = {
        "parameters": {"quick": False},
        "settings": {"gail_config": {"obs_type": "image", "shared_encoder": True, "discriminator": "wgan"}},
        "training": {"final_disc_acc": 0.8},
        "evaluation": {"n_layouts": 200, "gail": row(180.0)},
        "paper": {"steps": {"infogail": {"mean": 172.0, "std": 146.42}}},
    }
    text = report(tmp_path, {"02_manyhot_baseline": res02, "03_image_model_training": res03})
    assert line(text, "Section 4.1: 1-layer").endswith("| reproduced |")
    assert "differs: success at least 90%" in line(text, "Section 4.1: 2-layer")
    assert "differs: below 0.9" in line(text, "Fig. 3a") and line(text, "Fig. 3b").endswith("| reproduced |")
    assert line(text, "Fig. 4").endswith("| reproduced |")
    assert line(text, "Fig. 2").endswith("| implemented as described |")
    assert "reproduced (mean within 25%: +5%)" in line(text, "Steps, image GAIL")


def test_beyond_section_verdicts_follow_the_numbers(tmp_path):
    """Notebook 06's targets and comparisons are computed from its results: move a ratio
    past 1.1 or let two intervals overlap, and the verdict changes."""
    res = json.loads((paths.RESULTS / "06_beyond_the_dagger_problem.json").read_text())
    target = res["targets"]["game1"]["discrete"]
    target["ratio"] |= {"mean": 1.05, "lo": 1.02, "hi": 1.08}
    target["success_rate"] |= {"mean": 1.0, "lo": 1.0, "hi": 1.0}
    text = report(tmp_path, {"06_beyond_the_dagger_problem": res})
    assert "met on the seed mean" in line(text, "Game 1, discrete: <= 1.1x")
    target["ratio"] |= {"mean": 1.2, "lo": 1.15, "hi": 1.25}
    succ = {r["variant"]: r for r in res["reward_bias"]["ci"]["success_rate"]}
    succ["airl"] |= {"mean": 0.4, "lo": 0.3, "hi": 0.5}
    succ["infogail"] |= {"mean": 0.38, "lo": 0.32, "hi": 0.42}
    text = report(tmp_path, {"06_beyond_the_dagger_problem": res})
    assert "not met on the seed mean" in line(text, "Game 1, discrete: <= 1.1x")
    assert "not separable" in line(text, "airl against InfoGAIL's reward")
    per_game = line(text, "At least 95% success on each of the 11 games")
    assert per_game.endswith("| not met |") == (len(res["targets"]["games_at_95"]) < 11)


def test_adversarial_section_verdicts_follow_the_numbers(tmp_path):
    """Notebook 07's targets are computed from its per-seed values: one seed past 1.1x fails
    target 1, and target 2 follows the two success intervals."""
    res = json.loads((paths.RESULTS / "07_adversarial_imitation_at_scale.json").read_text())
    t = res["target"]["discrete"]
    n = len(t["ratio"]["values"])
    t |= {"met": True, "seeds_met": n, "agent": "log D GAIL from the BC start"}
    text = report(tmp_path, {"07_adversarial_imitation_at_scale": res})
    assert line(text, "Game 1, discrete: <= 1.1x").endswith(f"| met: {n} of {n} seeds |")
    t |= {"met": False, "seeds_met": n - 1}
    b = res["beats_bc_start"]["continuous"]
    for c in b.get("candidates", {b["variant"]: b}).values():  # the report shows every candidate
        c |= {"above": True}
    text = report(tmp_path, {"07_adversarial_imitation_at_scale": res})
    assert line(text, "Game 1, discrete: <= 1.1x").endswith(f"| not met: {n - 1} of {n} seeds |")
    assert line(text, "Game 1, continuous: an adversarial learner").endswith("| met |")
    assert "expert queries 0" in line(text, "Game 1, discrete: <= 1.1x")


def test_all_games_section_verdicts_follow_the_numbers(tmp_path):
    """Notebook 08's verdicts come from the per-game seed means: lift every game to the
    targets and they read met; drop one game and it is named."""
    import copy

    res = json.loads((paths.RESULTS / "08_all_games_from_pixels_and_text.json").read_text())
    for t in res["per_game_by_action_type"].values():
        for e in t.values():
            for row in e.values():
                row["success"]["mean"], row["ratio"]["mean"] = 1.0, 1.05
    text = report(tmp_path, {"08_all_games_from_pixels_and_text": res})
    assert line(text, "discrete: at least 95% success on each").endswith("| met |")
    assert line(text, "discrete: at most 1.2x").endswith("| met |")
    assert line(text, "discrete: at least 90% success on the held-out").endswith("| met |")
    worse = copy.deepcopy(res)
    worse["per_game_by_action_type"]["discrete"]["9"]["bc"]["success"]["mean"] = 0.9
    worse["per_game_by_action_type"]["discrete"]["3"]["bc"]["ratio"]["mean"] = 1.3
    worse["per_game_by_action_type"]["discrete"]["8"]["heldout"]["success"]["mean"] = 0.5
    text = report(tmp_path, {"08_all_games_from_pixels_and_text": worse})
    assert line(text, "discrete: at least 95% success on each").endswith("| not met (game 9) |")
    assert line(text, "discrete: at least 90% success on the held-out").endswith("| not met (game 8) |")
    assert line(text, "discrete: at most 1.2x").endswith("| not met (game 3) |")
    worse["per_game_by_action_type"]["discrete"]["10"]["bc"]["success"]["mean"] = 0.8
    text = report(tmp_path, {"08_all_games_from_pixels_and_text": worse})  # named in numeric order
    assert line(text, "discrete: at least 95% success on each").endswith("| not met (games 9, 10) |")
