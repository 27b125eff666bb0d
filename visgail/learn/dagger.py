"""DAgger (Ross, Gordon and Bagnell 2011): beyond the paper (issue 5).

Behavioural Cloning only ever sees the expert's states; once the learner drifts off them
it acts on states nobody labelled. DAgger runs the learner, asks the expert what it
would have done in every state the learner visited, adds those labels to the data and
retrains. Round ``r = 1 .. rounds``:

1. roll out the *mixture* policy in ``num_envs`` fresh layouts for ``n_steps`` steps
   each: in every world and every step, the executed action is the expert's with
   probability ``beta_r`` and the learner's (sampled) otherwise (imitation's
   ``InteractiveTrajectoryCollector`` draws one coin per step for the whole batch; we
   draw one per world, which gives the same expected mix with less variance);
2. label every visited state with the scripted expert
   (``visgail.env.expert.heading_actions`` on the env's ``World``, via ``find_world``),
   noiseless by default (``label_noise_std``): ``num_envs * n_steps`` labels per round;
3. aggregate: the new states join all earlier data (the demonstrations included);
4. retrain with ``visgail.learn.bc.train_bc`` on the aggregate, starting from the current
   weights (imitation's ``SimpleDAggerTrainer`` keeps training one policy too).

Beta schedule (imitation's ``ExponentialBetaSchedule``): ``beta_r = beta0 *
beta_decay ** (r - 1)``; round 0 is the BC policy the caller passes in (trained on the
demonstrations), so unlike imitation's schedule no round is pure expert.

Worlds auto-reset in the same step, so one world's ``n_steps`` may span several
episodes: every episode piece becomes one "trajectory" of the aggregate (``train_bc``
splits training and validation data by trajectory).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import gymnasium as gym
import numpy as np
import torch
from tqdm.auto import tqdm

from visgail.env.datasets import ExpertDataset
from visgail.env.expert import find_world, heading_actions
from visgail.env.games import Cell
from visgail.env.registry import GAMES
from visgail.learn.bc import BCConfig, train_bc
from visgail.learn.evaluate import EVAL_SEED, evaluate, torch_policy

ROLLOUT_SEED: int = 500_000
"""Round ``r`` of run ``seed`` resets its worlds with ``ROLLOUT_SEED + 10_000 * seed +
num_envs * r``: away from the datasets' small seeds and from ``EVAL_SEED``."""


@dataclass(frozen=True)
class DAggerConfig:
    """DAgger settings (ours: the paper has no DAgger)."""

    rounds: int = 4
    """Rounds of roll out - label - aggregate - retrain after the initial policy."""
    num_envs: int = 50
    """Layouts rolled out side by side per round."""
    n_steps: int = 20
    """Steps per layout per round; labels per round = ``num_envs * n_steps``."""
    beta0: float = 0.5
    """Probability of executing the expert's action in round 1."""
    beta_decay: float = 0.5
    """``beta_r = beta0 * beta_decay ** (r - 1)``."""
    label_noise_std: float = 0.0
    """Noise of the expert's labels (0: its clean heading action)."""
    learner_deterministic: bool = False
    """Whether the learner acts with its mode in the rollouts (default: sampled, as trained)."""
    bc: BCConfig = field(default_factory=lambda: BCConfig(epochs=10, batch_size=128, lr=1e-3, lr_decay=1.0))
    """Retraining on the aggregate after each round (warm start from the current weights)."""
    eval_layouts: int = 100
    """Layouts of the per-round evaluation (0: no evaluation, NaN in the history)."""
    eval_deterministic: bool = False
    """Whether the per-round evaluation uses the policy's mode."""

    def beta(self, round_: int) -> float:
        """Expert probability in round ``round_`` (1-based)."""
        return float(self.beta0 * self.beta_decay ** (round_ - 1))


