"""GAIL on gymnasium's CartPole-v1: the "properly-training" reference of the paper's Fig. 3(b, d).

The paper contrasts its image model's discriminator, which separates expert from policy
perfectly (Fig. 3(a, c)), with a healthy GAIL run on CartPole, whose discriminator
accuracy falls towards 0.5 while its loss rises, with spikes where the generator
suddenly improves (Fig. 3(b, d)). This module reproduces that reference:

- ``CartPoleExpert``: a scripted linear-feedback controller. It pushes right when
  ``w . (x, x_dot, theta, theta_dot) > 0`` with ``w = (1, 1.5, 18, 3)``, a PD law on the
  pole angle plus a weak cart-centring term (without it the cart drifts off the track
  before step 500). It balanced for the full 500 steps in all of 200 episodes we ran
  (reset seeds 0-199), also with 10% random actions; ``noise`` takes a uniformly random
  action with that probability, for variety in the demonstrations (as the paper's
  Gaussian noise does, Section 3.5).
- ``cartpole_demonstrations``: ``n_episodes`` expert episodes, concatenated into the two
  arrays ``gail_iteration`` reads (``observations``, ``actions``).
- ``cartpole_gail_config`` / ``build_cartpole_models`` / ``train_cartpole_gail``: the
  original GAN discriminator (Fig. 3(b, d) show the GAN accuracy falling to 0.5, the
  sign of a generator that matches the expert) on 4-D states, discrete actions, one
  ``visgail.learn.gail.gail_iteration`` per iteration on a ``SAME_STEP`` sync vector env.

Reward sign. CartPole pays for every step the pole stays up, so longer is better; the
non-negative ``-log(1 - D)`` (``"neg_log_1m_d"``, openai/imitation's choice for tasks
that do not end on success, ANCHORS) is the right sign. Its survival bonus alone already
favours balancing, so a rising return by itself does not show imitation; the sign of
imitation is the discriminator's accuracy falling to 0.5 after it had separated the two
sets well (``tests/test_cartpole.py`` checks both). ``expert_agreement`` is a further
measure, but a weak one here: TRPO on CartPole's own reward also ends up close to this
expert's switching rule (about 0.9 agreement, against 0.5 for a random policy).

Horizon. ``gail_iteration`` resets the envs at the start of every iteration (InfoGAIL
collects fresh paths), so ``n_steps`` must be at least CartPole's 500-step cap for whole
episodes to end inside an iteration and be counted in ``mean_return``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
from tqdm.auto import trange

from visgail.learn.adversarial import GANConfig, discriminator_optimizer
from visgail.learn.gail import GAILConfig, GAILModels, gail_iteration
from visgail.learn.nets import Discriminator, FlatEncoder, Policy, ValueNet
from visgail.learn.onpolicy import make_sync_vec, policy_optimizer_for, value_optimizer_for
from visgail.learn.trpo import TRPOConfig

ENV_ID = "CartPole-v1"
OBS_DIM = 4
"""CartPole's state: cart position, cart velocity, pole angle, pole angular velocity."""
N_ACTIONS = 2
"""Push left (0) or right (1)."""
MAX_RETURN = 500.0
"""CartPole-v1's episode cap, reward 1 a step: the best possible return."""
EXPERT_GAINS: tuple[float, float, float, float] = (1.0, 1.5, 18.0, 3.0)
"""``w`` of the expert's switching line ``w . s = 0`` (ours; see the module docstring)."""


class CartPoleExpert:
    """``obs (B, 4) -> (B,)`` int64 actions: 1 (right) where ``w . obs > 0``, else 0; with
    probability ``noise`` a uniformly random action instead, from a generator seeded by ``seed``."""

    def __init__(
        self, noise: float = 0.0, seed: int | list[int] | None = 0, gains: tuple[float, ...] = EXPERT_GAINS
    ) -> None:
        if not 0.0 <= noise <= 1.0:
            raise ValueError(f"noise must lie in [0, 1], got {noise!r}")
        if len(gains) != OBS_DIM:
            raise ValueError(f"gains must have {OBS_DIM} entries (x, x_dot, theta, theta_dot), got {len(gains)}")
        self.noise = float(noise)
        self.gains = np.asarray(gains, dtype=np.float64)
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64).reshape(-1, OBS_DIM)
        act = (obs @ self.gains > 0).astype(np.int64)
        if self.noise > 0:
            flip = self.rng.random(len(act)) < self.noise
            act[flip] = self.rng.integers(0, N_ACTIONS, size=int(flip.sum()))
        return act


