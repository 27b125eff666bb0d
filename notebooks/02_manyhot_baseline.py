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
# # 02 · The many-hot baseline (Section 4.1, Figs. 3 and 4)
#
# Before rendering images, the paper tried GAIL straight on MazeBase's **many-hot world
# state**: a 10 x 10 x 3 array for Game 1 ("Go to Goal0"; channels agent, Goal0, Goal1) with
# **discrete** moves. The encoder was a small CNN: 32 1x1 filters (`manyhot_layers=1`), then
# a second try with a 3x3 layer on top (`manyhot_layers=2`). Both trained agents were poor
# (Section 4.1). Fig. 3 shows the two-layer model's odd discriminator curves beside a GAIL
# run that trains properly (CartPole), and Fig. 4 a t-SNE of the learned embedding in which
# expert and policy states fall apart.
#
# Here: GAIL with InfoGAIL's WGAN critic (`visgail.learn.gail.train_gail`) on the many-hot Game 1
# world with each encoder, a GAN-discriminator GAIL run on CartPole as the healthy reference
# (`visgail.learn.cartpole`), a t-SNE of expert vs policy states in each trained encoder
# (`visgail.studies.embeddings`), and the trained agents against the expert and a random agent on
# random layouts (`visgail.learn.evaluate`).
#
# **Outputs.** `figures/02_fig3_discriminator.png` (Fig. 3), `figures/02_episodes.png`
# (episode length and goals per iteration), `figures/02_fig4_tsne.png` (Fig. 4),
# `figures/02_evaluation.png`, `results/02_manyhot_baseline.json`, and the two training
# runs (metrics and checkpoints) in `runs/02_manyhot_baseline/layers1` and `.../layers2`.
# `quick = True` shrinks every budget so the notebook runs in well under a minute (the
# tests do this with `output_dir` set to a temporary folder).
#
# **`results/02_manyhot_baseline.json`** (every number is computed below):
#
# - `notebook`, `parameters` (this notebook's parameters after the `quick` override);
# - `settings`: `changed` (each GAIL setting that differs from `GAILConfig`'s
#   paper/InfoGAIL defaults: `setting`, `ours`, `default`, `why`), `notes` (other
#   differences, in words), `gail_config` (the full config of each encoder's run) and
#   `cartpole_config`;
# - `expert_data`: `n_trajectories`, `n_states`, `mean_length`, `success_rate` of the demonstrations;
# - `encoders`: for `"1_layer"` and `"2_layer"`: `manyhot_layers`, `run_dir` (relative to
#   the output folder), `iterations`, `final_window`, `final_disc_acc`,
#   `final_disc_acc_expert`, `final_disc_acc_policy`, `final_disc_loss` (means over the last
#   `final_window` iterations), `max_disc_acc`, and `tsne` (`n_expert`, `n_policy`,
#   `embedding_dim`, `k`, `agreement_map`, `agreement_features`: the share of each state's
#   `k` nearest neighbours from its own group, in the t-SNE map and in the encoder's space);
# - `cartpole`: `iterations`, `early_disc_acc` / `early_disc_loss` (iterations 1-10),
#   `final_disc_acc` / `final_disc_loss` (last `final_window`), `final_mean_return`,
#   `expert_mean_return`;
# - `evaluation`: `game`, `obs_type`, `action_type`, `n_layouts`, and `{mean, std,
#   success_rate, n}` for `expert`, `random`, `gail_1_layer`, `gail_2_layer`;
# - `paper`: the paper's claims for this section, in our words (it gives no numbers for the
#   many-hot model).

