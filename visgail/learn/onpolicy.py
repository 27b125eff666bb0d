"""The on-policy loop: ``rollout -> rewards -> values -> gae -> policy and value update``.

The update is TRPO's (``trpo_step`` then ``value_step``, with a ``TRPOConfig``) or PPO's
(``ppo_step``, with a ``PPOConfig``); both read the same rollouts and the same GAE
estimates. ``update_from_batch`` is one iteration's update given a ``RolloutBatch`` and
the rewards to optimise (GAIL passes a discriminator's); ``train_onpolicy`` runs it on
environment rewards, e.g. on CartPole as a check that an optimiser learns.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import torch
from gymnasium.vector import AutoresetMode, VectorEnv
from torch import nn
from tqdm.auto import trange

from visgail.learn.keypoints import group_frames
from visgail.learn.ppo import PPOConfig, ppo_optimizer, ppo_step
from visgail.learn.rollout import RolloutBatch, batch_values, collect_rollout, start_rollout
from visgail.learn.trpo import TRPOConfig, check_finite, gae, trpo_step, value_step

OptimizerConfig = TRPOConfig | PPOConfig
"""The policy optimiser, chosen by the config's type."""
RewardFn = Callable[[RolloutBatch], np.ndarray]
"""Maps a batch to ``(T, N)`` rewards (larger is better) for the policy update."""


def env_reward(batch: RolloutBatch) -> np.ndarray:
    """The environment's own ``(T, N)`` rewards."""
    return batch.rewards


def make_sync_vec(env_id: str, num_envs: int, **kwargs) -> VectorEnv:
    """``gymnasium.make_vec`` with a synchronous vector env in ``SAME_STEP`` autoreset."""
    return gym.make_vec(
        env_id,
        num_envs=num_envs,
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP},
        **kwargs,
    )


def episode_metrics(batch: RolloutBatch) -> dict[str, float]:
    """Episodes ended in ``batch``: count, mean return, length and success rate (NaN if
    no episode ended, or, for success, if the env reports none)."""
    k = len(batch.episode_lengths)
    nan = float("nan")
    succ = batch.episode_successes
    return {
        "episodes": float(k),
        "mean_return": float(batch.episode_returns.mean()) if k else nan,
        "mean_length": float(batch.episode_lengths.mean()) if k else nan,
        "success_rate": float(succ.mean()) if (k and succ is not None) else nan,
    }


def update_from_batch(
    policy: nn.Module,
    value_net: nn.Module,
    value_optimizer: torch.optim.Optimizer,
    batch: RolloutBatch,
    rewards: np.ndarray,
    config: OptimizerConfig,
    *,
    generator: torch.Generator | None = None,
    device: str | torch.device = "cpu",
    recompute_log_probs: bool = False,
    policy_optimizer: torch.optim.Optimizer | None = None,
) -> dict[str, float]:
    """GAE on ``rewards`` with the current ``value_net``, then the policy and value update.

    With a ``TRPOConfig``: one ``trpo_step`` on the batch's own log-probabilities (or, with
    ``recompute_log_probs``, the current policy's: needed when a shared encoder moved since
    the rollout, as InfoGAIL does), then one ``value_step`` towards the GAE returns (its
    loss before the fit from the values GAE used, which are the value net's on the same
    frames). With a ``PPOConfig``: one ``ppo_step`` with ``policy_optimizer`` (required),
    its ratio's denominator again the rollout's or, with ``recompute_log_probs``, the
    current policy's log-probabilities.
    Returns the merged stats of both steps plus ``mean_reward`` and ``mean_value``."""
    rewards = np.asarray(rewards, dtype=np.float64)
    if rewards.shape != batch.rewards.shape:
        raise ValueError(f"rewards must have the batch's shape {batch.rewards.shape}, got {rewards.shape}")
    if not isinstance(config, OptimizerConfig):
        raise TypeError(f"config must be a TRPOConfig or a PPOConfig, got {type(config).__name__}")
    check_finite("rewards", rewards)
    t, n = batch.num_steps, batch.num_envs
    obs = torch.as_tensor(batch.obs.reshape(t * n, *batch.obs.shape[2:]), device=device)
    if isinstance(config, PPOConfig):  # keypoint encoders: colours found once, not per minibatch
        obs = group_frames(obs, policy, value_net)
    values, next_values = batch_values(value_net, batch, device=device, obs=obs)
    check_finite("values", values)
    adv, ret = gae(rewards, values, next_values, batch.terminated, batch.truncated, config.gamma, config.lam)
    actions = torch.as_tensor(batch.actions.reshape(t * n, *batch.actions.shape[2:]), device=device)
    adv_t, ret_t = torch.as_tensor(adv.reshape(-1), device=device), torch.as_tensor(ret.reshape(-1), device=device)
    values_t = torch.as_tensor(values.reshape(-1), device=device)
    old_log_probs = None if recompute_log_probs else torch.as_tensor(batch.log_probs.reshape(-1), device=device)
    if isinstance(config, PPOConfig):
        if policy_optimizer is None:
            raise ValueError("a PPOConfig needs policy_optimizer (visgail.learn.ppo.ppo_optimizer(policy, config))")
        if old_log_probs is None:
            with torch.no_grad():
                old_log_probs = policy.log_prob(obs, actions)
        stats = ppo_step(
            policy,
            value_net,
            policy_optimizer,
            value_optimizer,
            obs,
            actions,
            old_log_probs,
            adv_t,
            ret_t,
            values_t.float(),
            config,
            generator=generator,
        )
    else:
        stats = trpo_step(policy, obs, actions, adv_t, old_log_probs, config, generator=generator)
        stats |= value_step(
            value_net,
            value_optimizer,
            obs,
            ret_t,
            epochs=config.value_epochs,
            batch_size=config.value_batch_size,
            generator=generator,
            values=values_t,
        )
    return stats | {"mean_reward": float(rewards.mean()), "mean_value": float(values.mean())}