@dataclass(frozen=True)
class CartPoleEpisodes:
    """``N`` CartPole episodes, ``T`` steps in all, concatenated in episode order. As
    demonstrations, ``observations`` and ``actions`` are what ``gail_iteration`` reads."""

    returns: np.ndarray
    """``(N,)`` float64 undiscounted return of each episode (CartPole: its length)."""
    observations: np.ndarray
    """``(T, 4)`` float32, the state each action was taken in."""
    actions: np.ndarray
    """``(T,)`` int64 actions taken."""
    episode_starts: np.ndarray
    """``(N + 1,)`` int64 offsets: episode ``i`` is rows ``episode_starts[i]:episode_starts[i + 1]``."""

    @property
    def n_episodes(self) -> int:
        return len(self.returns)


def run_episodes(policy: Callable[[np.ndarray], np.ndarray], n_episodes: int, *, seed: int) -> CartPoleEpisodes:
    """One episode of ``policy`` (``obs (B, 4) float32 -> (B,)`` int actions) in each of
    ``n_episodes`` CartPole-v1 envs, env ``i`` reset with ``seed + i``; the envs step side
    by side, the policy is called on the still-running ones only."""
    n = n_episodes
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n_episodes must be a positive integer, got {n!r}")
    envs = [gym.make(ENV_ID) for _ in range(n)]
    obs = np.stack([env.reset(seed=seed + i)[0] for i, env in enumerate(envs)]).astype(np.float32)
    active = np.ones(n, dtype=bool)
    returns = np.zeros(n, dtype=np.float64)
    rows: list[tuple[int, np.ndarray, int]] = []
    while active.any():
        index = np.nonzero(active)[0]
        act = np.asarray(policy(obs[index]), dtype=np.int64)
        for j, i in enumerate(index):
            rows.append((int(i), obs[i].copy(), int(act[j])))
            o, r, term, trunc, _ = envs[i].step(int(act[j]))
            obs[i] = o
            returns[i] += r
            active[i] = not (term or trunc)
    for env in envs:
        env.close()
    rows.sort(key=lambda r: r[0])  # stable: group by episode, keeping time order
    counts = np.bincount([r[0] for r in rows], minlength=n)
    return CartPoleEpisodes(
        returns=returns,
        observations=np.stack([r[1] for r in rows]).astype(np.float32),
        actions=np.array([r[2] for r in rows], dtype=np.int64),
        episode_starts=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
    )


def cartpole_demonstrations(n_episodes: int, seed: int, *, noise: float = 0.0) -> CartPoleEpisodes:
    """``n_episodes`` episodes of ``CartPoleExpert(noise)``; episode ``i`` starts from
    ``reset(seed=seed + i)`` and the action noise comes from a generator seeded by
    ``[seed, 1]``."""
    return run_episodes(CartPoleExpert(noise=noise, seed=[seed, 1]), n_episodes, seed=seed)


def expert_agreement(policy: Callable[[np.ndarray], np.ndarray], observations: np.ndarray) -> float:
    """Fraction of ``observations`` (``(T, 4)``) where ``policy`` picks the noise-free
    expert's action: about 0.5 for a random policy, 1 for a perfect imitator."""
    return float(np.mean(np.asarray(policy(observations)) == CartPoleExpert(noise=0.0)(observations)))