# %% tags=["parameters"]
seed = 0  # networks, layouts, expert noise and every iteration's random streams
quick = False  # tiny budgets for the tests (well under a minute)
budget = "cpu"  # "cpu": the sizes below; "paper": the paper's and InfoGAIL's (visgail.budgets.PAPER)
output_dir = ""  # "" writes to the repo's figures/, results/ and runs/; else to <output_dir>/...
iterations = 75  # GAIL iterations per encoder (Fig. 4 is taken after 75)
num_envs = 10  # layouts rolled out per iteration (InfoGAIL collects 10 paths)
n_steps = 32  # steps per layout per iteration
n_trajectories = 100  # expert demonstrations (Section 3.1)
critic_batch_size = 64  # expert and policy pairs per critic step (InfoGAIL: 500)
warmup_iters = 30  # critic steps in iteration 0 (InfoGAIL: 120)
warmup_decrement = 5  # fewer critic steps in each warm-up iteration (InfoGAIL: 20)
critic_iters = 10  # critic steps per iteration after the warm-up (InfoGAIL: 10)
cartpole_iterations = 40  # GAIL iterations of the CartPole reference
cartpole_demos = 10  # CartPole expert episodes (500 steps each)
cartpole_n_steps = 500  # CartPole steps per env per iteration (whole episodes)
eval_layouts = 1000  # random Game 1 layouts per evaluated agent
tsne_states = 400  # expert states and policy states each in the t-SNE
resume = False  # True: continue runs found in runs_dir; False: train afresh

# %%
import shutil
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch

