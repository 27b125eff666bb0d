"""Steps-to-goal evaluation on random layouts (Section 4.2's comparison of policies).

``evaluate(policy, game, n_layouts)`` runs ``n_layouts`` worlds of a game side by side
in one ``MazeVectorEnv`` (world ``i`` is reset with ``seed + i``), keeps exactly the
*first* episode of every world (the vector env resets finished worlds in the same step;
later episodes are ignored and their worlds get dummy actions), and reports the number
of steps each episode took. An episode that hits the cap (300, Section 4.2) counts as
300 steps, as in the paper.

A policy is a callable ``obs (B, *obs_shape) uint8 -> actions``: ``(B, 2)`` float in
``[-1, 1]`` or ``(B,)`` int in 0..3. It is called only on the worlds still in their first
episode. Policies that need the world state rather than pixels (the expert) subclass
``EnvPolicy`` and are called as ``policy.act(env, index)`` instead.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from tqdm.auto import tqdm

from visgail.env.constants import ACTION_TYPES, MAX_STEPS
from visgail.env.expert import DEFAULT_NOISE_STD, find_world, heading_actions
from visgail.env.games import Cell
from visgail.env.registry import GAMES

EVAL_SEED: int = 1_000_000
"""Default seed of the first evaluation layout: far from the seeds that expert datasets
use (``seed + i`` from small seeds), so evaluation layouts are not training layouts."""

PAPER_STEPS: dict[str, tuple[float, float]] = {
    "expert": (5.39, 1.87),
    "random": (155.18, 90.90),
    "bc": (64.70, 117.68),
    "infogail": (172.00, 146.42),
}
"""Section 4.2's steps to reach the goal on random Game 1 layouts, ``(mean, std)``."""

PolicyFn = Callable[[np.ndarray], np.ndarray]


class EnvPolicy:
    """A policy that reads the environment instead of the observation."""

    def act(self, env: Any, index: np.ndarray) -> np.ndarray:
        """Actions for worlds ``index`` of the vector env ``env``."""
        raise NotImplementedError


@dataclass(frozen=True)
class EvalResult:
    """Steps to goal over ``n`` layouts (one episode each; capped episodes count as the cap)."""

    mean: float
    """Mean steps per episode."""
    std: float
    """Standard deviation of the steps (population, ``ddof=0``)."""
    success_rate: float
    """Fraction of episodes that reached the goal before the cap."""
    n: int
    """Number of layouts (episodes)."""
    steps: np.ndarray = field(repr=False, compare=False)
    """``(n,)`` int64 steps of each layout's episode."""
    successes: np.ndarray = field(repr=False, compare=False)
    """``(n,)`` bool, whether each episode succeeded."""

    def to_dict(self) -> dict[str, float | int]:
        return {"mean": self.mean, "std": self.std, "success_rate": self.success_rate, "n": self.n}

    def __str__(self) -> str:
        return f"{self.mean:.2f} +- {self.std:.2f} steps, {100 * self.success_rate:.1f}% success (n={self.n})"


def evaluate(
    policy: PolicyFn | EnvPolicy,
    game: int,
    n_layouts: int = 1000,
    *,
    obs_type: str = "image",
    action_type: str = "continuous",
    seed: int | Sequence[int] = EVAL_SEED,
    goal_pos: Cell | None = None,
    spawn_radius: float | None = None,
    max_steps: int = MAX_STEPS,
    progress: bool = False,
) -> EvalResult:
    """Run ``policy`` for one episode on each of ``n_layouts`` layouts of ``game``
    (layouts ``seed .. seed + n_layouts - 1``, or ``seed[i]`` for layout ``i`` when ``seed``
    is a sequence of ``n_layouts`` seeds); ``goal_pos``, ``spawn_radius`` and
    ``max_steps`` are passed to the environment. Deterministic given ``seed`` and a
    deterministic (or seeded) policy."""
    if isinstance(n_layouts, bool) or not isinstance(n_layouts, (int, np.integer)) or n_layouts < 1:
        raise ValueError(f"n_layouts must be a positive integer, got {n_layouts!r}")
    if game not in GAMES:
        raise ValueError(f"unknown game {game!r}: choose one of {list(GAMES)}")
    n = int(n_layouts)
    if not isinstance(seed, (int, np.integer)):
        seed = [int(s) for s in seed]
        if len(seed) != n:
            raise ValueError(f"seed holds {len(seed)} layout seeds for n_layouts={n}")
    env = gym.make_vec(
        GAMES[game],
        num_envs=n,
        vectorization_mode="vector_entry_point",
        obs_type=obs_type,
        action_type=action_type,
        max_steps=max_steps,
        goal_pos=goal_pos,
        spawn_radius=spawn_radius,
    )
    continuous = action_type == "continuous"
    obs, _ = env.reset(seed=seed)
    active = np.ones(n, dtype=bool)
    steps = np.zeros(n, dtype=np.int64)
    successes = np.zeros(n, dtype=bool)
    bar = tqdm(total=n, desc=f"evaluating, game {game}", unit="episode", disable=not progress)
    while active.any():
        index = np.nonzero(active)[0]
        chosen = policy.act(env, index) if isinstance(policy, EnvPolicy) else policy(obs[index])
        actions = np.zeros((n, 2), np.float32) if continuous else np.zeros(n, np.int64)
        actions[index] = _check_actions(chosen, len(index), continuous)
        obs, _, terminated, truncated, info = env.step(actions)
        ended = active & (terminated | truncated)
        steps[ended] = info["steps"][ended]
        successes[ended] = terminated[ended]
        active &= ~ended
        bar.update(int(ended.sum()))
    bar.close()
    env.close()
    return EvalResult(
        mean=float(steps.mean()),
        std=float(steps.std()),
        success_rate=float(successes.mean()),
        n=n,
        steps=steps,
        successes=successes,
    )


