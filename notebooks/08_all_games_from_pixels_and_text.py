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
# # 08 · One policy for all 11 games, from pixels and the mission text
#
# Notebook 06's multi-task agent read a hand-built task vector: the game's one-hot, parsed
# mission fields and the number of waypoints already passed, state that neither the picture
# nor the mission shows. Here one policy plays all 11 games reading only **the frame, the raw
# mission string and its own memory** (`visgail.learn.mission_policy.MissionPolicy`,
# beyond the paper; its `forward(images, missions, hidden)` takes exactly those):
#
# - the mission: a word tokenizer whose vocabulary comes from the 11 games' mission texts,
#   digits and marks split off (`"2,9"` is `2 , 9`), a word embedding and a GRU
#   (`visgail.learn.mission`);
# - the frame: pooled to the 10x10 cell grid, a per-cell layer whose features the mission
#   and the frame's own contents (the features' maximum over the cells, BabyAI's global
#   max-pool; `frame_context`) scale and shift (FiLM, BabyAI's design), then score maps
#   summarised as keypoints, presences and nearest instances
#   (`visgail.learn.keypoints.map_features`). Two fixes found by looking at failed episodes:
#   the frame context lets a map light the goal that Game 3's indicator names (conditioned on
#   the mission alone, the agent went to Goal0 first on 60% of layouts whatever the colour:
#   1.84x the expert's steps without the frame context, 1.27x with it), and the
#   nearest-instance softmax multiplies the standardised scores by `nearest_gain` = 5 (at 1
#   an instance more than 1.6 to 3.3 cells from the agent was not seen, and Game 9's agent
#   headed for the centroid of its tiles: 2.35x at gain 1, 1.45x at 5);
# - memory: a 16-wide GRU over time steps, zeroed at every episode start, for what the frame
#   does not show (Game 2's goals visited so far, Game 4's corner).
#
# Data: 100 noisy-expert demonstrations per game (1,100), none with a held-out mission (with
# continuous moves DART's: the expert rolled out at noise std 0.3, not 0.1, each state it
# visits labelled with its noise-free move; `AllGamesBudget.dart`, and Games 3 and 9 also with
# their cue swapped; `AllGamesBudget.swap_cues`, see "Continuous moves"), each
# with its seven images under the square's other symmetries (the flips and the transposes),
# the mission text transformed with it ("left" <-> "right" and "left" <-> "up", "north" <->
# "south" and "west" <-> "north", Game 6's offsets, Game 7's corner, Game 8's cell;
# `visgail.learn.augment.mirror_augment` with `transpose=True`): 8,800 episodes. BC on whole
# episodes with truncated backpropagation through time (`visgail.learn.mission_bc`), the
# demonstrations at varied paces: each state is first shown 1 to 3 extra times with
# probability 0.25, the copies masked out of the loss (`MissionBCConfig.repeat_states`).
# The expert's demonstrations all go straight to each goal, so without it the memory learned
# to keep Game 2's progress by the number of steps taken (a probe that read the goals
# visited from the memory said "both visited" on all 33 unfinished episodes at step 100,
# while 15 had not); with it, the 2026-12-20 run's Game 2 went from 3.71x the expert's
# steps to 2.85x, Game 4 from 2.26x to 1.70x and Game 3 from 1.27x to 1.17x. A repeated
# state goes through the per-frame layers once (`EpisodeBatch`); only the memory steps
# through its copies. Computing it once per state instead of at each showing changed only
# the order of the gradient sums, and that rerun landed elsewhere: Game 2 3.21x, Game 4
# 1.85x, Game 3 1.24x, seed 0 below 95% success on Games 2, 4 and 6 (the README's notebook
# 08 section has the seed-by-seed comparison): the end point of 20 epochs at a constant
# learning rate was itself a draw, which the averaged weights below are meant to damp. The
# DAgger row continues the same agent for one round of expert labels on its own rollouts and
# counts those labels as expert queries.
#
# Two changes since that run (2026-12-21), both aimed at Games 2, 4 and 6:
# - Game 2's goals renamed. Its agents went first to the goal the mission names on 33% and 44%
#   of 200 fresh layouts (seeds 0 and 1; the noisy expert: 88%, the rest crossing another goal
#   on its way), at chance: they had learnt which goal comes first from the layout, not from
#   the mission. Game 2 is the same game under any renaming of its three goals, so each
#   demonstration image also appears with its goals recoloured and renamed in the mission
#   (`visgail.learn.augment.rename_goals`), under the 5 of the 6 renamings that keep its
#   mission out of the held-out order; an epoch shows one of the 5, drawn anew
#   (`Episodes.groups`), so an epoch is no larger. Trained on Game 2 alone (seed 0, 20
#   epochs, 200 fresh layouts) it took Game 2 from 98.0% success at 2.61x the expert's steps
#   to 100% at 1.92x.
# - The weights averaged: each BC (and DAgger) phase ends at the exponential moving average of
#   its weights (`MissionBCConfig.ema_decay` = 0.999, about the last 1,000 of ~40,000 Adam
#   steps). A paired probe (seeds 0 and 1, the same training evaluated both ways) moved seed
#   0's end point from 4.46x, 3.54x and 4.05x the expert's steps on Games 2, 4 and 6 to 3.25x,
#   2.31x and 1.00x (Game 3 from 1.62x to 2.05x), and seed 1's Games 2 and 4 from 2.53x and
#   1.26x to 2.39x and 1.13x.
#
# With both (2026-12-21, the README's run c), against the run before them: Game 2 2.42x [2.32, 2.53] from
# 3.21x [2.75, 3.85], Game 4 1.50x from 1.85x, Game 6 1.00x from 1.62x, Game 3 1.15x from
# 1.24x, every game and seed at 98.0% success or more. Game 2's agent still did not read the
# order it was given: it stepped first on the named goal in about a third of fresh layouts,
# as before.
#
# One change since (run d, this run): **every renaming, every epoch, 16 episodes a step**
# (`AllGamesBudget.every_renaming`, `MissionBCConfig.batch_episodes` = 16). An epoch shows
# each Game 2 demonstration image under all 5 of its renamings, not one drawn: about 1.9x
# the states an epoch (Game 2's episodes are the longest) and about twice the CPU time. In
# BC-only probes (seeds 0 and 1, all 11 games, 500 fresh layouts) it took Game 2 from 2.29x
# and 2.52x the expert's steps to 1.89x and 1.61x at 8 episodes a step and to 1.33x and
# 1.51x at 16, and the first step onto the named goal from 36% and 33% of 200 fresh layouts
# to 73.5% and 64% (at 16). The larger batch alone, with one renaming, was worse on every
# hard game (Game 2 4.34x and 3.06x): what helped is more of Game 2 in each step's data.
# In this run (5 seeds) Game 2 is at 1.51x [1.40, 1.61] (from 2.42x), Game 4 at 1.32x [1.20, 1.42] (from 1.50x),
# Game 3 at 1.19x [1.09, 1.31] (from 1.15x), and the agents step first on the named goal on
# 73.0, 64.0, 74.0, 58.0, 57.5% of 200 fresh layouts (seeds 0-4; `python tools/first_goal.py`). The README's
# notebook 08 section has every probe and the run-by-run history.
#
# Held-out missions (`visgail.studies.all_games.HELDOUT`): 20 of Game 8's 100 target cells,
# 8 of Game 6's 36 offsets, and Game 2's order Goal2, Goal0, Goal1; each set is closed under
# the flips and the transpose, so no training image carries one. Per-game numbers are on 500 fresh
# layouts whose missions were trained on; held-out numbers on 500 fresh layouts with
# held-out missions only. Evaluation as in notebook 05: sampled actions, the 300-step cap
# (a capped episode counts 300 steps), the noisy expert on the same layouts as the
# reference. Intervals are 95% percentile bootstraps of the seed mean.
#
# Each (variant, action type, seed) is one `visgail.studies.all_games.run_all_games` call;
# `visgail.studies.sweep.run_sweep` spreads them over `workers` processes and caches each
# finished run under `runs/08_all_games_from_pixels_and_text/` (with its weights), so an
# interrupted notebook resumes where it stopped. The cache is keyed by each run's arguments
# and by the values of the budget it names, so a redefined budget recomputes its runs.
#
# Outputs: `figures/08_*.png` and `results/08_all_games_from_pixels_and_text.json`.

