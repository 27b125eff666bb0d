"""The heading-following expert of Section 3.5.

Heading ``d = target - position``, with the target given by
``World.current_targets`` (the next waypoint, then the nearest cell of the goal region).

- Continuous: a step along ``d``, of unit length or less, ``d / max(1, |d|_2)`` (a last
  step that lands exactly on the target's centre), plus zero-mean Gaussian noise of std
  ``noise_std`` on each component, then clipped to the action box ``[-1, 1]^2``.
- Discrete: the move along the heading: the unit heading ``d / |d|_2`` plus the same
  noise, then the axis of larger magnitude and its sign (ties go to the x axis). With no
  noise this takes the fewest moves, the Manhattan distance along the targets.

The paper gives no value for the noise; ``DEFAULT_NOISE_STD`` is ours.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from visgail.env.constants import ACTION_DELTAS, Action
from visgail.env.world import World

DEFAULT_NOISE_STD: float = 0.1


def find_world(env: Any) -> World:
    """The ``World`` behind a ``MazeEnv``, a ``MazeVectorEnv`` or a wrapper of either."""
    for candidate in (env, getattr(env, "unwrapped", None)):
        world = getattr(candidate, "world", None)
        if isinstance(world, World):
            return world
    raise TypeError(f"{type(env).__name__} is not a visgail environment (no World inside)")


def heading_actions(world: World, rng: np.random.Generator | None = None, noise_std: float = 0.0) -> np.ndarray:
    """Expert actions for every world: ``(B, 2)`` float32 or ``(B,)`` int64."""
    d = world.current_targets() - world.agent
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    noise = rng.normal(0.0, noise_std, size=d.shape) if (rng is not None and noise_std > 0) else 0.0
    if world.continuous:
        step = d / np.maximum(norm, 1.0) + noise
        return np.clip(step, -1.0, 1.0).astype(np.float32)
    h = d / np.maximum(norm, 1e-12) + noise
    along_x = np.abs(h[:, 0]) >= np.abs(h[:, 1])
    x_move = np.where(h[:, 0] < 0, Action.LEFT, Action.RIGHT)
    y_move = np.where(h[:, 1] < 0, Action.UP, Action.DOWN)
    return np.where(along_x, x_move, y_move).astype(np.int64)


def shortening_moves(world: World, actions: np.ndarray) -> np.ndarray:
    """``(B,)`` bool: whether each world's discrete move ``actions[b]`` (``(B,)`` int64)
    brings its agent one cell nearer its current target along the grid, i.e. is one of the
    fewest-move choices there (with a heading off both axes there are two)."""
    if world.continuous:
        raise ValueError("shortening_moves takes discrete moves; these worlds are continuous")
    d = world.current_targets() - world.agent
    return (ACTION_DELTAS[np.asarray(actions, dtype=np.int64)] * d).sum(axis=1) > 0


class Expert:
    """``Expert(noise_std=..., seed=...)(env)`` returns the expert's action for the
    env's current state: one action for a ``MazeEnv``, a batch for a ``MazeVectorEnv``.
    The noise comes from the expert's own generator, seeded by ``seed``."""

    def __init__(self, noise_std: float = DEFAULT_NOISE_STD, seed: int | Sequence[int] | None = None) -> None:
        if not (np.isfinite(noise_std) and noise_std >= 0):
            raise ValueError(f"noise_std must be a finite number >= 0, got {noise_std!r}")
        self.noise_std = float(noise_std)
        self.rng = np.random.default_rng(seed)

    def __call__(self, env: Any) -> np.ndarray | int:
        world = find_world(env)
        actions = heading_actions(world, self.rng, self.noise_std)
        if getattr(env, "num_envs", None) is None and world.num_worlds == 1 and not _is_vector(env):
            return actions[0] if world.continuous else int(actions[0])
        return actions


def _is_vector(env: Any) -> bool:
    from gymnasium.vector import VectorEnv

    return isinstance(env, VectorEnv) or isinstance(getattr(env, "unwrapped", None), VectorEnv)