from visgail import paths
from visgail.budgets import budget_parameters
from visgail.env.datasets import expert_dataset
from visgail.learn.adversarial import WGANConfig
from visgail.learn.cartpole import cartpole_demonstrations, cartpole_gail_config, train_cartpole_gail
from visgail.learn.checkpoint import config_to_dict
from visgail.learn.evaluate import evaluate, expert_policy, random_policy, torch_policy
from visgail.learn.gail import GAILConfig, train_gail
from visgail.plots.frames import save_figure
from visgail.plots.training import (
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
NAME = "02_manyhot_baseline"
globals().update(budget_parameters(NAME, budget, quick))  # "paper": the paper's sizes replace those above
figures_dir, results_dir, runs_dir = paths.output_dirs(output_dir, budget)
if quick:
    iterations, num_envs, n_steps, n_trajectories = 3, 4, 8, 10
    critic_batch_size, warmup_iters, warmup_decrement, critic_iters = 16, 3, 1, 2
    cartpole_iterations, cartpole_demos, cartpole_n_steps = 2, 2, 50
    eval_layouts, tsne_states = 50, 60
parameters = dict(
    seed=seed,
    quick=quick,
    budget=budget,
    iterations=iterations,
    num_envs=num_envs,
    n_steps=n_steps,
    n_trajectories=n_trajectories,
    critic_batch_size=critic_batch_size,
    warmup_iters=warmup_iters,
    warmup_decrement=warmup_decrement,
    critic_iters=critic_iters,
    cartpole_iterations=cartpole_iterations,
    cartpole_demos=cartpole_demos,
    cartpole_n_steps=cartpole_n_steps,
    eval_layouts=eval_layouts,
    tsne_states=tsne_states,
    resume=resume,
)
final_window = min(5, iterations)  # "final" numbers average the last few iterations

# %% [markdown]
# ## Expert demonstrations on the many-hot world
#
# `n_trajectories` noisy expert episodes of Game 1 in random layouts, observed as the 10 x 10 x 3
# many-hot state and acting with the four discrete moves (the heading-following expert of
# Section 3.5 picks the move closest to its noisy heading).

# %%
expert = expert_dataset(1, n_trajectories, obs_type="manyhot", action_type="discrete", seed=seed, progress=False)
expert_data = expert.summary()
print(
    f"{expert.n_trajectories} demonstrations, {len(expert.observations)} state-action pairs, "
    f"{expert.lengths.mean():.2f} steps on average, observations {expert.observations.shape[1:]}"
)

# %% [markdown]
# ## GAIL with the WGAN critic, one-layer and two-layer many-hot encoders
#
# Both runs use the paper's model (Section 3.2) with the many-hot encoder in place of the image
# CNN: the policy and the critic share the encoder and both losses update it (Fig. 2), the
# critic is InfoGAIL's Wasserstein critic (RMSprop, weight clipping, the reward `2 + 0.1 f`),
# and the policy takes TRPO steps.
#
# **Settings that differ from the paper / InfoGAIL, and why.** The critic sees
# `critic_batch_size` = 64 pairs per step instead of InfoGAIL's 500, and its warm-up is
# 30, 25, ..., 10 critic steps instead of 120, 100, ..., 20 (then 10 per iteration, as in
# InfoGAIL): at InfoGAIL's sizes each of the two runs alone would take longer than this
# notebook's whole budget (about 4 minutes on this 2-core CPU). Each iteration rolls out 10 layouts for 32 steps
# (`GAILConfig`'s default; InfoGAIL runs each path to the end, up to 300 steps). The table
# below lists every setting that differs from `GAILConfig`'s defaults; the results file keeps it
# under `settings`.

# %%
wgan = WGANConfig(
    batch_size=critic_batch_size,
    warmup_iters=warmup_iters,
    warmup_decrement=warmup_decrement,
    critic_iters=critic_iters,
)
configs = {
    layers: GAILConfig(
        obs_type="manyhot",
        action_type="discrete",
        manyhot_layers=layers,
        iterations=iterations,
        num_envs=num_envs,
        n_steps=n_steps,
        wgan=wgan,
    )
    for layers in (1, 2)
}
WHY = {
    "iterations": "the paper's Fig. 4 is taken after 75 iterations (GAILConfig's 150 is Section 4.2's run)",
    "wgan.batch_size": "CPU budget: a critic step on 500 + 500 pairs took 3-4 times as long as one on 64 + 64 here",
    "wgan.warmup_iters": "CPU budget: with 500-pair batches InfoGAIL's warm-up (120, 100, ..., 20 critic steps) "
    "took 60-110 s per run here, ours under 20 s",
    "wgan.warmup_decrement": "CPU budget: keeps the warm-up's six rounds while starting from 30 steps",
    "wgan.critic_iters": "CPU budget (quick mode)",
    "num_envs": "CPU budget (quick mode)",
    "n_steps": "InfoGAIL runs each path to its end, up to 300 steps"
    if budget == "paper"
    else "CPU budget (quick mode)",
}


def flat(config):
    return pd.json_normalize(config_to_dict(config), sep=".").to_dict("records")[0]


def changed_settings(config, reference):
    ours, ref = flat(config), flat(reference)
    return [
        {"setting": k, "ours": ours[k], "default": ref[k], "why": WHY.get(k, "")}
        for k in ours
        if ours[k] != ref[k] and k not in ("obs_type", "action_type", "manyhot_layers")
    ]


changed = changed_settings(configs[2], GAILConfig())
pd.DataFrame(changed)

# %%
runs = {}
for layers, config in configs.items():
    run_dir = runs_dir / "02_manyhot_baseline" / f"layers{layers}"
    if not resume:
        shutil.rmtree(run_dir, ignore_errors=True)
    start = time.perf_counter()
    models, rows = train_gail(config, expert, run_dir, seed=seed, progress=False)
    runs[layers] = {"models": models, "rows": rows, "run_dir": run_dir}
    last = pd.DataFrame(rows[-final_window:])
    print(
        f"{layers}-layer encoder: {len(rows)} iterations in {time.perf_counter() - start:.0f} s; last "
        f"{final_window}: accuracy {last.disc_acc.mean():.2f} (expert {last.disc_acc_expert.mean():.2f}, "
        f"policy {last.disc_acc_policy.mean():.2f}), critic loss {last.disc_loss.mean():+.3f}"
    )

# %% [markdown]
# ## The properly-training reference: GAIL on CartPole (Fig. 3 b, d)
#
# The paper's Fig. 3(b, d) comes from a GAIL run on OpenAI Gym's CartPole that trains as it
# should: the discriminator first separates expert from policy, then the policy catches up and
# the accuracy sinks towards chance while the loss climbs, with spikes where the generator
# suddenly improves. `visgail.learn.cartpole` runs that reference: a scripted balancing expert, the
# original GAN discriminator (accuracy is meaningful at 0.5 there) and the same TRPO loop.

# %%
cartpole_config = cartpole_gail_config(n_steps=cartpole_n_steps, iterations=cartpole_iterations)
demos = cartpole_demonstrations(cartpole_demos, seed=seed)
start = time.perf_counter()
_, cartpole_rows = train_cartpole_gail(
    cartpole_config, demos, iterations=cartpole_iterations, seed=seed, progress=False
)
cp = pd.DataFrame(cartpole_rows)
early = cp.iloc[1:11] if len(cp) > 1 else cp
cartpole = {
    "iterations": len(cp),
    "early_disc_acc": float(early.disc_acc.mean()),
    "early_disc_loss": float(early.disc_loss.mean()),
    "final_disc_acc": float(cp.disc_acc.tail(final_window).mean()),
    "final_disc_loss": float(cp.disc_loss.tail(final_window).mean()),
    "final_mean_return": float(cp.mean_return.tail(final_window).mean()),
    "expert_mean_return": float(demos.returns.mean()),
}
print(
    f"CartPole: {len(cp)} iterations in {time.perf_counter() - start:.0f} s; accuracy "
    f"{cartpole['early_disc_acc']:.2f} (iterations 1-10) -> {cartpole['final_disc_acc']:.2f} (last "
    f"{final_window}); return {cartpole['final_mean_return']:.0f} (expert {cartpole['expert_mean_return']:.0f})"
)

# %% [markdown]
# ## Fig. 3: discriminator accuracy and loss per iteration
#
# Top row, accuracy: (a) our model, one column per many-hot encoder (the paper's Fig. 3 shows
# the two-layer one), (b) CartPole. Bottom row, loss: (c) ours, (d) CartPole. The accuracy is
# measured on the critic's own training minibatches; for the WGAN critic a pair counts as
# "expert" when its score is above the midpoint of the two batch means. The WGAN loss is
# `mean f(policy) - mean f(expert)`: the more negative, the further apart the critic holds the
# two sets. The GAN loss is the cross-entropy, log 2 = 0.69 at chance.
#
# **Paper:** (a) near-perfect accuracy throughout, (c) odd-looking losses; (b) accuracy falling
# towards 0.5, (d) a rising loss with spikes. It gives no numbers.

# %%
fig, axes = plt.subplots(2, 3, figsize=(13, 7), layout="constrained")
for col, layers in enumerate(configs):
    rows = runs[layers]["rows"]
    plot_disc_accuracy(rows, axes[0, col], title=f"(a) ours: many-hot, {layers}-layer encoder, WGAN critic")
    plot_disc_loss(
        rows,
        axes[1, col],
        title=f"(c) ours: {layers}-layer encoder",
        ylabel="critic loss  mean f(policy) - mean f(expert)",
    )
plot_disc_accuracy(cartpole_rows, axes[0, 2], title="(b) CartPole, GAN discriminator")
plot_disc_loss(cartpole_rows, axes[1, 2], title="(d) CartPole", ylabel="discriminator loss (BCE)")
axes[1, 2].axhline(np.log(2), color="0.5", linestyle="--", linewidth=0.8)
fig.suptitle("Fig. 3: the discriminator during training, many-hot Game 1 (left) vs CartPole (right)")
save_figure(fig, figures_dir / "02_fig3_discriminator.png")
plt.show()

# %% [markdown]
# ## Episode length and goals reached per iteration
#
# From each iteration's own rollout (10 fresh layouts, 32 steps each): the mean length of the
# episodes that ended inside the window and the number of goals reached per layout. With a
# 32-step window and a 300-step cap, every episode that ends in the window is a success, so the
# left panel is "how fast the successes were" and the right one "how many there were". The
# trained agents are judged properly on whole episodes in the evaluation below. With only 10
# layouts an iteration the values jump; the bold lines are trailing means over 10 iterations.

# %%
smooth = min(10, iterations)  # trailing mean over this many iterations, drawn over the raw values
fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), layout="constrained")
for layers in configs:
    rows = runs[layers]["rows"]
    plot_episode_length(rows, axes[0], label=f"{layers}-layer encoder", smooth=smooth)
    plot_goals_per_layout(rows, num_envs, axes[1], label=f"{layers}-layer encoder", smooth=smooth)
