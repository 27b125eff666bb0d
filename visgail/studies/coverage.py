"""Coverage: beyond the paper (issue 5), one call per (variant, seed).

**Coverage study** (Section 4.2's setup: Game 1, Goal0 fixed at (5, 5), the paper's
``ImageEncoder``, continuous actions). The paper's BC, trained on demonstrations whose
agent starts within 3 of the goal, acts at random on the cells the expert never
visited. ``run_coverage_variant(variant, seed)`` trains one of:

- ``"bc"``: BC on ``n_demos`` radius-3 demonstrations (the paper's baseline);
- ``"dart"``: the same, but the expert's demonstrations carry more action noise
  (``dart_noise_std`` = 0.5 instead of 0.1; DART, Laskey et al. 2017). 0.5 per component
  is half a cell per step: large enough to push the expert a cell or two off its
  straight line every episode, small enough that the heading still dominates the label
  (the datasets record the executed, noisy action: zero-mean noise leaves the MSE/NLL
  optimum of the mean unchanged up to the clip to ``[-1, 1]``);
- ``"spawn_anywhere"``: demonstrations whose agent starts anywhere (Goal0 still at (5, 5));
- ``"dagger"``: ``"bc"``, then ``visgail.learn.dagger.train_dagger`` with the agent spawned
  anywhere (Goal0 at (5, 5)).

and measures steps-to-goal with the agent spawned anywhere (``visgail.learn.evaluate``), the
policy's mean-action field on one layout (``visgail.studies.action_field.action_field``) and the
cosine with the expert on the cells the radius-3 demonstrations visit and never visit
(``visgail.studies.action_field.field_agreement``; the reference is the same radius-3 data for
every variant, so "unvisited" means the same cells throughout).

Every variant gets the same BC compute, ``bc_samples`` frame-passes (epochs =
``ceil(bc_samples / training frames)``), so larger datasets are not favoured by more
gradient steps; DAgger's retraining comes on top of it (its cost is in ``cpu_s``).

Every result is JSON-ready (``visgail.studies.results.jsonable``: ``visgail.studies.sweep`` caches
results as JSON); the action field travels as ``field_to_dict`` and comes back by ``field_from_dict``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import torch

from visgail.env.datasets import expert_dataset
from visgail.env.expert import DEFAULT_NOISE_STD
from visgail.learn.bc import BCConfig, train_bc
from visgail.learn.dagger import DAggerConfig, train_dagger
from visgail.learn.evaluate import EVAL_SEED, evaluate, expert_policy, random_policy, torch_policy
from visgail.learn.nets import ImageEncoder, Policy
from visgail.studies.action_field import (
    ActionField,
    action_field,
    field_agreement,
    layout_with_agent_everywhere,
    visited_cells,
)
from visgail.studies.results import choose_budget, jsonable

VARIANTS: tuple[str, ...] = ("bc", "dart", "spawn_anywhere", "dagger")
BUDGETS: tuple[str, ...] = ("full", "quick", "paper")
GOAL: tuple[int, int] = (5, 5)
SPAWN_RADIUS: float = 3


@dataclass(frozen=True)
class CoverageBudget:
    """Sizes of one coverage run (``COVERAGE_BUDGETS["full"]``: about a CPU minute)."""

    n_demos: int = 1000
    """Expert demonstrations per variant (the paper's 1000)."""
    bc_samples: int = 20_000
    """BC frame-passes, the same for every variant (notebook 04: 30 epochs of ~1600 frames)."""
    batch_size: int = 128
    """BC minibatch (InfoGAIL: 1600; smaller for the short budget)."""
    lr: float = 1e-3
    """BC Adam rate (InfoGAIL: 1e-4; larger for the short budget)."""
    dart_noise_std: float = 0.5
    """The ``"dart"`` demonstrations' expert noise (default expert: 0.1)."""
    dagger: DAggerConfig = field(
        default_factory=lambda: DAggerConfig(
            rounds=3,
            num_envs=40,
            n_steps=10,
            bc=BCConfig(epochs=2, batch_size=128, lr=1e-3, lr_decay=1.0),
            eval_layouts=0,
        )
    )
    """The ``"dagger"`` rounds (1200 expert labels in all by default)."""
    n_eval: int = 500
    """Layouts of the steps-to-goal evaluation (spawn anywhere, Goal0 at (5, 5))."""
    n_field_layouts: int = 5
    """Layouts pooled for the cosine table."""


COVERAGE_BUDGETS: dict[str, CoverageBudget] = {
    "full": CoverageBudget(),
    "quick": CoverageBudget(
        n_demos=40,
        bc_samples=300,
        n_eval=10,
        n_field_layouts=1,
        dagger=DAggerConfig(
            rounds=1, num_envs=4, n_steps=5, bc=BCConfig(epochs=1, batch_size=64, lr=1e-3), eval_layouts=0
        ),
    ),
}
COVERAGE_BUDGETS["paper"] = COVERAGE_BUDGETS["full"]  # the paper fixes no size for this study (visgail.budgets)


def _bc_epochs(n_frames: int, samples: int, val_fraction: float) -> int:
    return max(1, math.ceil(samples / max(1, round(n_frames * (1 - val_fraction)))))


def field_to_dict(
    field_: ActionField, *, game: int, seed: int, continuous: bool, goal_pos: tuple[int, int] | None
) -> dict[str, Any]:
    """A JSON-ready ``ActionField`` (the ``field`` entry of ``run_coverage_variant``):
    ``{"game", "seed", "continuous", "goal_pos"`` (the arguments ``action_field`` drew the
    layout with), ``"goal"`` (Goal0's cell ``[x, y]`` or ``None``), ``"cells"`` (100
    ``[x, y]`` ints), ``"actions"`` (100 ``[dx, dy]`` floats, ``y`` down)``}``; the layout
    itself is not stored: ``field_from_dict`` redraws it from ``game`` / ``seed``."""
    return {
        "game": int(game),
        "seed": int(seed),
        "continuous": bool(continuous),
        "goal_pos": None if goal_pos is None else [int(v) for v in goal_pos],
        "goal": None if field_.goal is None else [int(v) for v in field_.goal],
        "cells": np.asarray(field_.cells, np.int64).tolist(),
        "actions": jsonable(np.asarray(field_.actions, np.float64)),
    }


def field_from_dict(d: dict[str, Any]) -> ActionField:
    """Rebuild the ``ActionField`` of ``field_to_dict`` (e.g. a cached ``field`` entry),
    its layout redrawn by ``visgail.studies.action_field.layout_with_agent_everywhere``, so that
    ``visgail.plots.policy.plot_action_field(field_from_dict(d), ax)`` works."""
    missing = {"game", "seed", "cells", "actions", "goal"} - set(d)
    if missing:
        raise ValueError(f"field dict lacks {sorted(missing)}: expected the keys of field_to_dict")
    goal_pos = d.get("goal_pos", d["goal"])
    world, _ = layout_with_agent_everywhere(
        int(d["game"]),
        obs_type="manyhot",
        continuous=bool(d.get("continuous", True)),
        seed=int(d["seed"]),
        goal_pos=None if goal_pos is None else tuple(goal_pos),
    )
    cells = np.asarray(d["cells"], np.int64).reshape(-1, 2)
    world.agent = cells.astype(np.float64)
    goal = next(((x, y) for o, x, y in world.layouts[0].objects if o.name == "GOAL0"), None)
    want = None if d["goal"] is None else tuple(int(v) for v in d["goal"])
    if goal != want:
        raise ValueError(f"field dict's goal {want} differs from the redrawn layout's Goal0 {goal}")
    actions = np.array([[np.nan if v is None else v for v in row] for row in d["actions"]], np.float64)
    return ActionField(cells, actions.reshape(-1, 2), goal, world)


def run_coverage_variant(
    variant: str,
    seed: int,
    *,
    budget: str | CoverageBudget = "full",
    data_dir: str | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Train and measure one coverage variant (``VARIANTS``) for one seed.

    Returns a JSON-ready dict (``json.dumps(..., allow_nan=False)`` works: lists, numbers,
    ``None`` for NaN): ``variant``, ``seed``, ``n_demos``, ``noise_std``, ``n_frames``
    (training frames, the DAgger aggregate included), ``n_dagger_labels``, ``bc_epochs``,
    ``eval`` (``EvalResult.to_dict()``: ``mean``, ``std``, ``success_rate``, ``n``;
    sampled actions, spawn anywhere), ``agreement`` (``field_agreement``: ``visited`` /
    ``unvisited``, each ``mean_cos``, ``frac_toward``, ``frac_within_45`` (``None`` with 0
    cells) and ``n_cells``, against the radius-3 demonstrations' cells), ``field`` (the
    mean-action field on layout ``seed`` as ``field_to_dict``; ``field_from_dict`` gives
    the ``ActionField`` for ``plot_action_field``), ``visited`` (``(10, 10)`` nested list,
    ``[y][x]`` radius-3 state counts) and ``visited_own`` (the variant's training data),
    ``dagger_history`` (``train_dagger``'s rows, ``None`` for its NaNs; ``None`` unless
    ``"dagger"``), ``cpu_s`` (process CPU seconds).
    """
    if variant not in VARIANTS:
        raise ValueError(f"unknown coverage variant {variant!r}: choose one of {list(VARIANTS)}")
    b = choose_budget(budget, COVERAGE_BUDGETS)
    t0 = time.process_time()
    common = dict(
        obs_type="image", action_type="continuous", seed=seed, directory=data_dir, progress=progress, goal_pos=GOAL
    )
    reference = expert_dataset(1, b.n_demos, spawn_radius=SPAWN_RADIUS, **common)
    noise = b.dart_noise_std if variant == "dart" else DEFAULT_NOISE_STD
    if variant == "dart":
        demos = expert_dataset(1, b.n_demos, spawn_radius=SPAWN_RADIUS, noise_std=noise, **common)
    elif variant == "spawn_anywhere":
        demos = expert_dataset(1, b.n_demos, **common)
    else:
        demos = reference
    torch.manual_seed(seed)
    policy = Policy(ImageEncoder(), discrete=False)
    bc = BCConfig(batch_size=b.batch_size, lr=b.lr, lr_decay=1.0)
    bc = replace(bc, epochs=_bc_epochs(len(demos.actions), b.bc_samples, bc.val_fraction))
    train_bc(policy, demos, bc, seed=seed, progress=progress)
    history, data = None, demos
    if variant == "dagger":
        res = train_dagger(
            policy,
            demos,
            b.dagger,
            game=1,
            obs_type="image",
            action_type="continuous",
            seed=seed,
            goal_pos=GOAL,
            spawn_radius=None,
            progress=progress,
        )
        history, data = res.history, res.dataset
    ev = evaluate(
        torch_policy(policy, deterministic=False, seed=seed),
        1,
        b.n_eval,
        seed=EVAL_SEED + seed,
        goal_pos=GOAL,
        spawn_radius=None,
    )
    visited = visited_cells(reference)
    mean_action = torch_policy(policy, deterministic=True)
    field_ = action_field(mean_action, 1, obs_type="image", continuous=True, seed=seed, goal_pos=GOAL)
    return jsonable(
        {
            "variant": variant,
            "seed": seed,
            "n_demos": b.n_demos,
            "noise_std": noise,
            "n_frames": len(data.actions),
            "n_dagger_labels": len(data.actions) - len(demos.actions),
            "bc_epochs": bc.epochs,
            "eval": ev.to_dict(),
            "agreement": field_agreement(mean_action, visited, range(seed, seed + b.n_field_layouts), goal_pos=GOAL),
            "field": field_to_dict(field_, game=1, seed=seed, continuous=True, goal_pos=GOAL),
            "visited": visited,
            "visited_own": visited_cells(data),
            "dagger_history": history,
            "cpu_s": time.process_time() - t0,
        }
    )


def coverage_reference(seed: int, *, budget: str | CoverageBudget = "full") -> dict[str, dict[str, float | int]]:
    """The expert (noise 0.1) and the uniform random agent on the coverage evaluation's
    layouts (Goal0 at (5, 5), spawn anywhere, seed ``EVAL_SEED + seed``)."""
    b = choose_budget(budget, COVERAGE_BUDGETS)
    kw = dict(seed=EVAL_SEED + seed, goal_pos=GOAL, spawn_radius=None)
    return jsonable(
        {
            "expert": evaluate(expert_policy(seed=seed), 1, b.n_eval, **kw).to_dict(),
            "random": evaluate(random_policy("continuous", seed=seed), 1, b.n_eval, **kw).to_dict(),
        }
    )
