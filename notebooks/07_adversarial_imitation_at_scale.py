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
# # 07 · Adversarial imitation at real budgets, without expert queries
#
# Notebook 06 measured the GAIL family at 2,560 policy steps a run: too few for any episode to
# end inside an iteration, so it could not tell a failing method from an unfinished one. Its
# expert-level agent also asked the expert for about 2,000 DAgger labels, which GAIL's setting
# does not allow. Here every learner sees the paper's setting only: Game 1 on fully random
# layouts (Goal0 anywhere, the agent anywhere), **100 expert demonstrations recorded once, and
# no expert call after that**. The headline runs (`log D` from a BC start, 5 seeds per action
# type) train for **1,003,520 policy env-steps** (490 iterations: the 1,000,000), every
# comparison for 401,408 (196 iterations; why: below).
#
# What every run shares (`visgail.studies.adversarial.BASE`, beyond the paper where marked):
#
# - the cell-keypoint encoder (`visgail.learn.keypoints`) for policy, value net and
#   discriminator, cheap enough for millions of steps;
# - PPO (`visgail.learn.ppo`, 4 epochs, minibatches of 256) as the policy optimiser, TRPO in one
#   comparison;
# - rollouts of whole episodes: 64 layouts x 32 steps = 2,048 steps an iteration, episodes carried
#   across iterations until success or the 300-step cap (`GAILConfig.rollout = "episodes"`);
# - a discriminator with **its own encoder** (`shared_encoder=False`); one comparison keeps
#   the paper's shared encoder (Fig. 2), where the discriminator's loss also trains the policy's
#   features;
# - a BC start on the demonstrations and their 8 mirror images (`visgail.learn.augment`), except
#   in the from-scratch comparison.
#
# Evaluation as in notebook 05: one episode on each of 500 fresh layouts per seed, sampled
# actions, a capped episode counts as 300 steps, the noisy expert (noise 0.1) on the same layouts
# as the reference. Budget curves show 100 layouts every 57,344 steps (28 iterations). Intervals are 95%
# percentile bootstraps of the seed mean (`visgail.studies.stats`); with 5 seeds read them as
# the spread of the seed mean.
#
# Each (variant, seed) is one call of `visgail.studies.adversarial.run_adversarial`;
# `visgail.studies.sweep.run_sweep` spreads them over `workers` processes and caches each
# finished one under `runs/07_adversarial_imitation_at_scale/`, and each run keeps its
# checkpoint there, so an interrupted notebook resumes where it stopped.
#
# Outputs: `figures/07_*.png` and `results/07_adversarial_imitation_at_scale.json`.

# %% tags=["parameters"]
seed = 0  # first seed; the headline runs use seeds seed .. seed + n_seeds - 1
n_seeds = 5  # seeds of the headline runs (issue 9: at least 5)
quick = False  # tiny budgets (and 2 seeds) for the tests
budget = "cpu"  # "cpu": this machine's sizes; "paper": the paper's (GAIL parts) and the (visgail.budgets)
output_dir = ""  # "" writes to the repo's figures/, results/, runs/; else under output_dir
workers = 2  # processes for the sweeps, one torch thread each
yardstick_seeds = 1  # seeds of the many-hot MLP yardstick (1: seed 0, discrete; more: both action types)

# %%
import dataclasses
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch

from visgail import paths
from visgail.budgets import budget_parameters, study_budget
from visgail.env.datasets import expert_dataset
from visgail.plots.adversarial import plot_budget_curves, plot_reward_field, plot_reward_vs_success
from visgail.plots.beyond import colour, plot_ci_bars
from visgail.plots.frames import save_figure
from visgail.studies.action_field import visited_cells
from visgail.studies.adversarial import BUDGETS, run_adversarial
from visgail.studies.gallery import save_json
from visgail.studies.recurrent_bc import run_recurrent_bc
from visgail.studies.stats import ci_row, format_ci
from visgail.studies.sweep import job_key, run_sweep
from visgail.studies.target_agent import TARGET_RATIO, TARGET_SUCCESS

