# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.6
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 06 · Beyond the paper: why GAIL fails here, and what fixes it
#
# The paper closes on an open question. Its image-based InfoGAIL agent, and to a lesser
# degree its BC agent, act at random in states the expert never visited (the "DAgger
# problem"); the authors suggest inverse RL or multi-task learning as ways out. This notebook
# measures five candidate explanations and remedies, each over several seeds with 95%
# bootstrap confidence intervals:
#
# 1. **Reward bias.** Success ends the episode, so a per-step reward's sign decides whether
#    the learner wants to reach the goal. We ablate the reward forms, DAC-style absorbing
#    states, and AIRL's reward, all warm-started from the same BC policy (Section 4.2's setup).
# 2. **Coverage.** DAgger, DART-style noisy demonstrations, and demonstrations whose start
#    cells cover the grid, against the paper's radius-3 BC, with quiver plots.
# 3. **The representation.** Linear probes from each learned representation to the agent's
#    and Goal0's cells: does the CNN lose the positions, or does the policy fail to use them?
# 4. **An agent that reaches the expert.** Our headline target: an image agent trained from
#    100 demonstrations within 1.1x the expert's steps at >= 99% success on random Game 1 layouts.
# 5. **Multi-task.** One network for all 11 games; the target is >= 95% success on each.
#
# Every experiment is one library call per (variant, seed) (`visgail.studies.reward_ablation`,
# `visgail.studies.coverage`, `visgail.studies.probes`, `visgail.studies.target_agent`,
# `visgail.studies.multitask`); `visgail.studies.sweep.run_sweep` spreads the calls over `workers` processes and caches each finished one under
# `runs/06_beyond_the_dagger_problem/`, so an interrupted run resumes where it stopped
# (delete that folder to recompute). Intervals are percentile bootstraps of the mean over
# seeds (`visgail.studies.stats`); with 5 seeds read them as the spread of the seed mean, not as
# exact 95% coverage.
#
# Outputs: `figures/06_*.png` and `results/06_beyond_the_dagger_problem.json`.

# %% tags=["parameters"]
seed = 0  # first seed; the runs use seeds seed .. seed + n_seeds - 1
n_seeds = 5  # seeds per variant (issue 5: at least 5)
quick = False  # tiny budgets (and 2 seeds) for the tests
budget = "cpu"  # "cpu": this machine's sizes; "paper": the paper's (GAIL parts) and the (visgail.budgets)
output_dir = ""  # "" writes to the repo's figures/, results/, runs/; else under output_dir
workers = 2  # processes for the seed sweeps, one torch thread each

# %%
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch

from visgail import paths
from visgail.budgets import budget_parameters, study_budget
from visgail.plots.beyond import plot_ci_bars, plot_per_game, plot_probe_r2, plot_rounds
from visgail.plots.frames import save_figure
from visgail.plots.policy import plot_action_field
from visgail.studies.coverage import VARIANTS as COVERAGE_VARIANTS
from visgail.studies.coverage import coverage_reference, field_from_dict, run_coverage_variant
from visgail.studies.gallery import save_json
from visgail.studies.multitask import run_multitask
from visgail.studies.probes import gail_manyhot_probe, probe_gail_run, run_probes
from visgail.studies.reward_ablation import run_reward_variant
from visgail.studies.stats import format_ci, summarise
from visgail.studies.sweep import run_sweep
from visgail.studies.target_agent import TARGET_RATIO, TARGET_SUCCESS, run_target_agent

torch.set_num_threads(1)
NAME = "06_beyond_the_dagger_problem"
globals().update(budget_parameters(NAME, budget, quick))  # "paper": the sizes replace those above
study = study_budget(budget, quick)  # the studies' budget: "full" (cpu), "paper" or "quick"
if quick:
    n_seeds = min(n_seeds, 2)
SEEDS = list(range(seed, seed + n_seeds))
figures_dir, results_dir, runs_dir = paths.output_dirs(output_dir, budget)
run_root = runs_dir / NAME
timing = {}


def sweep(section, fn, jobs):
    # run_sweep with this notebook's cache folder and workers, timed per section
    t0 = time.perf_counter()
    out = run_sweep(fn, jobs, cache_dir=run_root / "sweeps" / study / section, workers=workers, desc=section)
    timing[section] = round(time.perf_counter() - t0, 1)
    return out


