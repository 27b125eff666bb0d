"""GAIL and its InfoGAIL/WGAN variant on the paper's games (Sections 3.2-3.3, Fig. 2).

One iteration, in InfoGAIL's order (``wgail_info_0/models.py``):

1. roll out the policy for ``n_steps`` steps in each of ``num_envs`` layouts: fresh ones
   (InfoGAIL's), or with ``rollout="episodes"`` the episodes still running from the last one;
2. train the discriminator (GAN) or critic (WGAN) on expert vs policy pairs;
3. score the rollout's pairs and turn the scores into rewards (``config.reward``; signs
   in ``visgail.learn.adversarial``);
4. one TRPO step (or PPO's minibatch epochs) on those rewards and one value-baseline fit
   (``visgail.learn.onpolicy``).

Beyond the paper, all off by default: PPO (``policy_optimizer``), carried episodes
(``rollout``), the keypoint encoder (``encoder``), discriminator regularisers and reward
scaling (``visgail.learn.gail_config``), and:

- ``absorbing=True`` (DAC, Kostrikov et al. 2019; ``visgail.learn.absorbing``): the expert set
  gets one all-zero absorbing sample per successful trajectory and the policy set one
  per episode that ended ``terminated``; the step that ends such an episode earns
  ``gamma / (1 - gamma) * r(s_abs)`` on top, removing the sign bias of a fixed-sign
  per-step reward in episodes that end on success.
- ``discriminator="airl"`` (Fu, Luo & Levine 2018; ``visgail.learn.airl``): the discriminator
  scores ``(s, a, s')`` through ``f = g(s) + gamma h(s') - h(s)`` and the policy's log-
  probability, and the reward is ``f - log pi(a|s)``.

Everything random in iteration ``i`` is drawn from generators seeded by ``(seed, i)``
(layouts, action noise, minibatches, the Fisher subsample), so a run resumed from a
checkpoint repeats exactly what the uninterrupted run does. The policy sees the
discriminator the env-clipped actions it actually took, never the raw Gaussian samples,
so that out-of-box samples do not give themselves away.

A run lives in a directory: ``metrics.jsonl`` (one JSON object per iteration),
``checkpoint.pt`` (all networks, optimizers, RNG states, the metrics so far and the
config; written atomically every ``checkpoint_every`` iterations and at the end).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import time
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import trange

from visgail.atomic import atomic_write
from visgail.env.datasets import ExpertDataset
from visgail.learn.absorbing import (
    add_absorbing_bonus,
    expert_absorbing_count,
    policy_absorbing_count,
    with_absorbing,
)
from visgail.learn.adversarial import (
    discriminator_reward,
    train_discriminator,
)
from visgail.learn.airl import airl_reward, expert_transitions, policy_transitions, train_airl
from visgail.learn.allocator import reuse_freed_memory
from visgail.learn.checkpoint import (
    CheckpointError,
    arrays_to_tensors,
    capture_rng,
    config_from_dict,
    config_to_dict,
    load_checkpoint,
    save_checkpoint,
    tensors_to_arrays,
)
from visgail.learn.gail_config import GAILConfig, GAILModels, build_models, build_policy, check_expert, make_env
from visgail.learn.nets import Policy, prepare_observations
from visgail.learn.onpolicy import episode_metrics, update_from_batch
from visgail.learn.precision import autocast
from visgail.learn.rollout import RolloutState, collect_rollout, start_rollout
from visgail.learn.trpo import check_finite


def iteration_seed(seed: int, iteration: int, stream: int) -> int:
    """A 63-bit seed for one random stream of one iteration."""
    return int(np.random.SeedSequence([seed, iteration, stream]).generate_state(2, np.uint64)[0] >> np.uint64(1))


def _env_actions(actions: np.ndarray, discrete: bool) -> np.ndarray:
    return actions.astype(np.int64) if discrete else np.clip(actions, -1.0, 1.0).astype(np.float32)


def gail_iteration(
    models: GAILModels, venv, expert: ExpertDataset, config: GAILConfig, *, iteration: int, seed: int
) -> dict[str, float]:
    """One GAIL iteration on fresh episodes (InfoGAIL's: every iteration resets ``venv``),
    updating ``models`` in place; returns its metrics (``gail_step``)."""
    state = start_rollout(venv, iteration_seed(seed, iteration, 2) % (2**31))
    return gail_step(models, venv, state, expert, config, iteration=iteration, seed=seed)[0]


def gail_step(
    models: GAILModels,
    venv,
    state: RolloutState,
    expert: ExpertDataset,
    config: GAILConfig,
    *,
    iteration: int,
    seed: int,
) -> tuple[dict[str, float], RolloutState]:
    """One GAIL iteration (module docstring) from ``state``, updating ``models`` in place;
    returns its metrics and the rollout state to go on from (``config.rollout="episodes"``
    carries it to the next iteration). Runs under ``config.precision``'s autocast
    (``visgail.learn.precision``). Raises ``FloatingPointError`` naming the iteration and
    quantity on NaN/Inf."""
    with autocast(config.precision):
        t0 = time.perf_counter()
        gen = torch.Generator().manual_seed(iteration_seed(seed, iteration, 0))
        rng = np.random.default_rng(iteration_seed(seed, iteration, 1))
        prepare = None
        if config.encoder == "keypoints":  # pool every frame once, as it arrives, not at every minibatch
            prepare = functools.partial(prepare_observations, models.policy.encoder)
            expert = prepared_expert(models.policy.encoder, expert)
        batch, next_state = collect_rollout(
            models.policy, venv, config.n_steps, state=state, generator=gen, prepare=prepare
        )
        t1 = time.perf_counter()
        t, n = batch.num_steps, batch.num_envs
        extra: dict[str, float] = {}
        try:
            if config.discriminator == "airl":
                disc_stats, rewards, extra = _airl_rewards(models, batch, expert, config, rng)
            else:
                disc_stats, rewards, extra = _gan_rewards(models, batch, expert, config, rng, iteration)
            t2 = time.perf_counter()
            check_finite("rewards", rewards)
            if config.reward_norm == "std":
                extra["reward_std"] = float(rewards.std())
                rewards = rewards / (extra["reward_std"] + 1e-8)
            t3 = time.perf_counter()
            policy_stats = update_from_batch(
                models.policy,
                models.value,
                models.value_opt,
                batch,
                rewards,
                config.optimizer_config,
                generator=gen,
                recompute_log_probs=config.shared_encoder,
                policy_optimizer=models.policy_opt,
            )
            for key in ("kl", "entropy", "value_loss"):
                if key in policy_stats:
                    check_finite(key, policy_stats[key])
        except FloatingPointError as err:
            raise FloatingPointError(f"iteration {iteration}: {err}") from None
        t4 = time.perf_counter()
        row = {"iteration": iteration, "env_steps": (iteration + 1) * t * n, **episode_metrics(batch)}
        row |= {f"disc_{k}": v for k, v in disc_stats.items()}
        row |= policy_stats
        row |= extra
        row |= {"rollout_s": t1 - t0, "critic_s": t2 - t1, "reward_s": t3 - t2, "policy_s": t4 - t3, "time_s": t4 - t0}
        return {k: _json_number(v) for k, v in row.items()}, next_state


def _gan_rewards(
    models: GAILModels, batch, expert: ExpertDataset, config: GAILConfig, rng: np.random.Generator, iteration: int
) -> tuple[dict, np.ndarray, dict]:
    """GAN/WGAN: train on ``(s, a)`` pairs (plus absorbing samples), return the
    discriminator's stats, the ``(T, N)`` rewards and extra metrics."""
    t, n = batch.num_steps, batch.num_envs
    discrete = models.policy.discrete
    obs = batch.obs.reshape(t * n, *batch.obs.shape[2:])
    act = _env_actions(batch.actions.reshape(t * n, *batch.actions.shape[2:]), discrete)
    exp_obs = expert.observations
    exp_act = expert.actions.astype(np.int64) if discrete else expert.actions.astype(np.float32)
    if config.absorbing:
        exp_obs, exp_act = with_absorbing(exp_obs, exp_act, expert_absorbing_count(expert), discrete=discrete)
        obs, act = with_absorbing(obs, act, policy_absorbing_count(batch), discrete=discrete)
    clip_params = None
    if config.shared_encoder and not config.clip_shared_encoder:
        clip_params = list(models.disc.net.parameters())
    disc_stats = train_discriminator(
        models.disc,
        models.disc_opt,
        (exp_obs, exp_act),
        (obs, act),
        config.disc_config,
        iteration=iteration,
        rng=rng,
        clip_params=clip_params,
    )
    check_finite("discriminator loss", disc_stats["loss"])
    if not config.absorbing:
        return disc_stats, discriminator_reward(models.disc, obs, act, config.reward_kind).reshape(t, n), {}
    # score the T*N steps and one absorbing sample (the last row) in one pass
    scored_obs, scored_act = with_absorbing(obs[: t * n], act[: t * n], 1, discrete=discrete)
    r = discriminator_reward(models.disc, scored_obs, scored_act, config.reward_kind)
    r_abs = float(r[-1])
    rewards = add_absorbing_bonus(r[:-1].reshape(t, n), batch, r_abs, config.gamma)
    extra = {
        "absorbing_expert": float(expert_absorbing_count(expert)),
        "absorbing_policy": float(policy_absorbing_count(batch)),
        "reward_absorbing": r_abs,
        "mean_step_reward": float(r[:-1].mean()),
    }
    return disc_stats, rewards, extra


def _airl_rewards(
    models: GAILModels, batch, expert: ExpertDataset, config: GAILConfig, rng: np.random.Generator
) -> tuple[dict, np.ndarray, dict]:
    """AIRL: train on ``(s, a, s')`` transitions; rewards ``f - log pi``."""
    exp_tr = expert_transitions(expert)
    if models.policy.discrete:
        exp_tr = dataclasses.replace(exp_tr, actions=exp_tr.actions.astype(np.int64))
    else:
        exp_tr = dataclasses.replace(exp_tr, actions=exp_tr.actions.astype(np.float32))
    pol_tr = policy_transitions(batch)
    disc_stats = train_airl(models.disc, models.disc_opt, models.policy, exp_tr, pol_tr, config.airl, rng=rng)
    check_finite("discriminator loss", disc_stats["loss"])
    r, f = airl_reward(models.disc, models.policy, pol_tr)
    return disc_stats, r.reshape(batch.num_steps, batch.num_envs), {"mean_f": float(f.mean())}


def _json_number(value):
    """Plain floats for the metrics table, with NaN (e.g. no episode ended) as None."""
    if isinstance(value, (bool, np.bool_)):
        return float(value)
    if isinstance(value, (int, float, np.floating, np.integer)):
        return None if not np.isfinite(value) else float(value)
    return value


def _state_digest(state: dict | None) -> str | None:
    """SHA-256 of a ``state_dict``'s names and values (None for None): a warm start
    belongs to a run's identity, so a checkpoint never resumes under another one."""
    if state is None:
        return None
    h = hashlib.sha256()
    for name, tensor in state.items():
        h.update(name.encode())
        h.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()


def prepared_expert(encoder: torch.nn.Module, expert: ExpertDataset) -> ExpertDataset:
    """``expert`` with prepared observations (once: prepared data pass through as they are)."""
    if expert.observations.dtype != np.uint8:
        return expert
    return dataclasses.replace(expert, observations=prepare_observations(encoder, expert.observations))


def _rollout_state(venv, state: RolloutState) -> dict:
    """The running episodes of a ``rollout="episodes"`` run, checkpoint-ready: the worlds
    (``MazeVectorEnv.state_dict``) and each episode's return and length so far."""
    return arrays_to_tensors(
        {"env": venv.unwrapped.state_dict(), "returns": state.episode_returns, "lengths": state.episode_lengths}
    )


def _restore_rollout(venv, saved: dict) -> RolloutState:
    """Put ``_rollout_state``'s worlds back into ``venv``; the state to go on from."""
    saved = tensors_to_arrays(saved)
    env = venv.unwrapped
    env.load_state_dict(saved["env"])
    return RolloutState(env.observe(), saved["returns"].astype(np.float64), saved["lengths"].astype(np.int64))


def _write_metrics(path: Path, rows: list[dict]) -> None:
    with atomic_write(path, "w") as f:
        for row in rows:
            f.write(json.dumps(row) + "\n")


def train_gail(
    config: GAILConfig,
    expert: ExpertDataset,
    run_dir: str | Path,
    *,
    seed: int,
    init_policy: dict | None = None,
    stop_after: int | None = None,
    progress: bool = True,
) -> tuple[GAILModels, list[dict]]:
    """Train, or resume, the run in ``run_dir``.

    Args:
        expert: demonstrations of ``config.game`` in the run's observation/action types.
        seed: the run's seed (networks and every iteration's random streams).
        init_policy: a policy ``state_dict`` to start from (e.g. BC's, Section 4.2).
        stop_after: stop (with a checkpoint) once this many iterations are done in total,
            as an interruption would; calling again resumes.

    A ``checkpoint.pt`` already in ``run_dir`` is resumed if it was written with the same
    config, seed, expert data and warm start; otherwise a ``CheckpointError`` says what
    differs.
    Returns the models and all iterations' metrics. Raises glibc's mmap threshold for the
    process first (``visgail.learn.allocator.reuse_freed_memory``: no page faults on each
    step's fresh activations; results unchanged).
    """
    check_expert(config, expert)
    reuse_freed_memory()
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    ckpt_path, metrics_path = run_dir / "checkpoint.pt", run_dir / "metrics.jsonl"
    venv = make_env(config)
    models = build_models(config, venv.single_observation_space.shape, seed=seed)
    identity = {"seed": seed, "expert": config_to_dict(expert.meta), "init_policy": _state_digest(init_policy)}
    rows: list[dict] = []
    start = 0
    state: RolloutState | None = None  # the running episodes, with config.rollout == "episodes"
    if ckpt_path.exists():
        ckpt = load_checkpoint(ckpt_path, expect_kind="gail")
        try:  # through the dataclass, so that fields added since the checkpoint take their defaults
            saved_config = config_to_dict(config_from_dict(GAILConfig, ckpt.config))
        except (TypeError, ValueError) as err:
            raise CheckpointError(
                f"{ckpt_path} holds a config this code cannot read ({err}): use a new run_dir"
            ) from err
        saved = {"config": saved_config, **{k: ckpt.state["identity"].get(k) for k in identity}}
        want = {"config": config_to_dict(config), **identity}
        if json.dumps(saved, sort_keys=True, default=str) != json.dumps(want, sort_keys=True, default=str):
            diff = [k for k in want if json.dumps(saved[k], default=str) != json.dumps(want[k], default=str)]
            raise CheckpointError(f"{ckpt_path} belongs to another run (its {diff} differ): use a new run_dir")
        models.load(ckpt.state["models"])
        rows = list(ckpt.state["metrics"])
        start = int(ckpt.state["iteration"])
        if config.rollout == "episodes":
            state = _restore_rollout(venv, ckpt.state["rollout"])
    elif init_policy is not None:
        models.policy.load_state_dict(init_policy)
    _write_metrics(metrics_path, rows)

    if config.encoder == "keypoints":
        expert = prepared_expert(models.policy.encoder, expert)
    if config.rollout == "episodes" and state is None:
        state = start_rollout(venv, iteration_seed(seed, 0, 2) % (2**31))

    def checkpoint(done: int) -> None:
        saved = {
            "iteration": done,
            "models": models.state(),
            "metrics": rows,
            "identity": identity,
            "rng": capture_rng(),
        }
        if state is not None:
            saved["rollout"] = _rollout_state(venv, state)
        save_checkpoint(ckpt_path, kind="gail", state=saved, config=config)

    end = config.iterations if stop_after is None else min(stop_after, config.iterations)
    bar = trange(
        start, end, desc=f"GAIL game {config.game}", disable=not progress, initial=start, total=config.iterations
    )
    try:
        for i in bar:
            if state is None:
                row = gail_iteration(models, venv, expert, config, iteration=i, seed=seed)
            else:
                row, state = gail_step(models, venv, state, expert, config, iteration=i, seed=seed)
            rows.append(row)
            with open(metrics_path, "a") as f:
                f.write(json.dumps(row) + "\n")
            bar.set_postfix(
                {k: "-" if row[k] is None else f"{row[k]:.2f}" for k in ("success_rate", "mean_length", "disc_acc")}
            )
            if (i + 1) % config.checkpoint_every == 0 or i + 1 == end:
                checkpoint(i + 1)
    finally:
        venv.close()
    if start >= end:
        checkpoint(start)
    return models, rows


def load_gail_policy(run_dir: str | Path) -> tuple[Policy, GAILConfig]:
    """The trained policy of the run in ``run_dir`` and its config."""
    ckpt = load_checkpoint(Path(run_dir) / "checkpoint.pt", expect_kind="gail")
    config = config_from_dict(GAILConfig, ckpt.config)
    venv = make_env(config, num_envs=1)
    policy = build_policy(config, venv.single_observation_space.shape)
    venv.close()
    # a shared encoder's weights are saved under the policy's own keys too
    policy.load_state_dict(ckpt.state["models"]["policy"])
    return policy, config
