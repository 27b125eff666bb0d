"""A recurrent BC agent in notebook 07's setting (issue 9): beyond the paper, no expert queries.

The same 100 demonstrations ``run_adversarial`` sees (Game 1, fully random layouts,
``expert_dataset(1, n_demos, seed=seed)``), their images under the square's 8 symmetries
(``visgail.learn.augment.mirror_augment(transpose=True)``: exact for the renderer, the
moves and the mission; no new expert label), each also with Goal1 redrawn
``recurrent_distractors`` times (``visgail.learn.augment.move_distractor``, exact in the same
way; an epoch shows one of the versions of each image, drawn anew), and notebook 08's agent
(``visgail.learn.mission_policy.MissionPolicy``, the ``"film"`` configuration (``NETWORK``): per-cell
features, keypoint summaries and a 16-wide GRU over time steps; Game 1's mission is the
same every episode, so what it adds over the keypoint policy is the memory) trained by
``visgail.learn.bc_restarts.fit_bc`` on whole demonstrations (the best of
``restarts`` initialisations by training loss, ``AdversarialBudget.recurrent_training``). Nothing after the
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

from visgail.env.datasets import expert_dataset
from visgail.learn.augment import mirror_augment, move_distractor
from visgail.learn.bc_restarts import fit_bc
from visgail.learn.evaluate import expert_policy
from visgail.learn.mission_bc import Episodes
from visgail.learn.mission_env import MissionEnvPolicy
from visgail.learn.mission_policy import MissionPolicy
from visgail.studies.adversarial import BUDGETS, AdversarialBudget, evaluate_layouts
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
    gives ``n_demos``, ``n_eval`` and the training settings (``recurrent_training(action_type)``:
    ``recurrent_bc`` or ``recurrent_bc_discrete``). Returns a
    JSON-ready dict: ``seed``, ``action_type``, ``expert`` and ``final`` evaluations on the
    ``n_eval`` layouts (``mean``, ``std``, ``success_rate``, ``n``), ``ratio`` (final mean
    steps over the expert's), ``expert_queries`` (0), ``history`` (per epoch: ``epoch``,
    ``train_loss``, ...; the chosen initialisation's), ``restarts`` (``chosen``: which of
    the training's ``restarts`` initialisations, ``losses``: each one's training loss after
    ``restart_epochs``), ``config`` (the network's) and ``bc`` (the training settings),
    ``demonstrations`` (episodes an epoch trains on: the 8 images of each),
    ``distractor_versions`` (1 + ``recurrent_distractors``: the versions of each image an
    epoch draws one of) and ``cpu_s``."""
    b = choose_budget(budget, BUDGETS)
    training = b.recurrent_training(action_type)  # checks action_type before any work
    t0 = time.process_time()
    demos = expert_dataset(
        1, b.n_demos, obs_type="image", action_type=action_type, seed=seed, directory=data_dir, progress=False
    )

    def make_policy() -> MissionPolicy:
        return MissionPolicy(NETWORK, discrete=action_type == "discrete")

    versions = [demos]  # the demonstrations, then copies with Goal1 redrawn (one rng for all)
    rng = np.random.default_rng([seed, 11])
    versions += [move_distractor(demos, rng) for _ in range(b.recurrent_distractors)]
    prepare = make_policy()
    parts = [Episodes.from_dataset(a, range(a.n_trajectories), prepare)
             for a in (mirror_augment(v, transpose=True) for v in versions)]  # fmt: skip
    shown = len(parts[0])  # episodes an epoch shows: each symmetry of each demonstration once
    data = parts[0] if len(parts) == 1 else Episodes.concat(parts, groups=np.tile(np.arange(shown), len(parts)))
    history: list[dict] = []
    fit = fit_bc(make_policy, data, training, seed=seed, history=history)
    policy = fit.policy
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
            "demonstrations": shown,
            "distractor_versions": len(versions),
            "history": history,
            "restarts": {"chosen": fit.chosen, "losses": fit.restart_losses},
            "config": dataclasses.asdict(NETWORK),
            "bc": dataclasses.asdict(training),
            "cpu_s": time.process_time() - t0,
        }
    )
