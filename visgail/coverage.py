"""Coverage and the headline target: beyond the paper (issue 5), one call per (variant, seed).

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
- ``"dagger"``: ``"bc"``, then ``visgail.dagger.train_dagger`` with the agent spawned
  anywhere (Goal0 at (5, 5)).

and measures steps-to-goal with the agent spawned anywhere (``visgail.evaluate``), the
policy's mean-action field on one layout (``visgail.analysis.action_field``) and the
cosine with the expert on the cells the radius-3 demonstrations visit and never visit
(``visgail.plots_policy.field_agreement``; the reference is the same radius-3 data for
every variant, so "unvisited" means the same cells throughout).

Every variant gets the same BC compute, ``bc_samples`` frame-passes (epochs =
``ceil(bc_samples / training frames)``), so larger datasets are not favoured by more
gradient steps; DAgger's retraining comes on top of it (its cost is in ``cpu_s``).

**Headline target** (``run_target_agent``): an image agent from 100 expert
demonstrations (random Game 1 layouts) within 1.1x the expert's steps at >= 99% success:
``visgail.keypoints.CellKeypointEncoder`` + BC on the demonstrations and their images
under the square's 8 symmetries (``dihedral_augment``: exact for our renderer, no new
expert labels), then DAgger rounds on random layouts (their labels augmented the same
way), then a short fine-tune on the aggregate with a halving learning rate; the result
counts the extra expert labels. Whether the headline acts with sampled actions or the
policy's mode is fixed before the test layouts are played: by the budget, or
(``eval_mode="validated"``) by the fewer steps on separate validation layouts.

Every result is JSON-ready (``jsonable``: ``visgail.sweep`` caches results as JSON); the
action field travels as ``field_to_dict`` and comes back by ``field_from_dict``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from visgail.analysis import ActionField, action_field, layout_with_agent_everywhere, visited_cells
from visgail.atomic import atomic_write
from visgail.bc import BCConfig, train_bc
from visgail.dagger import DAggerConfig, train_dagger
from visgail.datasets import ExpertDataset, expert_dataset
from visgail.evaluate import EVAL_SEED, evaluate, expert_policy, random_policy, torch_policy
from visgail.expert import DEFAULT_NOISE_STD
from visgail.keypoints import CellKeypointEncoder
from visgail.nets import ImageEncoder, Policy
from visgail.plots_policy import field_agreement
from visgail.constants import GRID_SIZE as GRID

VARIANTS: tuple[str, ...] = ("bc", "dart", "spawn_anywhere", "dagger")
BUDGETS: tuple[str, ...] = ("full", "quick")
GOAL: tuple[int, int] = (5, 5)
SPAWN_RADIUS: float = 3
TARGET_RATIO: float = 1.1
TARGET_SUCCESS: float = 0.99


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
    dagger: DAggerConfig = field(default_factory=lambda: DAggerConfig(
        rounds=3, num_envs=40, n_steps=10, bc=BCConfig(epochs=2, batch_size=128, lr=1e-3, lr_decay=1.0),
        eval_layouts=0))
    """The ``"dagger"`` rounds (1200 expert labels in all by default)."""
    n_eval: int = 500
    """Layouts of the steps-to-goal evaluation (spawn anywhere, Goal0 at (5, 5))."""
    n_field_layouts: int = 5
    """Layouts pooled for the cosine table."""


COVERAGE_BUDGETS: dict[str, CoverageBudget] = {
    "full": CoverageBudget(),
    "quick": CoverageBudget(
        n_demos=40, bc_samples=300, n_eval=10, n_field_layouts=1,
        dagger=DAggerConfig(rounds=1, num_envs=4, n_steps=5, bc=BCConfig(epochs=1, batch_size=64, lr=1e-3),
                            eval_layouts=0)),
}


SYMMETRIC_GAMES: tuple[int, ...] = (1,)
"""Games whose rules are invariant under the square's 8 symmetries ("go to Goal0");
games with compass words in the mission ("the north half") are not."""

_DISCRETE_MAPS = {"transpose": np.array([1, 0, 3, 2]), "flip_x": np.array([2, 1, 0, 3]),
                  "flip_y": np.array([0, 3, 2, 1])}  # LEFT, UP, RIGHT, DOWN -> image of each move


def dihedral_augment(dataset: ExpertDataset) -> ExpertDataset:
    """The dataset under all 8 symmetries of the square (identity first): 8x the rows.

    Exact for our renderer: flipping a frame left-right, or transposing it, gives the
    frame of the mirrored layout pixel for pixel (checked in ``tests/test_coverage.py``),
    and the heading expert's action transforms with the layout (``x -> 9 - x`` negates
    ``dx``, LEFT <-> RIGHT; the transpose swaps ``dx`` and ``dy``, LEFT <-> UP, RIGHT <->
    DOWN). Discrete ties (``|dx| = |dy|``, which the expert breaks towards x) map to the
    other, equally short move. Each copy is a separate set of trajectories, so a copy of a
    training trajectory may land in ``train_bc``'s validation split.
    """
    if dataset.meta.game not in SYMMETRIC_GAMES:
        raise ValueError(f"game {dataset.meta.game} is not symmetric under the square's symmetries: "
                         f"augment only games {list(SYMMETRIC_GAMES)}")
    obs, act, pos = dataset.observations, dataset.actions, dataset.positions
    discrete = act.ndim == 1
    parts = []
    for t in (False, True):
        for fx in (False, True):
            for fy in (False, True):
                o, a, p = obs, act.copy(), pos.copy()
                if t:
                    o, p = o.transpose(0, 2, 1, 3), p[:, ::-1]
                    a = _DISCRETE_MAPS["transpose"][a] if discrete else a[:, ::-1]
                if fx:
                    o, p = o[:, :, ::-1], p * np.array([-1, 1], np.float32) + np.array([GRID - 1, 0], np.float32)
                    a = _DISCRETE_MAPS["flip_x"][a] if discrete else a * np.array([-1, 1], np.float32)
                if fy:
                    o, p = o[:, ::-1], p * np.array([1, -1], np.float32) + np.array([0, GRID - 1], np.float32)
                    a = _DISCRETE_MAPS["flip_y"][a] if discrete else a * np.array([1, -1], np.float32)
                parts.append((np.ascontiguousarray(o), np.ascontiguousarray(a), np.ascontiguousarray(p)))
    n, rows = dataset.n_trajectories, len(act)
    return ExpertDataset(
        observations=np.concatenate([q[0] for q in parts]), actions=np.concatenate([q[1] for q in parts]),
        positions=np.concatenate([q[2] for q in parts]),
        episode_starts=np.concatenate([dataset.episode_starts[:-1] + k * rows for k in range(8)] + [[8 * rows]]),
        successes=np.tile(dataset.successes, 8), missions=dataset.missions * 8,
        meta=replace(dataset.meta, n_trajectories=8 * n),
    )


def _budget(budget: str | CoverageBudget | TargetBudget, table: dict) -> Any:
    if isinstance(budget, (CoverageBudget, TargetBudget)):
        return budget
    if budget not in table:
        raise ValueError(f"unknown budget {budget!r}: choose one of {list(table)} (or pass a budget dataclass)")
    return table[budget]


def _bc_epochs(n_frames: int, samples: int, val_fraction: float) -> int:
    return max(1, math.ceil(samples / max(1, round(n_frames * (1 - val_fraction)))))


def jsonable(value: Any) -> Any:
    """``value`` with numpy arrays and scalars as Python lists and numbers, tuples as
    lists and non-finite floats (NaN: e.g. a cosine mean over 0 cells) as ``None``, so
    that ``json.dumps(..., allow_nan=False)`` accepts it."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if value is None or isinstance(value, str):
        return value
    raise TypeError(f"cannot make a {type(value).__name__} JSON-ready")