def ci_frame(rows, by, metrics, digits=2):
    # one row per group, one "mean [lo, hi] (n)" column per metric
    tables = {m: summarise(rows, by, m) for m in metrics}
    keys = [by] if isinstance(by, str) else list(by)
    frame = pd.DataFrame([{k: r[k] for k in keys} for r in tables[metrics[0]]])
    for m in metrics:
        frame[m] = [format_ci(r, digits) for r in tables[m]]
    return frame.set_index(keys), tables


print(f"budget {budget!r} (studies: {study!r}), seeds {SEEDS}, {workers} worker(s)")

# %% [markdown]
# ## 1 · Reward bias: which adversarial reward lets the learner reach the goal?
#
# All variants start from one BC policy per seed, trained on Section 4.2's 1000
# demonstrations (Goal0 at (5, 5), the agent within 3 of it), and then run GAIL with the agent
# spawned anywhere; only the reward changes. A reward that pays for survival should
# pull success below the BC start, one that pays for ending should keep or raise it.
#
# | variant | per-step reward | sign |
# |---|---|---|
# | `infogail` | `2 + 0.1 f` (InfoGAIL's code, `f` the critic's score) | mostly positive: pays for surviving |
# | `neg_log_1m_d` | `-log(1 - sigmoid f)` | never negative |
# | `log_d` | `log sigmoid f` | never positive: pays for ending |
# | `critic` | `f` | either |
# | `+absorbing` | DAC: success leads to an absorbing state whose reward the critic learns | the learner is told what ending is worth |
# | `+detached` | control: the critic does not train the shared CNN (what `+absorbing` also needs) | as its base |
# | `airl` | AIRL's `f(s, s') - log pi(a|s)` with `f = g(s) + gamma h(s') - h(s)` | either |

# %%
REWARD_VARIANTS = [
    "infogail",
    "neg_log_1m_d",
    "log_d",
    "critic",
    "infogail+absorbing",
    "log_d+absorbing",
    "infogail+detached",
    "airl",
]
reward_dir = run_root / "reward"
reward_runs = sweep(
    "reward",
    run_reward_variant,
    [dict(variant=v, seed=s, budget=study, out_dir=str(reward_dir)) for v in REWARD_VARIANTS for s in SEEDS],
)
reward_rows = [
    {"variant": r["variant"], "seed": r["seed"], "success_rate": r["success_rate"], "steps": r["steps_mean"]}
    for r in reward_runs
]
bc_rows = {
    r["seed"]: {
        "variant": "BC start",
        "seed": r["seed"],
        "success_rate": r["bc"]["eval"]["success_rate"],
        "steps": r["bc"]["eval"]["steps_mean"],
    }
    for r in reward_runs
}
reward_rows = list(bc_rows.values()) + reward_rows
reward_table, reward_ci = ci_frame(reward_rows, "variant", ["success_rate", "steps"])
reward_table

# %%
fig, axes = plt.subplots(1, 2, figsize=(13, 4), layout="constrained")
order = ["BC start", *REWARD_VARIANTS]
plot_ci_bars(
    reward_rows,
    "success_rate",
    order=order,
    ax=axes[0],
    ylabel="success rate (fraction of layouts)",
    title="Success after GAIL from the BC start (Goal0 at (5, 5), spawn anywhere)",
)
plot_ci_bars(
    reward_rows,
    "steps",
    order=order,
    ax=axes[1],
    ylabel="steps to Goal0 (cap 300)",
    title="Steps to the goal (lower is better)",
)
save_figure(fig, figures_dir / "06_reward_ablation.png")
plt.show()

# %% [markdown]
# Training curves: goals reached per layout in each iteration's rollout window (the rollouts'
# own success rate is 1 whenever an episode ends, since only success ends one early).

# %%
curve_rows = [
    {"variant": r["variant"], "seed": r["seed"], "iteration": it, "goals_per_env": g}
    for r in reward_runs
    for it, g in zip(r["curves"]["iteration"], r["curves"]["goals_per_env"])
]
fig = plot_rounds(
    curve_rows,
    "goals_per_env",
    x="iteration",
    by="variant",
    xlabel="GAIL iteration",
    ylabel="goals reached per layout per iteration",
)
save_figure(fig, figures_dir / "06_reward_curves.png")
plt.show()

