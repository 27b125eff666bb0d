"""Absorbing states for adversarial rewards in episodes that end (DAC, Kostrikov et al. 2019).

Why. An episode of our games ends when the agent reaches its goal. A per-step reward of
fixed sign then decides, on its own, whether the learner wants to get there: a reward
that is always positive (InfoGAIL's ``2 + 0.1 D``, ``-log(1 - D)``) pays for every step
survived, so ending the episode forfeits future pay; one that is always negative
(``log D``) pays for ending it. DAC removes that bias by treating the end of an episode
as a transition into an *absorbing state* ``s_abs`` that the agent never leaves, and
letting the discriminator learn the reward of being there.

What we do (DAC's Section 4.2, with its infinite tail summed in closed form):

- **Representation.** ``s_abs`` is stored as an all-zero observation (a black 53x53x3
  frame, or an all-zero many-hot grid; no real observation is all zero: every frame and
  grid shows the walls) with an all-zero action (continuous ``(0, 0)``; discrete action
  0). The discriminator sees it through ``AbsorbingFeatures``: an all-zero observation
  gets an all-zero *representation*, so its score comes from the discriminator's head
  alone and no gradient from it reaches the encoder. Why not let the black frame through
  the CNN: the encoder is shared with the policy and unclipped (``GAILConfig``
  defaults), the absorbing samples are trivially separable (the expert has one per
  trajectory, the policy few), and the linear WGAN loss then drives the encoder to make
  ``f(s_abs)`` grow without bound (we measured ``r(s_abs)`` 9 -> 95 in 25 iterations),
  which drags the policy's features along and wrecks it (success 90% -> 7%).
- **The critic does not train a shared, unclipped encoder** (``detach``). Even with
  ``s_abs`` off the CNN, the WGAN loss is ``(1 - a_pi) E_pi f - (1 - a_E) E_E f +
  (a_pi - a_E) f(s_abs)`` with ``a_E`` (about 1/3 with 2-step demos) and ``a_pi`` the
  absorbing fractions; when ``a_E > a_pi`` lowering ``f`` on *every* real frame pays, and
  an unclipped encoder can do that without bound (we measured critic scores -9 -> -234 in
  4 iterations, success 90% -> 6%): it is the Lipschitz bound that weight clipping is
  there to enforce. So with ``absorbing=True``, a shared encoder that is not clipped
  (``GAILConfig`` defaults) is trained by the TRPO loss only; the critic's clipped head
  still learns. This departs from the paper's Fig. 2 (both losses train the encoder).
- **Expert data.** One absorbing sample ``(s_abs, 0)`` per trajectory that ended by
  reaching its goal (``ExpertDataset.successes``); capped trajectories get none, their
  episode was cut by time, not ended.
- **Policy batch.** One absorbing sample per episode of the rollout that ended
  ``terminated`` (in our games: reached the goal; ``RolloutBatch.episode_terminated``;
  truncated episodes bootstrap as before and get none).
- **Return.** The step that ends an episode ``terminated`` gets
  ``r_t + gamma / (1 - gamma) * r(s_abs)``: ``sum_{k >= 1} gamma^k r(s_abs)``, the
  discounted value of staying in ``s_abs`` forever. GAE does not bootstrap past a
  terminated step, so nothing else changes. Sign: if the discriminator finds ``s_abs``
  expert-like (the expert always ends there, the policy rarely does), ``r(s_abs)`` is
  high and reaching the goal pays; with InfoGAIL's ``2 + 0.1 D`` the bonus is about
  ``gamma / (1 - gamma) * 2``, what the lost survival pay would have been, so the +2 no
  longer penalises success.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from visgail.env.datasets import ExpertDataset
from visgail.learn.rollout import RolloutBatch


class AbsorbingFeatures(nn.Module):
    """``encoder`` with the absorbing state mapped to the zero representation: rows of
    ``obs`` that are all zero get ``(out_dim,)`` zeros (and pass no gradient to
    ``encoder``); other rows get ``encoder(obs)`` (detached if ``detach``).
    ``(B, *obs_shape) -> (B, out_dim)``."""

    def __init__(self, encoder: nn.Module, *, detach: bool = False) -> None:
        super().__init__()
        self.encoder = encoder
        self.out_dim = encoder.out_dim
        self.detach = bool(detach)
        # detach: no gradient from the discriminator's loss into ``encoder`` at all (module docstring)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        real = obs.reshape(len(obs), -1).ne(0).any(1)
        z = self.encoder(obs)
        if self.detach:
            z = z.detach()
        return z * real.unsqueeze(1).to(z.dtype)


def absorbing_observations(k: int, obs_shape: tuple[int, ...], dtype: np.dtype = np.uint8) -> np.ndarray:
    """``(k, *obs_shape)`` all-zero observations: ``k`` copies of ``s_abs``."""
    return np.zeros((k, *obs_shape), dtype=dtype)


def absorbing_actions(k: int, discrete: bool, act_dim: int = 2) -> np.ndarray:
    """``(k,)`` int64 zeros (discrete) or ``(k, act_dim)`` float32 zeros: the absorbing action."""
    return np.zeros(k, dtype=np.int64) if discrete else np.zeros((k, act_dim), dtype=np.float32)


def with_absorbing(obs: np.ndarray, actions: np.ndarray, k: int, *, discrete: bool) -> tuple[np.ndarray, np.ndarray]:
    """``(obs, actions)`` with ``k`` absorbing samples appended at the end (a copy)."""
    if k < 0:
        raise ValueError(f"k must be >= 0, got {k!r}")
    act_dim = 1 if discrete else int(actions.shape[-1])
    return (
        np.concatenate([obs, absorbing_observations(k, obs.shape[1:], obs.dtype)]),
        np.concatenate([actions, absorbing_actions(k, discrete, act_dim).astype(actions.dtype)]),
    )


def expert_absorbing_count(expert: ExpertDataset) -> int:
    """Absorbing samples the expert data gets: one per trajectory that reached its goal."""
    return int(np.asarray(expert.successes, dtype=bool).sum())


def terminal_ends(batch: RolloutBatch) -> np.ndarray:
    """``(K,)`` bool over the batch's ended episodes: which ended ``terminated`` (in our
    games, by reaching the goal) and so enter the absorbing state."""
    return np.asarray(batch.episode_terminated, dtype=bool)


def policy_absorbing_count(batch: RolloutBatch) -> int:
    """Absorbing samples a rollout batch gets: one per episode that ended ``terminated``."""
    return int(terminal_ends(batch).sum())


def absorbing_value(r_absorbing: float, gamma: float) -> float:
    """``gamma / (1 - gamma) * r_absorbing``: the discounted return of staying in
    ``s_abs`` forever, seen from the step that entered it."""
    if not 0.0 <= gamma < 1.0:
        raise ValueError(f"gamma must lie in [0, 1) for an absorbing tail to be finite, got {gamma!r}")
    return gamma / (1.0 - gamma) * float(r_absorbing)


def add_absorbing_bonus(rewards: np.ndarray, batch: RolloutBatch, r_absorbing: float, gamma: float) -> np.ndarray:
    """``(T, N)`` rewards plus ``absorbing_value(r_absorbing, gamma)`` at each step that
    ended an episode ``terminated`` (a copy; other steps unchanged)."""
    out = np.array(rewards, dtype=np.float64, copy=True)
    if out.shape != batch.rewards.shape:
        raise ValueError(f"rewards must have the batch's shape {batch.rewards.shape}, got {out.shape}")
    idx = batch.final_index[terminal_ends(batch)]
    # an env ends at most one episode per step, so (t, n) pairs are distinct
    out[idx[:, 0], idx[:, 1]] += absorbing_value(r_absorbing, gamma)
    return out