torch.set_num_threads(1)
NAME = "07_adversarial_imitation_at_scale"
globals().update(budget_parameters(NAME, budget, quick))  # "paper": the sizes replace those above
study = study_budget(budget, quick)  # the studies' budget: "full" (cpu), "paper" or "quick"
if isinstance(yardstick_seeds, bool) or not isinstance(yardstick_seeds, int) or yardstick_seeds < 1:
    raise ValueError(f"yardstick_seeds must be a positive integer, got {yardstick_seeds!r}")
if quick:
    n_seeds = min(n_seeds, 2)
    yardstick_seeds = 2  # the quick run also takes the yardstick's 5-seed path
SEEDS = list(range(seed, seed + n_seeds))
ACTION_TYPES = ("discrete", "continuous")
figures_dir, results_dir, runs_dir = paths.output_dirs(output_dir, budget)
run_root = runs_dir / NAME
timing = {}
B = BUDGETS[study]
HEADLINE = "quick" if study == "quick" else "paper"  # the headline runs' budget: 1,003,520 steps
H = BUDGETS[HEADLINE]
for label, b in (("comparisons", B), ("headline", H)):
    print(
        f"{label}: {b.iterations} iterations x {b.num_envs * b.n_steps} steps = "
        f"{b.iterations * b.num_envs * b.n_steps:,} policy env-steps a run"
    )
print(f"budget {budget!r} (studies: {study!r}, headline {HEADLINE!r}); seeds {SEEDS}, {workers} worker(s)")


# the budgets' values join every cache key and checkpoint folder: a changed budget recomputes
CONTEXT = {"budget": dataclasses.asdict(B), "headline": dataclasses.asdict(H)}


def job(variant, s, action_type="discrete", start="bc", optimizer="ppo", obs="image", budget_name=None):
    # one run_adversarial call (at the notebook's study budget unless budget_name says
    # otherwise), its checkpoint folder under this notebook's runs/, and one folder of BC
    # starts for all runs (the comparisons load seed 0's from the headline run's)
    name = f"{variant}_{action_type}_{start}_{optimizer}_{obs}"
    args = dict(variant=variant, seed=s, action_type=action_type, start=start, optimizer=optimizer, obs=obs)
    args["budget"] = budget_name or study
    key = job_key(run_adversarial, args, CONTEXT)
    folders = {
        "run_dir": run_root / "runs" / study / name / f"seed{s}-{key[-12:]}",
        "bc_dir": run_root / "runs" / study / "bc_starts",
    }
    return args | {k: str(v) for k, v in folders.items()}


def sweep(section, jobs, fn=run_adversarial):
    # run_sweep of fn with this notebook's cache folder and workers, timed per section
    t0 = time.perf_counter()
    out = run_sweep(
        fn, jobs, cache_dir=run_root / "sweeps" / study / section, workers=workers, desc=section, context=CONTEXT
    )
    timing[section] = round(time.perf_counter() - t0, 1)
    return out


def in_order(runs):
    # runs (or rows) in the order they are shown: discrete first, then by seed
    return sorted(runs, key=lambda r: (ACTION_TYPES.index(r["action_type"]), r["seed"]))


def row(run):
    # the per-seed numbers of one run, as a flat dict
    return {
        "variant": run["variant"],
        "action_type": run["action_type"],
        "start": run["start"],
        "optimizer": run["optimizer"],
        "obs": run["obs"],
        "seed": run["seed"],
        "env_steps": run["curve"][-1]["env_steps"],
        "ratio": run["ratio"],
        "success": run["final"]["success_rate"],
        "steps": run["final"]["mean"],
        "expert_steps": run["expert"]["mean"],
        "bc_ratio": None if run["bc_start"] is None else run["bc_start"]["mean"] / run["expert"]["mean"],
        "bc_success": None if run["bc_start"] is None else run["bc_start"]["success_rate"],
        "expert_queries": run["expert_queries"],
        "cpu_s": run["cpu_s"],
    }


