"""Proximal Policy Optimization (Schulman et al. 2017), beside TRPO as a policy optimiser.

Beyond the paper, which trains its generator with TRPO (Section 3.3): HumanCompatibleAI/
imitation's GAIL and AIRL train theirs with stable-baselines3's PPO by default (ANCHORS),
and PPO's minibatch epochs take many small steps per batch where TRPO takes one, which
is what budgets of millions of env-steps need.

``ppo_step`` runs ``epochs`` shuffled passes over a flat batch of ``B`` samples in
minibatches of ``minibatch_size``; on each minibatch it takes one Adam step of the policy
on the clipped surrogate (eq. 7) with an entropy bonus,

    L_clip = mean_i min(rho_i A_i, clip(rho_i, 1 - eps, 1 + eps) A_i),
    rho_i = pi_theta(a_i|s_i) / pi_old(a_i|s_i),
    policy loss = -L_clip - entropy_coef * mean_i H(pi_theta(.|s_i)),

and one Adam step of the value net on ``(V(s) - R)^2`` (or, with ``value_clip``, the larger
of that and ``(V_old + clip(V - V_old, -c, c) - R)^2``, as in baselines' PPO2 and
stable-baselines3 ``clip_range_vf``). Advantages are normalised per minibatch (mean 0, std
1), as stable-baselines3 does. ``A`` and ``R`` come from ``visgail.learn.trpo.gae``, the
same estimates TRPO uses; ``visgail.learn.onpolicy`` runs either optimiser.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn
from torch.distributions import Categorical, Distribution, kl_divergence

from visgail.learn.natural_gradient import generator_device
from visgail.learn.trpo import check_finite


@dataclass(frozen=True)
class PPOConfig:
    """PPO settings. Defaults are stable-baselines3's ``PPO`` (the generator of
    HumanCompatibleAI/imitation's GAIL and AIRL, ANCHORS) unless marked otherwise."""

    gamma: float = 0.99
    """Discount (stable-baselines3 ``gamma``)."""
    lam: float = 0.95
    """GAE lambda (stable-baselines3 ``gae_lambda``)."""
    clip: float = 0.2
    """Clip range ``eps`` of the probability ratio (``clip_range``)."""
    epochs: int = 10
    """Passes over the batch per update (``n_epochs``)."""
    minibatch_size: int = 64
    """Samples per gradient step (``batch_size``)."""
    lr: float = 3e-4
    """Adam learning rate of the policy and the value net (``learning_rate``)."""
    entropy_coef: float = 0.0
    """Weight of the entropy bonus in the policy loss (``ent_coef``)."""
    value_clip: float | None = None
    """Clip of the value update around the rollout's values (``clip_range_vf``; None: off)."""
    max_grad_norm: float = 0.5
    """Gradient-norm clip of each network's step (``max_grad_norm``)."""
    target_kl: float | None = None
    """Stop the epochs early once the approximate KL passes this (``target_kl``; None: never)."""

    def __post_init__(self) -> None:
        for name in ("gamma", "lam"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"PPOConfig.{name} must lie in [0, 1], got {getattr(self, name)!r}")
        for name in ("clip", "lr", "max_grad_norm"):
            if not getattr(self, name) > 0:
                raise ValueError(f"PPOConfig.{name} must be positive, got {getattr(self, name)!r}")
        for name in ("epochs", "minibatch_size"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"PPOConfig.{name} must be a positive integer, got {value!r}")
        if self.entropy_coef < 0:
            raise ValueError(f"PPOConfig.entropy_coef must be >= 0, got {self.entropy_coef!r}")
        for name in ("value_clip", "target_kl"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"PPOConfig.{name} must be positive or None, got {value!r}")


def ppo_optimizer(module: nn.Module, config: PPOConfig) -> torch.optim.Optimizer:
    """Adam over ``module``'s trainable parameters at ``config.lr`` (eps 1e-5, as CleanRL
    and stable-baselines3's PPO use), as torch's fused kernel: the same update up to float
    rounding, 4x faster for these small nets than the per-tensor loop (0.17 against 0.73
    ms a step for the keypoint policy's 10 tensors, measured 2026-12-17)."""
    return torch.optim.Adam([p for p in module.parameters() if p.requires_grad], lr=config.lr, eps=1e-5, fused=True)


