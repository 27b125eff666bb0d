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
# # 04 · Does the image policy generalise? (Section 4.2, Figs. 5-7)
#
# The paper's generalisation test on Game 1 ("Go to Goal0"), with Goal0 always at (5, 5):
#
# 1. Behavioural Cloning (BC) on 1000 expert demonstrations whose agent starts within
#    distance 3 of the goal, so that most of the grid is never seen by the expert;
# 2. InfoGAIL (WGAN critic, TRPO policy steps) started from that BC policy, now with the
#    agent starting anywhere, for 150 iterations;
# 3. quiver plots of both policies' actions over the whole grid (Fig. 6: InfoGAIL, Fig. 7:
#    BC), to see whether the arrows still point at the goal in cells the expert never
#    visited. The paper finds they do not, and blames the sharply peaked state-action
#    distribution of its expert (Fig. 5).
#
# Besides the pictures we measure generalisation: the cosine between each policy's action
# and the expert's on visited and unvisited cells, and steps to the goal with Goal0 at
# (5, 5) for BC, InfoGAIL, the expert and the uniform random agent.
#
# Outputs: `figures/04_expert_distribution.png`, `figures/04_quiver_bc.png`,
# `figures/04_quiver_infogail.png`, `figures/04_infogail_training.png`,
# `results/04_generalization_quiver.json`, and the two trained models under
# `runs/04_generalization_quiver/` (notebook 05 evaluates them).
# `quick = True` shrinks every budget so that the notebook runs in well under a minute
# (the tests use it, writing into a temporary `output_dir`).

# %% tags=["parameters"]
seed = 0  # expert data, network initialisation, BC and GAIL randomness, quiver layout
quick = False  # tiny budgets for the tests
budget = "cpu"  # "cpu": the sizes below; "paper": the paper's and InfoGAIL's (visgail.budgets.PAPER)
output_dir = ""  # "" writes to the repo's figures/, results/, runs/; else under output_dir
n_demos = 1000  # expert trajectories (paper: 1000)
spawn_radius = 3  # the demos' agent starts within this distance of Goal0 (paper: 3)
bc_epochs = 30  # paper: 1000 iterations of BC; ours: CPU budget
bc_batch_size = 128  # InfoGAIL behavior_clone.py: 1600
bc_lr = 1e-3  # InfoGAIL: 1e-4 (a larger rate makes up for fewer epochs)
gail_iterations = 150  # paper: 150
num_envs = 8  # layouts per GAIL iteration (GAILConfig default 10)
n_steps = 16  # steps per layout per iteration (GAILConfig default 32)
critic_batch = 64  # WGAN critic minibatch (InfoGAIL: 500)
critic_iters = 5  # critic steps per iteration after the warm-up (InfoGAIL: 10)
warmup_iters = 40  # critic steps in iteration 0 (InfoGAIL: 120)
warmup_decrement = 10  # fewer critic steps per warm-up iteration (InfoGAIL: 20)
warmup_iterations = 4  # warm-up iterations (InfoGAIL: 6)
value_epochs = 2  # value-baseline passes per iteration (default 5)
cg_iters = 10  # conjugate-gradient iterations (InfoGAIL: 10)
n_eval = 200  # layouts per steps-to-goal evaluation
n_field_layouts = 20  # layouts pooled for the cosine table
resume = False  # True: reuse a BC checkpoint of the same config and continue the GAIL run in runs_dir

# %%
import shutil
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch

from visgail import paths
from visgail.budgets import INFOGAIL_ROLLOUT, budget_parameters
from visgail.env.datasets import expert_dataset
from visgail.learn.adversarial import WGANConfig
from visgail.learn.bc import BCConfig, load_bc_checkpoint, save_bc_checkpoint, train_bc
from visgail.learn.checkpoint import config_to_dict
from visgail.learn.evaluate import EVAL_SEED, evaluate, expert_policy, random_policy, torch_policy
from visgail.learn.gail import GAILConfig, train_gail
from visgail.learn.nets import ImageEncoder, Policy
from visgail.learn.trpo import TRPOConfig
from visgail.plots.frames import save_figure
from visgail.plots.policy import (
    plot_action_field,
    plot_action_vs_bearing,
    plot_direction_roses,
    plot_expert_coverage,
    plot_gail_history,
)
from visgail.studies.action_field import (
    REGIONS,
    action_field,
    angle_gap,
    expert_directions,
    field_agreement,
    field_cosines,
    region_of,
    visited_cells,
)
from visgail.studies.gallery import save_json