# %% [markdown]
# ## Which runs get 5 seeds
#
# One iteration (2,048 policy steps) costs 0.3 to 2.4 s on one core of the machines this
# project has run on (`benchmarks/bench_train.py --only-keypoint-ppo --threads 1`; the README
# records them). In the committed run (an AMD EPYC with AVX2, 2026-12-23) a 1,003,520-step run
# from a BC start, its evaluations included, took 245-269 CPU-s with discrete moves and 304-343
# with continuous ones (206-214 and 257-283 on an earlier host that day, 294-332 and 323-361 on a
# later one, bit for bit the same runs), and the many-hot yardstick, an MLP on the 10x10x3 world,
# 76 CPU-s at 401,408 steps. 1M
# steps for all 18 runs and the recurrent BC agent took about 58 minutes on two cores of an
# earlier host, over the 45 (`budget="paper"` runs it: the README reports that run). So
# the 10 headline runs, on which the targets are measured, get the 1,003,520 steps (490
# iterations, a curve point every 49 = 100,352 steps), and each comparison gets 401,408. The
# comparisons from a BC start load seed 0's from the headline run (`bc_dir`,
# `visgail.studies.bc_cache`: the same weights, bit for bit). The committed run, from empty
# `runs/` and `data/`, took **2,377 s (39.6 minutes)**, within the 45: headline 1,497 s,
# recurrent BC 380 s, comparisons 484 s (the run before it, with the continuous recurrent BC
# agent at 80 epochs, took 2,826 s on a host about 5% slower on the same runs). The many-hot
# yardstick runs on seed 0 (discrete) here; `yardstick_seeds=5` (the paper budget's) adds seeds 1-4
# and the continuous seeds, for target 2 (below).
#
# What the headline curves show (committed run, seed means on 100 layouts): with discrete moves
# they are flat from the first point (6.3-6.7 steps to the goal from 100,352 to 1,003,520
# steps, the expert 6.5, 100% success at every point); with continuous moves they fall from
# 9.7-10.4 steps (98.4-98.6% success) over the first two points to 5.2-5.4 (the expert 5.05,
# 100%) from 501,760 to 802,816 steps, and end at 5.9-6.5 (99.6-99.8%). Both plateau well
# before 1M: more steps would not change the verdicts. Among the comparisons the positive-reward
# collapses show at the first curve point; over its last three points the from-scratch run
# holds 90-93% success at 82-97 steps, and DAC's absorbing run swings between 27% and 96%.
#
# **5 seeds:** `log D` from a BC start, both action types (10 runs): the runs the targets are
# measured on. **One seed (seed 0, discrete):** every comparison (the other rewards, the
# shared encoder, from scratch, TRPO, the many-hot yardstick), enough to see a collapse or a
# plateau, not to rank close variants.

# %%
# continuous runs first (the longer ones), so that the two workers finish together; shown in order
finished = sweep("headline", [job("log_d", s, a, budget_name=HEADLINE) for a in reversed(ACTION_TYPES) for s in SEEDS])
headline_runs = in_order(finished)
headline_rows = [row(r) for r in headline_runs]
print(
    pd.DataFrame(headline_rows).drop(columns=["variant", "start", "optimizer", "obs"]).round(3).to_string(index=False)
)

# %% [markdown]
# ## Budget curves: `log D` from a BC start, 5 seeds
#
# Success and steps to the goal against policy env-steps, the BC start and the expert (each
# the mean over the same seeds, on the 500 final layouts) as horizontal lines.

# %%
fig, axes = plt.subplots(2, 2, figsize=(10, 6.8), layout="constrained")
for j, a in enumerate(ACTION_TYPES):
    runs = [r for r in headline_runs if r["action_type"] == a]
    refs_success = {
        "BC start": float(np.mean([r["bc_start"]["success_rate"] for r in runs])),
        "expert": float(np.mean([r["expert"]["success_rate"] for r in runs])),
    }
    refs_steps = {
        "BC start": float(np.mean([r["bc_start"]["mean"] for r in runs])),
        "expert": float(np.mean([r["expert"]["mean"] for r in runs])),
    }
    plot_budget_curves(
        {"log D, BC start": runs}, "success_rate", reference_lines=refs_success, ax=axes[0, j], title=f"{a}: success"
    )
    plot_budget_curves(
        {"log D, BC start": runs},
        "mean",
        reference_lines=refs_steps,
        ax=axes[1, j],
        title=f"{a}: steps to the goal",
    )
