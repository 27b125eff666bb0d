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
# # 03 · Training the image model (Sections 3.2-3.3, Fig. 2)
#
# The paper's model: a two-layer CNN turns the rendered 53 x 53 x 3 frame into a 9216-long
# state vector; a policy (generator) and InfoGAIL's Wasserstein critic sit on that one shared
# encoder, and both the critic's loss (Eq. 1, RMSprop) and the policy's TRPO loss update it
# (Fig. 2). The agent moves continuously: each action is an (x, y) step in [-1, 1]^2 (Section 3.4).
#
# Here: that model trained with `visgail.learn.gail.train_gail` on `game` (Game 1, "Go to Goal0", by
# default) from 100 expert demonstrations; the critic's accuracy and loss, and the policy's episode
# lengths and goals, per iteration; a t-SNE of expert vs policy frames in the learned encoder
# (`visgail.studies.embeddings`); and the trained policy against the expert and a random agent on random
# layouts, beside the paper's Section 4.2 numbers.
#
# **Outputs.** `figures/03_training_curves.png`, `figures/03_tsne.png`,
# `figures/03_evaluation.png`, `results/03_image_model_training.json`, and the trained run in
# **`runs/03_image_model_training/`**: `checkpoint.pt` (all networks, optimizer and RNG state,
# config; read the policy back with `visgail.learn.gail.load_gail_policy(run_dir)`) and
# `metrics.jsonl` (one row per iteration). Later notebooks may start from it; the results file
# gives its path under `run`. `quick = True` shrinks every budget for the tests.
#
# **`results/03_image_model_training.json`** (every number is computed below):
#
# - `notebook`, `parameters` (after the `quick` override);
# - `settings`: `changed` (each setting that differs from `GAILConfig`'s paper/InfoGAIL
#   defaults: `setting`, `ours`, `default`, `why`), `notes`, `gail_config` (the full config);
# - `run`: `run_dir`, `checkpoint`, `metrics` (paths relative to the output folder: the
#   repository root in a full run), `load_with`, `game`, `iterations`;
# - `expert_data`: `n_trajectories`, `n_states`, `mean_length`, `success_rate`;
# - `training`: `final_window`, `first_disc_acc` (iteration 0), `final_disc_acc`,
#   `final_disc_acc_expert`, `final_disc_acc_policy`, `final_disc_loss`, `final_mean_length`
#   (of episodes ended in the rollouts), `final_goals_per_layout` (means over the last
#   `final_window` iterations), `max_disc_acc`;
# - `tsne`: `n_expert`, `n_policy`, `embedding_dim`, `k`, `agreement_map`,
#   `agreement_features` (share of each frame's `k` nearest neighbours from its own group);
# - `evaluation`: `game`, `n_layouts`, and `{mean, std, success_rate, n}` for `expert`,
#   `random`, `gail`;
# - `paper`: `steps` (Section 4.2's `{mean, std}` for `expert`, `random`, `infogail`, Game 1)
#   and `claims` (in our words).

# %% tags=["parameters"]
seed = 0  # networks, layouts, expert noise and every iteration's random streams
quick = False  # tiny budgets for the tests (well under a minute)
budget = "cpu"  # "cpu": the sizes below; "paper": the paper's and InfoGAIL's (visgail.budgets.PAPER)
output_dir = ""  # "" writes to the repo's figures/, results/ and runs/; else to <output_dir>/...
game = 1  # the paper's game number (Section 3.1)
iterations = 75  # GAIL iterations (the paper's Fig. 4 point; Section 4.2 trains 150)
num_envs = 10  # layouts rolled out per iteration (InfoGAIL collects 10 paths)
n_steps = 32  # steps per layout per iteration
n_trajectories = 100  # expert demonstrations (Section 3.1)
critic_batch_size = 64  # expert and policy pairs per critic step (InfoGAIL: 500)
warmup_iters = 30  # critic steps in iteration 0 (InfoGAIL: 120)
warmup_decrement = 5  # fewer critic steps in each warm-up iteration (InfoGAIL: 20)
critic_iters = 10  # critic steps per iteration after the warm-up (InfoGAIL: 10)
eval_layouts = 300  # random layouts per evaluated agent (CPU budget: the trained policy often runs to the cap)
tsne_states = 500  # expert frames and policy frames each in the t-SNE
resume = False  # True: continue the run found in runs_dir; False: train afresh

# %%
import shutil
import time

import matplotlib.pyplot as plt
import pandas as pd
import torch