def _check_actions(actions: Any, num: int, continuous: bool) -> np.ndarray:
    arr = np.asarray(actions)
    want = (num, 2) if continuous else (num,)
    if arr.shape != want:
        raise ValueError(f"policy returned actions of shape {arr.shape} for {num} observations, expected {want}")
    return arr


class _ExpertPolicy(EnvPolicy):
    def __init__(self, noise_std: float, seed: int | None) -> None:
        self.noise_std = float(noise_std)
        self.rng = np.random.default_rng(seed)

    def act(self, env: Any, index: np.ndarray) -> np.ndarray:
        return heading_actions(find_world(env), self.rng, self.noise_std)[index]


def expert_policy(noise_std: float = DEFAULT_NOISE_STD, seed: int | None = 0) -> EnvPolicy:
    """The heading-following expert (Section 3.5) with Gaussian action noise ``noise_std``
    drawn from a generator seeded by ``seed``."""
    if not (np.isfinite(noise_std) and noise_std >= 0):
        raise ValueError(f"noise_std must be a finite number >= 0, got {noise_std!r}")
    return _ExpertPolicy(noise_std, seed)


def random_policy(action_type: str, seed: int | None = 0) -> PolicyFn:
    """The uniform random agent of Section 4.2: uniform over the 4 moves (discrete) or
    uniform in ``[-1, 1]^2`` (continuous), from a generator seeded by ``seed``."""
    if action_type not in ACTION_TYPES:
        raise ValueError(f"unknown action_type {action_type!r}: choose one of {list(ACTION_TYPES)}")
    rng = np.random.default_rng(seed)
    if action_type == "continuous":
        return lambda obs: rng.uniform(-1.0, 1.0, size=(len(obs), 2)).astype(np.float32)
    return lambda obs: rng.integers(0, 4, size=len(obs), dtype=np.int64)


def sample_actions(dist, discrete: bool, *, deterministic: bool, gen: torch.Generator) -> torch.Tensor:
    """Actions from a policy's distribution: the argmax or a sample of a categorical
    (``(B,)`` long), the mean or a sample of a Gaussian clipped to ``[-1, 1]`` (``(B, 2)``);
    samples come from ``gen``."""
    if discrete:
        probs = dist.probs
        return probs.argmax(-1) if deterministic else torch.multinomial(probs, 1, generator=gen).squeeze(1)
    mean = dist.mean
    if not deterministic:
        mean = mean + dist.stddev * torch.randn(mean.shape, generator=gen, device=mean.device, dtype=mean.dtype)
    return mean.clamp(-1.0, 1.0)


def torch_policy(policy: torch.nn.Module, *, deterministic: bool, seed: int = 0, batch_size: int = 1024) -> PolicyFn:
    """Wrap a ``visgail.learn.nets.Policy`` as a ``PolicyFn``.

    ``deterministic``: the mode (argmax, or the Gaussian mean) instead of a sample.
    Samples come from a ``torch.Generator`` seeded by ``seed`` (not the global RNG).
    Continuous actions are clipped to ``[-1, 1]``, the action box the env enforces.
    Observations go through in chunks of ``batch_size``.
    """
    device = next(policy.parameters()).device
    gen = torch.Generator(device=device)
    gen.manual_seed(seed)

    @torch.no_grad()
    def act_chunk(x: torch.Tensor) -> torch.Tensor:
        return sample_actions(policy(x), policy.discrete, deterministic=deterministic, gen=gen)

    def act(obs: np.ndarray) -> np.ndarray:
        out = [
            act_chunk(torch.from_numpy(np.ascontiguousarray(obs[a : a + batch_size])).to(device)).cpu().numpy()
            for a in range(0, len(obs), batch_size)
        ]
        arr = np.concatenate(out)
        return arr.astype(np.int64) if policy.discrete else arr.astype(np.float32)

    return act