save_figure(fig, figures_dir / "07_budget_curves.png")
plt.show()

# %% [markdown]
# ## A recurrent BC agent: memory, the 8 symmetries and Goal1 redrawn, no adversary
#
# Notebook 08's agent (`visgail.learn.mission_policy.MissionPolicy`: per-cell features, keypoint
# summaries and a 16-wide GRU over time steps; without the frame context notebook 08 added
# later for Game 3, `visgail.studies.recurrent_bc.NETWORK`; Game 1's mission text is the same in every
# episode, so what it adds over the keypoint policy is memory) trained by BC on whole
# demonstrations: the same 100 each seed's adversarial runs see, under the square's 8
# symmetries (800 episodes), each also in `B.recurrent_distractors` copies with Goal1 redrawn
# (`visgail.learn.augment.move_distractor`: Goal1 neither blocks nor ends an episode and the
# expert ignores it, so a copy is as likely a layout as the original, with the same moves; an
# epoch shows one version of each of the 800, drawn anew), the learning rate annealed on a
# cosine from 1e-3 towards 0: with continuous moves for 40 epochs from the best of 3
# initialisations by training loss after 8 epochs (`B.recurrent_bc`,
# `visgail.learn.bc_restarts.fit_bc`), with discrete moves for 20 epochs from one
# (`B.recurrent_bc_discrete`) (`visgail.studies.recurrent_bc.run_recurrent_bc`). No expert
# query after the demonstrations; evaluated on the same 500 layouts per seed as the runs above.
#
# Why each piece (measured outside this notebook, continuous seeds 0-9, README): the continuous
# loss starts on a plateau near 1.4 (the mean move, not the goal's direction) that an
# initialisation leaves after 2 to 9 epochs, or now and then not at all (seed 1's own, 40.66x);
# the restarts remove that. A trained agent can also stall on a rare layout: without the
# copies, seed 2 headed for a bottom corner and stayed there on the 2 of its 500 layouts where
# Goal1 sat beside Goal0 on the bottom edge (1.241x at 99.6%); with Goal1 anywhere else the
# same agent reached Goal0 in 5-9 steps. The copies show the agent many more places of Goal1.
# With both, continuous seeds 0-9 end at 1.005-1.049x the expert's steps and 100% success
# after 80 epochs, and at 1.025-1.066x after 40 (103-117 CPU-s a run against 178-191), the
# setting used here.
# The discrete loss has no plateau, and 20 epochs from one initialisation gave seeds 0-9
# 1.0006-1.0058x at 100% (48-65 CPU-s a run, against 160-174 with the continuous recipe).
# In the committed run: 1.002-1.006x (discrete) and 1.027-1.066x (continuous), 100% success on
# every seed, so target 1 is met in both action types.

# %%
# continuous runs first (the longer ones), so that the two workers finish together; shown in order
recurrent_jobs = [dict(seed=s, action_type=a, budget=study) for a in reversed(ACTION_TYPES) for s in SEEDS]
finished = sweep("recurrent_bc", recurrent_jobs, run_recurrent_bc)
recurrent_runs = in_order(finished)
recurrent_rows = [
    {
        "action_type": r["action_type"],
        "seed": r["seed"],
        "ratio": r["ratio"],
        "success": r["final"]["success_rate"],
        "steps": r["final"]["mean"],
        "expert_steps": r["expert"]["mean"],
        "expert_queries": r["expert_queries"],
        "final_loss": r["history"][-1]["train_loss"],
        "init": r["restarts"]["chosen"],
        "init_losses": [round(x, 3) for x in r["restarts"]["losses"]],
        "cpu_s": r["cpu_s"],
    }
    for r in recurrent_runs
]
RECURRENT_TRAINING = {
    a: {k: getattr(B.recurrent_training(a), k) for k in ("epochs", "lr_schedule", "restarts", "restart_epochs")}
    for a in ACTION_TYPES
}
for a, t in RECURRENT_TRAINING.items():
    best = f", the best of {t['restarts']} initialisations by training loss after {t['restart_epochs']} epochs"
    print(
        f"recurrent BC, {a}: {t['epochs']} epochs ({t['lr_schedule']} learning rate) over "
        f"{recurrent_runs[0]['demonstrations']} episodes{best if t['restarts'] > 1 else ''}"
    )