axes[0].set_title(f"Length of episodes that ended within {n_steps} steps", fontsize=9)
axes[1].set_title(f"Goals reached per layout in the {n_steps}-step rollout", fontsize=9)
for ax in axes:
    ax.legend(fontsize=8)
fig.suptitle("Many-hot Game 1: the policy's own rollouts per GAIL iteration")
save_figure(fig, figures_dir / "02_episodes.png")
plt.show()

# %% [markdown]
# ## The trained agents on random layouts
#
# Each agent plays one episode in each of `eval_layouts` random Game 1 layouts (the same layouts
# for every agent, seeds far from the training ones), with discrete moves; an episode that hits
# the 300-step cap counts 300 steps. The GAIL policies sample their moves, as in training. The
# expert is the noisy heading-follower that made the demonstrations; the random agent picks one
# of the four moves uniformly.
#
# **Paper:** no numbers for the many-hot model, only that its trajectories were poor: often not
# reaching the goal, running to the step cap, stuck in corners (Section 4.1). Its Section 4.2
# numbers are for continuous control with images (notebook 03).

# %%
agents = {
    "expert": expert_policy(seed=seed),
    "random": random_policy("discrete", seed=seed),
    **{
        f"gail_{layers}_layer": torch_policy(runs[layers]["models"].policy, deterministic=False, seed=seed)
        for layers in configs
    },
}
evaluation = {"game": 1, "obs_type": "manyhot", "action_type": "discrete", "n_layouts": eval_layouts}
for name, agent in agents.items():
    result = evaluate(agent, 1, eval_layouts, obs_type="manyhot", action_type="discrete")
    evaluation[name] = result.to_dict()
    print(f"{name:13s} {result}")