# %% [markdown]
# ## 2 · Coverage: DAgger, DART and demonstrations that cover the grid
#
# Section 4.2's setup with the paper's CNN and continuous actions: Goal0 at (5, 5), the
# learner evaluated with the agent spawned anywhere. `bc` is the paper's BC (demonstrations
# start within 3 of the goal); `dart` adds more noise to those demonstrations; `spawn_anywhere`
# starts the demonstrations anywhere; `dagger` continues `bc` with rounds in which the
# scripted expert labels the states the learner visits. Every variant gets the same BC
# compute. "Unvisited" cells are those the radius-3 demonstrations never reach, the same cells
# for every variant.

# %%
coverage_runs = sweep(
    "coverage", run_coverage_variant, [dict(variant=v, seed=s, budget=study) for v in COVERAGE_VARIANTS for s in SEEDS]
)
coverage_refs = sweep("coverage_reference", coverage_reference, [dict(seed=s, budget=study) for s in SEEDS])
coverage_rows = [
    {
        "variant": r["variant"],
        "seed": r["seed"],
        "success_rate": r["eval"]["success_rate"],
        "steps": r["eval"]["mean"],
        "cos_unvisited": r["agreement"]["unvisited"]["mean_cos"],
        "cos_visited": r["agreement"]["visited"]["mean_cos"],
        "expert_labels": r["n_frames"],
    }
    for r in coverage_runs
]
coverage_rows += [
    {
        "variant": name,
        "seed": s,
        "success_rate": ref[name]["success_rate"],
        "steps": ref[name]["mean"],
        "cos_unvisited": None,
        "cos_visited": None,
        "expert_labels": None,
    }
    for s, ref in zip(SEEDS, coverage_refs)
    for name in ("expert", "random")
]
coverage_table, coverage_ci = ci_frame(coverage_rows, "variant", ["success_rate", "steps"])
cos_table, coverage_cos = ci_frame(
    [r for r in coverage_rows if r["cos_unvisited"] is not None],
    "variant",
    ["cos_unvisited", "cos_visited", "expert_labels"],
    digits=3,
)
coverage_table.join(cos_table)

# %%
first = {r["variant"]: r for r in coverage_runs if r["seed"] == SEEDS[0]}
fig, axes = plt.subplots(1, len(COVERAGE_VARIANTS), figsize=(4.4 * len(COVERAGE_VARIANTS), 4.2), layout="constrained")
for ax, name in zip(axes, COVERAGE_VARIANTS):
    r = first[name]
    plot_action_field(
        field_from_dict(r["field"]),
        ax,
        visited=np.array(r["visited_own"]),
        colorbar=name == COVERAGE_VARIANTS[-1],
        title=f"{name} (seed {SEEDS[0]}): shaded = cells in its training data",
    )
fig.suptitle("Mean action in every cell, coloured by its cosine with the expert's (Goal0 at (5, 5))", fontsize=11)
save_figure(fig, figures_dir / "06_coverage_quivers.png")
plt.show()
fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), layout="constrained")
cover_order = ["expert", *COVERAGE_VARIANTS, "random"]
plot_ci_bars(
    coverage_rows,
    "success_rate",
    order=cover_order,
    ax=axes[0],
    ylabel="success rate",
    title="Success, agent spawned anywhere",
)
plot_ci_bars(
    [r for r in coverage_rows if r["cos_unvisited"] is not None],
    "cos_unvisited",
    order=list(COVERAGE_VARIANTS),
    ax=axes[1],
    ylabel="mean cosine with the expert",
    title="Agreement on cells the radius-3 demonstrations never visit",
)
save_figure(fig, figures_dir / "06_coverage.png")
plt.show()

# %% [markdown]
# ## 3 · What the representation encodes
#
# A ridge probe (features standardised, penalty chosen by grouped cross-validation on the
# training layouts) reads the agent's and Goal0's cells off each representation, on layouts
# no encoder was trained on. Baselines: the same architecture at its random initialisation,
# and the raw input. The GAIL-trained encoders are the CNN of the `infogail` runs of part 1
# and many-hot encoders trained with notebook 02's GAIL settings. R² is over the four
# coordinates (agent x, y; Goal0 x, y), pooled per target.

