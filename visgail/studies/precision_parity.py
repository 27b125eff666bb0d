"""Learning parity of ``precision="bf16"`` (issue 12): the same GAIL runs in float32 and
in bfloat16, seed by seed, and whether their success intervals overlap.

The task is ``benchmarks/bench_train.py``'s: the paper's model (Section 3.2's CNN shared by
policy and WGAN critic, TRPO) at ``GAILConfig``'s defaults, 10 layouts x 32 steps an
iteration, 100 expert trajectories of Game 1, with notebook 03's CPU-budget critic
(batches of 64 + 64, a warm-up of 30, 25, ..., 5 steps: InfoGAIL's 500-pair batches and
120-step warm-up would make the ten runs take hours here). To give a short run something
to learn, the layouts are Section 4.2's with Goal0 at (5, 5), and the agent starts within
``SPAWN_RADIUS`` cells of it (the expert's demonstrations too). ``parity_job`` trains one
run from scratch and scores it on fresh layouts; ``parity_summary`` gives the per-seed
values, 95% bootstrap intervals and the verdict. ``benchmarks/bf16_parity.py`` runs the
sweep (resumable through ``visgail.studies.sweep``).
"""

from __future__ import annotations

import dataclasses
import tempfile
from collections.abc import Sequence

from visgail.env.datasets import expert_dataset
from visgail.learn.adversarial import WGANConfig
from visgail.learn.evaluate import evaluate, torch_policy
from visgail.learn.gail import GAILConfig, train_gail
from visgail.learn.precision import PRECISIONS, check_precision
from visgail.studies.stats import ci_row

GOAL = (5, 5)
SPAWN_RADIUS = 3.0
EVAL_SEED = 900_000
"""First layout seed of the evaluation (apart from the training layouts' streams)."""
PARITY_TASK = GAILConfig(
    goal_pos=GOAL,
    spawn_radius=SPAWN_RADIUS,
    wgan=WGANConfig(batch_size=64, warmup_iters=30, warmup_decrement=5),
)


def parity_job(*, seed: int, precision: str, iterations: int, eval_layouts: int, expert_trajectories: int) -> dict:
    """One run of ``PARITY_TASK`` at ``precision`` for ``iterations`` iterations from seed
    ``seed``, then ``eval_layouts`` fresh layouts with sampled actions. Returns
    ``success`` (fraction), ``mean_steps``, ``train_s`` (the iterations' own timings) and
    the last iteration's ``mean_length`` and ``disc_loss``."""
    check_precision(precision)
    for name, value in (("iterations", iterations), ("eval_layouts", eval_layouts)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    config = dataclasses.replace(PARITY_TASK, precision=precision, iterations=iterations)
    expert = expert_dataset(
        1,
        expert_trajectories,
        obs_type="image",
        action_type="continuous",
        seed=0,
        goal_pos=GOAL,
        spawn_radius=SPAWN_RADIUS,
        progress=False,
    )
    with tempfile.TemporaryDirectory() as run_dir:
        models, rows = train_gail(config, expert, run_dir, seed=seed, progress=False)
    result = evaluate(
        torch_policy(models.policy, deterministic=False, seed=seed),
        1,
        eval_layouts,
        seed=EVAL_SEED + 10_000 * seed,
        goal_pos=GOAL,
        spawn_radius=SPAWN_RADIUS,
    )
    return {
        "success": result.success_rate,
        "mean_steps": result.mean,
        "train_s": sum(r["time_s"] for r in rows),
        "mean_length": rows[-1]["mean_length"],
        "disc_loss": rows[-1]["disc_loss"],
    }


def parity_summary(jobs: Sequence[dict], results: Sequence[dict]) -> dict:
    """Per precision: ``success`` and ``mean_steps`` as ``ci_row``s (per-seed ``values``,
    ``mean``, ``lo``, ``hi``) and the summed ``train_s``; ``overlap``: whether the two
    success intervals overlap (parity); ``seconds_ratio``: bf16 training time over fp32's."""
    by: dict[str, list[dict]] = {p: [] for p in PRECISIONS}
    for job, res in zip(jobs, results):
        by[job["precision"]].append(res)
    out: dict = {}
    for p, rows in by.items():
        if rows:
            out[p] = {
                "success": ci_row([r["success"] for r in rows]),
                "mean_steps": ci_row([r["mean_steps"] for r in rows]),
                "train_s": sum(r["train_s"] for r in rows),
            }
    if all(p in out for p in PRECISIONS):
        a, b = out["fp32"]["success"], out["bf16"]["success"]
        out["overlap"] = bool(a["lo"] <= b["hi"] and b["lo"] <= a["hi"])
        out["seconds_ratio"] = out["bf16"]["train_s"] / out["fp32"]["train_s"]
    return out
