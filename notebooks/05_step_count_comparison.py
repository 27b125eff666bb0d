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
# # 05 · Steps to the goal: expert, random, BC and InfoGAIL (Section 4.2's table)
#
# The paper sizes its "DAgger problem" by the number of steps four agents need to reach
# Goal0 on random Game 1 layouts, with episodes cut at 300 steps (a cut-off episode counts
# 300): the noisy expert, a uniformly random agent, the BC agent and the InfoGAIL agent.
# Its numbers: expert 5.39 ± 1.87, random 155.18 ± 90.90, BC 64.70 ± 117.68, InfoGAIL
# 172.00 ± 146.42.
#
# The BC and InfoGAIL agents are the ones notebook 04 trained (Goal0 fixed at (5, 5)): this
# notebook loads their checkpoints from `runs/04_generalization_quiver/` and stops with an
# error if notebook 04 has not been run into the same `output_dir` (`make figures` runs 04
# first; the test runs 04 then 05 in quick mode). The paper does not say whether its table
# used fully random layouts or the fixed-goal layouts its agents were trained on, so we
# report both.
#
# Outputs: `figures/05_step_distributions.png`, `results/05_step_count_comparison.json`.

# %% tags=["parameters"]
seed = 0  # evaluation layouts (EVAL_SEED + seed onwards) and the agents' action noise
quick = False  # tiny budgets for the tests
budget = "cpu"  # "cpu": the sizes below, reading notebook 04's CPU run; "paper": its paper-budget run
output_dir = ""  # "" reads runs/ and writes figures/, results/ of the repo; else under output_dir
n_layouts = 1000  # random Game 1 layouts, one episode each
n_fixed_layouts = 300  # layouts with Goal0 at (5, 5), the agent starting anywhere (CPU budget)
max_steps = 300  # episode cap (paper: 300)

# %%
import json
import time
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
import torch

from visgail import paths
from visgail.budgets import budget_parameters
from visgail.learn.checkpoint import load_checkpoint
from visgail.learn.evaluate import EVAL_SEED, PAPER_STEPS, evaluate, expert_policy, random_policy, torch_policy
from visgail.learn.gail import load_gail_policy
from visgail.learn.nets import ImageEncoder, Policy
from visgail.plots.frames import save_figure
from visgail.plots.policy import plot_step_distributions
from visgail.studies.gallery import save_json

torch.set_num_threads(1)  # deterministic, and leaves the other core to a parallel notebook
NAME = "05_step_count_comparison"
globals().update(budget_parameters(NAME, budget, quick))  # "paper": the paper's sizes replace those above
SOURCE = "04_generalization_quiver"
GOAL = (5, 5)
if quick:
    n_layouts, n_fixed_layouts = 20, 20
figures_dir, results_dir, runs_dir = paths.output_dirs(output_dir, budget)
base_dir = Path(output_dir) if output_dir else paths.ROOT
source_json = results_dir / f"{SOURCE}.json"
if not source_json.is_file():
    raise FileNotFoundError(
        f"{source_json} is missing: run notebook {SOURCE} first, with the same output_dir and budget"
    )
checkpoints = json.loads(source_json.read_text())["checkpoints"]

# %% [markdown]
# ## The agents
#
# The expert keeps its action noise (std 0.1); the random agent draws each action
# uniformly from [-1, 1]²; BC and InfoGAIL sample from their Gaussian policies, as they were
# trained (notebook 04 also reports their mean actions on the fixed-goal layouts).

# %%
bc_checkpoint = load_checkpoint(base_dir / checkpoints["bc"], expect_kind="bc")
bc_policy = Policy(ImageEncoder(), discrete=False)
bc_policy.load_state_dict(bc_checkpoint.state["policy"])
gail_policy, gail_config = load_gail_policy(base_dir / checkpoints["infogail_run_dir"])
print(
    f"BC from {checkpoints['bc']}; InfoGAIL from {checkpoints['infogail_run_dir']} "
    f"({gail_config.iterations} iterations, Goal0 at {gail_config.goal_pos})"
)


def agents():
    return {
        "expert": expert_policy(seed=seed),
        "random": random_policy("continuous", seed=seed),
        "bc": torch_policy(bc_policy, deterministic=False, seed=seed),
        "infogail": torch_policy(gail_policy, deterministic=False, seed=seed),
    }