import visgail
from visgail import paths
from visgail.budgets import budget_parameters
from visgail.env.datasets import expert_dataset
from visgail.learn.adversarial import WGANConfig
from visgail.learn.checkpoint import config_to_dict
from visgail.learn.evaluate import PAPER_STEPS, evaluate, expert_policy, random_policy, torch_policy
from visgail.learn.gail import GAILConfig, train_gail
from visgail.plots.frames import save_figure
from visgail.plots.training import (
    goals_per_layout,
    plot_disc_accuracy,
    plot_disc_loss,
    plot_embedding_map,
    plot_episode_length,
    plot_goals_per_layout,
    plot_steps_comparison,
)
from visgail.studies.embeddings import embedding_map, expert_states, policy_states
from visgail.studies.gallery import save_json

torch.set_num_threads(1)  # deterministic, and `make -j2 figures` shares the two cores
NAME = "03_image_model_training"
globals().update(budget_parameters(NAME, budget, quick))  # "paper": the paper's sizes replace those above
figures_dir, results_dir, runs_dir = paths.output_dirs(output_dir, budget)
if quick:
    iterations, num_envs, n_steps, n_trajectories = 3, 4, 8, 10
    critic_batch_size, warmup_iters, warmup_decrement, critic_iters = 16, 3, 1, 2
    eval_layouts, tsne_states = 20, 60
parameters = dict(
    seed=seed,
    quick=quick,
    budget=budget,
    game=game,
    iterations=iterations,
    num_envs=num_envs,
    n_steps=n_steps,
    n_trajectories=n_trajectories,
    critic_batch_size=critic_batch_size,
    warmup_iters=warmup_iters,
    warmup_decrement=warmup_decrement,
    critic_iters=critic_iters,
    eval_layouts=eval_layouts,
    tsne_states=tsne_states,
    resume=resume,
)
final_window = min(5, iterations)  # "final" numbers average the last few iterations
mission = visgail.get_game(game).title
print(f"Game {game}: {mission}")

# %% [markdown]
# ## Expert demonstrations
#
# `n_trajectories` episodes of the noisy heading-following expert (Section 3.5) in random layouts
# of the game, observed as rendered frames, with continuous actions.

# %%
expert = expert_dataset(game, n_trajectories, obs_type="image", action_type="continuous", seed=seed, progress=False)
expert_data = expert.summary()
print(
    f"{expert.n_trajectories} demonstrations, {len(expert.observations)} frame-action pairs, "
    f"{expert.lengths.mean():.2f} steps on average, frames {expert.observations.shape[1:]}"
)

# %% [markdown]
# ## Training the model of Fig. 2
#
# `GAILConfig`'s defaults are the paper's model: image observations, continuous actions, the WGAN
# critic (RMSprop lr 5e-5, weights clipped to 0.01, InfoGAIL's reward `2 + 0.1 f`) on the shared
# encoder, TRPO for the policy.
#
# **Settings that differ from the paper / InfoGAIL, and why.** The critic sees
# `critic_batch_size` = 64 pairs per step instead of InfoGAIL's 500, and its warm-up is 30, 25,
# ..., 10 critic steps instead of 120, 100, ..., 20 (then 10 per iteration, as in InfoGAIL): with
# InfoGAIL's sizes the first iteration alone takes about 85 s on this CPU and each later one
# about 5 s, past this notebook's budget of about 8 minutes. We train 75 iterations (the point
# at which the paper shows its Fig. 4), not Section 4.2's 150. Each iteration rolls out 10 layouts
# for 32 steps (`GAILConfig`'s default; InfoGAIL runs each path to its end, up to 300 steps).

# %%
config = GAILConfig(
    game=game,
    iterations=iterations,
    num_envs=num_envs,
    n_steps=n_steps,
    wgan=WGANConfig(
        batch_size=critic_batch_size,
        warmup_iters=warmup_iters,
        warmup_decrement=warmup_decrement,
        critic_iters=critic_iters,
    ),
)
WHY = {
    "iterations": ("" if budget == "paper" else "CPU budget; ")
    + "75 is where the paper shows its Fig. 4 (GAILConfig's 150 is Section 4.2's run)",
    "wgan.batch_size": "CPU budget: a critic step on 500 + 500 frames costs about 5-8 times one on 64 + 64",
    "wgan.warmup_iters": "CPU budget: InfoGAIL's 120-step first critic round alone takes about 85 s here",
    "wgan.warmup_decrement": "CPU budget: keeps the warm-up's six rounds while starting from 30 steps",
    "wgan.critic_iters": "CPU budget (quick mode)",
    "num_envs": "CPU budget (quick mode)",
    "n_steps": "InfoGAIL runs each path to its end, up to 300 steps"
    if budget == "paper"
    else "CPU budget (quick mode)",
}


