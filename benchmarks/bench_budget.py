"""What the paper budget (``visgail.budgets``) costs, notebook by notebook, in CPU-hours.

    python benchmarks/bench_budget.py [--threads 1] [--workers 1 8 32] [--out FILE]

Each training unit is timed once at the paper profile's sizes on this machine and
multiplied by how often the notebook runs it: "a timed iteration times the counts".

- GAIL (notebooks 02, 03, 04; the GAIL parts of 06): one post-warm-up iteration
  (``gail_iteration`` at ``iteration=6``: a 10 x 300-step rollout, 10 critic steps on 500
  + 500 pairs, TRPO, 5 value passes), on models fresh from the notebook's seed. A run of
  ``I`` iterations costs ``I * t + c * sum(w_i - 10)``, where ``c`` is the iteration's
  critic time per step and ``w_i`` = 120, 100, ..., 20 are the warm-up's critic steps.
  An iteration's cost hardly depends on the weights (a "fresh" rollout is always 3,000
  steps; the line search's tries and the CG's early exit vary a little).
- BC (04, and 06's reward study): one epoch on the 1000 Section 4.2 demonstrations at
  batch 1600, times 1000 epochs.
- 07: one GAIL+PPO iteration of the headline configuration (keypoints, ``log D``,
  2,048 steps) times 490 iterations, times the notebook's runs; the many-hot yardstick's 9
  extra runs at the paper profile (``yardstick_seeds=5``) at the committed paper-budget run's
  mean CPU seconds a run (``results/paper/07_adversarial_imitation_at_scale.json``).
- 08: the paper profile changes run counts, not sizes, so its cost is the committed CPU run's
  per-run CPU seconds (``results/08_all_games_from_pixels_and_text.json``, ``cpu_s``,
  measured on the machine named there) times the paper profile's runs.

Evaluation, figures and the CPU-budget parts that the profile leaves alone are not in
these figures: they add about the CPU profile's notebook time (README table).

Wall time on ``N`` Ray workers (one CPU each, ``visgail.sweep``): notebooks 02-05 train in
one process, so their wall time is their CPU time whatever ``N``; a sweep notebook's jobs
run ``N`` at a time, so its wall time is at least ``max(total / N, longest job)``: that
lower bound is what is printed. Results go to ``benchmarks/results/budget.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import torch

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from bench_train import cpu_model  # noqa: E402 (beside this file)

from visgail import paths  # noqa: E402
from visgail.atomic import atomic_write  # noqa: E402
from visgail.budgets import PAPER  # noqa: E402
from visgail.env.datasets import expert_dataset  # noqa: E402
from visgail.learn.adversarial import WGANConfig  # noqa: E402
from visgail.learn.bc import BCConfig, train_bc  # noqa: E402
from visgail.learn.gail import GAILConfig, build_models, gail_iteration, make_env  # noqa: E402
from visgail.learn.nets import ImageEncoder, Policy  # noqa: E402
from visgail.learn.trpo import TRPOConfig  # noqa: E402
from visgail.studies import adversarial  # noqa: E402

_W = WGANConfig()
WARMUP_STEPS = [_W.warmup_iters - i * _W.warmup_decrement for i in range(_W.warmup_iterations)]
"""InfoGAIL's warm-up critic steps: 120, 100, 80, 60, 40, 20."""


def gail_config(notebook: str, **kw) -> GAILConfig:
    """The GAIL run of ``notebook`` at the paper profile (``visgail.budgets.PAPER``)."""
    p = PAPER[notebook]
    wgan = WGANConfig(
        batch_size=p.get("critic_batch", p.get("critic_batch_size")),
        warmup_iters=p["warmup_iters"],
        warmup_decrement=p["warmup_decrement"],
        critic_iters=p["critic_iters"],
        warmup_iterations=p.get("warmup_iterations", WGANConfig().warmup_iterations),
    )
    trpo = TRPOConfig(fvp_subsample=0.1, value_epochs=p.get("value_epochs", 5), cg_iters=p.get("cg_iters", 10))
    iterations = p.get("gail_iterations", p.get("iterations"))
    return GAILConfig(iterations=iterations, num_envs=p["num_envs"], n_steps=p["n_steps"], wgan=wgan, trpo=trpo, **kw)


