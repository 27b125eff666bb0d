"""Reward-form ablation on Game 1 images: which adversarial reward lets a learner reach the goal?

The question (the paper's Section 4.2 result, and ANCHORS' note on InfoGAIL's ``2 + 0.1 D``):
in episodes that end on success, the sign of a per-step reward decides whether the
learner wants to end them. We warm-start every variant from the same Behavioural-Cloning
policy, which already reaches the goal most of the time, so that a reward that pays for
survival shows up within a few iterations as a *falling* success rate, and one that pays
for ending as a steady or rising one. (GAIL from scratch on images does not reach the goal
in our budgets, so without the warm start every variant would read "0% success".)

Setup (Section 4.2, continuous actions, the paper's ``ImageEncoder`` CNN everywhere):

1. BC on 1000 expert demonstrations with Goal0 at (5, 5) and the agent spawned within 3 of
   it (``BCConfig(epochs=10, batch_size=128, lr=1e-3)``; cached per seed in
   ``out_dir/bc_seed{seed}.pt`` and shared by all variants of that seed).
2. GAIL from the BC policy, the agent spawned anywhere, Goal0 at (5, 5), expert data the
   same demonstrations; ``GAILConfig`` defaults (WGAN critic, shared encoder, TRPO with
   max KL 0.01) except for the CPU-budget sizes in ``BUDGETS`` (the sizes of notebook 04).
3. Steps to goal of the sampled policy on 200 fresh layouts (``visgail.learn.evaluate``,
   seed ``EVAL_SEED``), same goal setup as training; also of the BC start.

Variants (``VARIANTS``): the reward forms of ``visgail.learn.adversarial`` on the WGAN critic's
score (``infogail``, ``neg_log_1m_d``, ``log_d``, ``critic``), the same with DAC absorbing
states (``+absorbing``, ``visgail.learn.absorbing``), and ``airl`` (``visgail.learn.airl``). The
``+absorbing`` variants' critic does not train the shared encoder (``visgail.learn.absorbing``
says why), so ``+detached`` variants (the same without absorbing states, critic detached
from the encoder) separate the effect of the absorbing state from that of the detach.

The seed drives BC's initialisation and minibatches, GAIL's networks, layouts and
noise; the demonstrations are the fixed seed-0 set (as in notebook 04).

Cost (one torch thread, CPU seconds, measured on the shared 2-core machine): the
``"full"`` budget's GAIL run plus its evaluation takes 38-50 s per (variant, seed)
(``result["gail_cpu_s"]``); the BC start 13 s per seed, once for all variants; ``"quick"``
about 2 s per call. Seed 0 at ``"full"`` (sampled policy, 200 layouts; BC start 67.6
steps, 90% success): infogail 173 / 43%, neg_log_1m_d 170 / 44.5%, log_d 163 / 46.5%,
critic 164 / 46%, infogail+detached 132 / 67%, infogail+absorbing 70 / 84%,
log_d+absorbing 154 / 50.5%, airl 74 / 79.5% (steps / success).
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np
import torch

from visgail import paths
from visgail.atomic import atomic_write
from visgail.env.constants import MAX_STEPS
from visgail.env.datasets import expert_dataset
from visgail.learn.adversarial import WGANConfig
from visgail.learn.airl import AIRLConfig
from visgail.learn.bc import BCConfig, train_bc
from visgail.learn.evaluate import EVAL_SEED, evaluate, torch_policy
from visgail.learn.gail import GAILConfig, build_policy, make_env, train_gail
from visgail.learn.trpo import TRPOConfig

GOAL: tuple[int, int] = (5, 5)
"""Goal0's cell in training and evaluation (Section 4.2)."""
DEMO_SPAWN_RADIUS: float = 3
"""The demonstrations' agent starts within this distance of Goal0 (Section 4.2)."""

VARIANTS: dict[str, dict] = {
    "infogail": {"reward": "infogail"},
    "neg_log_1m_d": {"reward": "neg_log_1m_d"},
    "log_d": {"reward": "log_d"},
    "critic": {"reward": "critic"},
    "infogail+absorbing": {"reward": "infogail", "absorbing": True},
    "neg_log_1m_d+absorbing": {"reward": "neg_log_1m_d", "absorbing": True},
    "log_d+absorbing": {"reward": "log_d", "absorbing": True},
    "airl": {"discriminator": "airl"},
    "infogail+detached": {"reward": "infogail", "disc_trains_encoder": False},
    "log_d+detached": {"reward": "log_d", "disc_trains_encoder": False},
}
"""Variant name -> the ``GAILConfig`` fields it sets."""