def flat(cfg):
    return pd.json_normalize(config_to_dict(cfg), sep=".").to_dict("records")[0]


ours, ref = flat(config), flat(GAILConfig())
changed = [
    {"setting": k, "ours": ours[k], "default": ref[k], "why": WHY.get(k, "")}
    for k in ours
    if ours[k] != ref[k] and k != "game"
]
pd.DataFrame(changed)

# %%
run_dir = runs_dir / "03_image_model_training"
if not resume:
    shutil.rmtree(run_dir, ignore_errors=True)
start = time.perf_counter()
models, rows = train_gail(config, expert, run_dir, seed=seed, progress=False)
df = pd.DataFrame(rows)
tail = df.tail(final_window)
print(
    f"{len(rows)} iterations in {time.perf_counter() - start:.0f} s; last {final_window}: critic accuracy "
    f"{tail.disc_acc.mean():.2f} (expert {tail.disc_acc_expert.mean():.2f}, policy "
    f"{tail.disc_acc_policy.mean():.2f}), critic loss {tail.disc_loss.mean():+.3f}"
)
print("saved", sorted(p.name for p in run_dir.iterdir()), "in", run_dir)

# %% [markdown]
# ## Training curves
#
# (a) The critic's accuracy on its own training minibatches, overall and on each set (a pair counts
# as "expert" when its score is above the midpoint of the two batch means); (b) its loss
# `mean f(policy) - mean f(expert)`, the negative of Eq. 1's bracket: the more negative, the
# further apart it holds the two sets. (c, d) From each iteration's own rollout (10 fresh layouts,
# 32 steps each): the mean length of the episodes that ended inside the window, and goals reached
# per layout. With a 32-step window and a 300-step cap, every episode that ends in the window is a
# success; whole episodes are measured in the evaluation below. With only 10 layouts an
# iteration (c) and (d) jump; the bold lines are trailing means over 10 iterations.
#
# **Paper:** its Fig. 3(a, c) show these curves for the many-hot model only (notebook 02); for
# the image model it reports the evaluation (Section 4.2) and no training curves.

# %%
fig, axes = plt.subplots(2, 2, figsize=(11, 7), layout="constrained")
plot_disc_accuracy(rows, axes[0, 0], title="(a) critic accuracy")
plot_disc_loss(rows, axes[0, 1], title="(b) critic loss", ylabel="mean f(policy) - mean f(expert)")
smooth = min(10, iterations)  # trailing mean over this many iterations, drawn over the raw values
plot_episode_length(rows, axes[1, 0], title=f"(c) length of episodes that ended within {n_steps} steps", smooth=smooth)
axes[1, 0].axhline(
    expert_data["mean_length"], color="tab:green", linestyle="--", linewidth=0.8, label="expert demonstrations"
)
axes[1, 0].legend(fontsize=8)
plot_goals_per_layout(
    rows, num_envs, axes[1, 1], smooth=smooth, title=f"(d) goals reached per layout in the {n_steps}-step rollout"
)
axes[1, 1].legend(fontsize=8)
fig.suptitle(f"The image model (Fig. 2) on Game {game}: WGAN critic, shared encoder, continuous moves")
save_figure(fig, figures_dir / "03_training_curves.png")
plt.show()

# %% [markdown]
# ## t-SNE of expert vs policy frames in the learned encoder
#
# `tsne_states` frames from the expert's demonstrations (what the critic was shown) and as many from
# fresh rollouts of the trained policy, through the shared image encoder (9216 features), PCA to 50
# dimensions, then t-SNE (fixed seed). The title gives the share of each frame's 10 nearest
# neighbours from its own group, in the map and in the full embedding: about 0.5 when mixed, 1.0
# when apart.
#
# **Paper:** shows this picture only for the many-hot model (Fig. 4: fully apart).

# %%
e_obs = expert_states(expert, tsne_states, seed=seed)
p_obs = policy_states(models.policy, config, tsne_states, seed=seed, num_envs=num_envs)
emb = embedding_map(models.disc.encoder, e_obs, p_obs, seed=seed)
tsne = emb.summary()
ax = plot_embedding_map(
    emb.points,
    emb.labels,
    title=(
        f"Image encoder after {len(rows)} iterations, Game {game}\nsame-group neighbours: "
        f"{tsne['agreement_map']:.2f} in the map, {tsne['agreement_features']:.2f} in the embedding"
    ),
)
ax.figure.set_size_inches(5.5, 5.5)
save_figure(ax.figure, figures_dir / "03_tsne.png")
plt.show()

