"""What notebook 01 computes: one sample layout per game, and the expert's record.

- ``sample_game``: the first layout of a game after ``reset(seed=...)``, as a frame
  rendered at ``scale`` (``53 * scale`` pixels square, for figures), its many-hot state
  and its mission text.
- ``evaluate_expert``: the expert's success rate and steps on ``n_layouts`` random
  layouts of one game. Each layout is the first episode of one world of a
  ``MazeVectorEnv`` (world ``i`` seeded ``seed + i``), so every layout counts exactly
  once: taking the first ``n`` episodes to finish from fewer worlds would favour the
  short ones. An episode that hits the cap counts as ``max_steps`` steps and a
  failure (Section 4.2: "episodes that hit 300 count as 300 steps").

The paper reports the Game 1 expert at 5.39 +- 1.87 steps to the goal (Section 4.2,
``PAPER_GAME1_EXPERT_STEPS``); it does not say whether its +- is a population or a
sample standard deviation. Ours is the population one (``ddof=0``).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from visgail.atomic import atomic_write
from visgail.env.constants import ACTION_TYPES, MAX_STEPS, Obj
from visgail.env.expert import DEFAULT_NOISE_STD, find_world
from visgail.env.games import get_game
from visgail.env.registry import GAMES

PAPER_GAME1_EXPERT_STEPS: tuple[float, float] = (5.39, 1.87)
"""Mean and std of the expert's steps to the goal on random Game 1 layouts (Section 4.2)."""


@dataclass(frozen=True)
class GameSample:
    """One layout of one game, ready to plot."""

    game: int
    """The paper's game number, 1 to 11."""
    title: str
    """The game's name in Section 3.1, e.g. "Navigate to Object"."""
    mission: str
    """The layout's mission text."""
    frame: np.ndarray
    """``(53 * scale, 53 * scale, 3)`` uint8 rendered frame."""
    manyhot: np.ndarray
    """``(10, 10, O)`` uint8 many-hot state, the agent in channel 0."""
    objects: tuple[Obj, ...]
    """The object type of each of the ``O`` channels."""


def sample_game(game: int, *, seed: int, scale: int = 4) -> GameSample:
    """The layout that ``reset(seed=seed)`` draws for ``game``, rendered at ``scale``."""
    if isinstance(scale, bool) or not isinstance(scale, (int, np.integer)) or scale < 1:
        raise ValueError(f"scale must be a positive integer, got {scale!r}")
    env = gym.make(GAMES[game], obs_type="manyhot", render_mode="rgb_array", render_scale=int(scale))
    try:
        state, info = env.reset(seed=seed)
        g = get_game(game)
        return GameSample(game, g.title, info["mission"], env.render(), state, g.objects)
    finally:
        env.close()


@dataclass(frozen=True)
class ExpertStats:
    """The expert's record on ``n_layouts`` random layouts of one game."""

    game: int
    """The paper's game number, 1 to 11."""
    action_type: str
    """``"continuous"`` or ``"discrete"``."""
    noise_std: float
    """Std of the expert's Gaussian action noise (``visgail.env.expert``)."""
    n_layouts: int
    """How many layouts (one episode each)."""
    success_rate: float
    """Fraction of episodes that reached the goal before the cap."""
    steps_mean: float
    """Mean steps per episode (capped episodes count ``max_steps``)."""
    steps_std: float
    """Population std (``ddof=0``) of the steps per episode."""
    optimal_mean: float
    """Mean of ``Layout.optimal_moves()``: the fewest discrete moves for each layout."""

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-ready fields."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def episode_steps(
    game: int,
    n_layouts: int,
    *,
    action_type: str = "continuous",
    noise_std: float = DEFAULT_NOISE_STD,
    seed: int = 0,
    max_steps: int = MAX_STEPS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run the expert on the first episode of ``n_layouts`` worlds.

    Returns ``(steps, success, optimal)``: ``(n_layouts,)`` int64 steps taken, bool
    success, and int64 fewest discrete moves of each layout.
    """
    from visgail.learn.evaluate import evaluate, expert_policy

    if action_type not in ACTION_TYPES:
        raise ValueError(f"unknown action_type {action_type!r}: choose one of {list(ACTION_TYPES)}")
    result = evaluate(
        expert_policy(noise_std, seed),
        game,
        n_layouts,
        obs_type="manyhot",
        action_type=action_type,
        seed=seed,
        max_steps=max_steps,
    )
    # the same layouts again, only to read their fewest-move counts
    env = gym.make_vec(
        GAMES[game],
        num_envs=int(n_layouts),
        vectorization_mode="vector_entry_point",
        obs_type="manyhot",
        action_type=action_type,
        max_steps=max_steps,
    )
    env.reset(seed=seed)
    optimal = np.array([layout.optimal_moves() for layout in find_world(env).layouts], dtype=np.int64)
    env.close()
    return result.steps, result.successes, optimal


def evaluate_expert(
    game: int,
    n_layouts: int,
    *,
    action_type: str = "continuous",
    noise_std: float = DEFAULT_NOISE_STD,
    seed: int = 0,
) -> ExpertStats:
    """Summarise ``episode_steps`` for one game (see the module docstring)."""
    steps, success, optimal = episode_steps(game, n_layouts, action_type=action_type, noise_std=noise_std, seed=seed)
    return ExpertStats(
        game=int(game),
        action_type=action_type,
        noise_std=float(noise_std),
        n_layouts=int(n_layouts),
        success_rate=float(success.mean()),
        steps_mean=float(steps.mean()),
        steps_std=float(steps.std()),
        optimal_mean=float(optimal.mean()),
    )


def expert_table(
    n_layouts: int,
    *,
    noise_stds: tuple[float, ...] = (0.0, DEFAULT_NOISE_STD),
    action_types: tuple[str, ...] = ACTION_TYPES,
    seed: int = 0,
) -> list[ExpertStats]:
    """``evaluate_expert`` for every game, action type and noise level; the same
    layouts (same ``seed``) for every setting of one game."""
    return [
        evaluate_expert(n, n_layouts, action_type=a, noise_std=s, seed=seed)
        for n in GAMES
        for a in action_types
        for s in noise_stds
    ]


def save_json(obj: Any, path: str | os.PathLike) -> Path:
    """Write ``obj`` as indented, key-sorted JSON, through a temporary file in the same
    folder and ``os.replace``, so a reader never sees half a file. Returns the path."""
    path = Path(path)
    text = json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n"
    with atomic_write(path, "w") as f:
        f.write(text)
    return path