@dataclasses.dataclass(frozen=True)
class Budget:
    """The sizes of one budget."""

    n_demos: int
    """Expert demonstrations (Section 4.2: 1000)."""
    bc_epochs: int
    """BC epochs (the paper: 1000 iterations; ours: CPU budget)."""
    iterations: int
    """GAIL iterations (paper: 150)."""
    num_envs: int
    """Layouts per GAIL iteration."""
    n_steps: int
    """Steps per layout per iteration."""
    critic_batch: int
    """Critic / discriminator minibatch (InfoGAIL: 500)."""
    critic_iters: int
    """Critic (and AIRL) steps per iteration after the warm-up (InfoGAIL: 10)."""
    warmup_iters: int
    """Critic steps in iteration 0 (InfoGAIL: 120)."""
    warmup_iterations: int
    """Warm-up iterations (InfoGAIL: 6)."""
    n_eval: int
    """Evaluation layouts."""
    warmup_decrement: int = 10
    """Fewer critic steps in each warm-up iteration (InfoGAIL: 20)."""
    value_epochs: int = 2
    """Value-baseline passes per iteration (``TRPOConfig``'s default: 5)."""
    bc_batch_size: int = 128
    """BC minibatch (InfoGAIL: 1600)."""
    bc_lr: float = 1e-3
    """BC learning rate (InfoGAIL: 1e-4)."""
    eval_max_steps: int = MAX_STEPS
    """Step cap of the evaluation episodes (the paper's 300; the quick budget's is short)."""


BUDGETS: dict[str, Budget] = {
    "full": Budget(
        n_demos=1000,
        bc_epochs=10,
        iterations=20,
        num_envs=8,
        n_steps=16,
        critic_batch=64,
        critic_iters=5,
        warmup_iters=40,
        warmup_iterations=4,
        n_eval=200,
    ),
    "quick": Budget(
        n_demos=100,
        bc_epochs=2,
        iterations=2,
        num_envs=2,
        n_steps=4,
        critic_batch=16,
        critic_iters=1,
        warmup_iters=2,
        warmup_iterations=1,
        n_eval=4,
        eval_max_steps=30,  # an untrained policy wanders to the cap: 300 steps would be most of the call
    ),
    "paper": Budget(
        n_demos=1000,
        bc_epochs=1000,
        iterations=150,
        num_envs=10,
        n_steps=300,
        critic_batch=500,
        critic_iters=10,
        warmup_iters=120,
        warmup_iterations=6,
        n_eval=1000,
        warmup_decrement=20,
        value_epochs=5,
        bc_batch_size=1600,
        bc_lr=1e-4,
    ),
}
"""``"full"``: the notebook's runs (about 40-50 CPU s each, plus 13 s of BC per seed);
``"quick"``: about 2 s, for tests; ``"paper"``: Section 4.2's sizes and InfoGAIL's
(``visgail.budgets``)."""


def _budget(budget: str) -> Budget:
    if budget not in BUDGETS:
        raise ValueError(f"unknown budget {budget!r}: choose one of {list(BUDGETS)}")
    return BUDGETS[budget]