torch.set_num_threads(1)  # deterministic, and leaves the other core to a parallel notebook
NAME = "04_generalization_quiver"
globals().update(budget_parameters(NAME, budget, quick))  # "paper": the paper's sizes replace those above
GOAL = (5, 5)
if quick:  # tiny budgets for the tests
    n_demos, bc_epochs, gail_iterations, n_eval, n_field_layouts = 200, 4, 2, 20, 2
    warmup_iters, warmup_iterations = 5, 1
figures_dir, results_dir, runs_dir = paths.output_dirs(output_dir, budget)
base_dir = Path(output_dir) if output_dir else paths.ROOT  # checkpoint paths in the results are relative to it
data_dir = base_dir / "data" if output_dir else paths.DATA
run_dir = runs_dir / NAME
bc_path, gail_dir = run_dir / "bc.pt", run_dir / "infogail"

# %% [markdown]
# ## The expert's demonstrations
#
# `n_demos` noisy heading-following expert episodes (Section 3.5) with Goal0 at (5, 5) and
# the agent starting within distance `spawn_radius` of it. The episodes are short (the
# expert needs a few steps at most), and all their states lie inside that disc: the rest of
# the grid is what "states the expert has not seen" means below. The goal cell itself never
# appears as a state, since an episode ends there.

# %%
demos = expert_dataset(
    1,
    n_demos,
    obs_type="image",
    action_type="continuous",
    seed=seed,
    directory=data_dir,
    progress=False,
    goal_pos=GOAL,
    spawn_radius=spawn_radius,
)
visited = visited_cells(demos)
print(
    f"{demos.n_trajectories} trajectories, {len(demos.actions)} states, "
    f"{demos.lengths.mean():.2f} steps on average, success {demos.successes.mean():.0%}"
)
print(f"cells with at least one expert state: {int((visited > 0).sum())} of 100")

# %% [markdown]
# ## Fig. 5: the expert's state-action distribution is sharply peaked
#
# The paper sketches (Fig. 5) an expert whose action is fully determined by where the agent
# stands, so that the demonstrations hold one action per state and nothing else. Ours is
# such an expert: left, the states per cell and the expert's mean action there; middle, the
# distribution of action directions for agents left of, right of, above and below the goal
# (an agent left of the goal only ever steps rightwards, and so on); right, action direction
# against the bearing to the goal (all on the diagonal, up to the expert's noise). A learner that matches this distribution is
# never shown what to do elsewhere, nor how to come back after overshooting.

# %%
angles, bearings = expert_directions(demos)
regions = region_of(demos.positions, GOAL)
gap_deg = np.degrees(angle_gap(angles, bearings))
fig = plt.figure(figsize=(13, 4.2), layout="constrained")
ax_cov = fig.add_subplot(1, 3, 1)
ax_rose = fig.add_subplot(1, 3, 2, projection="polar")
ax_diag = fig.add_subplot(1, 3, 3)
plot_expert_coverage(demos, ax_cov, title="expert states per cell, mean action")
plot_direction_roses(angles, regions, ax_rose, title="action direction by region")
plot_action_vs_bearing(angles, bearings, ax_diag, title="action direction vs bearing to Goal0")
fig.suptitle(f"Our Fig. 5: {n_demos} expert demonstrations, Goal0 at (5, 5), start within {spawn_radius}", fontsize=11)
save_figure(fig, figures_dir / "04_expert_distribution.png")
plt.show()
peak = {}
for k, name in enumerate(REGIONS):
    a = angles[regions == k]
    resultant = np.exp(1j * a).mean()
    peak[name] = {
        "n": int(len(a)),
        "resultant_length": float(abs(resultant)),
        "mean_direction_deg": float(np.degrees(np.angle(resultant))),
    }
print(f"median |action - bearing|: {np.median(gap_deg):.1f} deg; within 15 deg: {(gap_deg < 15).mean():.1%}")
pd.DataFrame(peak).T

