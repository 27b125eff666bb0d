"""Adversarial imitation at real budgets (issue 9): one call per (variant, seed).

The paper's setting: Game 1 on fully random layouts (Goal0 anywhere, the agent anywhere),
``n_demos`` expert demonstrations recorded once, and no expert call after that. Every
run uses the cell-keypoint encoder (``visgail.learn.keypoints``) for policy, discriminator
and value net, PPO (or TRPO) as the policy optimiser and episodes carried across
iterations (``GAILConfig.rollout="episodes"``), so that a learner pays for every step of a
long episode; the discriminator has an encoder of its own (``BASE``).
``run_adversarial(variant, seed, ...)`` trains one ``VARIANTS`` entry from
scratch or from a Behavioural-Cloning start (the target agent's BC recipe: the
demonstrations and their 8 mirror images, ``visgail.learn.augment``) and returns its
budget curve: success and steps to the goal on fresh layouts every ``eval_every``
iterations, against policy env-steps, beside the discriminator's accuracy and the mean
reward it paid (a reward that rises while success falls is a policy exploiting its
discriminator). ``reward_field`` maps the learned reward over the grid of one layout.

Evaluation as in notebook 05 (``visgail.learn.evaluate``): the first episode of each of
``n_eval`` layouts from ``EVAL_SEED + seed``, sampled actions, a capped episode counts as
300 steps; the expert (noise 0.1) on the same layouts is the reference.
"""

from __future__ import annotations

import dataclasses
import json
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from visgail.atomic import atomic_write
from visgail.env.datasets import expert_dataset
from visgail.env.expert import heading_actions
from visgail.learn.adversarial import GANConfig, discriminator_reward
from visgail.learn.augment import dihedral_augment
from visgail.learn.bc import BCConfig
from visgail.learn.evaluate import EVAL_SEED, evaluate, expert_policy, torch_policy
from visgail.learn.gail import GAILConfig, train_gail
from visgail.learn.gail_config import GAILModels, build_policy
from visgail.learn.mission_bc import MissionBCConfig
from visgail.learn.nets import prepare_observations
from visgail.learn.ppo import PPOConfig
from visgail.studies.action_field import layout_with_agent_everywhere
from visgail.studies.bc_cache import cached_train_bc
from visgail.studies.results import choose_budget, jsonable
from visgail.studies.target_agent import TARGET_BUDGETS

VARIANTS: dict[str, dict[str, Any]] = {
    "infogail": {"discriminator": "wgan"},
    "log_d": {"discriminator": "gan", "reward": "log_d"},
    "neg_log_1m_d": {"discriminator": "gan", "reward": "neg_log_1m_d"},
    "absorbing": {"discriminator": "gan", "reward": "log_d", "absorbing": True},
    "airl": {"discriminator": "airl"},
    "log_d+shared": {"discriminator": "gan", "reward": "log_d", "shared_encoder": True},
}
"""``GAILConfig`` overrides per variant: InfoGAIL's critic and ``2 + 0.1 f``; the GAN
discriminator with ``log D`` (never positive: favours ending episodes) or ``-log(1 - D)``
(never negative: favours long ones); ``log D`` with DAC's absorbing states; AIRL; and
``log D`` with the paper's shared encoder (Fig. 2: the discriminator's loss trains the
policy's encoder too), where every other variant gives the discriminator its own."""
STARTS: tuple[str, ...] = ("bc", "scratch")
OPTIMIZERS: tuple[str, ...] = ("ppo", "trpo")
ACTION_TYPES: tuple[str, ...] = ("discrete", "continuous")
OBS_TYPES: dict[str, dict[str, Any]] = {
    "image": {"obs_type": "image", "encoder": "keypoints"},
    "manyhot": {"obs_type": "manyhot", "encoder": "paper", "manyhot_layers": 0},
}
"""Inputs: the frame through the cell-keypoint encoder (the main setting), or the many-hot
world flattened into the heads' fully connected layers (``manyhot_layers=0``: an MLP on
the 300 many-hot inputs, as issue 9 asks): the yardstick of the standard-library setting,
a learner that is told where everything is. Until 2026-12-23 the yardstick was notebook
02's two-layer many-hot network (1x1 then 3x3 filters and a 3,200-wide layer): 786 CPU-s
for 401,408 steps on an AMD EPYC core against 82 for the MLP, 1.013x against 1.082x the
expert's steps, both at 100% success (seed 0, discrete)."""

