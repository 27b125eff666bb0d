"""Adversarial Inverse Reinforcement Learning (AIRL; Fu, Luo & Levine 2018, Section 5).

The discriminator scores transitions ``(s, a, s')`` and has the form

    D(s, a, s') = exp f(s, s') / (exp f(s, s') + pi(a | s)),
    f(s, s')    = g(s) + gamma * h(s') - h(s)       (h(s') := 0 after a terminal step)

with ``g`` a state-only reward approximator and ``h`` a shaping term. So its logit is
``f(s, s') - log pi(a | s)``; it is trained by binary cross-entropy, label 1 for expert
transitions and 0 for the policy's, with ``log pi`` the current policy's, held fixed
(no gradient into the policy). The policy's reward is

    r(s, a, s') = log D - log(1 - D) = f(s, s') - log pi(a | s),

the entropy-regularised reward of the paper's Eq. 4. Sign convention, as in
``visgail.learn.adversarial``: high ``f`` means expert-like.

Networks (``AIRLDiscriminator``): ``g`` and ``h`` are the paper's discriminator MLP
(FC(256) - LeakyReLU - FC(128) - LeakyReLU - FC(1)) on one encoder's representation, with
no action input. The encoder is the policy's when ``GAILConfig.shared_encoder`` (the
paper's Fig. 2: both losses train it; what we measure with) or a fresh ``ImageEncoder``
of its own otherwise. ``s`` and ``s'`` go through the encoder in one batch.

Expert transitions (``expert_transitions``): ``s'`` of row ``i`` is row ``i + 1`` of the
same trajectory; the last row of a trajectory that reached its goal is terminal; the
last row of a capped trajectory has no recorded ``s'`` and is left out. Policy
transitions (``policy_transitions``) come from a ``RolloutBatch``: ``s'`` from
``visgail.learn.rollout.transition_next_obs``, terminal = ``terminated`` (a truncated step
bootstraps ``h`` from its true last observation). Policy actions are the raw Gaussian
samples, whose ``log pi`` the policy actually had; expert actions are the recorded ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from visgail.env.datasets import ExpertDataset
from visgail.learn.adversarial import sample_indices
from visgail.learn.rollout import RolloutBatch, transition_next_obs


@dataclass(frozen=True)
class AIRLConfig:
    """AIRL's discriminator optimiser. The paper uses Adam; the rate and batch are
    ``GANConfig``'s (baselines/gail ``d_stepsize`` 3e-4; InfoGAIL's batch of 500)."""

    lr: float = 3e-4
    """Adam learning rate."""
    batch_size: int = 500
    """Expert and policy transitions per step, each."""
    steps: int = 10
    """Discriminator steps per GAIL iteration (as many as the WGAN critic's after its warm-up)."""

    def __post_init__(self) -> None:
        if not self.lr > 0:
            raise ValueError(f"AIRLConfig.lr must be positive, got {self.lr!r}")
        for name in ("batch_size", "steps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"AIRLConfig.{name} must be a positive integer, got {value!r}")


@dataclass(frozen=True)
class Transitions:
    """``M`` transitions ``(s, a, s', terminal)``."""

    obs: np.ndarray
    """``(M, *obs_shape)`` states ``s`` (uint8 for images)."""
    actions: np.ndarray
    """``(M, 2)`` float32 or ``(M,)`` int64 actions."""
    next_obs: np.ndarray
    """``(M, *obs_shape)`` next states ``s'`` (ignored where ``terminal``)."""
    terminal: np.ndarray
    """``(M,)`` bool: the step ended the episode in a terminal state (``h(s') = 0``)."""

    def __len__(self) -> int:
        return len(self.obs)


def _mlp(in_dim: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(in_dim, 256), nn.LeakyReLU(), nn.Linear(256, 128), nn.LeakyReLU(), nn.Linear(128, 1))


class AIRLDiscriminator(nn.Module):
    """``f(s, s') = g(s) + gamma h(s') (1 - terminal) - h(s)`` over one encoder."""

    def __init__(self, encoder: nn.Module, *, gamma: float) -> None:
        super().__init__()
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must lie in [0, 1], got {gamma!r}")
        self.encoder = encoder
        self.gamma = float(gamma)
        self.g = _mlp(encoder.out_dim)
        self.h = _mlp(encoder.out_dim)

    def terms(self, obs: torch.Tensor, next_obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(g(s), h(s), h(s'))``, each ``(B,)`` float32."""
        b = len(obs)
        z = self.encoder(torch.cat([obs, next_obs]))
        zs, zn = z[:b], z[b:]
        return self.g(zs).squeeze(-1).float(), self.h(zs).squeeze(-1).float(), self.h(zn).squeeze(-1).float()

    def f(self, obs: torch.Tensor, next_obs: torch.Tensor, terminal: torch.Tensor) -> torch.Tensor:
        """``(B,)`` ``f(s, s')``."""
        g, hs, hn = self.terms(obs, next_obs)
        return g + self.gamma * (~terminal.bool()).to(hn.dtype) * hn - hs

    def forward(
        self, obs: torch.Tensor, next_obs: torch.Tensor, terminal: torch.Tensor, log_pi: torch.Tensor
    ) -> torch.Tensor:
        """``(B,)`` logits ``f(s, s') - log pi(a | s)`` of ``D``."""
        return self.f(obs, next_obs, terminal) - log_pi.to(torch.float32)


def expert_transitions(expert: ExpertDataset) -> Transitions:
    """The expert's transitions (module docstring: successful ends are terminal, a
    capped trajectory's last row is dropped)."""
    starts = np.asarray(expert.episode_starts)
    n_rows = int(starts[-1])
    last = np.zeros(n_rows, dtype=bool)
    last[starts[1:] - 1] = True
    success_of_row = np.repeat(np.asarray(expert.successes, dtype=bool), np.diff(starts))
    keep = ~last | success_of_row
    rows = np.nonzero(keep)[0]
    nxt = np.where(last[rows], rows, np.minimum(rows + 1, n_rows - 1))  # terminal rows: s' unused
    return Transitions(expert.observations[rows], expert.actions[rows], expert.observations[nxt], last[rows])


def policy_transitions(batch: RolloutBatch) -> Transitions:
    """A rollout batch's ``T * N`` transitions, row-major ``(t, n)``, raw actions."""
    t, n = batch.num_steps, batch.num_envs
    flat = lambda x: x.reshape(t * n, *x.shape[2:])  # noqa: E731
    return Transitions(flat(batch.obs), flat(batch.actions), flat(transition_next_obs(batch)), flat(batch.terminated))


def _tensor(x: np.ndarray, idx: np.ndarray | None, device: torch.device) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(x if idx is None else x[idx])).to(device)


@torch.no_grad()
def policy_log_probs(policy: nn.Module, obs: np.ndarray, actions: np.ndarray, *, chunk: int = 1024) -> np.ndarray:
    """``(M,)`` float32 ``log pi(a | s)`` of the current ``policy``, in chunks."""
    dev = next(policy.parameters()).device
    out = [
        policy.log_prob(_tensor(obs[a : a + chunk], None, dev), _tensor(actions[a : a + chunk], None, dev))
        for a in range(0, len(obs), chunk)
    ]
    return torch.cat(out).float().cpu().numpy() if out else np.zeros(0, np.float32)


def airl_step(
    disc: AIRLDiscriminator,
    optimizer: torch.optim.Optimizer,
    policy_net: nn.Module,
    expert: Transitions,
    policy: Transitions,
    *,
    rng: np.random.Generator,
    batch_size: int = AIRLConfig.batch_size,
) -> dict[str, float]:
    """One BCE step on a minibatch of each set: loss ``0.5 (BCE(l_E, 1) + BCE(l_pi, 0))``
    with ``l = f - log pi`` and ``log pi`` the current ``policy_net``'s on the minibatch,
    without gradient. Returns, measured before the update: ``loss``, ``acc`` /
    ``acc_expert`` / ``acc_policy`` (logit > 0 means "expert"), the mean ``D`` and the
    mean ``f`` on each set."""
    dev = next(disc.parameters()).device
    ie, ip = sample_indices(len(expert), batch_size, rng), sample_indices(len(policy), batch_size, rng)
    b = len(ie)
    obs = torch.cat([_tensor(expert.obs, ie, dev), _tensor(policy.obs, ip, dev)])
    act = torch.cat([_tensor(expert.actions, ie, dev), _tensor(policy.actions, ip, dev)])
    nxt = torch.cat([_tensor(expert.next_obs, ie, dev), _tensor(policy.next_obs, ip, dev)])
    term = torch.cat([_tensor(expert.terminal, ie, dev), _tensor(policy.terminal, ip, dev)])
    with torch.no_grad():
        log_pi = policy_net.log_prob(obs, act)
    f = disc.f(obs, nxt, term)  # one encoder pass for both sets' s and s'
    logits = f - log_pi.to(f.dtype)
    le, lp = logits[:b], logits[b:]
    loss = 0.5 * (
        F.binary_cross_entropy_with_logits(le, torch.ones_like(le))
        + F.binary_cross_entropy_with_logits(lp, torch.zeros_like(lp))
    )
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    optimizer.step()
    acc_e, acc_p = (le > 0).float().mean().item(), (lp < 0).float().mean().item()
    return {
        "loss": loss.item(),
        "acc": 0.5 * (acc_e + acc_p),
        "acc_expert": acc_e,
        "acc_policy": acc_p,
        "d_expert": torch.sigmoid(le).mean().item(),
        "d_policy": torch.sigmoid(lp).mean().item(),
        "f_expert": f[:b].mean().item(),
        "f_policy": f[b:].mean().item(),
    }


def train_airl(
    disc: AIRLDiscriminator,
    optimizer: torch.optim.Optimizer,
    policy_net: nn.Module,
    expert: Transitions,
    policy: Transitions,
    config: AIRLConfig,
    *,
    rng: np.random.Generator,
) -> dict[str, float]:
    """``config.steps`` ``airl_step``s (``log pi`` from ``policy_net`` as it is at each
    step: with a shared encoder the steps move it a little). Returns the mean
    statistics and ``steps``."""
    history = [
        airl_step(disc, optimizer, policy_net, expert, policy, rng=rng, batch_size=config.batch_size)
        for _ in range(config.steps)
    ]
    stats = {k: float(np.mean([h[k] for h in history])) for k in history[0]}
    stats["steps"] = float(config.steps)
    return stats


@torch.no_grad()
def airl_reward(
    disc: AIRLDiscriminator, policy_net: nn.Module, trans: Transitions, *, chunk: int = 512
) -> tuple[np.ndarray, np.ndarray]:
    """``(reward, f)``, each ``(M,)`` float64: ``r = f(s, s') - log pi(a | s)`` with the
    current networks, and ``f`` alone."""
    dev = next(disc.parameters()).device
    logp = policy_log_probs(policy_net, trans.obs, trans.actions, chunk=chunk).astype(np.float64)
    fs = []
    for a in range(0, len(trans), chunk):
        idx = np.arange(a, min(a + chunk, len(trans)))
        fs.append(
            disc.f(_tensor(trans.obs, idx, dev), _tensor(trans.next_obs, idx, dev), _tensor(trans.terminal, idx, dev))
            .double()
            .cpu()
            .numpy()
        )
    f = np.concatenate(fs) if fs else np.zeros(0)
    return f - logp, f