print(pd.DataFrame(recurrent_rows).round(3).to_string(index=False))

# %% [markdown]
# ## Target 1: an agent at the expert's level, without expert queries
#
# The candidates are the BC start (BC on the demonstrations and their mirror images), the
# adversarial learner on top of it and the recurrent BC agent; per action type we report
# whichever has the lower mean ratio. The target: at most 1.1x the expert's steps with at least
# 99% success on **every** seed.


# %%
def per_seed(rows, key):
    return [float(r[key]) for r in sorted(rows, key=lambda r: r["seed"])]


RECURRENT = "recurrent BC (memory, 8 symmetries, Goal1 redrawn)"
target, target_frame = {}, []
for a in ACTION_TYPES:
    rows = [r for r in headline_rows if r["action_type"] == a]
    candidates = {
        "BC start (100 demos + mirror images)": (per_seed(rows, "bc_ratio"), per_seed(rows, "bc_success")),
        "log D GAIL from the BC start": (per_seed(rows, "ratio"), per_seed(rows, "success")),
        RECURRENT: tuple(
            per_seed([r for r in recurrent_rows if r["action_type"] == a], k) for k in ("ratio", "success")
        ),
    }
    best = min(candidates, key=lambda k: np.mean(candidates[k][0]))
    ratios, successes = candidates[best]
    met = [r <= TARGET_RATIO and s >= TARGET_SUCCESS for r, s in zip(ratios, successes)]
    target[a] = {
        "agent": best,
        "ratio": ci_row(ratios),
        "success": ci_row(successes),
        "expert_queries": ci_row([0.0] * len(ratios)),
        "seeds_met": int(sum(met)),
        "met": bool(all(met)),
    }
    for name, (rs, ss) in candidates.items():
        target_frame.append(
            {
                "action type": a,
                "agent": name,
                "ratio": format_ci(ci_row(rs), 3),
                "success": format_ci(ci_row(ss), 3),
                "seeds at target": int(sum(r <= TARGET_RATIO and s >= TARGET_SUCCESS for r, s in zip(rs, ss))),
            }
        )
print(f"target: ratio <= {TARGET_RATIO}, success >= {TARGET_SUCCESS:.0%} on each of {len(SEEDS)} seeds")
pd.DataFrame(target_frame)

# %%
fig, axes = plt.subplots(1, 2, figsize=(12.5, 4.2), layout="constrained")
for ax, key, bc_key, label in (
    (axes[0], "ratio", "bc_ratio", "agent steps / expert steps"),
    (axes[1], "success", "bc_success", "success rate"),
):
    table = {}
    for a in ACTION_TYPES:
        rows = [r for r in headline_rows if r["action_type"] == a]
        table[f"{a}: BC start"] = per_seed(rows, bc_key)
        table[f"{a}: + log D GAIL"] = per_seed(rows, key)
        table[f"{a}: recurrent BC"] = per_seed([r for r in recurrent_rows if r["action_type"] == a], key)
    refs = (
        {f"target {TARGET_RATIO}x": TARGET_RATIO, "expert": 1.0}
        if key == "ratio"
        else {f"target {TARGET_SUCCESS:.0%}": TARGET_SUCCESS}
    )
    plot_ci_bars(table, key, ax=ax, reference_lines=refs, ylabel=label, title=f"{label}: 500 random layouts per seed")
    if key == "ratio":
        ax.set_yscale("log")
save_figure(fig, figures_dir / "07_target.png")
plt.show()