# %% tags=["parameters"]
seed = 0  # first seed
n_seeds = 5  # seeds of the agent, both action types (issue 10: at least 5)
n_ablation_seeds = 5  # seeds of each ablation (discrete; issue 10: at least 5); see "Which runs get how many seeds"
continuous = True  # also the agent with continuous moves (5 runs; see "Continuous moves")
quick = False  # tiny budgets (and 2 seeds) for the tests
budget = "cpu"  # "cpu": this machine's sizes; "paper": the paper's (GAIL parts) and the (visgail.budgets)
output_dir = ""  # "" writes to the repo's figures/, results/, runs/; else under output_dir
workers = 2  # processes for the sweep, one torch thread each

# %%
import time
from dataclasses import asdict

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from IPython.display import display
from matplotlib.ticker import ScalarFormatter

from visgail import paths
from visgail.budgets import budget_parameters, study_budget
from visgail.env.registry import GAMES
from visgail.learn.mission_env import MissionEnvPolicy
from visgail.plots.beyond import plot_per_game
from visgail.plots.frames import plot_game_gallery, save_figure, to_pixels
from visgail.plots.widgets import record_rollout, rollout_viewer
from visgail.studies.all_games import (
    ALL_GAMES,
    BUDGETS,
    HELDOUT,
    all_games_jobs,
    load_mission_policy,
    run_all_games,
)
from visgail.studies.gallery import save_json
from visgail.studies.stats import ci_row, format_ci
from visgail.studies.sweep import run_sweep

