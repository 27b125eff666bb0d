"""The headline target agent: beyond the paper (issue 5), one call per (seed, action type).

``run_target_agent``: an image agent from 100 expert
demonstrations (random Game 1 layouts) within 1.1x the expert's steps at >= 99% success:
``visgail.learn.keypoints.CellKeypointEncoder`` + BC on the demonstrations and their images
under the square's 8 symmetries (``dihedral_augment``: exact for our renderer, no new
expert labels), then DAgger rounds on random layouts (their labels augmented the same
way), then a short fine-tune on the aggregate with a halving learning rate; the result
counts the extra expert labels. Whether the headline acts with sampled actions or the
policy's mode is fixed before the test layouts are played: by the budget, or
(``eval_mode="validated"``) by the fewer steps on separate validation layouts.

Its result is JSON-ready (``visgail.studies.results.jsonable``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from visgail.atomic import atomic_write
from visgail.env.datasets import expert_dataset
from visgail.learn.augment import dihedral_augment
from visgail.learn.bc import BCConfig, train_bc
from visgail.learn.dagger import DAggerConfig, train_dagger
from visgail.learn.evaluate import EVAL_SEED, evaluate, expert_policy, torch_policy
from visgail.learn.keypoints import CellKeypointEncoder
from visgail.learn.nets import Policy
from visgail.studies.results import choose_budget, jsonable

TARGET_RATIO: float = 1.1
"""The target's steps relative to the expert's (at most)."""
TARGET_SUCCESS: float = 0.99
"""The target's success rate (at least)."""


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
    dagger: DAggerConfig = field(
        default_factory=lambda: DAggerConfig(
            rounds=4,
            num_envs=50,
            n_steps=10,
            bc=BCConfig(epochs=8, batch_size=64, lr=1e-3, lr_decay=1.0),
            eval_layouts=0,
        )
    )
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
    "quick": TargetBudget(
        n_demos=20,
        bc=BCConfig(epochs=3, batch_size=64, lr=1e-3, lr_decay=1.0),
        n_eval=20,
        dagger=DAggerConfig(
            rounds=1, num_envs=5, n_steps=5, bc=BCConfig(epochs=1, batch_size=64, lr=1e-3), eval_layouts=0
        ),
        finetune=BCConfig(epochs=1, batch_size=64, lr=5e-4, lr_decay=0.5, lr_decay_every=1),
        n_val=10,
    ),
}
TARGET_BUDGETS["paper"] = TARGET_BUDGETS["full"]  # the paper fixes no size for this study (visgail.budgets)


def load_target_policy(path: str | Path) -> Policy:
    """The policy ``run_target_agent(..., save_dir=...)`` saved at ``path`` (weights only)."""
    blob = torch.load(path, map_location="cpu", weights_only=True)
    policy = Policy(CellKeypointEncoder(int(blob["keypoints"])), discrete=blob["action_type"] == "discrete")
    policy.load_state_dict(blob["state_dict"])
    return policy


def run_target_agent(
    seed: int,
    *,
    action_type: str,
    budget: str | TargetBudget = "full",
    data_dir: str | None = None,
    save_dir: str | Path | None = None,
    progress: bool = False,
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
    b = choose_budget(budget, TARGET_BUDGETS)
    if b.eval_mode not in EVAL_MODES:
        raise ValueError(f"unknown TargetBudget.eval_mode {b.eval_mode!r}: choose one of {list(EVAL_MODES)}")
    t0 = time.process_time()
    demos = expert_dataset(
        1, b.n_demos, obs_type="image", action_type=action_type, seed=seed, directory=data_dir, progress=progress
    )
    torch.manual_seed(seed)
    policy = Policy(CellKeypointEncoder(b.keypoints), discrete=action_type == "discrete")
    data = dihedral_augment(demos) if b.augment else demos
    train_bc(policy, data, b.bc, seed=seed, progress=progress)

    def ev(fn, n: int = b.n_eval, first: int = EVAL_SEED + seed) -> dict[str, float | int]:
        return evaluate(fn, 1, n, action_type=action_type, seed=first).to_dict()

    def both(prefix: str) -> None:
        out[f"{prefix}sampled"] = ev(torch_policy(policy, deterministic=False, seed=seed))
        out[f"{prefix}mode"] = ev(torch_policy(policy, deterministic=True))

    out: dict[str, Any] = {
        "seed": seed,
        "action_type": action_type,
        "n_demos": b.n_demos,
        "n_demo_frames": len(demos.actions),
        "expert": ev(expert_policy(seed=seed)),
    }
    both("bc_")
    res = train_dagger(
        policy,
        data,
        b.dagger,
        game=1,
        obs_type="image",
        action_type=action_type,
        seed=seed,
        augment=dihedral_augment if b.augment else None,
        progress=progress,
    )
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