# %%
probe_runs = sweep("probes", run_probes, [dict(seed=s, budget=study) for s in SEEDS])
gail_image_probes = sweep(
    "probes_gail_image",
    probe_gail_run,
    [
        dict(run_dir=str(reward_dir / study / "infogail" / f"seed{s}"), seed=s, budget=study, label="CNN (paper), GAIL")
        for s in SEEDS
    ],
)
gail_manyhot_probes = sweep(
    "probes_gail_manyhot",
    gail_manyhot_probe,
    [
        dict(
            seed=s,
            layers=layers,
            budget=study,
            run_dir=str(run_root / "gail_manyhot" / study / f"layers{layers}" / f"seed{s}"),
        )
        for layers in (1, 2)
        for s in SEEDS
    ],
)
probe_rows = [row for run in probe_runs for row in run["rows"]] + gail_image_probes + gail_manyhot_probes
probe_table, probe_ci = ci_frame(
    probe_rows, "encoder", ["r2_agent", "r2_goal", "cell_acc_agent", "cell_acc_goal"], digits=3
)
probe_table

# %%
probe_order = list(dict.fromkeys(r["encoder"] for r in probe_rows))
fig, axes = plt.subplots(2, 1, figsize=(13, 7), layout="constrained")
plot_probe_r2(probe_rows, order=probe_order, ax=axes[0], title="Linear probes: R² of the agent's and Goal0's cells")
plot_probe_r2(
    probe_rows,
    targets=("cell_acc_agent", "cell_acc_goal"),
    order=probe_order,
    floor=0.0,
    ax=axes[1],
    ylabel="exact cell read-out (fraction)",
    title="The same probes: fraction of exactly decoded cells",
)
save_figure(fig, figures_dir / "06_probes.png")
plt.show()

# %% [markdown]
# ## 4 · An image agent that reaches the expert from 100 demonstrations
#
# The paper's CNN cannot learn Game 1 from 100 random-layout demonstrations (notebook 05, and
# the issue-3 note in the report). Our agent changes the encoder, not the data:
# `visgail.learn.keypoints.CellKeypointEncoder` pools the frame to one value per grid cell and reads
# out expected cell coordinates (a spatial soft-argmax), so what it learns about a colour in
# one cell holds in every cell. It is trained by BC on the 100 demonstrations and their 8
# mirror images (the games' rules and our renderer are exactly symmetric), then refined by a
# few DAgger rounds; the extra expert labels are counted and reported. Evaluated with sampled
# actions on 500 random layouts per seed, against the noisy expert on the same layouts.

# %%
target_runs = sweep(
    "target",
    run_target_agent,
    [dict(seed=s, action_type=a, budget=study) for a in ("discrete", "continuous") for s in SEEDS],
)
target_rows = [
    {
        "action_type": r["action_type"],
        "seed": r["seed"],
        "ratio": r["ratio"],
        "success_rate": r["sampled"]["success_rate"],
        "steps": r["sampled"]["mean"],
        "expert_steps": r["expert"]["mean"],
        "bc_steps": r["bc_sampled"]["mean"],
        "expert_labels": r["n_expert_labels"],
        "met": float(r["met"]),
    }
    for r in target_runs
]
target_table, target_ci = ci_frame(
    target_rows, "action_type", ["ratio", "success_rate", "steps", "expert_steps", "bc_steps", "expert_labels"]
)
print(pd.DataFrame(target_rows).to_string(index=False))
target_table

# %%
fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), layout="constrained")
plot_ci_bars(
    {a: [r["ratio"] for r in target_rows if r["action_type"] == a] for a in ("discrete", "continuous")},
    "ratio",
    ax=axes[0],
    reference_lines={f"target {TARGET_RATIO}x": TARGET_RATIO, "expert": 1.0},
    ylabel="agent steps / expert steps",
    title="Steps relative to the expert (random Game 1 layouts)",
)
plot_ci_bars(
    {a: [r["success_rate"] for r in target_rows if r["action_type"] == a] for a in ("discrete", "continuous")},
    "success_rate",
    ax=axes[1],
    reference_lines={f"target {TARGET_SUCCESS:.0%}": TARGET_SUCCESS},
    ylabel="success rate",
    title="Success (random Game 1 layouts)",
)
axes[1].set_ylim(0.9, 1.005)
save_figure(fig, figures_dir / "06_target_agent.png")
plt.show()

# %% [markdown]
# ## 5 · One network for all 11 games
#
# A single keypoint network for the 11 games, discrete moves, BC on 100 demonstrations per game
# plus DAgger rounds. A picture cannot say which goal a mission names in some games (Game 2's
# order, the target cells of Games 6-8, Game 9's tile type, Game 11's half), nor which
# waypoints were already passed, so the network also gets a task vector: the game's one-hot,
# those mission fields, and the waypoints visited so far (`visgail.learn.multitask.task_features`).
# That input is part of the result.