torch.set_num_threads(1)
NAME = "08_all_games_from_pixels_and_text"
globals().update(budget_parameters(NAME, budget, quick))  # "paper": the sizes replace those above
study = study_budget(budget, quick)  # the studies' budget: "full" (cpu), "paper" or "quick"
if quick:
    n_seeds, n_ablation_seeds = min(n_seeds, 2), min(n_ablation_seeds, 2)
SEEDS = list(range(seed, seed + n_seeds))
ABLATION_SEEDS = list(range(seed, seed + n_ablation_seeds))
ABLATIONS = {"no_memory": "without memory", "concat": "mission concatenated, no FiLM", "image_only": "image only"}
figures_dir, results_dir, runs_dir = paths.output_dirs(output_dir, budget)
run_root = runs_dir / NAME
B = BUDGETS[study]
timing = {}
print(f"budget {budget!r} (studies: {study!r}): {B.n_demos} demos a game, {B.bc.epochs} BC epochs, "
      f"{B.n_eval} layouts a game; seeds {SEEDS}, ablation seeds {ABLATION_SEEDS}, {workers} worker(s)")  # fmt: skip

# %% [markdown]
# ## Which runs get how many seeds
#
# One run (BC on 8,800 episodes at varied paces, evaluation on 11 x 500 layouts, held-out
# sets, and for the agent one DAgger round with its evaluation) costs 22 to 32 core-minutes
# for the agent (1,345-1,930 CPU-s) and 16 to 21 for an ablation (989-1,266 CPU-s) at 20 BC
# epochs with every renaming of Game 2, on the machine this notebook's committed run used
# (an AMD EPYC with AVX2, no AVX-512 or AMX, slow that day: the same agent runs of seeds 0
# and 1 took 1,218 and 1,211 CPU-s on another host of that name); with one renaming drawn
# an epoch they were 838-971 and 576-794, before the renaming and the averaging 845-914 and 621-773,
# with each repeated state computed at each showing 1,158-1,369 and 845-1,068 CPU-s there,
# and without the varied paces 851-872 and 573-771.
# **5 seeds:** the agent (FiLM + memory) with its DAgger row in both action types (10 runs;
# `continuous = False` leaves out the 5 with continuous moves), and each ablation, discrete
# moves (15 runs), as the issue asks. With 2 seeds an ablation's numbers moved between runs
# more than its verdict (image only, Game 2: 89.6% in run c's seeds 0-1, 99.1% in run d's).
# On an AMD EPYC with AVX2 (2026-12-21) the 9 ablation runs of seeds 2-4 took 919-1,100
# CPU-s each (an execution that read the other 11 runs from the cache: 5380 s wall), and the
# 5 continuous runs on DART demonstrations with Games 3 and 9 cue-swapped 823-859 CPU-s each
# (one that read the 20 discrete runs: 2538 s wall). 25 runs from an empty cache are about
# 28,200 CPU-s (their
# `cpu_s`), about 4 hours on two workers.