# %% [markdown]
# ## Behavioural Cloning (the model of Fig. 7)
#
# The paper's generator on the paper's image encoder (Section 3.2), fitted to the expert's
# actions by maximum likelihood (`visgail.learn.bc`, best validation epoch kept). The paper runs
# 1000 BC iterations to overfit on purpose; on this CPU we run `bc_epochs` epochs with a
# larger learning rate and smaller batches than InfoGAIL's BC script (`budget = "paper"`:
# InfoGAIL's). The checkpoint is saved for notebook 05; with `resume = True` a checkpoint of
# the same configuration is read back instead of training again (a paper-budget run is hours).

# %%
torch.manual_seed(seed)
bc_policy = Policy(ImageEncoder(), discrete=False)
bc_config = BCConfig(epochs=bc_epochs, batch_size=bc_batch_size, lr=bc_lr)
restored = load_bc_checkpoint(bc_path, bc_policy, demos, bc_config, seed=seed) if resume else None
if restored is not None:
    bc_result, bc_seconds = restored
    print(f"BC read back from {bc_path}")
else:
    t0 = time.perf_counter()
    bc_result = train_bc(bc_policy, demos, bc_config, seed=seed, progress=budget == "paper")
    bc_seconds = time.perf_counter() - t0
    save_bc_checkpoint(bc_path, bc_policy, bc_result, bc_config, seconds=bc_seconds)
best = bc_result.history[bc_result.best_epoch]
print(
    f"BC: {bc_epochs} epochs in {bc_seconds:.0f} s; best epoch {bc_result.best_epoch}, "
    f"validation MSE {best['val_mse']:.4f} (epoch 0: {bc_result.history[0]['val_mse']:.4f})"
)

# %% [markdown]
# ## InfoGAIL from the BC policy, the agent starting anywhere (the model of Fig. 6)
#
# The paper's model: a WGAN critic (InfoGAIL) sharing the image encoder with the policy,
# TRPO policy steps, InfoGAIL's reward `2 + 0.1 f(s, a)`, trained against the same
# demonstrations while the agent now starts anywhere. Its policy starts from BC's weights.
# To fit 150 iterations into a few CPU minutes the per-iteration work is cut (smaller critic
# minibatches, fewer critic steps and a shorter warm-up, fewer and shorter rollouts, fewer
# value-fit passes); the `settings` entry of the results lists every change. The run
# starts afresh each time (`gail_dir` is cleared), so two runs give the same numbers;
# `resume = True` continues the run from its last checkpoint (`train_gail` resumes a run of
# the same configuration exactly, so the numbers are the same as an uninterrupted run's).

# %%
gail_config = GAILConfig(
    goal_pos=GOAL,
    spawn_radius=None,
    iterations=gail_iterations,
    num_envs=num_envs,
    n_steps=n_steps,
    wgan=WGANConfig(
        batch_size=critic_batch,
        critic_iters=critic_iters,
        warmup_iters=warmup_iters,
        warmup_decrement=warmup_decrement,
        warmup_iterations=warmup_iterations,
    ),
    trpo=TRPOConfig(fvp_subsample=0.1, value_epochs=value_epochs, cg_iters=cg_iters),
    checkpoint_every=25 if budget == "cpu" else 5,  # a paper-budget iteration takes about a minute
)
if not resume:
    shutil.rmtree(gail_dir, ignore_errors=True)
gail_models, gail_rows = train_gail(
    gail_config, demos, gail_dir, seed=seed, init_policy=bc_policy.state_dict(), progress=budget == "paper"
)
gail_seconds = sum(row["time_s"] for row in gail_rows)  # every iteration's, across resumed runs
gail_policy = gail_models.policy
print(
    f"InfoGAIL: {gail_iterations} iterations in {gail_seconds:.0f} s "
    f"({gail_seconds / gail_iterations:.2f} s per iteration)"
)
axes = plot_gail_history(gail_rows)
axes[0].figure.suptitle(
    "InfoGAIL warm-started from BC: its rollouts (Goal0 at (5, 5), start anywhere) and its critic", fontsize=10
)
save_figure(axes[0].figure, figures_dir / "04_infogail_training.png")
plt.show()

