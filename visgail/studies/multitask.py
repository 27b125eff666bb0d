"""The multi-task study (issue 5, notebook 06): one keypoint policy with a task vector
for all 11 games (``visgail.learn.multitask``), trained and evaluated per seed.

``run_multitask(seed, budget=...)`` trains one agent (BC, then DAgger rounds) and
evaluates it on fresh layouts of every game, beside the noisy expert that made the
demonstrations; ``evaluate_multitask`` is the evaluation alone.
"""

from __future__ import annotations

import time
from dataclasses import asdict

from visgail.learn.evaluate import EvalResult, evaluate, expert_policy
from visgail.learn.multitask import (
    ALL_GAMES,
    MultiTaskConfig,
    MultiTaskEnvPolicy,
    MultiTaskPolicy,
    check_games,
    train_multitask,
)


def evaluate_multitask(
    policy: MultiTaskPolicy, games, n_layouts: int, *, seed: int, deterministic: bool = False
) -> dict[int, EvalResult]:
    """``visgail.learn.evaluate.evaluate`` of ``policy`` on each game (discrete images; layouts
    from ``visgail.learn.evaluate.EVAL_SEED``, actions sampled from a generator seeded by ``seed``)."""
    agent = MultiTaskEnvPolicy(policy, deterministic=deterministic, seed=seed)
    return {g: evaluate(agent, g, n_layouts, obs_type="image", action_type="discrete") for g in check_games(games)}


BUDGETS: dict[str, tuple[dict, int]] = {
    "full": ({}, 200),
    "quick": (
        {
            "n_trajectories": 10,
            "epochs": 3,
            "dagger_rounds": 1,
            "dagger_envs": 4,
            "dagger_steps": 8,
            "dagger_epochs": 1,
            "keypoints": 8,
        },
        5,
    ),
}
"""``run_multitask`` budgets: config overrides and evaluation layouts per game."""
BUDGETS["paper"] = BUDGETS["full"]  # the paper fixes no size for this study (visgail.budgets)


def run_multitask(seed: int, *, budget: str = "full", games=ALL_GAMES, progress: bool = False) -> dict:
    """Train and evaluate one multi-task agent. Returns ``config`` (dict), ``per_game``
    (game -> ``{"mean", "std", "success_rate", "n"}``), ``expert`` (the same for the
    noisy expert that made the demonstrations), ``history``, ``dagger_labels`` (extra
    expert labels) and ``cpu_s`` (process CPU seconds for training + evaluation)."""
    if budget not in BUDGETS:
        raise ValueError(f"unknown budget {budget!r}: choose one of {list(BUDGETS)}")
    overrides, n_eval = BUDGETS[budget]
    config = MultiTaskConfig(games=check_games(games), **overrides)
    start = time.process_time()
    policy, history = train_multitask(config, seed=seed, progress=progress)
    results = evaluate_multitask(policy, config.games, n_eval, seed=seed, deterministic=config.deterministic)
    cpu = time.process_time() - start
    expert = {
        g: evaluate(expert_policy(seed=seed), g, n_eval, obs_type="image", action_type="discrete").to_dict()
        for g in config.games
    }
    bc_samples = next(h["samples"] for h in history)
    return {
        "config": asdict(config),
        "per_game": {g: r.to_dict() for g, r in results.items()},
        "expert": expert,
        "history": history,
        "dagger_labels": history[-1]["samples"] - bc_samples,
        "cpu_s": cpu,
    }