def time_gail_iteration(config: GAILConfig, n_demos: int = 100, seed: int = 0, **demo_kw) -> dict:
    """One post-warm-up iteration of ``config`` (module docstring): wall and CPU seconds."""
    demos = expert_dataset(
        config.game, n_demos, obs_type=config.obs_type, action_type=config.action_type, seed=seed, progress=False,
        **demo_kw,
    )  # fmt: skip
    venv = make_env(config)
    models = build_models(config, venv.single_observation_space.shape, seed=seed)
    try:
        c0, t0 = time.process_time(), time.perf_counter()
        row = gail_iteration(models, venv, demos, config, iteration=WGANConfig().warmup_iterations, seed=seed)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        venv.close()
    critic_iters = config.wgan.critic_iters if config.discriminator == "wgan" else 1
    per_critic = row["critic_s"] / critic_iters * (cpu / wall)
    warm = config.discriminator == "wgan"
    extra = per_critic * sum(max(0, w - critic_iters) for w in WARMUP_STEPS) if warm else 0.0
    return {
        "iteration_wall_s": wall,
        "iteration_cpu_s": cpu,
        "phases_s": {k: row[k] for k in ("rollout_s", "critic_s", "reward_s", "policy_s")},
        "critic_step_cpu_s": per_critic,
        "warmup_extra_cpu_s": extra,
        "run_cpu_s": config.iterations * cpu + extra,
        "iterations": config.iterations,
        "steps_per_iteration": config.num_envs * config.n_steps,
    }


def time_bc_epoch(seed: int = 0) -> dict:
    """One epoch of notebook 04's BC at the paper profile (1000 demos, batch 1600)."""
    p = PAPER["04_generalization_quiver"]
    demos = expert_dataset(
        1, 1000, obs_type="image", action_type="continuous", seed=seed, progress=False, goal_pos=(5, 5),
        spawn_radius=3,
    )  # fmt: skip
    torch.manual_seed(seed)
    policy = Policy(ImageEncoder(), discrete=False)
    c0, t0 = time.process_time(), time.perf_counter()
    train_bc(policy, demos, BCConfig(epochs=1, batch_size=p["bc_batch_size"], lr=p["bc_lr"]), seed=seed, progress=False)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"epoch_wall_s": wall, "epoch_cpu_s": cpu, "epochs": p["bc_epochs"], "run_cpu_s": cpu * p["bc_epochs"]}


