"""The keypoint GAIL+PPO row of ``bench_train.py``: policy env-steps consumed per second
by whole iterations (rollout, discriminator, rewards, policy and value updates).

The configuration (``CONFIG``) is the one the adversarial-imitation-at-scale study is
sized for: Game 1 images, discrete actions, the cell-keypoint encoder for policy,
discriminator and value net, the GAN discriminator (``log D`` reward), PPO, and episodes
carried across iterations over 64 layouts x 32 steps = 2048 policy steps an iteration.
Target (issue 9): at least 10,000 steps/s on this 2-core machine.

``measure(threads, repeats)`` builds the models, runs one untimed iteration (allocator
and autograd warm-up), then times ``repeats`` iterations; the rate is the median
iteration's. Each row also records the phase split ``gail_step`` reports and the
1-minute load average, since other work on a shared machine slows every figure.
"""

from __future__ import annotations

import multiprocessing
import os
import statistics
import time
from dataclasses import replace

import torch

from visgail.env.datasets import generate_dataset
from visgail.learn.adversarial import GANConfig
from visgail.learn.gail import GAILConfig, gail_step, prepared_expert
from visgail.learn.gail_config import build_models, make_env
from visgail.learn.ppo import PPOConfig
from visgail.learn.rollout import start_rollout

TARGET_STEPS_PER_S = 10_000.0
"""Issue 9's target for this row."""
CONFIG = GAILConfig(
    action_type="discrete",
    encoder="keypoints",
    discriminator="gan",
    gan=GANConfig(batch_size=500, reward="log_d"),
    policy_optimizer="ppo",
    ppo=PPOConfig(epochs=4, minibatch_size=256),
    rollout="episodes",
    num_envs=64,
    n_steps=32,
)
PHASES = ("rollout_s", "critic_s", "reward_s", "policy_s")


def with_minibatch(minibatch_size: int | None) -> GAILConfig:
    """``CONFIG``, or ``CONFIG`` with PPO's minibatch size changed (``None``: as it is; a
    size must divide the 2048 policy steps of an iteration; ``PPOConfig`` checks that it is
    a positive integer)."""
    if minibatch_size is None:
        return CONFIG
    config = replace(CONFIG, ppo=replace(CONFIG.ppo, minibatch_size=minibatch_size))
    steps = config.num_envs * config.n_steps
    if steps % minibatch_size:
        raise ValueError(f"minibatch_size must divide the {steps} policy steps of an iteration, got {minibatch_size}")
    return config


def measure(
    threads: int,
    repeats: int = 5,
    *,
    seed: int = 0,
    expert_trajectories: int = 100,
    barrier=None,
    minibatch_size: int | None = None,
) -> dict:
    """Time ``repeats`` whole iterations of ``CONFIG`` on ``threads`` torch threads.
    ``barrier`` (a ``multiprocessing`` barrier): wait on it after the warm-up iteration, so
    that runs in several processes time their iterations side by side. ``minibatch_size``:
    PPO's minibatch instead of ``CONFIG``'s 256 (``with_minibatch``; fewer, larger
    updates, a different optimiser from the one notebook 07 runs)."""
    config = with_minibatch(minibatch_size)
    torch.set_num_threads(threads)
    expert = generate_dataset(1, expert_trajectories, obs_type="image", action_type="discrete", seed=seed)
    venv = make_env(config)
    try:
        models = build_models(config, venv.single_observation_space.shape, seed=seed)
        expert = prepared_expert(models.policy.encoder, expert)  # once, as train_gail does
        state = start_rollout(venv, seed)
        rows = []
        for i in range(repeats + 1):
            start = time.perf_counter()
            row, state = gail_step(models, venv, state, expert, config, iteration=i, seed=seed)
            row["wall_s"] = time.perf_counter() - start
            row["load_1min"] = os.getloadavg()[0]
            if i:  # iteration 0 warms up allocator and autograd
                rows.append(row)
            elif barrier is not None:
                barrier.wait()
                window_start = time.monotonic()
        window = time.monotonic() - window_start if barrier is not None else None
    finally:
        venv.close()
    steps = config.num_envs * config.n_steps
    wall = statistics.median(r["wall_s"] for r in rows)
    return {
        "steps_per_s": steps / wall,
        "iteration_s": wall,
        "steps_per_iteration": steps,
        "torch_threads": threads,
        "target_steps_per_s": TARGET_STEPS_PER_S,
        "target_met": steps / wall >= TARGET_STEPS_PER_S,
        "phases_s": {p: statistics.median(r[p] for r in rows) for p in PHASES},
        "load_1min": [r["load_1min"] for r in rows],
        "config": "benchmarks/keypoint_ppo.py: CONFIG",
        "ppo_minibatch_size": config.ppo.minibatch_size,
    } | ({} if window is None else {"timed_window_s": window, "timed_steps": steps * len(rows)})


def _side(threads: int, repeats: int, seed: int, expert_trajectories: int, barrier, queue) -> None:
    queue.put(measure(threads, repeats, seed=seed, expert_trajectories=expert_trajectories, barrier=barrier))


def measure_side_by_side(
    processes: int = 2, repeats: int = 5, *, seed: int = 0, expert_trajectories: int = 100
) -> dict:
    """``processes`` runs of ``measure(1, repeats)`` at once, one process and one torch thread
    each, as the studies' sweeps run them on this machine's cores; their timed iterations start
    together (a barrier after each one's warm-up). ``steps_per_s``: all runs' timed policy
    env-steps over the longest run's timed window, the machine's rate, not one run's."""
    ctx = multiprocessing.get_context("spawn")
    barrier, queue = ctx.Barrier(processes), ctx.Queue()
    args = (1, repeats, seed, expert_trajectories, barrier, queue)
    procs = [ctx.Process(target=_side, args=args) for _ in range(processes)]
    for proc in procs:
        proc.start()
    runs = [queue.get() for _ in procs]
    for proc in procs:
        proc.join()
    rate = sum(r["timed_steps"] for r in runs) / max(r["timed_window_s"] for r in runs)
    return {
        "steps_per_s": rate,
        "processes": processes,
        "per_run_steps_per_s": [r["steps_per_s"] for r in runs],
        "target_steps_per_s": TARGET_STEPS_PER_S,
        "target_met": rate >= TARGET_STEPS_PER_S,
        "config": "benchmarks/keypoint_ppo.py: CONFIG, one torch thread a process",
    }


def line(r: dict) -> str:
    phases = ", ".join(f"{k[:-2]} {v:.3f} s" for k, v in r["phases_s"].items())
    verdict = "met" if r["target_met"] else "NOT met"
    return (
        f"keypoint GAIL+PPO, {r['torch_threads']} thread(s): {r['steps_per_s']:.0f} policy steps/s "
        f"({r['iteration_s']:.3f} s per {r['steps_per_iteration']}-step iteration: {phases}); "
        f"target {TARGET_STEPS_PER_S:.0f} {verdict}; load {max(r['load_1min']):.1f}"
    )