# %%
ACTION_TYPES = ("discrete", "continuous") if continuous else ("discrete",)
jobs = all_games_jobs(
    SEEDS, budget=study, variants=("film",), action_types=ACTION_TYPES, run_root=str(run_root / "runs")
) + all_games_jobs(
    ABLATION_SEEDS,
    budget=study,
    variants=tuple(ABLATIONS),
    action_types=("discrete",),
    run_root=str(run_root / "runs"),
)
t0 = time.perf_counter()
runs = run_sweep(
    run_all_games,
    jobs,
    cache_dir=run_root / "sweeps" / study / "runs",
    workers=workers,
    desc="runs",
    context={"budget": asdict(B)},
)  # a redefined budget recomputes its runs
timing["runs"] = round(time.perf_counter() - t0, 1)
agent = {a: sorted((r for r in runs if r["variant"] == "film" and r["action_type"] == a), key=lambda r: r["seed"])
         for a in ACTION_TYPES}  # fmt: skip


def per_game_rows(rs, key, label):
    # one row per (run, game): the per-seed numbers of evaluation ``key``
    return [
        {"variant": label, "seed": r["seed"], "game": int(g), "success_rate": e["success_rate"], "ratio": e["ratio"],
         "steps": e["mean"], "expert_steps": e["expert"]["mean"]}
        for r in rs for g, e in r[key].items()
    ]  # fmt: skip


METRICS = (("success", "success_rate"), ("ratio", "ratio"))


def summary(rs, key):
    # per game: success and ratio over seeds, as ci_row dicts
    games = sorted({int(g) for r in rs for g in r[key]})
    return {
        str(g): {m: ci_row([r[key][str(g)][src] for r in rs]) for m, src in METRICS}
        for g in games
    }  # fmt: skip


tables = {a: {k: summary(agent[a], k) for k in ("bc", "dagger", "heldout", "dagger_heldout")} for a in ACTION_TYPES}
frame = pd.DataFrame(
    [
        {
            "action": a,
            "game": int(g),
            "BC success": format_ci(t["bc"][g]["success"], 3),
            "BC ratio": format_ci(t["bc"][g]["ratio"], 2),
            "DAgger success": format_ci(t["dagger"][g]["success"], 3),
            "DAgger ratio": format_ci(t["dagger"][g]["ratio"], 2),
        }
        for a, t in tables.items()
        for g in t["bc"]
    ]  # fmt: skip
)
frame

# %% [markdown]
# ## Success and steps per game, without and with DAgger
#
# Bars: seed means with 95% intervals, dots: seeds. The dashed line is the 95%
# target (success) and 1.2x (steps relative to the expert).

