"""A recurrent BC agent in notebook 07's setting (issue 9): beyond the paper, no expert queries.

The same 100 demonstrations ``run_adversarial`` sees (Game 1, fully random layouts,
``expert_dataset(1, n_demos, seed=seed)``), their images under the square's 8 symmetries
(``visgail.learn.augment.mirror_augment(transpose=True)``: exact for the renderer, the
moves and the mission; no new expert label), and notebook 08's agent
(``visgail.learn.mission_policy.MissionPolicy``, the ``"film"`` configuration (``NETWORK``): per-cell
features, keypoint summaries and a 16-wide GRU over time steps; Game 1's mission is the
same every episode, so what it adds over the keypoint policy is the memory) trained by
``visgail.learn.mission_bc.train_bc`` on whole demonstrations. Nothing after the
demonstrations asks the expert anything: ``expert_queries`` is 0.

``run_recurrent_bc(seed, action_type=..., budget=...)`` evaluates it as ``run_adversarial``
evaluates its learners: the first episode of each of ``n_eval`` layouts from
``EVAL_SEED + seed``, sampled actions (generator seeded by ``seed``), a capped episode
counts as 300 steps, the noisy expert on the same layouts as the reference.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np
import torch

from visgail.env.datasets import expert_dataset
from visgail.learn.augment import mirror_augment
from visgail.learn.evaluate import expert_policy
from visgail.learn.mission_bc import Episodes, MissionEnvPolicy, train_bc
from visgail.learn.mission_policy import MissionPolicy
from visgail.studies.adversarial import ACTION_TYPES, BUDGETS, AdversarialBudget, evaluate_layouts
from visgail.studies.all_games import VARIANTS
from visgail.studies.results import choose_budget, jsonable

NETWORK = dataclasses.replace(VARIANTS["film"], frame_context=False)
"""Notebook 08's agent (``visgail.studies.all_games.VARIANTS["film"]``) as notebook 07's
committed run trained it: without ``frame_context`` (added on 2026-12-20 for Game 3's
indicator; Game 1's frames hold nothing for it to read, and with it the recurrent BC test at the
small budget took 212.65 steps on 40 layouts, the random policy 166.05)."""


def run_recurrent_bc(
    seed: int,
    *,
    action_type: str = "discrete",
    budget: str | AdversarialBudget = "full",
    data_dir: str | None = None,
) -> dict[str, Any]:
    """Train the recurrent agent on ``seed``'s demonstrations and evaluate it (module docstring).

    ``budget`` (a ``visgail.studies.adversarial.BUDGETS`` name or an ``AdversarialBudget``)
    gives ``n_demos``, ``n_eval`` and the training settings ``recurrent_bc``. Returns a
    JSON-ready dict: ``seed``, ``action_type``, ``expert`` and ``final`` evaluations on the
    ``n_eval`` layouts (``mean``, ``std``, ``success_rate``, ``n``), ``ratio`` (final mean
    steps over the expert's), ``expert_queries`` (0), ``history`` (per epoch: ``epoch``,
    ``train_loss``, ...), ``config`` (the network's) and ``bc`` (the training settings),
    ``demonstrations`` (episodes trained on, the 8 images of each) and ``cpu_s``."""
    b = choose_budget(budget, BUDGETS)
    if action_type not in ACTION_TYPES:
        raise ValueError(f"unknown action_type {action_type!r}: choose one of {list(ACTION_TYPES)}")
    t0 = time.process_time()
    torch.manual_seed(seed)
    demos = expert_dataset(
        1, b.n_demos, obs_type="image", action_type=action_type, seed=seed, directory=data_dir, progress=False
    )
    policy = MissionPolicy(NETWORK, discrete=action_type == "discrete")
    augmented = mirror_augment(demos, transpose=True)
    data = Episodes.from_dataset(augmented, range(augmented.n_trajectories), policy)
    history: list[dict] = []
    opt = torch.optim.Adam(policy.parameters(), lr=b.recurrent_bc.lr)
    train_bc(policy, data, b.recurrent_bc, epochs=b.recurrent_bc.epochs, opt=opt,
             rng=np.random.default_rng([seed, 8]), history=history, phase="bc")  # fmt: skip
    kw = dict(obs_type="image", action_type=action_type, seed=seed)
    final = evaluate_layouts(MissionEnvPolicy(policy, seed=seed), b.n_eval, **kw)
    expert = evaluate_layouts(expert_policy(seed=seed), b.n_eval, **kw)
    return jsonable(
        {
            "seed": seed,
            "action_type": action_type,
            "expert": expert,
            "final": final,
            "ratio": final["mean"] / expert["mean"],
            "expert_queries": 0,
            "demonstrations": len(data),
            "history": history,
            "config": dataclasses.asdict(NETWORK),
            "bc": dataclasses.asdict(b.recurrent_bc),
            "cpu_s": time.process_time() - t0,
        }
    )