# %% [markdown]
# ## Figs. 6 and 7: each policy's action over the whole grid
#
# One layout (Goal0 at (5, 5), the Goal1 distractor as a dashed square), the agent placed in
# each of the 100 cells in turn, and the policy's mean action there as an arrow coloured by
# its cosine with the expert's (blue: same direction, red: opposite). Grey arrows are the
# expert's; shaded cells are those the expert's demonstrations visit. The paper reports
# that outside the expert's cells both policies act more or less at random.

# %%
field_policies = {
    "infogail": torch_policy(gail_policy, deterministic=True),
    "bc": torch_policy(bc_policy, deterministic=True),
}
fields = {
    name: action_field(fn, 1, obs_type="image", continuous=True, seed=seed, goal_pos=GOAL)
    for name, fn in field_policies.items()
}
titles = {
    "infogail": f"Our Fig. 6: InfoGAIL after {gail_iterations} iterations (start anywhere)",
    "bc": f"Our Fig. 7: BC on {n_demos} demos (start within {spawn_radius})",
}
files = {"infogail": "04_quiver_infogail.png", "bc": "04_quiver_bc.png"}
for name, field in fields.items():
    fig, ax = plt.subplots(figsize=(5.2, 5.4), layout="constrained")
    plot_action_field(field, ax, visited=visited, title=titles[name])
    save_figure(fig, figures_dir / files[name])
    plt.show()

# %% [markdown]
# ## Generalisation in numbers
#
# Per cell, the cosine between the policy's mean action and the expert's, pooled over
# `n_field_layouts` layouts (the distractor moves), on the cells the expert visits and on
# the others: mean cosine, the share of cells where the action at least shrinks the
# distance to the goal (cosine > 0), and the share within 45 degrees of the expert's action.
# A policy acting at random scores about 0, 50% and 25%.

# %%
field_seeds = range(seed, seed + n_field_layouts)
cos_policies = {**field_policies, "random": random_policy("continuous", seed=seed)}
agree = {name: field_agreement(fn, visited, field_seeds) for name, fn in cos_policies.items()}
pd.DataFrame({(name, part): agree[name][part] for name in agree for part in ("visited", "unvisited")}).T


# %% [markdown]
# ## Steps to the goal with Goal0 at (5, 5)
#
# `n_eval` layouts each, Goal0 at (5, 5), the agent starting within 3 of it (BC's training
# distribution) or anywhere (InfoGAIL's). Episodes that reach the 300-step cap count 300.
# The learned policies are run both as trained (actions sampled from their Gaussian) and
# with their mean action; the expert keeps its noise (std 0.1).

# %%
def eval_policies():
    return {
        "expert": expert_policy(seed=seed),
        "random": random_policy("continuous", seed=seed),
        "bc": torch_policy(bc_policy, deterministic=False, seed=seed),
        "bc_mean_action": torch_policy(bc_policy, deterministic=True),
        "infogail": torch_policy(gail_policy, deterministic=False, seed=seed),
        "infogail_mean_action": torch_policy(gail_policy, deterministic=True),
    }


layouts = {"spawn_within_3": spawn_radius, "spawn_anywhere": None}
evaluation = {
    where: {
        name: evaluate(fn, 1, n_eval, seed=EVAL_SEED + seed, goal_pos=GOAL, spawn_radius=radius).to_dict()
        for name, fn in eval_policies().items()
    }
    for where, radius in layouts.items()
}
pd.concat({where: pd.DataFrame(rows).T for where, rows in evaluation.items()}, axis=1)

# %% [markdown]
# ## Ours beside the paper
#
# The paper gives pictures, not numbers, for this experiment: its quiver plots show both
# policies acting more or less at random off the expert's cells (no generalisation), and its
# Fig. 5 sketches an expert with a single action per state.

# %%
for name, label in (("bc", "BC (Fig. 7)"), ("infogail", f"InfoGAIL after {gail_iterations} iterations (Fig. 6)")):
    a = agree[name]
    print(
        f"{label}: mean cosine with the expert {a['visited']['mean_cos']:+.2f} on the expert's cells, "
        f"{a['unvisited']['mean_cos']:+.2f} elsewhere (random agent: {agree['random']['unvisited']['mean_cos']:+.2f})"
    )