# %%
n_act = len(ACTION_TYPES)
fig, axes = plt.subplots(2, n_act, figsize=(6 * n_act, 6.4), layout="constrained", squeeze=False)
for j, a in enumerate(ACTION_TYPES):
    rows = per_game_rows(agent[a], "bc", "BC (no expert queries)") + per_game_rows(
        agent[a], "dagger", "+ 1 DAgger round"
    )
    plot_per_game(
        rows, metric="success_rate", threshold=0.95, ax=axes[0, j], title=f"{a}: success, {B.n_eval} layouts a game"
    )
    plot_per_game(rows, metric="ratio", threshold=1.2, percent=False, ax=axes[1, j],
                  ylabel="agent steps / expert steps", title=f"{a}: steps relative to the expert")  # fmt: skip
    axes[1, j].set_yscale("log")
    axes[1, j].yaxis.set_major_formatter(ScalarFormatter())
    axes[1, j].yaxis.set_minor_formatter(ScalarFormatter())
save_figure(fig, figures_dir / "08_per_game.png")
plt.show()

# %% [markdown]
# ## Held-out missions
#
# The same agents on missions no demonstration had: Game 2's held-out order, Game 6's
# held-out offsets, Game 8's held-out cells. The target is 90% success.

# %%
fig, axes = plt.subplots(1, n_act, figsize=(5 * n_act, 3.2), layout="constrained", squeeze=False)
for ax, a in zip(axes[0], ACTION_TYPES):
    rows = (
        per_game_rows(agent[a], "bc", "trained missions (BC)")
        + per_game_rows(agent[a], "heldout", "held-out missions (BC)")
        + per_game_rows(agent[a], "dagger_heldout", "held-out missions (DAgger)")
    )
    plot_per_game([r for r in rows if r["game"] in HELDOUT], threshold=0.9, ax=ax, title=f"{a}: held-out missions")
save_figure(fig, figures_dir / "08_heldout.png")
plt.show()
pd.DataFrame(
    [{"action": a, "game": int(g), "held-out success (BC)": format_ci(tables[a]["heldout"][g]["success"], 3),
      "held-out ratio (BC)": format_ci(tables[a]["heldout"][g]["ratio"], 2),
      "held-out success (DAgger)": format_ci(tables[a]["dagger_heldout"][g]["success"], 3)}
     for a in ACTION_TYPES for g in tables[a]["heldout"]]
)  # fmt: skip

# %% [markdown]
# ## Ablations: memory, FiLM, the mission itself
#
# Discrete moves, BC only, seeds as above. "image only" is the paper's input: the frame
# without the mission, which cannot tell Game 7's four corners or Game 8's cells apart.

# %%
ablation = {v: sorted((r for r in runs if r["variant"] == v), key=lambda r: r["seed"]) for v in ABLATIONS}
rows = per_game_rows([r for r in agent["discrete"] if r["seed"] in ABLATION_SEEDS], "bc", "agent (FiLM + memory)")
for v, label in ABLATIONS.items():
    rows += per_game_rows(ablation[v], "bc", label)
fig = plot_per_game(rows, metric="success_rate", threshold=0.95,
                    title=f"discrete, seeds {ABLATION_SEEDS}: success per game")  # fmt: skip
fig.set_size_inches(11, 3.4)
save_figure(fig, figures_dir / "08_ablations.png")
plt.show()

# %% [markdown]
# ## A rollout per game
#
# Seed 0's BC agent on one fresh layout per game (layout seed 2,000,000 + game), sampled
# actions, for each action type run. One widget per game steps through the discrete
# agent's episode, mission shown; the figures show each first frame and the path walked
# (`08_gallery.png` discrete, `08_gallery_continuous.png` continuous).