def clipped_surrogate(log_probs: torch.Tensor, old_log_probs: torch.Tensor, adv: torch.Tensor, clip: float):
    """``(L_clip, rho)``: the mean clipped surrogate (to maximise) and the ratios."""
    ratio = torch.exp(log_probs - old_log_probs)
    return torch.min(ratio * adv, ratio.clamp(1.0 - clip, 1.0 + clip) * adv).mean(), ratio


def value_loss(values: torch.Tensor, old_values: torch.Tensor, returns: torch.Tensor, clip: float | None):
    """Mean squared error to ``returns``; with ``clip``, the larger of the plain and the
    clipped error per sample (values may move at most ``clip`` from ``old_values``)."""
    plain = (values - returns) ** 2
    if clip is None:
        return plain.mean()
    clipped = (old_values + (values - old_values).clamp(-clip, clip) - returns) ** 2
    return torch.max(plain, clipped).mean()


def mean_kl(old: Distribution, new: Distribution) -> torch.Tensor:
    """Mean ``KL(old || new)``. For categoricals it is summed from the normalised logits:
    torch's ``kl_divergence`` returns inf where a probability of ``new`` underflows to 0
    (a logit gap above about 88 in float32), which a nearly deterministic policy reaches
    long before its log-probabilities stop being finite."""
    if isinstance(old, Categorical) and isinstance(new, Categorical):
        return (old.probs * (old.logits - new.logits)).sum(-1).mean()
    return kl_divergence(old, new).mean()


def _clip_and_step(optimizer: torch.optim.Optimizer, max_grad_norm: float) -> float:
    """Clip the gradient norm of ``optimizer``'s parameters, step; the norm before clipping."""
    params = [p for group in optimizer.param_groups for p in group["params"] if p.grad is not None]
    norm = float(nn.utils.clip_grad_norm_(params, max_grad_norm))
    optimizer.step()
    return norm


def _step(optimizer: torch.optim.Optimizer, loss: torch.Tensor, max_grad_norm: float) -> float:
    optimizer.zero_grad()
    loss.backward()
    return _clip_and_step(optimizer, max_grad_norm)


def _disjoint(a: nn.Module, b: nn.Module) -> bool:
    """Whether ``a`` and ``b`` share no parameter."""
    return not {id(p) for p in a.parameters()} & {id(p) for p in b.parameters()}