# %% [markdown]
# ## The reward forms, the shared encoder, from scratch, TRPO and the many-hot yardstick
#
# One seed each (seed 0), discrete moves, 401,408 steps each. The `log D` curve is the
# headline's seed 0, 1,003,520 steps long (its table row is at that budget, the others at 401,408). `log_d+shared` is the paper's architecture (Fig. 2): one encoder, trained
# by both the discriminator's loss and the policy's. The many-hot yardstick is an MLP on the
# flattened 10x10x3 world (`ManyHotEncoder(layers=0)`), the setting of the standard imitation
# libraries: in the committed run GAIL lifts its BC start from 89.0% success and 6.38x the
# expert's steps to 100% and 1.082x, where the keypoint learners' BC start is already at 100%.

# %%
COMPARISONS = {
    "log D, many-hot MLP": job("log_d", seed, obs="manyhot"),
    "InfoGAIL reward (WGAN, 2 + 0.1 f)": job("infogail", seed),
    "-log(1 - D)": job("neg_log_1m_d", seed),
    "log D + absorbing (DAC)": job("absorbing", seed),
    "AIRL": job("airl", seed),
    "log D, shared encoder (Fig. 2)": job("log_d+shared", seed),
    "log D from scratch": job("log_d", seed, start="scratch"),
    "log D, TRPO": job("log_d", seed, optimizer="trpo"),
}
# submitted longest first (CPU-s of the committed run), so that the two workers finish together
LONGEST_FIRST = ["log D, TRPO", "AIRL", "InfoGAIL reward (WGAN, 2 + 0.1 f)", "log D, shared encoder (Fig. 2)"]
LONGEST_FIRST += [k for k in COMPARISONS if k not in LONGEST_FIRST]
finished = dict(zip(LONGEST_FIRST, sweep("comparisons", [COMPARISONS[k] for k in LONGEST_FIRST])))
comparison_runs = {k: finished[k] for k in COMPARISONS}
comparison_runs = {
    "log D (headline, seed 0)": next(r for r in headline_runs if r["action_type"] == "discrete" and r["seed"] == seed)
} | comparison_runs
comparison_rows = [{"run": k} | row(r) for k, r in comparison_runs.items()]
pd.DataFrame(comparison_rows)[
    ["run", "env_steps", "ratio", "success", "steps", "expert_steps", "bc_ratio", "bc_success", "cpu_s"]
].round(3)

# %%
first = next(iter(comparison_runs.values()))
refs = {"BC start": first["bc_start"]["success_rate"], "expert": first["expert"]["success_rate"]}
fig, axes = plt.subplots(1, 3, figsize=(15, 3.8), layout="constrained")
groups = {k: [r] for k, r in comparison_runs.items()}
rewards_only = {k: v for k, v in groups.items() if k in list(groups)[:6]}
plot_budget_curves(
    rewards_only, "success_rate", reference_lines=refs, ax=axes[0], title="reward forms and encoders: success (seed 0)"
)
rest = {k: v for k, v in groups.items() if k not in rewards_only or k == "log D (headline, seed 0)"}
plot_budget_curves(
    rest, "success_rate", reference_lines=refs, ax=axes[1], title="start, optimiser, input: success (seed 0)"
)
plot_budget_curves(groups, "disc_acc", ax=axes[2], title="discriminator accuracy (training batches)")
save_figure(fig, figures_dir / "07_comparisons.png")
plt.show()

# %% [markdown]
# ## Where a learner fails, why
#
# Left: each run's path through (mean reward the discriminator paid, success) over its budget
# curve; a path going right and down is a policy exploiting its discriminator. Right: the
# learned reward over the grid of one layout at the end of training, for the expert's action
# in each cell (AIRL: its `f`), Goal0 starred and the cells the 100 demonstrations visit dotted.

# %%
fig, ax = plt.subplots(figsize=(5.5, 4), layout="constrained")
plot_reward_vs_success(groups, ax=ax, title="reward paid against success (seed 0)")
save_figure(fig, figures_dir / "07_reward_vs_success.png")
plt.show()