BASE = GAILConfig(
    encoder="keypoints",
    shared_encoder=False,
    gan=GANConfig(batch_size=500),
    policy_optimizer="ppo",
    ppo=PPOConfig(epochs=4, minibatch_size=256),
    rollout="episodes",
    num_envs=64,
    n_steps=32,
    checkpoint_every=10**9,  # train_gail checkpoints where run_adversarial stops it
)
"""The shared settings (``benchmarks/keypoint_ppo.py`` times them with the paper's shared
encoder, as they were when it was measured). The
discriminator has its own encoder (``shared_encoder=False``, as HumanCompatibleAI/imitation's
reward nets do): with the paper's shared one its loss also moves the policy's input features,
outside PPO's trust region. Measured with ``log D`` from BC starts (discrete): shared, 2 of 5
seeds collapsed within 1M steps (to 16% and 28% success); seed 2, which collapsed before 100k
steps shared, stays at 100% with its own encoder (issue 9's notes). Notebook 07 keeps one
shared-encoder run as a comparison."""


@dataclass(frozen=True)
class AdversarialBudget:
    """Sizes of one run."""

    n_demos: int = 100
    """Expert demonstrations (the paper's 100)."""
    iterations: int = 196
    """GAIL iterations: ``196 x 2048`` = 401,408 policy env-steps (issue 9 asks for 1M; 18 runs
    of 1M do not fit notebook 07's 45 minutes on two cores, see the notebook)."""
    eval_every: int = 28
    """Iterations between two points of the budget curve."""
    n_eval_curve: int = 100
    """Layouts per curve point."""
    n_eval: int = 500
    """Layouts of the final evaluation (and the BC start's, and the expert's)."""
    bc: BCConfig = TARGET_BUDGETS["full"].bc
    """The BC start (``"bc"`` starts), on the demonstrations and their 8 mirror images."""
    num_envs: int = BASE.num_envs
    """Layouts rolled out side by side."""
    n_steps: int = BASE.n_steps
    """Steps of each per iteration."""
    recurrent_bc: MissionBCConfig = MissionBCConfig(epochs=40, lr_schedule="cosine", restarts=3, restart_epochs=8)
    """Training of the recurrent BC agent with continuous moves (``visgail.studies.recurrent_bc``, no adversary;
    ``recurrent_bc_discrete`` for discrete ones):
    passes over the demonstrations' 800 images (8 episodes an Adam step, Adam 1e-3, notebook
    08's). 40 (below; 80 before that), not notebook 08's 20. Before the restarts and the Goal1
    copies, a probe on notebook 08's evaluation layouts (500 from ``EVAL_SEED``) gave
    continuous ratios 1.078-1.159 at 20 epochs (seeds 0-4), and for
    seeds 1 and 2: 1.031 and 1.083 at 40, 1.030 and 1.040 at 80; discrete was 1.002-1.007
    at 20 (about 40 CPU-s a run at 20 epochs, 120 at 80, on an AMD EPYC core). Cosine,
    not constant: at a constant 1e-3, continuous seed 1 on an Intel Xeon with AMX ended
    at 99.4% success and 1.38x the expert (3 of its 500 layouts capped at 300 steps, the
    agent's first moves already under half the expert's length), and was still there at
    120 epochs (99.6%, 1.29x); the cosine schedule gave 100% and 1.035x at epoch 40 (lr
    halfway down) and 100% and 1.029x at 80. Chosen on seed 1, so checked on seeds 5-9
    (continuous, not in the notebook): cosine 1.017, 1.020, 1.303 (99.6%), 1.250 (loss
    stuck at -0.36) and 1.002; constant 1.020, 1.393, 1.030, 1.009 and 1.062. Each misses
    on some seeds (cosine 2 of seeds 0-9, constant 3), not on the same ones.

    The best of 3 initialisations after 8 epochs (``restarts``; 2026-12-23, an AMD EPYC):
    the continuous loss starts on a plateau near 1.4 that an initialisation leaves after 2
    to 9 epochs, or not within 16 (3 of 18 in a probe of seeds 0-5, 3 initialisations
    each: seed 1's own never left it in 80 epochs on that CPU, 40.66x). With the restarts
    every continuous seed 0-9 left it (9 of 10 at the target; seed 2 missed at 1.241 from
    2 of its 500 layouts, both with Goal1 beside Goal0 on the bottom edge: with Goal1
    anywhere else the same agent reaches Goal0 in 5-9 steps), hence
    ``AdversarialBudget.recurrent_distractors``.

    40 epochs, not 80, since 2026-12-23 (with the restarts and the Goal1 copies; an AMD EPYC
    core, outside the notebook): continuous seeds 0-9 at 1.025-1.066x, 100% success, 103-117
    CPU-s a run, against 1.005-1.032x and 178-191 CPU-s (seeds 0-4) at 80 epochs: about 8%
    less of the notebook's CPU time, for a ratio still well inside the 1.1x target."""

    recurrent_bc_discrete: MissionBCConfig = MissionBCConfig(epochs=20, lr_schedule="cosine")
    """The same with discrete moves: 20 epochs, one initialisation. The discrete loss shows no
    plateau (3 initialisations after 8 epochs: 0.26-0.40 on seeds 0-4, against 1.4 on the
    continuous plateau), and with 80 epochs and 3 initialisations the committed run of
    2026-12-23 took 160-174 CPU-s a run for 1.000-1.001x. 20 epochs from one initialisation
    (2026-12-23, an AMD EPYC core, Goal1 redrawn as in the notebook): seeds 0-9 at 1.0006-1.0058x,
    100% success, 48-65 CPU-s a run."""

    recurrent_distractors: int = 7
    """Copies of each demonstration with Goal1 redrawn that the recurrent BC agent also
    trains on (``visgail.learn.augment.move_distractor``; an epoch shows one of the
    ``1 + recurrent_distractors`` versions of each of its 800 images, drawn anew each
    epoch, so an epoch costs the same). 0: the demonstrations and their symmetries only.
    A trained agent can stall on a rare layout: continuous seed 2 (restarts, no copies)
    headed for a bottom corner instead and stayed there, on both layouts where Goal1 sat beside
    Goal0 on the bottom edge, 2 of 500, so 1.241x at 99.6%; 100 demonstrations hold few
    such layouts. With 7 copies (2026-12-23, an AMD EPYC): see the README's notebook 07
    section."""

    def recurrent_training(self, action_type: str) -> MissionBCConfig:
        """``recurrent_bc_discrete`` for ``"discrete"``, ``recurrent_bc`` for ``"continuous"``."""
        if action_type not in ACTION_TYPES:
            raise ValueError(f"unknown action_type {action_type!r}: choose one of {list(ACTION_TYPES)}")
        return self.recurrent_bc_discrete if action_type == "discrete" else self.recurrent_bc

    def __post_init__(self) -> None:
        if isinstance(self.recurrent_distractors, bool) or not isinstance(self.recurrent_distractors, int) \
                or self.recurrent_distractors < 0:  # fmt: skip
            raise ValueError(f"AdversarialBudget.recurrent_distractors must be an integer >= 0, "
                             f"got {self.recurrent_distractors!r}")  # fmt: skip
        for name in ("n_demos", "iterations", "eval_every", "n_eval_curve", "n_eval", "num_envs", "n_steps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"AdversarialBudget.{name} must be a positive integer, got {value!r}")


BUDGETS: dict[str, AdversarialBudget] = {
    "full": AdversarialBudget(),
    "quick": AdversarialBudget(
        n_demos=10,
        iterations=2,
        eval_every=1,
        n_eval_curve=8,
        n_eval=10,
        bc=BCConfig(epochs=2, batch_size=64, lr=1e-3, lr_decay=1.0),
        num_envs=16,
        n_steps=128,
        recurrent_bc=MissionBCConfig(epochs=1, restarts=2, restart_epochs=1),
        recurrent_bc_discrete=MissionBCConfig(epochs=1),
        recurrent_distractors=1,
    ),
    "paper": AdversarialBudget(iterations=490, eval_every=49),
}
"""``"full"``: notebook 07's CPU budget; ``"paper"``: the 1,003,520 policy steps a run that
issue 9 asks for (``490 x 2048``), with the curve point every 49 iterations (the paper's
own setting here is its data: 100 demonstrations, no expert queries)."""


def adversarial_config(
    variant: str, *, action_type: str, optimizer: str, budget: AdversarialBudget, obs: str = "image"
) -> GAILConfig:
    """The ``GAILConfig`` of one run; ``ValueError`` naming the field for an unknown choice."""
    for name, value, allowed in (
        ("variant", variant, list(VARIANTS)),
        ("action_type", action_type, list(ACTION_TYPES)),
        ("optimizer", optimizer, list(OPTIMIZERS)),
        ("obs", obs, list(OBS_TYPES)),
    ):
        if value not in allowed:
            raise ValueError(f"unknown {name} {value!r}: choose one of {allowed}")
    return dataclasses.replace(
        BASE,
        **VARIANTS[variant],
        **OBS_TYPES[obs],
        action_type=action_type,
        policy_optimizer=optimizer,
        iterations=budget.iterations,
        num_envs=budget.num_envs,
        n_steps=budget.n_steps,
    )


def bc_start(
    demos, config: GAILConfig, budget: AdversarialBudget, seed: int, *, cache_dir: str | Path | None = None
) -> torch.nn.Module:
    """The BC start: ``config``'s policy trained on ``demos`` and their 8 mirror images
    (kept in, or loaded from, ``cache_dir``: ``visgail.studies.bc_cache``)."""
    torch.manual_seed(seed)
    policy = build_policy(config, demos.observations.shape[1:])
    cached_train_bc(policy, dihedral_augment(demos), budget.bc, seed=seed, cache_dir=cache_dir)
    return policy


def evaluate_layouts(agent, n: int, *, obs_type: str, action_type: str, seed: int) -> dict[str, float | int]:
    """``agent`` (a ``visgail.learn.evaluate`` policy) on seed ``seed``'s evaluation layouts:
    the first episode of each of ``n`` Game 1 layouts from ``EVAL_SEED + seed`` (the layouts
    every learner of this study, and ``visgail.studies.recurrent_bc``, is measured on)."""
    return evaluate(agent, 1, n, obs_type=obs_type, action_type=action_type, seed=EVAL_SEED + seed).to_dict()


def _policy_eval(policy: torch.nn.Module, n: int, config: GAILConfig, seed: int) -> dict[str, float | int]:
    agent = torch_policy(policy, deterministic=False, seed=seed)
    return evaluate_layouts(agent, n, obs_type=config.obs_type, action_type=config.action_type, seed=seed)


def _curve_point(models: GAILModels, rows: list[dict], since: int, n: int, config: GAILConfig, seed: int) -> dict:
    window = rows[since:]
    mean = lambda key: float(np.mean([r[key] for r in window if r.get(key) is not None]))  # noqa: E731
    return {
        "iteration": len(rows),
        "env_steps": int(rows[-1]["env_steps"]),
        "eval": _policy_eval(models.policy, n, config, seed),
        "disc_acc": mean("disc_acc"),
        "mean_reward": mean("mean_reward"),
        "train_success": mean("success_rate") if any(r.get("success_rate") is not None for r in window) else None,
    }


def run_adversarial(
    variant: str,
    seed: int,
    *,
    action_type: str = "discrete",
    start: str = "bc",
    optimizer: str = "ppo",
    budget: str | AdversarialBudget = "full",
    obs: str = "image",
    run_dir: str | Path | None = None,
    data_dir: str | None = None,
    bc_dir: str | Path | None = None,
) -> dict[str, Any]:
    """Train one variant for one seed and measure its budget curve (module docstring).

    Every setting is checked before any work starts (``ValueError`` naming it). ``run_dir``
    keeps the run's checkpoint and its curve so far (``curve.json``), so an interrupted call
    resumes where it stopped (default: a temporary folder, removed after). ``bc_dir`` keeps
    BC starts for other runs that start from the same one (``bc_start``; default: none
    kept); a run that finds its BC start there loads it, the same weights bit for bit.
    Returns a JSON-ready dict: ``variant``, ``seed``, ``action_type``, ``start``, ``optimizer``, ``obs``
    (``OBS_TYPES``: the frame through the keypoint encoder, or the many-hot world); ``expert``
    and ``bc_start`` (``None`` from scratch) evaluations on the ``n_eval`` layouts
    (``mean``, ``std``, ``success_rate``, ``n``), ``curve`` (per point: ``iteration``,
    ``env_steps``, ``eval`` on ``n_eval_curve`` layouts, the window's mean ``disc_acc``,
    ``mean_reward`` and ``train_success``), ``final`` (the trained policy on the ``n_eval``
    layouts), ``ratio`` (final mean steps over the expert's), ``expert_queries`` (0: none
    after the demonstrations), ``config`` and ``cpu_s``.
    """
    b = choose_budget(budget, BUDGETS)
    if start not in STARTS:
        raise ValueError(f"unknown start {start!r}: choose one of {list(STARTS)}")
    config = adversarial_config(variant, action_type=action_type, optimizer=optimizer, budget=b, obs=obs)
    t0 = time.process_time()
    demos = expert_dataset(
        1, b.n_demos, obs_type=config.obs_type, action_type=action_type, seed=seed, directory=data_dir, progress=False
    )
    bc_policy = bc_start(demos, config, b, seed, cache_dir=bc_dir) if start == "bc" else None
    init = None if bc_policy is None else bc_policy.state_dict()
    out: dict[str, Any] = {
        "variant": variant, "seed": seed, "action_type": action_type, "start": start, "optimizer": optimizer,
        "obs": obs,
        "expert": evaluate_layouts(expert_policy(seed=seed), b.n_eval, obs_type="image", action_type=action_type,
                                   seed=seed),
        "bc_start": None, "expert_queries": 0, "config": dataclasses.asdict(config),
    }  # fmt: skip
    if bc_policy is not None:
        out["bc_start"] = _policy_eval(bc_policy, b.n_eval, config, seed)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(run_dir) if run_dir is not None else Path(tmp)
        curve_path = folder / "curve.json"  # the points so far: a rerun goes on from the last
        curve = json.loads(curve_path.read_text()) if curve_path.is_file() else []
        done = curve[-1]["iteration"] if curve else 0
        models = None
        while done < b.iterations:
            done = min(done + b.eval_every, b.iterations)
            models, rows = train_gail(config, demos, folder, seed=seed, init_policy=init, stop_after=done,
                                      progress=False)  # fmt: skip
            curve.append(_curve_point(models, rows, done - min(b.eval_every, done), b.n_eval_curve, config, seed))
            with atomic_write(curve_path, "w") as f:
                f.write(json.dumps(jsonable(curve), allow_nan=False))
        if models is None:  # every point was there: the finished run's models
            models, _ = train_gail(config, demos, folder, seed=seed, init_policy=init, progress=False)
        out["final"] = _policy_eval(models.policy, b.n_eval, config, seed)
        out["reward_field"] = reward_field(models, config, seed=seed)
    out["curve"] = curve
    out["ratio"] = out["final"]["mean"] / out["expert"]["mean"]
    out["cpu_s"] = time.process_time() - t0
    return jsonable(out)


@torch.no_grad()
def reward_field(models: GAILModels, config: GAILConfig, *, seed: int) -> dict[str, Any]:
    """The reward the discriminator pays for the expert's (noise-free) action in each cell
    of one layout (drawn from ``seed``; Goal0 anywhere): ``cells`` ``(100, 2)`` ``[x, y]``,
    ``reward`` ``(100,)``, ``goal`` ``[x, y]``, ``reward_kind``. AIRL pays ``f`` here (its
    ``- log pi`` term belongs to the policy, not to the cell)."""
    world, obs = layout_with_agent_everywhere(
        1, obs_type=config.obs_type, continuous=config.action_type == "continuous", seed=seed, goal_pos=None
    )
    act = heading_actions(world, None, 0.0)  # (100,) int64 moves or (100, 2) float32 steps
    prepared = prepare_observations(models.policy.encoder, obs)
    if config.discriminator == "airl":
        disc = models.disc
        reward = disc.g(disc.encoder(torch.from_numpy(prepared))).squeeze(-1).numpy().astype(np.float64)
    else:
        reward = discriminator_reward(models.disc, prepared, act, config.reward_kind)
    goal = next(((x, y) for o, x, y in world.layouts[0].objects if o.name == "GOAL0"), None)
    return {
        "cells": world.agent.astype(np.int64).tolist(),
        "reward": np.asarray(reward, np.float64).tolist(),
        "goal": None if goal is None else [int(v) for v in goal],
        "reward_kind": config.reward_kind,
    }