print("paper: off the expert's cells both act about at random, i.e. a mean cosine near 0")
print(f"expert (Fig. 5): {(gap_deg < 15).mean():.1%} of its actions lie within 15 deg of the bearing to the goal")


# %%
def relative(path):
    return str(path.relative_to(base_dir))


differs = {
    "bc_epochs": (bc_epochs, 1000, "paper, Fig. 7: 1000 iterations of BC"),
    "bc_batch_size": (bc_batch_size, 1600, "InfoGAIL behavior_clone.py"),
    "bc_lr": (bc_lr, 1e-4, "InfoGAIL behavior_clone.py"),
    "num_envs": (num_envs, INFOGAIL_ROLLOUT["num_envs"], "InfoGAIL models.py: 10 paths an iteration"),
    "n_steps": (n_steps, INFOGAIL_ROLLOUT["n_steps"], "InfoGAIL models.py: each path run to the 300-step cap"),
    "critic_batch": (critic_batch, WGANConfig().batch_size, "InfoGAIL models.py"),
    "critic_iters": (critic_iters, WGANConfig().critic_iters, "InfoGAIL models.py"),
    "warmup_iters": (warmup_iters, WGANConfig().warmup_iters, "InfoGAIL models.py"),
    "warmup_decrement": (warmup_decrement, WGANConfig().warmup_decrement, "InfoGAIL models.py"),
    "warmup_iterations": (warmup_iterations, WGANConfig().warmup_iterations, "InfoGAIL models.py"),
    "value_epochs": (value_epochs, TRPOConfig().value_epochs, "TRPOConfig default (baselines vf_iters)"),
    "cg_iters": (cg_iters, TRPOConfig().cg_iters, "InfoGAIL utils.py"),
}
results = {
    "notebook": NAME,
    "parameters": {
        "seed": seed,
        "quick": quick,
        "budget": budget,
        "n_demos": n_demos,
        "spawn_radius": spawn_radius,
        "gail_iterations": gail_iterations,
        "n_eval": n_eval,
        "n_field_layouts": n_field_layouts,
    },
    "precision": gail_config.precision,
    "settings": {
        "why": "CPU budget: 150 GAIL iterations and BC on 1000 demos in about 10 minutes on 2 cores"
        if budget == "cpu"
        else "the paper's budget (visgail.budgets.PAPER)",
        "differs_from_reference": {
            k: {"ours": o, "reference": r, "source": s} for k, (o, r, s) in differs.items() if o != r
        },
        "bc_config": config_to_dict(bc_config),
        "gail_config": config_to_dict(gail_config),
        "evaluation_layout_seed": EVAL_SEED + seed,
    },
    "data": {
        "n_trajectories": demos.n_trajectories,
        "n_states": int(len(demos.actions)),
        "mean_length": float(demos.lengths.mean()),
        "visited_cells": int((visited > 0).sum()),
        "visited_counts": visited.tolist(),
    },
    "expert_distribution": {
        "median_gap_deg": float(np.median(gap_deg)),
        "frac_within_15deg": float((gap_deg < 15).mean()),
        "regions": peak,
    },
    "bc": {
        "best_epoch": bc_result.best_epoch,
        "best_val_loss": bc_result.best_val_loss,
        "best_val_mse": best["val_mse"],
        "first_val_mse": bc_result.history[0]["val_mse"],
    },
    "infogail": {
        "iterations": len(gail_rows),
        "history": [
            {
                k: r.get(k)
                for k in (
                    "iteration",
                    "episodes",
                    "success_rate",
                    "mean_length",
                    "disc_acc",
                    "disc_gap",
                    "mean_reward",
                    "kl",
                )
            }
            for r in gail_rows
        ],
    },
    "quiver_cosines": {name: {"mean_cos": float(np.nanmean(field_cosines(f)))} for name, f in fields.items()},
    "agreement": agree,
    "evaluation": evaluation,
    "checkpoints": {"bc": relative(bc_path), "infogail_run_dir": relative(gail_dir)},
}
print("wrote", save_json(results, results_dir / f"{NAME}.json"))