# %%
ax = plot_steps_comparison(
    {k: evaluation[k] for k in agents},
    title=(
        f"Many-hot Game 1, discrete moves: steps to the goal on {eval_layouts} random layouts "
        "(success rate above each bar)"
    ),
)
ax.figure.set_size_inches(7.5, 3.6)
save_figure(ax.figure, figures_dir / "02_evaluation.png")
plt.show()

# %% [markdown]
# ## Fig. 4: t-SNE of expert vs policy states in the learned embedding
#
# For each trained encoder: `tsne_states` states from the expert's demonstrations (what the critic
# was shown) and as many from fresh rollouts of the trained policy, passed through the shared
# encoder (3200 features), reduced to 50 dimensions by PCA and mapped to 2-D by t-SNE (fixed
# seed). The title gives the share of each state's 10 nearest neighbours that come from its own
# group, in the map and in the full 3200-dimensional embedding: about 0.5 when the two groups
# are mixed, 1.0 when they are apart.
#
# **Paper:** after 75 iterations all expert states lie on one side of the map and all policy
# states on the other, which the paper offers as the reason its discriminator was perfect.

# %%
maps = {}
fig, axes = plt.subplots(1, len(configs), figsize=(11, 5.2), layout="constrained")
for ax, layers in zip(axes, configs):
    models = runs[layers]["models"]
    e_obs = expert_states(expert, tsne_states, seed=seed)
    p_obs = policy_states(models.policy, configs[layers], tsne_states, seed=seed, num_envs=num_envs)
    maps[layers] = embedding_map(models.disc.encoder, e_obs, p_obs, seed=seed)
    s = maps[layers].summary()
    plot_embedding_map(
        maps[layers].points,
        maps[layers].labels,
        ax,
        title=(
            f"{layers}-layer encoder after {iterations} iterations\nsame-group neighbours: "
            f"{s['agreement_map']:.2f} in the map, {s['agreement_features']:.2f} in the embedding"
        ),
    )