def field_to_dict(field_: ActionField, *, game: int, seed: int, continuous: bool,
                  goal_pos: tuple[int, int] | None) -> dict[str, Any]:
    """A JSON-ready ``ActionField`` (the ``field`` entry of ``run_coverage_variant``):
    ``{"game", "seed", "continuous", "goal_pos"`` (the arguments ``action_field`` drew the
    layout with), ``"goal"`` (Goal0's cell ``[x, y]`` or ``None``), ``"cells"`` (100
    ``[x, y]`` ints), ``"actions"`` (100 ``[dx, dy]`` floats, ``y`` down)``}``; the layout
    itself is not stored: ``field_from_dict`` redraws it from ``game`` / ``seed``."""
    return {"game": int(game), "seed": int(seed), "continuous": bool(continuous),
            "goal_pos": None if goal_pos is None else [int(v) for v in goal_pos],
            "goal": None if field_.goal is None else [int(v) for v in field_.goal],
            "cells": np.asarray(field_.cells, np.int64).tolist(),
            "actions": jsonable(np.asarray(field_.actions, np.float64))}


def field_from_dict(d: dict[str, Any]) -> ActionField:
    """Rebuild the ``ActionField`` of ``field_to_dict`` (e.g. a cached ``field`` entry),
    its layout redrawn by ``visgail.analysis.layout_with_agent_everywhere``, so that
    ``visgail.plots_policy.plot_action_field(field_from_dict(d), ax)`` works."""
    missing = {"game", "seed", "cells", "actions", "goal"} - set(d)
    if missing:
        raise ValueError(f"field dict lacks {sorted(missing)}: expected the keys of field_to_dict")
    goal_pos = d.get("goal_pos", d["goal"])
    world, _ = layout_with_agent_everywhere(int(d["game"]), obs_type="manyhot", continuous=bool(d.get("continuous", True)),
                                            seed=int(d["seed"]), goal_pos=None if goal_pos is None else tuple(goal_pos))
    cells = np.asarray(d["cells"], np.int64).reshape(-1, 2)
    world.agent = cells.astype(np.float64)
    goal = next(((x, y) for o, x, y in world.layouts[0].objects if o.name == "GOAL0"), None)
    want = None if d["goal"] is None else tuple(int(v) for v in d["goal"])
    if goal != want:
        raise ValueError(f"field dict's goal {want} differs from the redrawn layout's Goal0 {goal}")
    actions = np.array([[np.nan if v is None else v for v in row] for row in d["actions"]], np.float64)
    return ActionField(cells, actions.reshape(-1, 2), goal, world)


