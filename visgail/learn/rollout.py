"""Batched on-policy rollouts from a gymnasium ``VectorEnv`` in ``SAME_STEP`` autoreset mode.

One call to ``collect_rollout`` steps ``N`` environments ``T`` times with one batched,
gradient-free policy forward per step and returns a ``RolloutBatch`` of ``(T, N, ...)``
arrays plus a ``RolloutState`` to continue from (the next observations and the running
length and return of every unfinished episode, so that episodes spanning two calls are
counted whole).

In ``SAME_STEP`` mode the observation returned after a step that ended an episode is
already the first one of the next episode; the true last observation of the finished
episode, needed to bootstrap a truncated one, comes in ``info["final_obs"]``. The batch
keeps those in ``final_obs``, one row per finished episode (see ``RolloutBatch``).

Continuous actions are stored as sampled (unclipped Gaussian samples, so that their
log-probabilities are those of the policy) and clipped to the action box only to step
the environment. Sampling uses an explicit ``torch.Generator``, never the global seed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium.vector import AutoresetMode, VectorEnv
from torch.distributions import Categorical, Distribution, Independent, Normal
from tqdm.auto import tqdm


@dataclass(frozen=True)
class RolloutBatch:
    """``T`` steps of ``N`` environments; ``K`` episodes ended during the collection.

    Episode ``k`` ended at step ``final_index[k] = (t, n)``; the ``K`` rows of ``final_*``
    and ``episode_*`` follow row-major ``(t, n)`` order.
    """

    obs: np.ndarray
    """``(T, N, *obs_shape)`` observations the actions were taken in (uint8 for images)."""
    actions: np.ndarray
    """``(T, N)`` int64 (discrete) or ``(T, N, act_dim)`` float32 unclipped samples."""
    log_probs: np.ndarray
    """``(T, N)`` float32 ``log pi(a_t | s_t)`` of the sampling policy."""
    rewards: np.ndarray
    """``(T, N)`` float64 environment rewards."""
    terminated: np.ndarray
    """``(T, N)`` bool: the step ended its episode in a terminal state (no bootstrap)."""
    truncated: np.ndarray
    """``(T, N)`` bool: the step ended its episode by a time limit (bootstrap from ``final_obs``)."""
    next_obs: np.ndarray
    """``(N, *obs_shape)`` observations after the last step (the next collection's first)."""
    final_obs: np.ndarray
    """``(K, *obs_shape)`` true last observation of each episode that ended."""
    final_index: np.ndarray
    """``(K, 2)`` int64 ``(t, n)`` of the step that ended each episode."""
    episode_returns: np.ndarray
    """``(K,)`` float64 undiscounted sum of env rewards of each ended episode (whole episode)."""
    episode_lengths: np.ndarray
    """``(K,)`` int64 steps of each ended episode, counted across collections."""
    episode_terminated: np.ndarray
    """``(K,)`` bool: the episode ended by ``terminated`` (else by ``truncated``)."""
    episode_successes: np.ndarray | None
    """``(K,)`` bool ``final_info["success"]`` of each ended episode; None if the env reports none."""

    @property
    def num_steps(self) -> int:
        """``T``."""
        return int(self.rewards.shape[0])

    @property
    def num_envs(self) -> int:
        """``N``."""
        return int(self.rewards.shape[1])

    @property
    def dones(self) -> np.ndarray:
        """``(T, N)`` bool ``terminated | truncated``."""
        return self.terminated | self.truncated


@dataclass(frozen=True)
class RolloutState:
    """Where a collection stopped: what the next ``collect_rollout`` starts from."""

    obs: np.ndarray
    """``(N, *obs_shape)`` current observations."""
    episode_returns: np.ndarray
    """``(N,)`` float64 env reward so far in each running episode."""
    episode_lengths: np.ndarray
    """``(N,)`` int64 steps so far in each running episode."""


def start_rollout(venv: VectorEnv, seed: int | None) -> RolloutState:
    """Reset ``venv`` with ``seed`` and return a state at the start of fresh episodes."""
    check_same_step(venv)
    obs, _ = venv.reset(seed=seed)
    n = venv.num_envs
    return RolloutState(np.asarray(obs), np.zeros(n, dtype=np.float64), np.zeros(n, dtype=np.int64))


def check_same_step(venv: VectorEnv) -> None:
    """Raise ``ValueError`` unless ``venv`` resets finished sub-environments in the same step."""
    mode = venv.metadata.get("autoreset_mode")
    if mode != AutoresetMode.SAME_STEP:
        raise ValueError(
            f"collect_rollout needs autoreset_mode {AutoresetMode.SAME_STEP!r}, got {mode!r}: build the env "
            "with vector_kwargs={'autoreset_mode': gymnasium.vector.AutoresetMode.SAME_STEP}"
        )


def sample_actions(dist: Distribution, generator: torch.Generator) -> torch.Tensor:
    """Sample from ``Categorical``, ``Normal`` or ``Independent(Normal)`` with ``generator``."""
    if isinstance(dist, Categorical):
        return torch.multinomial(dist.probs, 1, generator=generator).squeeze(-1)
    base = dist.base_dist if isinstance(dist, Independent) else dist
    if isinstance(base, Normal):
        noise = torch.randn(base.loc.shape, generator=generator, device=base.loc.device, dtype=base.loc.dtype)
        return base.loc + base.scale * noise
    raise TypeError(f"cannot sample {type(dist).__name__}: expected Categorical, Normal or Independent(Normal)")


def env_actions(actions: np.ndarray, space: gym.Space) -> np.ndarray:
    """Actions to step the env with: clipped to a ``Box``, unchanged for ``Discrete``."""
    if isinstance(space, gym.spaces.Box):
        return np.clip(actions, space.low, space.high).astype(space.dtype)
    return actions


def _final_successes(info: dict[str, Any], done: np.ndarray) -> np.ndarray | None:
    final_info = info.get("final_info", {})
    success = final_info.get("success") if isinstance(final_info, dict) else None
    if success is None:
        return None
    return np.asarray(success, dtype=bool)[done]


class _EpisodeLog:
    """Running per-env counters and the list of episodes that ended."""

    def __init__(self, state: RolloutState, prepare: Callable[[np.ndarray], np.ndarray]) -> None:
        self.prepare = prepare
        self.returns = state.episode_returns.astype(np.float64).copy()
        self.lengths = state.episode_lengths.astype(np.int64).copy()
        self.ended: dict[str, list] = {k: [] for k in ("obs", "index", "ret", "len", "term", "succ")}
        self.reports_success = True

    def step(self, t: int, rewards: np.ndarray, terminated: np.ndarray, done: np.ndarray, info: dict) -> None:
        self.returns += rewards
        self.lengths += 1
        if not done.any():
            return
        mask = np.asarray(info.get("_final_obs", np.zeros_like(done)), dtype=bool)
        if not np.array_equal(mask, done):
            raise RuntimeError(f"step {t}: info['_final_obs'] {mask} does not match the done envs {done}")
        idx = np.nonzero(done)[0]
        self.ended["obs"].extend(self.prepare(np.stack(np.asarray(info["final_obs"])[idx])))
        self.ended["index"].extend((t, int(n)) for n in idx)
        self.ended["ret"].extend(self.returns[idx])
        self.ended["len"].extend(self.lengths[idx])
        self.ended["term"].extend(terminated[idx])
        succ = _final_successes(info, done)
        self.reports_success &= succ is not None
        if succ is not None:
            self.ended["succ"].extend(succ)
        self.returns[idx] = 0.0
        self.lengths[idx] = 0

    def arrays(self, obs_shape: tuple[int, ...], obs_dtype: np.dtype) -> dict[str, np.ndarray | None]:
        e = self.ended
        k = len(e["index"])
        return {
            "final_obs": np.stack(e["obs"]) if k else np.zeros((0, *obs_shape), dtype=obs_dtype),
            "final_index": np.array(e["index"], dtype=np.int64).reshape(k, 2),
            "episode_returns": np.array(e["ret"], dtype=np.float64),
            "episode_lengths": np.array(e["len"], dtype=np.int64),
            "episode_terminated": np.array(e["term"], dtype=bool),
            "episode_successes": np.array(e["succ"], dtype=bool) if self.reports_success else None,
        }


@torch.no_grad()
def collect_rollout(
    policy: torch.nn.Module,
    venv: VectorEnv,
    n_steps: int,
    *,
    state: RolloutState,
    generator: torch.Generator,
    device: str | torch.device = "cpu",
    progress: bool = False,
    prepare: Callable[[np.ndarray], np.ndarray] | None = None,
) -> tuple[RolloutBatch, RolloutState]:
    """Step ``venv`` ``n_steps`` times from ``state`` with actions sampled from ``policy``.

    Args:
        policy: ``policy(obs_tensor)`` returns a torch ``Distribution`` over ``(N, ...)``
            actions (``visgail.learn.nets.Policy``); its ``discrete`` attribute picks the dtype.
        venv: a ``VectorEnv`` in ``AutoresetMode.SAME_STEP`` (``ValueError`` otherwise).
        n_steps: ``T``, steps per environment.
        state: from ``start_rollout`` or the previous call.
        generator: the ``torch.Generator`` all action noise comes from (on ``device``).
        device: where the policy runs.
        progress: show a tqdm bar over the ``T`` steps.
        prepare: a parameter-free map of ``(N, *obs_shape)`` observations, applied to each
            step's frames before the policy reads them (e.g. ``visgail.learn.nets.
            prepare_observations`` with a keypoint encoder: each frame pooled once, as it
            arrives); the batch's ``obs``, ``next_obs`` and ``final_obs`` then hold its
            outputs, and the returned state the env's own observations.

    Returns:
        The ``RolloutBatch`` and the ``RolloutState`` to continue from.
    """
    check_same_step(venv)
    if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
        raise ValueError(f"n_steps must be a positive integer, got {n_steps!r}")
    n = venv.num_envs
    raw = np.asarray(state.obs)
    if raw.shape[0] != n:
        raise ValueError(f"state.obs holds {raw.shape[0]} observations for {n} environments")
    prepare = prepare or (lambda frames: frames)
    obs = prepare(raw)
    discrete = bool(policy.discrete)
    buf_obs = np.empty((n_steps, *obs.shape), dtype=obs.dtype)
    buf_logp = np.empty((n_steps, n), dtype=np.float32)
    buf_rew = np.empty((n_steps, n), dtype=np.float64)
    buf_term = np.empty((n_steps, n), dtype=bool)
    buf_trunc = np.empty((n_steps, n), dtype=bool)
    actions_list: list[np.ndarray] = []
    log = _EpisodeLog(state, prepare)
    for t in tqdm(range(n_steps), desc="rollout", disable=not progress, leave=False):
        dist = policy(torch.as_tensor(obs, device=device))
        act = sample_actions(dist, generator)
        buf_obs[t] = obs
        buf_logp[t] = dist.log_prob(act).cpu().numpy()
        act_np = act.cpu().numpy().astype(np.int64 if discrete else np.float32)
        actions_list.append(act_np)
        raw, rew, term, trunc, info = venv.step(env_actions(act_np, venv.single_action_space))
        raw = np.asarray(raw)
        obs = prepare(raw)
        buf_rew[t], buf_term[t], buf_trunc[t] = rew, term, trunc
        log.step(t, buf_rew[t], buf_term[t], buf_term[t] | buf_trunc[t], info)
    batch = RolloutBatch(
        obs=buf_obs,
        actions=np.stack(actions_list),
        log_probs=buf_logp,
        rewards=buf_rew,
        terminated=buf_term,
        truncated=buf_trunc,
        next_obs=obs.copy(),
        **log.arrays(obs.shape[1:], obs.dtype),
    )
    return batch, RolloutState(raw.copy(), log.returns.copy(), log.lengths.copy())


@torch.no_grad()
def batch_values(
    value_fn: Callable[[torch.Tensor], torch.Tensor],
    batch: RolloutBatch,
    *,
    device: str | torch.device = "cpu",
    chunk: int = 1024,
    obs: Any = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``V(s_t)`` and ``V`` of the state after each step, both ``(T, N)`` float32, for ``gae``.

    The state after step ``t`` is ``obs[t + 1]``, ``next_obs`` after the last step, and
    ``final_obs`` where the step ended an episode (its value is unused after a
    termination). ``value_fn`` maps ``(B, *obs_shape)`` tensors to ``(B,)``; it runs on
    chunks of ``chunk`` observations. ``obs``: the batch's ``T * N`` observations in a
    form ``value_fn`` reads and ``obs[a:b]`` slices, e.g. a keypoint encoder's
    ``ColourGroups`` built once for the whole update (default: ``batch.obs``).
    """

    def run(frames) -> np.ndarray:
        chunks = [frames[i : i + chunk] for i in range(0, len(frames), chunk)]
        out = [value_fn(torch.as_tensor(c, device=device) if isinstance(c, np.ndarray) else c) for c in chunks]
        return torch.cat(out).float().cpu().numpy() if out else np.zeros(0, dtype=np.float32)

    t, n = batch.num_steps, batch.num_envs
    if obs is None:
        obs = batch.obs.reshape(t * n, *batch.obs.shape[2:])
    elif len(obs) != t * n:
        raise ValueError(f"obs holds {len(obs)} observations, the batch {t * n}")
    values = run(obs).reshape(t, n)
    next_values = np.concatenate([values[1:], run(batch.next_obs)[None]], axis=0)
    if len(batch.final_index):
        next_values[batch.final_index[:, 0], batch.final_index[:, 1]] = run(batch.final_obs)
    return values, next_values


def transition_next_obs(batch: RolloutBatch) -> np.ndarray:
    """``(T, N, *obs_shape)`` observation that followed each step: ``obs[t + 1]``,
    ``next_obs`` after the batch's last step, and the episode's true last observation
    (``final_obs``) where the step ended an episode (SAME_STEP autoreset has already
    put the next episode's first frame in ``obs[t + 1]`` there). With ``batch.terminated``
    these make the ``(s, a, s', done)`` transitions AIRL's discriminator scores."""
    out = np.concatenate([batch.obs[1:], batch.next_obs[None]], axis=0)
    if len(batch.final_index):
        out[batch.final_index[:, 0], batch.final_index[:, 1]] = batch.final_obs
    return out