# %% [markdown]
# ## Random layouts (the paper's wording)
#
# Every layout is random: Goal0, the Goal1 distractor and the agent's start. The learned
# agents were only ever trained with Goal0 at (5, 5).

# %%
t0 = time.perf_counter()
random_layouts = {
    name: evaluate(fn, 1, n_layouts, seed=EVAL_SEED + seed, max_steps=max_steps) for name, fn in agents().items()
}
print(f"{n_layouts} random layouts in {time.perf_counter() - t0:.0f} s")
table = pd.DataFrame({name: r.to_dict() for name, r in random_layouts.items()}).T
table["paper"] = [f"{PAPER_STEPS[n][0]:.2f} \u00b1 {PAPER_STEPS[n][1]:.2f}" for n in table.index]
table["ours"] = [f"{r.mean:.2f} \u00b1 {r.std:.2f}" for r in random_layouts.values()]
table[["ours", "paper", "success_rate", "n"]]

# %% [markdown]
# ## Goal0 at (5, 5), the agent starting anywhere (what the agents were trained for)
#
# The same four agents on `n_fixed_layouts` layouts of InfoGAIL's training distribution in
# notebook 04. Fewer layouts than above: the learned agents often run to the cap here, and
# every step of theirs costs a CNN forward pass on this CPU.

# %%
t0 = time.perf_counter()
fixed_layouts = {
    name: evaluate(fn, 1, n_fixed_layouts, seed=EVAL_SEED + seed, goal_pos=GOAL, max_steps=max_steps)
    for name, fn in agents().items()
}
print(f"{n_fixed_layouts} fixed-goal layouts in {time.perf_counter() - t0:.0f} s")
fixed = pd.DataFrame({name: r.to_dict() for name, r in fixed_layouts.items()}).T
fixed["paper"] = [f"{PAPER_STEPS[n][0]:.2f} \u00b1 {PAPER_STEPS[n][1]:.2f}" for n in fixed.index]
fixed["ours"] = [f"{r.mean:.2f} \u00b1 {r.std:.2f}" for r in fixed_layouts.values()]
fixed[["ours", "paper", "success_rate", "n"]]

# %% [markdown]
# ## The step distributions
#
# Violins of the steps per episode, our mean ± std (black) beside the paper's (red). A
# policy that either succeeds quickly or runs to the cap has a two-humped violin and a
# large standard deviation, which is how the paper explains its BC and InfoGAIL spreads.

# %%
fig, axes = plt.subplots(1, 2, figsize=(12, 4), layout="constrained", sharey=True)
plot_step_distributions(
    {n: r.steps for n, r in random_layouts.items()},
    axes[0],
    paper=PAPER_STEPS,
    cap=max_steps,
    title=f"random Game 1 layouts (n = {n_layouts})",
)
plot_step_distributions(
    {n: r.steps for n, r in fixed_layouts.items()},
    axes[1],
    paper=PAPER_STEPS,
    cap=max_steps,
    title=f"Goal0 at (5, 5), start anywhere (n = {n_fixed_layouts})",
)
fig.suptitle("Steps to reach Goal0 (episodes cut at the cap count the cap)", fontsize=11)
save_figure(fig, figures_dir / "05_step_distributions.png")
plt.show()

# %%
results = {
    "notebook": NAME,
    "parameters": {
        "seed": seed,
        "quick": quick,
        "budget": budget,
        "n_layouts": n_layouts,
        "n_fixed_layouts": n_fixed_layouts,
        "max_steps": max_steps,
    },
    "precision": gail_config.precision,  # the InfoGAIL agent's; BC runs in float32
    **{name: r.to_dict() for name, r in random_layouts.items()},
    "fixed_goal": {name: r.to_dict() for name, r in fixed_layouts.items()},
    "paper": {name: {"mean": m, "std": s} for name, (m, s) in PAPER_STEPS.items()},
    "settings": {
        "layouts": "top level: random Game 1 layouts; fixed_goal: Goal0 at (5, 5), the agent starting anywhere",
        "layout_seed": EVAL_SEED + seed,
        "actions": "expert with noise std 0.1; uniform random in [-1, 1]^2; BC and InfoGAIL sampled from "
        "their Gaussian policies",
        "std": "population (ddof = 0)",
        "checkpoints": checkpoints,
        "infogail_iterations": gail_config.iterations,
    },
}
print("wrote", save_json(results, results_dir / f"{NAME}.json"))