fig.suptitle("Fig. 4: expert vs policy states in the many-hot encoder's embedding (t-SNE)")
save_figure(fig, figures_dir / "02_fig4_tsne.png")
plt.show()

# %% [markdown]
# ## Ours beside the paper

# %%
PAPER = {
    "performance": "Neither the one-layer nor the two-layer many-hot encoder gave a satisfactory agent: its "
    "trajectories often miss the goal, run to the step cap or get stuck in corners (Section 4.1).",
    "fig3": "With the two-layer encoder the discriminator is close to perfect throughout and its loss looks odd "
    "(Fig. 3a, c); on CartPole a healthy run's accuracy falls towards chance while its loss rises, with "
    "spikes (Fig. 3b, d).",
    "fig4": "After 75 iterations a t-SNE of the embedding shows expert and policy states fully apart (Fig. 4).",
    "explanation": "The paper's reading: CNNs pay off through local spatial structure, which the many-hot "
    "matrix does not have.",
    "numbers": "The paper gives no numbers for the many-hot model.",
}
encoders = {}
for layers in configs:
    df = pd.DataFrame(runs[layers]["rows"])
    tail = df.tail(final_window)
    encoders[f"{layers}_layer"] = {
        "manyhot_layers": layers,
        "run_dir": runs[layers]["run_dir"].relative_to(runs_dir.parent).as_posix(),
        "iterations": len(df),
        "final_window": final_window,
        "final_disc_acc": float(tail.disc_acc.mean()),
        "final_disc_acc_expert": float(tail.disc_acc_expert.mean()),
        "final_disc_acc_policy": float(tail.disc_acc_policy.mean()),
        "final_disc_loss": float(tail.disc_loss.mean()),
        "max_disc_acc": float(df.disc_acc.max()),
        "tsne": maps[layers].summary(),
    }
for name, text in PAPER.items():
    print(f"paper, {name}: {text}")
print()
for name, e in encoders.items():
    ev = evaluation[f"gail_{name}"]
    print(
        f"ours, {name}: final critic accuracy {e['final_disc_acc']:.2f} (max {e['max_disc_acc']:.2f}); "
        f"t-SNE same-group neighbours {e['tsne']['agreement_map']:.2f}; "
        f"{ev['mean']:.1f} \u00b1 {ev['std']:.1f} steps, {ev['success_rate']:.0%} success"
    )
for name in ("expert", "random"):
    ev = evaluation[name]
    print(f"ours, {name}: {ev['mean']:.1f} \u00b1 {ev['std']:.1f} steps, {ev['success_rate']:.0%} success")
print(
    f"ours, CartPole: accuracy {cartpole['early_disc_acc']:.2f} -> {cartpole['final_disc_acc']:.2f}, "
    f"loss {cartpole['early_disc_loss']:.2f} -> {cartpole['final_disc_loss']:.2f}"
)

# %%
results = {
    "notebook": "02_manyhot_baseline",
    "parameters": parameters,
    "precision": configs[2].precision,
    "settings": {
        "changed": changed,
        "notes": [
            "n_steps = 32 rollout steps per layout and iteration is GAILConfig's default; InfoGAIL runs paths "
            "to their end (up to 300 steps).",
            "The per-iteration episode curves come from each iteration's own 32-step rollouts; the evaluation "
            "plays whole episodes (cap 300).",
            "The reward is InfoGAIL's 2 + 0.1 f (GAILConfig's default for the WGAN critic): a bonus for every "
            "step, which favours long episodes in a game that ends on success (visgail.learn.adversarial).",
        ],
        "gail_config": {f"{layers}_layer": config_to_dict(c) for layers, c in configs.items()},
        "cartpole_config": config_to_dict(cartpole_config),
    },
    "expert_data": expert_data,
    "encoders": encoders,
    "cartpole": cartpole,
    "evaluation": evaluation,
    "paper": PAPER,
}
print("wrote", save_json(results, results_dir / "02_manyhot_baseline.json"))