# %% [markdown]
# ## The trained policy on random layouts (Section 4.2's comparison)
#
# One episode in each of `eval_layouts` random layouts (the same layouts for every agent, seeds
# far from the training ones); an episode that hits the 300-step cap counts 300 steps. The GAIL
# policy samples its actions, as in training (clipped to [-1, 1]^2). The random agent draws each
# step uniformly from [-1, 1]^2.
#
# **Paper (Game 1):** expert 5.39 ± 1.87, random 155.18 ± 90.90, InfoGAIL 172.00 ± 146.42 steps
# (its InfoGAIL agent is the one of Section 4.2, warm-started from Behavioural Cloning).

# %%
agents = {
    "expert": expert_policy(seed=seed),
    "random": random_policy("continuous", seed=seed),
    "gail": torch_policy(models.policy, deterministic=False, seed=seed),
}
evaluation = {"game": game, "n_layouts": eval_layouts}
start = time.perf_counter()
for name, agent in agents.items():
    result = evaluate(agent, game, eval_layouts, obs_type="image", action_type="continuous")
    evaluation[name] = result.to_dict()
    paper = PAPER_STEPS.get("infogail" if name == "gail" else name) if game == 1 else None
    beside = f"   (paper {paper[0]:.2f} \u00b1 {paper[1]:.2f})" if paper else ""
    print(f"{name:7s} {result}{beside}")
print(f"evaluation: {time.perf_counter() - start:.0f} s")

# %%
shown = {"expert": "expert", "random": "random", "gail": "GAIL image model"}  # name in the figure
paper_bars = {shown[k]: PAPER_STEPS["infogail" if k == "gail" else k] for k in agents}
ax = plot_steps_comparison(
    {shown[k]: evaluation[k] for k in agents},
    paper_bars if game == 1 else None,
    title=(f"Game {game}: steps to the goal on {eval_layouts} random layouts (our success rate above each bar)"),
)
ax.figure.set_size_inches(7, 3.6)
save_figure(ax.figure, figures_dir / "03_evaluation.png")
plt.show()

# %%
_, goals = goals_per_layout(rows, num_envs)
training = {
    "final_window": final_window,
    "first_disc_acc": float(df.disc_acc.iloc[0]),
    "final_disc_acc": float(tail.disc_acc.mean()),
    "final_disc_acc_expert": float(tail.disc_acc_expert.mean()),
    "final_disc_acc_policy": float(tail.disc_acc_policy.mean()),
    "final_disc_loss": float(tail.disc_loss.mean()),
    "final_mean_length": None if tail.mean_length.isna().all() else float(tail.mean_length.mean()),
    "final_goals_per_layout": float(goals[-final_window:].mean()),
    "max_disc_acc": float(df.disc_acc.max()),
}
relative = lambda p: p.relative_to(runs_dir.parent).as_posix()  # noqa: E731
results = {
    "notebook": "03_image_model_training",
    "parameters": parameters,
    "precision": config.precision,
    "settings": {
        "changed": changed,
        "notes": [
            "n_steps = 32 rollout steps per layout and iteration is GAILConfig's default; InfoGAIL runs paths "
            "to their end (up to 300 steps).",
            "The per-iteration episode curves come from each iteration's own 32-step rollouts; the evaluation "
            "plays whole episodes (cap 300).",
            "The reward is InfoGAIL's 2 + 0.1 f (GAILConfig's default for the WGAN critic): a bonus for every "
            "step, which favours long episodes in a game that ends on success (visgail.learn.adversarial).",
            "No Behavioural Cloning warm start (the paper's Section 4.2 agent has one; see notebook 05).",
        ],
        "gail_config": config_to_dict(config),
    },
    "run": {
        "run_dir": relative(run_dir),
        "checkpoint": relative(run_dir / "checkpoint.pt"),
        "metrics": relative(run_dir / "metrics.jsonl"),
        "load_with": "visgail.learn.gail.load_gail_policy(run_dir)",
        "game": game,
        "iterations": len(rows),
    },
    "expert_data": expert_data,
    "training": training,
    "tsne": tsne,
    "evaluation": evaluation,
    "paper": {
        "steps": {k: {"mean": m, "std": s} for k, (m, s) in PAPER_STEPS.items() if k != "bc"},
        "claims": {
            "model": "A two-layer CNN on 53 x 53 x 3 frames feeds a policy and a WGAN critic; both losses train it "
            "(Sections 3.2-3.3, Fig. 2).",
            "evaluation": "On Game 1 the InfoGAIL agent needs more steps than a random one, 172.00 vs 155.18, "
            "with the largest spread: it either walks straight to the goal or overshoots and runs "
            "to the 300-step cap (Section 4.2).",
        },
    },
}
print("wrote", save_json(results, results_dir / "03_image_model_training.json"))