# %%
galleries = {}
for a in ACTION_TYPES:
    policy = load_mission_policy(run_root / "runs" / study / f"film_{a}" / f"seed{seed}" / "bc.pt")
    gallery = galleries[a] = {}
    for g in ALL_GAMES:
        env = gym.make(GAMES[g], obs_type="image", action_type=a, render_mode="rgb_array")
        actor = MissionEnvPolicy(policy, seed=seed)
        gallery[g] = record_rollout(
            env, lambda e, actor=actor: actor.act(e, np.arange(1))[0], seed=2_000_000 + g, max_steps=60
        )
        env.close()
    fig = plot_game_gallery(
        [r.frames[0] for r in gallery.values()],
        [
            f"{g}: {r.mission}\n{len(r.actions)} steps, {'success' if r.success else 'not reached'}"
            for g, r in gallery.items()
        ],
    )
    for ax, r in zip(fig.axes, gallery.values()):
        path = to_pixels(r.positions, r.frames.shape[1])
        ax.plot(path[:, 0], path[:, 1], color="white", linewidth=1.6, alpha=0.9)
        ax.plot(path[-1, 0], path[-1, 1], "o", color="white", markersize=4)
    fig.suptitle(f"seed {seed}'s BC agent, {a} moves")
    save_figure(fig, figures_dir / ("08_gallery.png" if a == "discrete" else f"08_gallery_{a}.png"))
    plt.show()
for r in galleries["discrete"].values():  # one viewer per game, its mission in the caption
    display(rollout_viewer(r))

# %% [markdown]
# ## Continuous moves
#
# The same network with a Gaussian head and the same recipe, 5 seeds (2026-12-21; the numbers
# are in the tables above and `per_game_by_action_type["continuous"]`), on DART
# demonstrations (Laskey et al. 2017; `AllGamesBudget.dart`): the expert is rolled out with
# noise of std 0.3 on each component, not its own 0.1, and every state it visits is labelled
# with its noise-free move. Games 3 and 9 are also shown with their cue swapped
# (`AllGamesBudget.swap_cues`): each Game 3 demonstration again with the indicator's other
# colour and Goal0 and Goal1 exchanged (the target keeps its cell, so the moves stay), each
# Game 9 one with Water and Grass exchanged in the frames and the mission. BC alone then
# reaches 98.4% success or more on every game's seed mean (Game 2 98.4% [97.8, 99.0], its seed
# 4 at 97.2%; Game 4 99.6%, Game 3 99.7%, the rest 100%), with steps within 1.2x of the
# expert's on 9 games (1, 5, 6, 7, 8, 10, 11: 1.02-1.06x; Game 9 1.16x [1.11, 1.21]; Game 3
# 1.20x [1.12, 1.28], within only just). Games 2 and 4 stay slow: 2.88x [2.62, 3.14] and 1.87x
# [1.63, 2.19]. Game 2's held-out order is at 96.4% [93.9, 98.0]. So the success and held-out
# targets are met with continuous moves too, and the steps target is not, on Games 2 and 4 as
# with discrete moves. One DAgger round (about 15,700 expert labels) adds nothing (Game 2
# 2.77x, Game 4 2.09x). On 200 fresh Game 2 layouts these agents step first on the goal the
# mission names first in 78.0-84.5% of episodes (the noisy expert 91.0%; `python
# tools/first_goal.py runs/08_all_games_from_pixels_and_text/runs/full/film_continuous/seed*/bc.pt
# --expert --action-type continuous`).
#
# Why the cue swap. Without it (the DART run before, the same code otherwise) Games 3 and 9
# were at 2.12x and 2.19x with wide intervals, set by one seed: seed 2 at 4.83x and 5.68x.
# That seed had not learnt to read the colour cues even on its own demonstrations (on Game 9,
# teacher-forced, -0.24 nats a step against seed 1's -1.44; 4.95 on fresh demonstrations), its
# Game 9 episodes circling the grid past the named tiles. A swapped pair shows the same layout
# with only the cue changed and the same moves, as Game 2's renamings show it with only the
# goals' names changed. With the swap Game 3 went to 1.20x and Game 9 to 1.16x, and Game 4,
# which no swap touches, from 2.67x to 1.87x (seeds 2 and 3 mended, three seeds slower); the
# README's notebook 08 section has the seeds.
#
# Why DART. The run before the DART one trained on the noisy expert's own moves at std 0.1, as
# the discrete agent does. Its BC reached 95% on 10 games only (Game 2 75.8%), with Game 2 at
# 8.86x, Game 3 5.00x, Game 4 4.25x, Game 8 2.29x, Game 9 2.12x, Game 6 1.26x and Game 2's
# held-out order at 71.1%, while one DAgger round took Game 3 to 1.74x and Game 8 to 1.12x.
# The reading was not what failed: those agents stepped first on the goal Game 2's mission
# names first about as often as the discrete ones (the same command on their weights, since
# replaced; the README's notebook 08 section has the shares). Their failed
# episodes looped round the grid near its edges and passed the goals by: states no
# demonstration visits, the covariate shift DAgger's labels repair. DART widens the states
# demonstrated without querying the expert during training; copying the noisier moves
# themselves also widens them but copies their wobble (a probe: every easy game at
# 1.15-1.24x), which the noise-free labels drop. With discrete moves the agent sits on one of
# 100 cells, so its frames stay closer to the demonstrated ones (our reading, not measured);
# a probe of DART with discrete moves (seeds 0-2, BC only; the README's notebook 08 section)
# took Games 3 and 4 closer to the expert on some seeds and Game 2 further on two of three,
# so the discrete agent keeps the noisy expert's own moves.