def time_ppo_iteration(seed: int = 0) -> dict:
    """One iteration of notebook 07's headline run (``log_d``, discrete) at the paper budget."""
    budget = adversarial.BUDGETS["paper"]
    config = adversarial.adversarial_config("log_d", action_type="discrete", optimizer="ppo", budget=budget)
    config = dataclasses.replace(config, rollout="fresh")  # same sizes; no state to carry in one iteration
    out = time_gail_iteration(config, n_demos=budget.n_demos, seed=seed)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--threads", type=int, default=1, help="torch threads (the notebooks use 1)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 8, 32], help="Ray worker counts to report")
    parser.add_argument("--out", type=Path, default=HERE / "results" / "budget.json")
    args = parser.parse_args(argv)
    if args.threads < 1 or any(n < 1 for n in args.workers):
        parser.error("--threads and --workers must be positive")
    torch.set_num_threads(args.threads)
    load = os.getloadavg()[0]
    units: dict[str, dict] = {}
    for name, config in (
        (
            "02 many-hot GAIL (per encoder)",
            gail_config("02_manyhot_baseline", obs_type="manyhot", action_type="discrete"),
        ),  # noqa: E501
        ("03 image GAIL", gail_config("03_image_model_training")),
        ("04 image GAIL from BC", gail_config("04_generalization_quiver", goal_pos=(5, 5))),
    ):
        units[name] = time_gail_iteration(config)
        print(f"{name}: {units[name]['iteration_cpu_s']:.1f} CPU-s an iteration", flush=True)
    units["04 BC"] = time_bc_epoch()
    print(f"04 BC: {units['04 BC']['epoch_cpu_s']:.1f} CPU-s an epoch", flush=True)
    units["07 GAIL+PPO run"] = time_ppo_iteration()
    print(f"07 GAIL+PPO: {units['07 GAIL+PPO run']['iteration_cpu_s']:.2f} CPU-s an iteration", flush=True)

    gail02, gail03 = units["02 many-hot GAIL (per encoder)"]["run_cpu_s"], units["03 image GAIL"]["run_cpu_s"]
    gail04, bc04 = units["04 image GAIL from BC"]["run_cpu_s"], units["04 BC"]["run_cpu_s"]
    res06 = json.loads((paths.RESULTS / "06_beyond_the_dagger_problem.json").read_text())
    res07 = json.loads((paths.RESULTS / "07_adversarial_imitation_at_scale.json").read_text())
    res08 = json.loads((paths.RESULTS / "08_all_games_from_pixels_and_text.json").read_text())
    n06 = len(res06["seeds"])
    reward_variants = len(res06["reward_bias"]["variants"])
    n07 = len(res07["seeds"]) * 2 + len(res07["comparisons"]["rows"]) - 1  # row 0 is headline seed 0
    # the many-hot yardstick's extra seeds (seed 0, discrete, is a comparison above), at the mean CPU-s
    # of the committed paper-budget run's yardstick runs
    n_yard = 2 * PAPER["07_adversarial_imitation_at_scale"]["yardstick_seeds"] - 1
    paper07 = json.loads((paths.RESULTS / "paper" / "07_adversarial_imitation_at_scale.json").read_text())
    per_yard = float(np.mean([r["cpu_s"] for r in paper07["yardstick"]["rows"]]))
    per_run_08 = float(np.mean(list(res08["cpu_s"].values())))
    runs08 = len(res08["seeds"]) * 2 + 3 * PAPER["08_all_games_from_pixels_and_text"]["n_ablation_seeds"]
    notebooks = {
        "02_manyhot_baseline": {"jobs": [2 * gail02], "what": "2 many-hot GAIL runs, 75 iterations each"},
        "03_image_model_training": {"jobs": [gail03], "what": "1 image GAIL run, 75 iterations"},
        "04_generalization_quiver": {"jobs": [bc04 + gail04], "what": "BC 1000 epochs, then 150 GAIL iterations"},
        "06_beyond_the_dagger_problem": {
            "jobs": [gail04] * (reward_variants * n06) + [bc04] * n06 + [2 * gail02] * n06,
            "what": f"reward study: {reward_variants} variants x {n06} seeds of 150 GAIL iterations, {n06} BC "
            f"starts of 1000 epochs; many-hot probes: 2 x {n06} GAIL runs of 75 iterations (the BC-only "
            "studies keep their CPU sizes)",
        },
        "07_adversarial_imitation_at_scale": {
            "jobs": [units["07 GAIL+PPO run"]["iteration_cpu_s"] * adversarial.BUDGETS["paper"].iterations] * n07
            + [per_yard] * n_yard,
            "what": f"{n07} runs of 490 iterations x 2,048 steps (the BC starts and evaluations not counted) and "
            f"{n_yard} many-hot yardstick runs at the committed paper-budget run's mean {per_yard:.0f} CPU-s a run",
        },
        "08_all_games_from_pixels_and_text": {
            "jobs": [per_run_08] * runs08,
            "what": f"{runs08} runs (agent 5 seeds x 2 action types, 3 ablations x 5 seeds) at the committed "
            f"run's mean {per_run_08:.0f} CPU-s a run",
        },
    }
    for name, row in notebooks.items():
        total = sum(row["jobs"])
        row["cpu_hours"] = total / 3600
        sweep = name.startswith(("06", "07", "08"))
        row["wall_hours_on_workers"] = {
            str(n): (max(total / n, max(row["jobs"])) if sweep else total) / 3600 for n in args.workers
        }
        row["jobs"] = len(row["jobs"])
    out = {
        "machine": platform.processor() or platform.machine(),
        "cpu_model": cpu_model(),
        "threads": args.threads,
        "load_1min_before": load,
        "load_1min_after": os.getloadavg()[0],
        "units": units,
        "notebooks": notebooks,
    }
    print(f"\n{'notebook':36s} {'CPU-h':>7s} " + " ".join(f"{'wall h, ' + str(n) + ' w':>12s}" for n in args.workers))
    for name, row in notebooks.items():
        walls = " ".join(f"{row['wall_hours_on_workers'][str(n)]:12.2f}" for n in args.workers)
        print(f"{name:36s} {row['cpu_hours']:7.2f} {walls}")
    with atomic_write(args.out, "w") as f:
        f.write(json.dumps(out, indent=2) + "\n")
    print("wrote", args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