@dataclass(frozen=True)
class DAggerResult:
    """What ``train_dagger`` did; the policy now holds the final round's weights."""

    history: list[dict[str, float]] = field(repr=False)
    """One dict per round (round 0: the initial policy): ``round``, ``beta``, ``n_labels``
    (expert labels added this round), ``n_labels_total``, ``n_frames`` (aggregate size),
    ``eval_mean``, ``eval_success``, ``cpu_s`` (process CPU seconds so far)."""
    dataset: ExpertDataset = field(repr=False)
    """The aggregate: the demonstrations then every round's labelled states."""
    n_labels: int
    """Expert labels DAgger added (beyond the demonstrations)."""


def _check(config: DAggerConfig) -> None:
    for name in ("rounds", "num_envs", "n_steps"):
        v = getattr(config, name)
        if isinstance(v, bool) or not isinstance(v, int) or v < (0 if name == "rounds" else 1):
            raise ValueError(f"DAggerConfig.{name} must be an integer >= {0 if name == 'rounds' else 1}, got {v!r}")
    if not (0.0 <= config.beta0 <= 1.0 and 0.0 <= config.beta_decay <= 1.0):
        raise ValueError(
            f"DAggerConfig.beta0 and beta_decay must lie in [0, 1], got {config.beta0!r}, {config.beta_decay!r}"
        )
    if config.label_noise_std < 0 or config.eval_layouts < 0:
        raise ValueError("DAggerConfig.label_noise_std and eval_layouts must be >= 0")


def concat_datasets(a: ExpertDataset, b: ExpertDataset) -> ExpertDataset:
    """``a``'s trajectories then ``b``'s (``a``'s meta, with the new trajectory count)."""
    if a.observations.shape[1:] != b.observations.shape[1:] or a.actions.shape[1:] != b.actions.shape[1:]:
        raise ValueError("datasets disagree in observation or action shape")
    return ExpertDataset(
        observations=np.concatenate([a.observations, b.observations]),
        actions=np.concatenate([a.actions, b.actions.astype(a.actions.dtype)]),
        positions=np.concatenate([a.positions, b.positions]),
        episode_starts=np.concatenate([a.episode_starts, b.episode_starts[1:] + a.episode_starts[-1]]),
        successes=np.concatenate([a.successes, b.successes]),
        missions=a.missions + b.missions,
        meta=replace(a.meta, n_trajectories=a.n_trajectories + b.n_trajectories),
    )


def collect_labelled(
    policy: torch.nn.Module,
    template: ExpertDataset,
    *,
    game: int,
    obs_type: str,
    action_type: str,
    num_envs: int,
    n_steps: int,
    beta: float,
    seed: int,
    rng: np.random.Generator,
    label_noise_std: float = 0.0,
    deterministic: bool = False,
    goal_pos: Cell | None = None,
    spawn_radius: float | None = None,
) -> ExpertDataset:
    """Run the beta-mixture for ``n_steps`` in ``num_envs`` worlds (reset with ``seed``)
    and return every visited state with the expert's label: ``num_envs * n_steps`` rows,
    one trajectory per episode piece; ``template`` gives the meta."""
    env = gym.make_vec(
        GAMES[game],
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        obs_type=obs_type,
        action_type=action_type,
        goal_pos=goal_pos,
        spawn_radius=spawn_radius,
    )
    world = find_world(env)
    learner = torch_policy(policy, deterministic=deterministic, seed=int(rng.integers(2**31)))
    obs, info = env.reset(seed=seed)
    rows_obs, rows_act, rows_pos, rows_piece, rows_world = [], [], [], [], []
    piece = np.zeros(num_envs, np.int64)  # episode piece index per world
    piece_ends: list[tuple[int, int, bool]] = []  # (world, piece, success)
    missions = {(i, 0): str(m) for i, m in enumerate(info["mission"])}
    for _ in range(n_steps):
        labels = heading_actions(world, rng, label_noise_std)
        acted = learner(obs)
        use_expert = rng.random(num_envs) < beta
        actions = np.where(use_expert[:, None] if acted.ndim == 2 else use_expert, labels, acted)
        rows_obs.append(obs), rows_act.append(labels), rows_pos.append(world.agent.astype(np.float32))
        rows_piece.append(piece.copy()), rows_world.append(np.arange(num_envs))
        obs, _, terminated, truncated, info = env.step(actions)
        for i in np.nonzero(terminated | truncated)[0]:
            piece_ends.append((int(i), int(piece[i]), bool(terminated[i])))
            piece[i] += 1
            missions[(int(i), int(piece[i]))] = str(info["mission"][i])
    env.close()
    world_id, piece_id = np.concatenate(rows_world), np.concatenate(rows_piece)
    order = np.lexsort((np.repeat(np.arange(n_steps), num_envs), piece_id, world_id))  # by world, piece, time
    keys = np.stack([world_id[order], piece_id[order]], axis=1)
    new = np.ones(len(keys), bool)
    new[1:] = (keys[1:] != keys[:-1]).any(1)
    starts = np.concatenate([np.nonzero(new)[0], [len(keys)]]).astype(np.int64)
    ended = {(w, p): s for w, p, s in piece_ends}
    pieces = [tuple(int(v) for v in keys[s]) for s in starts[:-1]]
    return ExpertDataset(
        observations=np.concatenate(rows_obs)[order],
        actions=np.concatenate(rows_act)[order],
        positions=np.concatenate(rows_pos)[order],
        episode_starts=starts,
        successes=np.array([ended.get(k, False) for k in pieces], bool),
        missions=tuple(missions[k] for k in pieces),
        meta=replace(template.meta, n_trajectories=len(pieces)),
    )