# %% [markdown]
# ## Targets and the results file

# %%
bc_d = tables["discrete"]["bc"]
targets = {}
for a in ACTION_TYPES:
    t = tables[a]
    targets[a] = {
        "success_95_every_game": all(t["bc"][g]["success"]["mean"] >= 0.95 for g in t["bc"]),
        "ratio_1.2_every_game": all(t["bc"][g]["ratio"]["mean"] <= 1.2 for g in t["bc"]),
        "heldout_90": all(t["heldout"][g]["success"]["mean"] >= 0.9 for g in t["heldout"]),
        "games_at_95": sorted(int(g) for g in t["bc"] if t["bc"][g]["success"]["mean"] >= 0.95),
        "games_at_1.2": sorted(int(g) for g in t["bc"] if t["bc"][g]["ratio"]["mean"] <= 1.2),
    }
print(pd.DataFrame(targets).T.to_string())


def entries(t):
    # per game: bc, dagger, heldout (and dagger_heldout) where they apply
    return {g: {k: t[k][g] for k in ("bc", "dagger", "heldout", "dagger_heldout") if g in t[k]} for g in t["bc"]}


results = {
    "notebook": NAME,
    "parameters": {
        "seed": seed,
        "n_seeds": n_seeds,
        "n_ablation_seeds": n_ablation_seeds,
        "quick": quick,
        "continuous": continuous,
        "workers": workers,
    },  # fmt: skip
    "action_types": list(ACTION_TYPES),
    "budget": study,
    "budget_profile": budget,
    "precision": "fp32",  # MissionPolicy's BC and DAgger run without autocast
    "seeds": SEEDS,
    "ablation_seeds": ABLATION_SEEDS,
    "n_eval": B.n_eval,
    "per_game_action_type": "discrete",
    "per_game": entries(tables["discrete"]),
    "per_game_by_action_type": {a: entries(tables[a]) for a in ACTION_TYPES},
    "expert_queries": {
        "bc": 0,
        **{f"dagger_{a}": ci_row([r["expert_queries"] for r in agent[a]]) for a in ACTION_TYPES},
    },
    "heldout_missions": {str(g): sorted(list(k) for k in keys) for g, keys in HELDOUT.items()},
    "ablations": {v: summary(ablation[v], "bc") for v in ABLATIONS},
    "targets": targets,
    "config": {"policy": agent["discrete"][0]["config"], "budget": agent["discrete"][0]["budget"]},
    "cpu_s": {f"{r['variant']}_{r['action_type']}_seed{r['seed']}": round(r["cpu_s"], 1) for r in runs},
    "timing_s": timing,
}
save_json(results, results_dir / f"{NAME}.json")
print(f"wrote {results_dir / f'{NAME}.json'}; sweep wall time {timing['runs']} s")