def run_coverage_variant(
    variant: str, seed: int, *, budget: str | CoverageBudget = "full", data_dir: str | None = None,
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
    b = _budget(budget, COVERAGE_BUDGETS)
    t0 = time.process_time()
    common = dict(obs_type="image", action_type="continuous", seed=seed, directory=data_dir, progress=progress,
                  goal_pos=GOAL)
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
        res = train_dagger(policy, demos, b.dagger, game=1, obs_type="image", action_type="continuous", seed=seed,
                           goal_pos=GOAL, spawn_radius=None, progress=progress)
        history, data = res.history, res.dataset
    ev = evaluate(torch_policy(policy, deterministic=False, seed=seed), 1, b.n_eval, seed=EVAL_SEED + seed,
                  goal_pos=GOAL, spawn_radius=None)
    visited = visited_cells(reference)
    mean_action = torch_policy(policy, deterministic=True)
    field_ = action_field(mean_action, 1, obs_type="image", continuous=True, seed=seed, goal_pos=GOAL)
    return jsonable({
        "variant": variant, "seed": seed, "n_demos": b.n_demos, "noise_std": noise, "n_frames": len(data.actions),
        "n_dagger_labels": len(data.actions) - len(demos.actions), "bc_epochs": bc.epochs, "eval": ev.to_dict(),
        "agreement": field_agreement(mean_action, visited, range(seed, seed + b.n_field_layouts), goal_pos=GOAL),
        "field": field_to_dict(field_, game=1, seed=seed, continuous=True, goal_pos=GOAL),
        "visited": visited, "visited_own": visited_cells(data), "dagger_history": history,
        "cpu_s": time.process_time() - t0,
    })


def coverage_reference(seed: int, *, budget: str | CoverageBudget = "full") -> dict[str, dict[str, float | int]]:
    """The expert (noise 0.1) and the uniform random agent on the coverage evaluation's
    layouts (Goal0 at (5, 5), spawn anywhere, seed ``EVAL_SEED + seed``)."""
    b = _budget(budget, COVERAGE_BUDGETS)
    kw = dict(seed=EVAL_SEED + seed, goal_pos=GOAL, spawn_radius=None)
    return jsonable({"expert": evaluate(expert_policy(seed=seed), 1, b.n_eval, **kw).to_dict(),
                     "random": evaluate(random_policy("continuous", seed=seed), 1, b.n_eval, **kw).to_dict()})


EVAL_MODES: tuple[str, ...] = ("sampled", "mode", "validated")
"""How ``run_target_agent`` acts for its headline ``ratio``: sampled actions, the policy's
mode (argmax / Gaussian mean), or whichever of the two needs fewer steps on separate
validation layouts (``VAL_SEED_OFFSET``), chosen before the test layouts are played."""
VAL_SEED_OFFSET: int = 10_000
"""Validation layouts start at ``EVAL_SEED + VAL_SEED_OFFSET + seed``: disjoint from the
test layouts ``EVAL_SEED + seed + [0, n_eval)`` for ``n_eval <= VAL_SEED_OFFSET``."""


@dataclass(frozen=True)
class TargetBudget:
    """Sizes of one headline-target run.

    ``TARGET_BUDGETS["full"]``: 75-95 CPU s per run on one core (seeds 0-2, validation
    included). Measured sampled-action ratios (agent / expert steps, 500 test layouts,
    100% success in all six): discrete 1.035, 1.126, 1.056; continuous 1.122, 1.079,
    1.089 (without the fine-tune: 1.036, 1.168, 1.066 and 1.108, 1.117, 1.101; with 5
    DAgger rounds of 6 epochs instead of 4 of 8 it was worse on average). Misses come
    from rare long episodes (one stuck episode of 300 steps in 500 costs ~0.09 of ratio)."""

    n_demos: int = 100
    """Expert demonstrations, random Game 1 layouts (the target's 100)."""
    keypoints: int = 8
    """``CellKeypointEncoder`` keypoints."""
    augment: bool = True
    """Train on the 8 symmetric copies of every frame (``dihedral_augment``), DAgger's too."""
    bc: BCConfig = BCConfig(epochs=40, batch_size=64, lr=1e-3, lr_decay=1.0)
    """BC on the (augmented) demonstrations (cross-entropy / Gaussian NLL)."""
    dagger: DAggerConfig = field(default_factory=lambda: DAggerConfig(
        rounds=4, num_envs=50, n_steps=10, bc=BCConfig(epochs=8, batch_size=64, lr=1e-3, lr_decay=1.0),
        eval_layouts=0))
    """DAgger rounds on random layouts: ``rounds * num_envs * n_steps`` extra expert labels."""
    finetune: BCConfig | None = BCConfig(epochs=6, batch_size=64, lr=5e-4, lr_decay=0.5, lr_decay_every=1)
    """A last pass over DAgger's aggregate with a halving learning rate (``None``: none);
    no new labels."""
    eval_mode: str = "sampled"
    """How the headline ``ratio`` acts (``EVAL_MODES``). Measured (seeds 0-2, full budget):
    ``"validated"`` picked the mode on 200 validation layouts for 3 of 6 runs and the mode
    then lost on the test layouts in 2 of them (rare deterministic loops that 200
    layouts do not show), so the default is the target's sampled actions."""
    n_val: int = 200
    """Validation layouts for ``eval_mode="validated"``."""
    n_eval: int = 500
    """Evaluation (test) layouts (seed ``EVAL_SEED + seed``)."""


TARGET_BUDGETS: dict[str, TargetBudget] = {
    "full": TargetBudget(),
    "quick": TargetBudget(n_demos=20, bc=BCConfig(epochs=3, batch_size=64, lr=1e-3, lr_decay=1.0), n_eval=20,
                          dagger=DAggerConfig(rounds=1, num_envs=5, n_steps=5,
                                              bc=BCConfig(epochs=1, batch_size=64, lr=1e-3), eval_layouts=0),
                          finetune=BCConfig(epochs=1, batch_size=64, lr=5e-4, lr_decay=0.5, lr_decay_every=1),
                          n_val=10),
}


def load_target_policy(path: str | Path) -> Policy:
    """The policy ``run_target_agent(..., save_dir=...)`` saved at ``path`` (weights only)."""
    blob = torch.load(path, map_location="cpu", weights_only=True)
    policy = Policy(CellKeypointEncoder(int(blob["keypoints"])), discrete=blob["action_type"] == "discrete")
    policy.load_state_dict(blob["state_dict"])
    return policy


def run_target_agent(
    seed: int, *, action_type: str, budget: str | TargetBudget = "full", data_dir: str | None = None,
    save_dir: str | Path | None = None, progress: bool = False,
) -> dict[str, Any]:
    """Keypoint encoder + BC on ``n_demos`` demonstrations (8x by the grid's symmetries)
    + DAgger + a fine-tune with a decaying learning rate, for one seed.

    Returns a JSON-ready dict (``json.dumps(..., allow_nan=False)`` works; NaN becomes
    ``None``): ``seed``, ``action_type``, ``n_demos``, ``n_demo_frames``,
    ``n_dagger_labels`` (extra expert labels), ``n_expert_labels`` (both); evaluations
    (``EvalResult.to_dict()``: ``mean``, ``std``, ``success_rate``, ``n``) on the
    ``n_eval`` test layouts: ``expert`` (noise 0.1), ``bc_sampled`` / ``bc_mode`` (BC
    alone), ``dagger_sampled`` / ``dagger_mode`` (after DAgger, before the fine-tune) and
    ``sampled`` / ``mode`` (the final policy); ``val`` (the same ``sampled`` / ``mode``
    dicts of the final policy on the ``n_val`` validation layouts, with a fine-tune also
    ``dagger_sampled`` / ``dagger_mode``; ``None`` unless
    ``eval_mode="validated"``); ``eval_mode`` (``"sampled"`` or ``"mode"``: the one the
    headline uses, fixed by the budget or by ``val`` before any test episode);
    ``ratio_sampled`` / ``ratio_mode`` (final steps / expert steps), ``ratio`` (of
    ``eval_mode``), ``success`` (its success rate), ``met`` (``ratio <= 1.1`` and
    ``success >= 0.99``), ``dagger_history``, ``policy_path`` (``None``, or with
    ``save_dir`` the weights file for ``load_target_policy``), ``cpu_s``.
    """
    if action_type not in ("discrete", "continuous"):
        raise ValueError(f"unknown action_type {action_type!r}: choose 'discrete' or 'continuous'")
    b = _budget(budget, TARGET_BUDGETS)
    if b.eval_mode not in EVAL_MODES:
        raise ValueError(f"unknown TargetBudget.eval_mode {b.eval_mode!r}: choose one of {list(EVAL_MODES)}")
    t0 = time.process_time()
    demos = expert_dataset(1, b.n_demos, obs_type="image", action_type=action_type, seed=seed,
                           directory=data_dir, progress=progress)
    torch.manual_seed(seed)
    policy = Policy(CellKeypointEncoder(b.keypoints), discrete=action_type == "discrete")
    data = dihedral_augment(demos) if b.augment else demos
    train_bc(policy, data, b.bc, seed=seed, progress=progress)

    def ev(fn, n: int = b.n_eval, first: int = EVAL_SEED + seed) -> dict[str, float | int]:
        return evaluate(fn, 1, n, action_type=action_type, seed=first).to_dict()

    def both(prefix: str) -> None:
        out[f"{prefix}sampled"] = ev(torch_policy(policy, deterministic=False, seed=seed))
        out[f"{prefix}mode"] = ev(torch_policy(policy, deterministic=True))

    out: dict[str, Any] = {"seed": seed, "action_type": action_type, "n_demos": b.n_demos,
                           "n_demo_frames": len(demos.actions), "expert": ev(expert_policy(seed=seed))}
    both("bc_")
    res = train_dagger(policy, data, b.dagger, game=1, obs_type="image", action_type=action_type, seed=seed,
                       augment=dihedral_augment if b.augment else None, progress=progress)
    both("dagger_")
    first = EVAL_SEED + VAL_SEED_OFFSET + seed
    val = {}

    def validate_modes(prefix: str) -> None:
        val[f"{prefix}sampled"] = ev(torch_policy(policy, deterministic=False, seed=seed), b.n_val, first)
        val[f"{prefix}mode"] = ev(torch_policy(policy, deterministic=True), b.n_val, first)

    if b.eval_mode == "validated" and b.finetune is not None:
        validate_modes("dagger_")  # to compare the fine-tune's effect on validation layouts too
    if b.finetune is not None:
        train_bc(policy, res.dataset, b.finetune, seed=seed + 100_000, progress=progress)
    mode, out["val"] = b.eval_mode, None
    if mode == "validated":  # choose on validation layouts, before any test episode of this policy
        validate_modes("")
        out["val"] = val
        mode = "mode" if val["mode"]["mean"] < val["sampled"]["mean"] else "sampled"
    both("")
    out["n_dagger_labels"] = res.n_labels
    out["n_expert_labels"] = len(demos.actions) + res.n_labels
    out["eval_mode"] = mode
    out["ratio_sampled"] = out["sampled"]["mean"] / out["expert"]["mean"]
    out["ratio_mode"] = out["mode"]["mean"] / out["expert"]["mean"]
    out["ratio"] = out[f"ratio_{mode}"]
    out["success"] = out[mode]["success_rate"]
    out["met"] = bool(out["ratio"] <= TARGET_RATIO and out["success"] >= TARGET_SUCCESS)
    out["dagger_history"] = res.history
    out["policy_path"] = None
    if save_dir is not None:
        path = Path(save_dir) / f"target_{action_type}_seed{seed}.pt"
        with atomic_write(path, "wb") as f:
            torch.save({"state_dict": policy.state_dict(), "keypoints": b.keypoints, "action_type": action_type}, f)
        out["policy_path"] = str(path)
    out["cpu_s"] = time.process_time() - t0
    return jsonable(out)