def cartpole_gail_config(**overrides) -> GAILConfig:
    """A ``GAILConfig`` for CartPole (``overrides`` replace any field).

    Used: ``discriminator="gan"`` (original GAIL, Fig. 3(b, d)), ``reward="neg_log_1m_d"``
    (module docstring), ``num_envs`` x ``n_steps`` = 4 x 500 (whole episodes, see the module
    docstring), ``trpo`` (gamma 0.99: CartPole's long horizon, as in the TRPO CartPole test;
    value lr 1e-3; Fisher products on the whole batch, cheap for these nets), ``gan`` (Adam
    lr 1e-3 and 5 steps an iteration, ours: ``GANConfig``'s 3e-4 and 1 step are sized for
    the 9216-feature image nets; openai/imitation uses 0.01 on low-dimensional states;
    with these the accuracy is back near 0.5 within 40 iterations) and ``iterations``
    (40). Unused here: the maze fields ``game``, ``obs_type``, ``action_type``,
    ``manyhot_layers``, ``max_steps``, ``goal_pos``, ``spawn_radius``, ``log_std_init``,
    ``learn_log_std``, ``shared_encoder`` / ``clip_shared_encoder`` (``FlatEncoder`` has no
    weights to share), ``wgan`` and ``checkpoint_every``; they keep their defaults.
    """
    base = dict(
        discriminator="gan",
        reward="neg_log_1m_d",
        shared_encoder=False,
        iterations=40,
        num_envs=4,
        n_steps=500,
        trpo=TRPOConfig(gamma=0.99, lam=0.97, value_lr=1e-3),
        gan=GANConfig(lr=1e-3, steps=5, batch_size=500, reward="neg_log_1m_d"),
    )
    return GAILConfig(**(base | overrides))


def build_cartpole_models(config: GAILConfig, seed: int) -> GAILModels:
    """Fresh CartPole networks initialised from ``seed``: the paper's FC heads (Section 3.2)
    on ``FlatEncoder(4)`` states, a 2-way categorical policy, a discriminator over
    [state, one-hot action], a value baseline; Adam for the value net, and the
    discriminator's optimizer for ``config.disc_config``."""
    torch.manual_seed(seed)
    policy = Policy(FlatEncoder(OBS_DIM), discrete=True, act_dim=N_ACTIONS)
    disc = Discriminator(FlatEncoder(OBS_DIM), discrete=True, act_dim=N_ACTIONS)
    value = ValueNet(FlatEncoder(OBS_DIM))
    value_opt = value_optimizer_for(value, config.optimizer_config)
    policy_opt = policy_optimizer_for(policy, config.optimizer_config)
    disc_opt = discriminator_optimizer(disc.parameters(), config.disc_config)
    return GAILModels(policy, value, disc, value_opt, disc_opt, policy_opt)


def train_cartpole_gail(
    config: GAILConfig, demos: CartPoleEpisodes, *, iterations: int | None = None, seed: int, progress: bool = True
) -> tuple[GAILModels, list[dict]]:
    """Run ``iterations`` (default ``config.iterations``) GAIL iterations on CartPole-v1.

    Each row is ``gail_iteration``'s: ``disc_acc`` / ``disc_acc_expert`` /
    ``disc_acc_policy`` / ``disc_loss`` (GAN: measured on the step's minibatch before the
    update, averaged over the iteration's steps), ``mean_return`` / ``mean_length`` /
    ``episodes`` of the episodes that ended (env rewards: the true CartPole score), the
    TRPO and value stats, and the phase timings ``rollout_s`` ... ``time_s``.
    """
    iterations = config.iterations if iterations is None else iterations
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise ValueError(f"iterations must be a positive integer, got {iterations!r}")
    if demos.observations.shape[1:] != (OBS_DIM,):
        raise ValueError(f"demos.observations must be (T, {OBS_DIM}), got {demos.observations.shape}")
    models = build_cartpole_models(config, seed)
    venv = make_sync_vec(ENV_ID, config.num_envs)
    rows: list[dict] = []
    try:
        bar = trange(iterations, desc="GAIL CartPole", disable=not progress)
        for i in bar:
            row = gail_iteration(models, venv, demos, config, iteration=i, seed=seed)
            rows.append(row)
            bar.set_postfix({k: "-" if row[k] is None else f"{row[k]:.2f}" for k in ("mean_return", "disc_acc")})
    finally:
        venv.close()
    return models, rows