def train_dagger(
    policy: torch.nn.Module,
    dataset: ExpertDataset,
    config: DAggerConfig = DAggerConfig(),
    *,
    game: int,
    obs_type: str,
    action_type: str,
    seed: int,
    goal_pos: Cell | None = None,
    spawn_radius: float | None = None,
    augment: Callable[[ExpertDataset], ExpertDataset] | None = None,
    progress: bool = True,
) -> DAggerResult:
    """DAgger rounds from ``policy`` (already trained on ``dataset``, e.g. by
    ``train_bc``); rollouts and evaluations use ``goal_pos`` / ``spawn_radius``.
    ``augment`` (e.g. ``visgail.learn.augment.dihedral_augment``) maps each round's labelled
    states to the rows that join the aggregate; ``n_labels`` counts the expert's labels
    before it. Deterministic given ``seed`` and the policy's weights."""
    _check(config)
    rng = np.random.default_rng([seed, 5])
    t0 = time.process_time()
    data, history, total = dataset, [], 0

    def log(round_: int, beta: float, n_new: int) -> None:
        if config.eval_layouts:
            res = evaluate(
                torch_policy(policy, deterministic=config.eval_deterministic, seed=seed),
                game,
                config.eval_layouts,
                obs_type=obs_type,
                action_type=action_type,
                seed=EVAL_SEED + seed,
                goal_pos=goal_pos,
                spawn_radius=spawn_radius,
            )
            mean, success = res.mean, res.success_rate
        else:
            mean = success = float("nan")
        history.append(
            {
                "round": round_,
                "beta": beta,
                "n_labels": n_new,
                "n_labels_total": total,
                "n_frames": len(data.actions),
                "eval_mean": mean,
                "eval_success": success,
                "cpu_s": time.process_time() - t0,
            }
        )

    log(0, 1.0, 0)
    for r in tqdm(range(1, config.rounds + 1), desc="DAgger", unit="round", disable=not progress):
        beta = config.beta(r)
        new = collect_labelled(
            policy,
            dataset,
            game=game,
            obs_type=obs_type,
            action_type=action_type,
            num_envs=config.num_envs,
            n_steps=config.n_steps,
            beta=beta,
            seed=ROLLOUT_SEED + 10_000 * seed + config.num_envs * r,
            rng=rng,
            label_noise_std=config.label_noise_std,
            deterministic=config.learner_deterministic,
            goal_pos=goal_pos,
            spawn_radius=spawn_radius,
        )
        data = concat_datasets(data, augment(new) if augment is not None else new)
        total += len(new.actions)
        train_bc(policy, data, config.bc, seed=seed + 1000 * r, progress=False)
        log(r, beta, len(new.actions))
    return DAggerResult(history, data, total)