demos = expert_dataset(1, B.n_demos, obs_type="image", action_type="discrete", seed=seed, progress=False)
visited = visited_cells(demos)
shown = [k for k in groups if k != "log D, many-hot MLP"][:6]
fig, axes = plt.subplots(2, 3, figsize=(12, 7), layout="constrained")
for ax, k in zip(axes.ravel(), shown):
    plot_reward_field(comparison_runs[k]["reward_field"], visited=visited, ax=ax, title=k)
save_figure(fig, figures_dir / "07_reward_fields.png")
plt.show()

# %% [markdown]
# ## Target 2: does an adversarial learner beat its BC start?
#
# Per action type and candidate: the learner's success interval over seeds against its BC
# start's. "Above" means the whole interval of the learner lies above the whole interval of
# the start. A BC start that already succeeds on nearly every layout leaves no room above it,
# so the steps are compared too: "below" when the learner's ratio interval lies under the
# start's. The candidates are the headline runs (`log D` on the keypoint encoder) and, with
# `yardstick_seeds` above 1 (the paper budget: 5), the many-hot MLP yardstick on that many seeds
# in both action types, at the comparisons' budget; `beats_bc_start` reports the candidate whose
# interval stands furthest above its start's.

# %%
YARDSTICK = "log D, many-hot MLP"
yardstick = {("discrete", seed): comparison_runs[YARDSTICK]}  # the comparison run is seed 0's
if yardstick_seeds > 1:
    todo = [(a, s) for a in ACTION_TYPES for s in range(seed, seed + yardstick_seeds) if (a, s) not in yardstick]
    yardstick |= dict(zip(todo, sweep("yardstick", [job("log_d", s, a, obs="manyhot") for a, s in todo])))
yardstick_rows = in_order(row(r) for r in yardstick.values())


def versus_bc_start(variant, rows):
    # a learner's success and ratio intervals over seeds against its BC start's
    after, before = ci_row(per_seed(rows, "success")), ci_row(per_seed(rows, "bc_success"))
    ratio, bc_ratio = ci_row(per_seed(rows, "ratio")), ci_row(per_seed(rows, "bc_ratio"))
    return {
        "variant": variant,
        "obs": rows[0]["obs"],
        "seeds": [r["seed"] for r in rows],
        "above": bool(after["lo"] > before["hi"]),
        "success": after,
        "bc_success": before,
        "ratio": ratio,
        "bc_ratio": bc_ratio,
        "ratio_below": bool(ratio["hi"] < bc_ratio["lo"]),
    }


beats, beats_table, beats_colours = {}, {}, {}
for a in ACTION_TYPES:
    candidates = {"log_d": [r for r in headline_rows if r["action_type"] == a]}
    if yardstick_seeds > 1:
        candidates["log_d (many-hot MLP)"] = [r for r in yardstick_rows if r["action_type"] == a]
    compared = {k: versus_bc_start(k, rows) for k, rows in candidates.items()}
    best = max(compared.values(), key=lambda c: (c["above"], c["success"]["lo"] - c["bc_success"]["hi"]))
    beats[a] = best | {"candidates": compared}
    for k, c in compared.items():
        print(
            f"{a}, {k}: success {format_ci(c['success'], 3)} vs BC start {format_ci(c['bc_success'], 3)}: "
            f"above = {c['above']}; ratio {format_ci(c['ratio'], 3)} vs {format_ci(c['bc_ratio'], 3)}: "
            f"below = {c['ratio_below']}"
        )
        beats_table[f"{a}: {k}, BC start"] = per_seed(candidates[k], "bc_success")
        beats_table[f"{a}: {k}"] = per_seed(candidates[k], "success")
        beats_colours[f"{a}: {k}, BC start"] = "0.75"  # every BC start grey, each learner in its colour
        beats_colours[f"{a}: {k}"] = colour(list(candidates).index(k))
    print(f"{a}: beats_bc_start reports {best['variant']!r} (above = {best['above']})")

# %%
fig, ax = plt.subplots(figsize=(2.2 + 1.1 * len(beats_table), 4.2), layout="constrained")
plot_ci_bars(
    beats_table,
    "success",
    ax=ax,
    reference_lines={"expert": 1.0},
    colours=beats_colours,
    ylabel="success rate",
    title="target 2: each learner against its BC start (500 random layouts per seed)",
)
save_figure(fig, figures_dir / "07_beats_bc_start.png")
plt.show()

