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
# # 01 · The environment: the paper's 11 games, rendered
#
# Section 3.1 of the paper builds random 10x10 MazeBase games and draws them with a custom
# renderer (Fig. 1b: the agent a red disc, Goal0 a navy square). This notebook shows what
# `visgail` draws for all 11 games, the many-hot world state behind each image, one expert
# episode, and how the heading-following expert of Section 3.5 does on random layouts.
#
# Outputs: `figures/01_game_gallery.png`, `figures/01_manyhot_channels.png`,
# `figures/01_expert_rollout.png` and `results/01_environment_rendering.json`.
# Set `quick = True` for a fast run on fewer layouts (the tests do, with `output_dir` set to
# a temporary folder so the committed figures stay as they are).

# %% tags=["parameters"]
seed = 0  # layouts and expert noise
quick = False  # fewer layouts for the expert table (the tests use it)
scale = 4  # figure frames are 53 * scale pixels square
output_dir = ""  # "" writes to the repo's figures/ and results/; else to <output_dir>/figures and /results

# %%
from pathlib import Path

import gymnasium as gym
import matplotlib.pyplot as plt
import pandas as pd

import visgail
from visgail import paths
from visgail.env.expert import DEFAULT_NOISE_STD
from visgail.plots.frames import plot_game_gallery, plot_manyhot_rows, plot_rollout_strip, save_figure
from visgail.plots.widgets import record_rollout, rollout_viewer
from visgail.studies.gallery import PAPER_GAME1_EXPERT_STEPS, expert_table, sample_game, save_json

figures_dir = Path(output_dir) / "figures" if output_dir else paths.FIGURES
results_dir = Path(output_dir) / "results" if output_dir else paths.RESULTS
n_layouts = 20 if quick else 1000

# %% [markdown]
# ## The 11 games and their missions (our Fig. 1b)
#
# One random layout of each game `n` (`reset(seed=seed + n)`, so the games do not all
# put Goal0 in the same cell), titled with the game's name from
# Section 3.1 and the layout's mission text. The frames are drawn at `scale` times the
# 53x53 observation; the agent's observation is the same picture at 53x53.

# %%
samples = [sample_game(n, seed=seed + n, scale=scale) for n in visgail.GAMES]
fig = plot_game_gallery([s.frame for s in samples], [f"{s.game}. {s.title}\n\u201c{s.mission}\u201d" for s in samples])
fig.suptitle("The 11 games of Section 3.1, one random layout each", fontsize=13)
save_figure(fig, figures_dir / "01_game_gallery.png")
plt.show()

# %% [markdown]
# ## The many-hot state beside its image (Section 3.1)
#
# MazeBase's world state is an H x W x O many-hot array: one channel per object type, a 1
# where that object is. Each game has its own channels (Game 1: agent, Goal0 and a Goal1
# distractor, the 10x10x3 input of Section 4.1). Several objects can share a cell, which is
# what the image encoder has to untangle.

# %%
shown = [samples[n - 1] for n in (1, 3, 9)]
fig = plot_manyhot_rows(
    [s.manyhot for s in shown],
    [s.objects for s in shown],
    [s.frame for s in shown],
    [f"Game {s.game}: \u201c{s.mission}\u201d" for s in shown],
)
fig.suptitle("Many-hot channels (10 x 10 each) beside the rendered image", fontsize=12)
save_figure(fig, figures_dir / "01_manyhot_channels.png")
plt.show()

# %% [markdown]
# ## An expert episode (Section 3.5)
#
# The expert heads for its next target (here Game 2's ordered goals) with steps of length
# at most 1, plus zero-mean Gaussian noise (std `DEFAULT_NOISE_STD`, our value: the paper
# gives none). Each panel shows the state, the path walked so far, and the action taken
# there as an arrow.

# %%
env = gym.make(visgail.GAMES[2], action_type="continuous", render_mode="rgb_array", render_scale=scale)
rollout = record_rollout(env, visgail.Expert(noise_std=DEFAULT_NOISE_STD, seed=seed), seed=seed)
env.close()
axes = plot_rollout_strip(
    rollout.frames,
    rollout.actions,
    positions=rollout.positions,
    final_note="goal reached" if rollout.success else "cut off",
)
fig = axes[0].figure
fig.suptitle(f"Expert, Game 2: \u201c{rollout.mission}\u201d ({len(rollout.actions)} steps)", fontsize=11)
save_figure(fig, figures_dir / "01_expert_rollout.png")
plt.show()

# %% [markdown]
# ## Step through the episode
#
# Play, or drag the slider; the label gives the step, the action taken in that state and
# the mission. (The viewer needs a live kernel: a saved notebook shows no frames.)

# %%
viewer = rollout_viewer(rollout, width=318)
viewer

# %% [markdown]
# ## The expert on random layouts (Section 4.2)
#
# Success rate and steps per episode on `n_layouts` random layouts of every game, with
# continuous and discrete actions, without noise and with the default noise. Each layout is
# the first episode of one world of a vector env, so every layout counts once; an episode
# that hits the 300-step cap counts 300 steps. `optimal` is the fewest discrete moves
# (Manhattan distance through the targets): the noiseless discrete expert must match it.
# The discrete expert's noise is added to its unit heading before it picks an axis, so a
# std of 0.1 only breaks ties between two moves that are both optimal: its step counts do
# not change. The continuous expert moves diagonally and needs fewer steps than `optimal`.

# %%
stats = expert_table(n_layouts, noise_stds=(0.0, DEFAULT_NOISE_STD), seed=seed)
table = pd.DataFrame([s.as_dict() for s in stats])
table["steps"] = [f"{m:.2f} \u00b1 {s:.2f}" for m, s in zip(table.steps_mean, table.steps_std)]
titles = {n: visgail.get_game(n).title for n in visgail.GAMES}
table.insert(1, "title", table.game.map(titles))
table.pivot(index=["game", "title"], columns=["action_type", "noise_std"], values=["success_rate", "steps"])

# %% [markdown]
# ### Game 1 against the paper
#
# The paper reports the expert at **5.39 ± 1.87** steps to the goal on random Game 1
# layouts (Section 4.2, continuous actions). Its expert adds noise of an unstated size;
# ours is shown with and without noise (std with `ddof=0`).

# %%
game1 = table[(table.game == 1) & (table.action_type == "continuous")]
paper_mean, paper_std = PAPER_GAME1_EXPERT_STEPS
print(f"Game 1 continuous expert, steps to goal on {n_layouts} layouts:")
print(f"  paper                : {paper_mean:.2f} \u00b1 {paper_std:.2f}")
for row in game1.itertuples():
    print(
        f"  ours, noise std {row.noise_std:.2f}: {row.steps_mean:.2f} \u00b1 {row.steps_std:.2f}"
        f"  (success {row.success_rate:.0%})"
    )

# %%
results = {
    "notebook": "01_environment_rendering",
    "parameters": {"seed": seed, "quick": quick, "scale": scale, "n_layouts": n_layouts},
    "missions": {str(s.game): s.mission for s in samples},
    "expert": [s.as_dict() for s in stats],
    "game1_continuous_steps": {
        "paper": {"mean": paper_mean, "std": paper_std},
        "ours": [
            {"noise_std": r.noise_std, "mean": r.steps_mean, "std": r.steps_std, "n_layouts": r.n_layouts}
            for r in game1.itertuples()
        ],
    },
    "rollout": {
        "game": 2,
        "mission": rollout.mission,
        "steps": int(len(rollout.actions)),
        "success": rollout.success,
    },
}
print("wrote", save_json(results, results_dir / "01_environment_rendering.json"))