def policy_optimizer_for(policy: nn.Module, config: OptimizerConfig) -> torch.optim.Optimizer | None:
    """PPO's Adam over ``policy`` (``ppo_optimizer``), or None for TRPO, which keeps no state."""
    return ppo_optimizer(policy, config) if isinstance(config, PPOConfig) else None


def value_optimizer_for(value_net: nn.Module, config: OptimizerConfig) -> torch.optim.Optimizer:
    """The value net's Adam: ``TRPOConfig.value_lr`` (fused), or PPO's ``ppo_optimizer``."""
    if isinstance(config, PPOConfig):
        return ppo_optimizer(value_net, config)
    return torch.optim.Adam(value_net.parameters(), lr=config.value_lr, fused=True)


def train_onpolicy(
    env: str | Callable[[], VectorEnv],
    policy: nn.Module,
    value_net: nn.Module,
    config: OptimizerConfig,
    *,
    iterations: int,
    n_steps: int,
    seed: int,
    num_envs: int = 8,
    reward_fn: RewardFn = env_reward,
    device: str | torch.device = "cpu",
    progress: bool = True,
) -> list[dict[str, float]]:
    """Train ``policy`` (and its baseline ``value_net``) with TRPO or PPO (by ``config``'s
    type) for ``iterations`` iterations of ``n_steps`` steps in each of ``num_envs``
    environments; episodes run on across iterations.

    Args:
        env: a gymnasium id (built by ``make_sync_vec``) or a factory of a ``SAME_STEP``
            ``VectorEnv`` (then ``num_envs`` is the factory's); closed at the end.
        seed: resets the envs and seeds the generator of action noise and minibatches.
        reward_fn: rewards the policy is trained on (default: the env's).

    Returns one dict per iteration: ``iteration``, ``env_steps`` (cumulative),
    ``episodes``/``mean_return``/``mean_length``/``success_rate`` of the episodes that
    ended in it (env rewards), the ``update_from_batch`` stats and ``time_s``. Raises
    ``FloatingPointError`` naming the iteration and quantity if a loss or stat is NaN/Inf.
    """
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise ValueError(f"iterations must be a positive integer, got {iterations!r}")
    venv = make_sync_vec(env, num_envs) if isinstance(env, str) else env()
    generator = torch.Generator(device=device).manual_seed(seed)
    if not isinstance(config, OptimizerConfig):
        raise TypeError(f"config must be a TRPOConfig or a PPOConfig, got {type(config).__name__}")
    optimizer = value_optimizer_for(value_net, config)
    policy_optimizer = policy_optimizer_for(policy, config)
    history: list[dict[str, float]] = []
    steps = 0
    try:
        state = start_rollout(venv, seed)
        bar = trange(iterations, desc="ppo" if isinstance(config, PPOConfig) else "trpo", disable=not progress)
        for i in bar:
            start = time.perf_counter()
            batch, state = collect_rollout(policy, venv, n_steps, state=state, generator=generator, device=device)
            steps += batch.num_steps * batch.num_envs
            try:
                stats = update_from_batch(
                    policy,
                    value_net,
                    optimizer,
                    batch,
                    reward_fn(batch),
                    config,
                    generator=generator,
                    device=device,
                    policy_optimizer=policy_optimizer,
                )
            except FloatingPointError as err:
                raise FloatingPointError(f"iteration {i}: {err}") from None
            row = {"iteration": float(i), "env_steps": float(steps), **episode_metrics(batch), **stats}
            row["time_s"] = time.perf_counter() - start
            history.append(row)
            bar.set_postfix(ret=f"{row['mean_return']:.1f}", kl=f"{row['kl']:.4f}")
    finally:
        venv.close()
    return history