# %%
mt_runs = sweep("multitask", run_multitask, [dict(seed=s, budget=study) for s in SEEDS])
mt_rows = [
    {
        "game": int(g),
        "seed": s,
        "variant": "multi-task agent",
        "success_rate": res["success_rate"],
        "steps": res["mean"],
    }
    for s, run in zip(SEEDS, mt_runs)
    for g, res in run["per_game"].items()
]
mt_rows += [
    {"game": int(g), "seed": s, "variant": "expert", "success_rate": res["success_rate"], "steps": res["mean"]}
    for s, run in zip(SEEDS, mt_runs)
    for g, res in run["expert"].items()
]
mt_table, mt_ci = ci_frame(mt_rows, ["variant", "game"], ["success_rate", "steps"])
mt_table.loc["multi-task agent"]

# %%
fig = plot_per_game(mt_rows, threshold=0.95, title="Success per game: one network for all 11 games")
save_figure(fig, figures_dir / "06_multitask.png")
plt.show()
print(f"extra DAgger labels per seed: {[run['dagger_labels'] for run in mt_runs]}")

# %% [markdown]
# ## Summary and results file
#
# The targets are checked per seed and on the seed mean; `results/06_beyond_the_dagger_problem.json`
# keeps every per-seed value, its interval, the wall time of each sweep and the settings, and
# `paper/REPRODUCTION.md` reads it (`make report`).

# %%
game_success = {r["game"]: r for r in mt_ci["success_rate"] if r["variant"] == "multi-task agent"}
targets = {
    "game1": {
        a: {
            "ratio": next(r for r in target_ci["ratio"] if r["action_type"] == a),
            "success_rate": next(r for r in target_ci["success_rate"] if r["action_type"] == a),
            "seeds_met": int(sum(r["met"] for r in target_rows if r["action_type"] == a)),
            "n_seeds": len(SEEDS),
        }
        for a in ("discrete", "continuous")
    },
    "per_game": {str(g): game_success[g] for g in sorted(game_success)},
    "games_at_95": [g for g in sorted(game_success) if game_success[g]["mean"] >= 0.95],
    "thresholds": {"ratio": TARGET_RATIO, "success": TARGET_SUCCESS, "per_game_success": 0.95},
}
for a, t in targets["game1"].items():
    print(
        f"Game 1, {a}: ratio {format_ci(t['ratio'], 3)}, success {format_ci(t['success_rate'], 3)}; "
        f"target met on {t['seeds_met']} of {t['n_seeds']} seeds"
    )
print(f"games at >= 95% success (seed mean): {targets['games_at_95']} of {len(game_success)}")
results = {
    "notebook": NAME,
    "parameters": {
        "seed": seed,
        "n_seeds": n_seeds,
        "quick": quick,
        "workers": workers,
        "budget": study,
        "budget_profile": budget,
    },
    "precision": "fp32",  # every study here runs at GAILConfig's default precision or without autocast
    "seeds": SEEDS,
    "reward_bias": {"variants": REWARD_VARIANTS, "rows": reward_rows, "ci": reward_ci, "curves": curve_rows},
    "coverage": {"variants": list(COVERAGE_VARIANTS), "rows": coverage_rows, "ci": coverage_ci | coverage_cos},
    "probes": {"rows": probe_rows, "ci": probe_ci},
    "target": {"rows": target_rows, "ci": target_ci},
    "multitask": {"rows": mt_rows, "ci": mt_ci, "dagger_labels": [run["dagger_labels"] for run in mt_runs]},
    "targets": targets,
    "timing_s": timing,
    "settings": {
        "reward_bias": reward_runs[0]["config"] | {"bc": "visgail.studies.reward_ablation.bc_start"},
        "cpu_s": {
            "reward": sum(r["gail_cpu_s"] for r in reward_runs),
            "coverage": sum(r["cpu_s"] for r in coverage_runs),
            "probes": sum(r["cpu_s"] for r in probe_runs),
            "target": sum(r["cpu_s"] for r in target_runs),
            "multitask": sum(r["cpu_s"] for r in mt_runs),
        },
        "intervals": "95% percentile bootstrap of the mean over seeds (visgail.studies.stats, 10000 resamples)",
    },
}
print("wrote", save_json(results, results_dir / f"{NAME}.json"))
print("sweep wall times (s):", timing)