def ppo_step(
    policy: nn.Module,
    value_net: nn.Module,
    policy_optimizer: torch.optim.Optimizer,
    value_optimizer: torch.optim.Optimizer,
    obs: torch.Tensor,
    actions: torch.Tensor,
    old_log_probs: torch.Tensor,
    advantages: torch.Tensor,
    returns: torch.Tensor,
    old_values: torch.Tensor,
    config: PPOConfig,
    *,
    generator: torch.Generator | None = None,
) -> dict[str, float]:
    """One PPO update of ``policy`` and ``value_net`` in place (module docstring).

    Args:
        obs: ``(B, *obs_shape)``, or any batch both nets read that ``obs[idx]`` indexes
            (``update_from_batch`` passes keypoint encoders' ``ColourGroups``);
            actions: ``(B,)`` long or ``(B, act_dim)`` float.
        old_log_probs: ``(B,)`` ``log pi_old(a|s)`` of the policy that sampled the actions.
        advantages, returns, old_values: ``(B,)`` GAE estimates, their value targets and
            the value net's outputs they were computed with; advantages larger is better.
        generator: shuffles the minibatches.

    Returns ``policy_loss``, ``value_loss``, ``entropy``, ``approx_kl`` (the last epoch's
    mean of ``(rho - 1) - log rho``), ``clip_frac`` (share of ratios outside the clip
    range), ``grad_norm`` (the policy's, before clipping, averaged), ``epochs_run``;
    ``kl`` and ``entropy`` of the whole batch after the update (comparable with
    ``trpo_step``'s), and ``value_loss_before`` / ``value_loss_after`` over the whole batch.
    Raises ``FloatingPointError`` naming the first non-finite quantity.
    """
    n = obs.shape[0]
    for name, t in (("old_log_probs", old_log_probs), ("advantages", advantages), ("returns", returns)):
        if t.shape != (n,):
            raise ValueError(f"{name} must have shape ({n},), got {tuple(t.shape)}")
        check_finite(name, t)
    advantages, returns, old_values = advantages.float(), returns.float(), old_values.float()
    old_log_probs = old_log_probs.float()
    with torch.no_grad():
        old_dist = policy(obs)
    before = float(((old_values - returns) ** 2).mean())
    sums = {"policy_loss": 0.0, "value_loss": 0.0, "clip_frac": 0.0, "grad_norm": 0.0}
    steps, epochs_run, approx_kl = 0, 0, 0.0
    separate = _disjoint(policy, value_net)

    def minibatch_value_loss(mb_obs, idx: torch.Tensor) -> torch.Tensor:
        v_loss = value_loss(value_net(mb_obs), old_values[idx], returns[idx], config.value_clip)
        check_finite("value loss", v_loss)
        return v_loss

    for _ in range(config.epochs):
        perm = torch.randperm(n, generator=generator, device=generator_device(generator, obs)).to(obs.device)
        kls = []
        for start in range(0, n, config.minibatch_size):
            idx = perm[start : start + config.minibatch_size]
            adv = advantages[idx]
            if len(idx) > 1:
                adv = (adv - adv.mean()) / (adv.std() + 1e-8)
            mb_obs = obs[idx]  # indexed once for both nets
            dist = policy(mb_obs)
            log_probs = dist.log_prob(actions[idx])
            surrogate, ratio = clipped_surrogate(log_probs, old_log_probs[idx], adv, config.clip)
            entropy = dist.entropy().mean()
            loss = -surrogate - config.entropy_coef * entropy
            check_finite("policy loss", loss)
            if separate:  # one backward pass for both losses: the same gradients, half the passes
                v_loss = minibatch_value_loss(mb_obs, idx)
                policy_optimizer.zero_grad()
                value_optimizer.zero_grad()
                (loss + v_loss).backward()
                sums["grad_norm"] += _clip_and_step(policy_optimizer, config.max_grad_norm)
                _clip_and_step(value_optimizer, config.max_grad_norm)
            else:  # the value net reads parameters the policy step just moved
                sums["grad_norm"] += _step(policy_optimizer, loss, config.max_grad_norm)
                v_loss = minibatch_value_loss(mb_obs, idx)
                _step(value_optimizer, v_loss, config.max_grad_norm)
            with torch.no_grad():
                log_ratio = log_probs - old_log_probs[idx]
                kls.append(float(((log_ratio.exp() - 1) - log_ratio).mean()))
                sums["clip_frac"] += float(((ratio - 1).abs() > config.clip).float().mean())
            sums["policy_loss"] += float(loss.detach())
            sums["value_loss"] += float(v_loss.detach())
            steps += 1
        epochs_run += 1
        approx_kl = sum(kls) / len(kls)
        if config.target_kl is not None and approx_kl > config.target_kl:
            break
    stats = {k: v / steps for k, v in sums.items()}
    with torch.no_grad():
        dist = policy(obs)
        stats["kl"] = float(mean_kl(old_dist, dist))
        stats["entropy"] = float(dist.entropy().mean())
        stats["value_loss_after"] = float(((value_net(obs) - returns) ** 2).mean())
    stats |= {"approx_kl": approx_kl, "epochs_run": float(epochs_run), "value_loss_before": before}
    for name, value in stats.items():
        if not math.isfinite(value):
            raise FloatingPointError(f"{name} is not finite ({value})")
    return stats