def variant_config(variant: str, budget: str = "full") -> GAILConfig:
    """The ``GAILConfig`` of ``variant`` at ``budget``."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r}: choose one of {list(VARIANTS)}")
    b = _budget(budget)
    return GAILConfig(
        goal_pos=GOAL,
        spawn_radius=None,
        iterations=b.iterations,
        num_envs=b.num_envs,
        n_steps=b.n_steps,
        wgan=WGANConfig(
            batch_size=b.critic_batch,
            critic_iters=b.critic_iters,
            warmup_iters=b.warmup_iters,
            warmup_decrement=b.warmup_decrement,
            warmup_iterations=b.warmup_iterations,
        ),
        airl=AIRLConfig(batch_size=b.critic_batch, steps=b.critic_iters),
        trpo=TRPOConfig(fvp_subsample=0.1, value_epochs=b.value_epochs),
        checkpoint_every=5,
        **VARIANTS[variant],
    )


def demonstrations(budget: str = "full", *, data_dir: str | Path | None = None):
    """The Section 4.2 demonstrations (seed 0), cached in ``data_dir`` (default ``data/``)."""
    b = _budget(budget)
    return expert_dataset(
        1,
        b.n_demos,
        obs_type="image",
        action_type="continuous",
        seed=0,
        directory=data_dir or paths.DATA,
        progress=False,
        goal_pos=GOAL,
        spawn_radius=DEMO_SPAWN_RADIUS,
    )


def bc_start(seed: int, budget: str, out_dir: Path, demos) -> tuple[dict, dict]:
    """BC's policy ``state_dict`` for ``seed`` and its record (training and evaluation),
    cached in ``out_dir``: computed once per (seed, budget), shared by all variants."""
    b = _budget(budget)
    path = out_dir / f"bc_{budget}_seed{seed}.pt"
    if path.exists():
        saved = torch.load(path, weights_only=True)
        return saved["policy"], json.loads(saved["record"])
    t0 = time.process_time()
    venv = make_env(variant_config("infogail", budget), num_envs=1)
    obs_shape = venv.single_observation_space.shape
    venv.close()
    torch.manual_seed(seed)
    policy = build_policy(variant_config("infogail", budget), obs_shape)
    result = train_bc(
        policy, demos, BCConfig(epochs=b.bc_epochs, batch_size=b.bc_batch_size, lr=b.bc_lr), seed=seed, progress=False
    )
    bc_cpu = time.process_time() - t0
    ev = _evaluate(policy, seed, b.n_eval, b.eval_max_steps)
    record = {
        "best_epoch": result.best_epoch,
        "val_mse": result.history[result.best_epoch]["val_mse"],
        "cpu_s": bc_cpu,
        "eval": ev,
    }
    state = {k: v.detach().clone() for k, v in policy.state_dict().items()}
    with atomic_write(path) as f:  # a unique temporary: two workers may train the same seed's start at once
        torch.save({"policy": state, "record": json.dumps(record)}, f)
    return state, record


def _evaluate(policy, seed: int, n_eval: int, max_steps: int) -> dict:
    res = evaluate(
        torch_policy(policy, deterministic=False, seed=seed),
        1,
        n_eval,
        obs_type="image",
        action_type="continuous",
        seed=EVAL_SEED,
        goal_pos=GOAL,
        spawn_radius=None,
        max_steps=max_steps,
    )
    return {"steps_mean": res.mean, "steps_std": res.std, "success_rate": res.success_rate, "n": res.n}


CURVE_KEYS: tuple[str, ...] = (
    "goals_per_env",
    "mean_reward",
    "disc_acc",
    "entropy",
    "kl",
    "reward_absorbing",
    "mean_f",
)


def _curves(rows: list[dict], num_envs: int) -> dict[str, list]:
    """Per-iteration training curves. ``goals_per_env``: episodes that reached the goal
    in the iteration's ``n_steps`` per layout, divided by the layouts (the rollouts'
    own success rate is 1 whenever an episode ends, since only successes end early)."""
    out: dict[str, list] = {"iteration": [r["iteration"] for r in rows]}
    out["goals_per_env"] = [((r["episodes"] or 0.0) * (r["success_rate"] or 0.0)) / num_envs for r in rows]
    for key in CURVE_KEYS[1:]:
        if any(key in r for r in rows):
            out[key] = [r.get(key) for r in rows]
    return out


def run_reward_variant(
    variant: str,
    seed: int,
    *,
    budget: str = "full",
    out_dir: str | Path,
    data_dir: str | Path | None = None,
    progress: bool = False,
) -> dict:
    """Train one (variant, seed) from the BC start and evaluate it; resumable.

    Args:
        variant: a key of ``VARIANTS``.
        seed: BC and GAIL seed.
        budget: ``"full"`` (the notebook's; see ``BUDGETS``), ``"paper"`` or ``"quick"`` (tests).
        out_dir: BC starts go to ``out_dir/``, GAIL runs to ``out_dir/{budget}/{variant}/seed{seed}/``
            (``train_gail``'s checkpoint and metrics: an interrupted call resumes).
        data_dir: where the demonstrations are cached (default ``data/``).

    Returns a JSON-able dict: ``variant``, ``seed``, ``budget``, ``steps_mean``,
    ``steps_std``, ``success_rate``, ``n_eval`` (the trained policy, sampled, on
    ``n_eval`` fresh layouts), ``bc`` (the BC start's record, same evaluation),
    ``curves`` (``_curves``), ``gail_cpu_s`` (CPU seconds of this call's GAIL training
    and evaluation, excluding BC) and ``config``. Also written to ``result.json``.
    """
    torch.set_num_threads(1)
    out_dir = Path(out_dir)
    config = variant_config(variant, budget)
    b = _budget(budget)
    demos = demonstrations(budget, data_dir=data_dir)
    init, bc_record = bc_start(seed, budget, out_dir, demos)
    run_dir = out_dir / budget / variant / f"seed{seed}"
    t0 = time.process_time()
    models, rows = train_gail(config, demos, run_dir, seed=seed, init_policy=init, progress=progress)
    ev = _evaluate(models.policy, seed, b.n_eval, b.eval_max_steps)
    result = {
        "variant": variant,
        "seed": seed,
        "budget": budget,
        "steps_mean": ev["steps_mean"],
        "steps_std": ev["steps_std"],
        "success_rate": ev["success_rate"],
        "n_eval": ev["n"],
        "bc": bc_record,
        "curves": _curves(rows, config.num_envs),
        "gail_cpu_s": time.process_time() - t0,
        "config": dataclasses.asdict(config),
    }
    with open(run_dir / "result.json", "w") as f:
        json.dump(result, f, default=str)
    return result


def summarise(results: list[dict]) -> dict[str, dict[str, float]]:
    """Per variant: mean and std over seeds of ``steps_mean`` and ``success_rate``."""
    out: dict[str, dict[str, float]] = {}
    for name in dict.fromkeys(r["variant"] for r in results):
        rs = [r for r in results if r["variant"] == name]
        steps = np.array([r["steps_mean"] for r in rs])
        succ = np.array([r["success_rate"] for r in rs])
        out[name] = {
            "seeds": len(rs),
            "steps_mean": float(steps.mean()),
            "steps_sd": float(steps.std()),
            "success_mean": float(succ.mean()),
            "success_sd": float(succ.std()),
        }
    return out