# %% [markdown]
# ## Notebook 06's small budget beside this one
#
# Notebook 06 ran the reward forms for 20 iterations of 8 layouts x 16 steps (2,560 policy
# steps a run) on the paper's CNN; its verdicts are restated here at about 160 times that budget.

# %%
small = {}
small_path = results_dir / "06_beyond_the_dagger_problem.json"
if small_path.is_file():
    import json

    reward_ci = json.loads(small_path.read_text())["reward_bias"]["ci"]
    small = {r["variant"]: r for r in reward_ci.get("success_rate", [])}
names_06 = {
    "InfoGAIL reward (WGAN, 2 + 0.1 f)": "infogail",
    "-log(1 - D)": "neg_log_1m_d",
    "log D (headline, seed 0)": "log_d",
    "log D + absorbing (DAC)": "log_d+absorbing",
    "AIRL": "airl",
}
restated = [
    {
        "variant": k,
        "small_budget_success": small.get(v),
        "success": comparison_runs[k]["final"]["success_rate"],
        "ratio": comparison_runs[k]["ratio"],
    }
    for k, v in names_06.items()
]
pd.DataFrame(
    {
        "variant": r["variant"],
        "06, 2,560 steps: success (5 seeds)": "-"
        if r["small_budget_success"] is None
        else format_ci(r["small_budget_success"], 3),
        f"07, {B.iterations * B.num_envs * B.n_steps:,} steps: success (seed 0)": round(r["success"], 3),
        "07: ratio (seed 0)": round(r["ratio"], 3),
    }
    for r in restated
)

# %% [markdown]
# ## Results file
#
# `results/07_adversarial_imitation_at_scale.json` keeps every per-seed value, the intervals,
# the curves, the wall time of each sweep and the settings; `paper/REPRODUCTION.md` reads it
# (`make report`).

# %%
for a, t in target.items():
    print(
        f"target 1, {a}: {t['agent']}: ratio {format_ci(t['ratio'], 3)}, success {format_ci(t['success'], 3)}, "
        f"met on {t['seeds_met']} of {len(SEEDS)} seeds"
    )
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
    "precision": "fp32",  # every run here at GAILConfig's default precision, or without autocast
    "seeds": SEEDS,
    "env_steps_per_run": B.iterations * B.num_envs * B.n_steps,  # the comparisons'
    "headline_env_steps_per_run": H.iterations * H.num_envs * H.n_steps,
    "n_eval": B.n_eval,
    "target": target,
    "beats_bc_start": beats,
    "yardstick": {"rows": yardstick_rows, "seeds": yardstick_seeds},
    "recurrent_bc": {
        "rows": recurrent_rows,
        "training": RECURRENT_TRAINING,
        "distractor_copies": B.recurrent_distractors,
        "agent": RECURRENT,
    },
    "headline": {
        "rows": headline_rows,
        "curves": {f"{r['action_type']}/seed{r['seed']}": r["curve"] for r in headline_runs},
    },
    "comparisons": {
        "rows": comparison_rows,
        "curves": {k: r["curve"] for k, r in comparison_runs.items()},
        "reward_fields": {k: r["reward_field"] for k, r in comparison_runs.items()},
    },
    "small_budget_restated": restated,
    "thresholds": {"ratio": TARGET_RATIO, "success": TARGET_SUCCESS},
    "timing_s": timing,
    "settings": {
        "config": headline_runs[0]["config"],
        "cpu_s": sum(r["cpu_s"] for r in headline_runs)
        + sum(r["cpu_s"] for k, r in comparison_runs.items() if k != "log D (headline, seed 0)")  # counted above
        + sum(r["cpu_s"] for r in recurrent_runs)
        + sum(r["cpu_s"] for k, r in yardstick.items() if k != ("discrete", seed)),
    },
}
print("wrote", save_json(results, results_dir / f"{NAME}.json"))
print("sweep wall times (s):", timing)
