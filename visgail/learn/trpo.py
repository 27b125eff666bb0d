"""Trust Region Policy Optimization (Schulman et al. 2015) with GAE (Schulman et al. 2016).

The paper trains its generator with InfoGAIL's TRPO (Section 3.3); these are the pieces,
as small functions; ``visgail.learn.onpolicy`` runs them in a short loop,

    rollout -> rewards -> values -> ``gae`` -> ``trpo_step`` -> ``value_step``

on env rewards, and GAIL on a discriminator's. One TRPO step maximises the surrogate
``L(theta) = mean_i[pi_theta(a_i|s_i) / pi_old(a_i|s_i) * A_i]`` (``pi_old`` sampled the
actions) subject to ``mean_i KL(pi_k(.|s_i) || pi_theta(.|s_i)) <= max_kl``, where
``pi_k`` is the policy at the start of the step: the natural gradient ``s = F^-1 g``
(``g = grad L``, ``F`` the Fisher matrix, i.e. the Hessian of the mean KL, applied by
``fisher_vector_product`` and inverted by ``conjugate_gradient``, both in
``visgail.learn.natural_gradient``), scaled to the KL boundary ``sqrt(2 max_kl / s'Fs) s``,
then shrunk by ``line_search`` until the surrogate improves enough and the KL holds.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn
from torch.distributions import Categorical, Distribution, Independent, Normal, kl_divergence

from visgail.learn.natural_gradient import (
    conjugate_gradient,
    flat_grad,
    generator_device,
    get_flat_params,
    make_fvp,
    set_flat_params,
    trainable,
)
from visgail.learn.precision import full_precision

ADVANTAGE_NORMS = ("std", "mean_std", "none")


@dataclass(frozen=True)
class TRPOConfig:
    """TRPO and baseline settings. Defaults are the InfoGAIL code's (``wgail_info_0``
    ``models.py``/``utils.py``, see ANCHORS) where it has one, else as cited."""

    gamma: float = 0.95
    """Discount (InfoGAIL ``--gamma``)."""
    lam: float = 0.97
    """GAE lambda (InfoGAIL ``--lam``)."""
    max_kl: float = 0.01
    """Trust-region radius on the mean KL (InfoGAIL ``--max_kl``)."""
    cg_damping: float = 0.1
    """``F + damping * I`` in the Fisher-vector product (InfoGAIL ``--cg_damping``)."""
    cg_iters: int = 10
    """Conjugate-gradient iterations (InfoGAIL ``utils.conjugate_gradient``)."""
    cg_residual_tol: float = 1e-10
    """CG stops once ``r'r`` falls below this (InfoGAIL ``utils.conjugate_gradient``)."""
    fvp_subsample: float = 1.0
    """Fraction of the batch the Fisher products use: InfoGAIL the whole batch; openai/imitation 0.1."""
    line_search_steps: int = 10
    """Backtracking tries (InfoGAIL ``utils.linesearch``: 10)."""
    line_search_shrink: float = 0.5
    """Step fraction multiplier per try (InfoGAIL: 0.5)."""
    line_search_accept: float = 0.1
    """Least actual / expected improvement accepted (InfoGAIL: 0.1)."""
    kl_tolerance: float = 1.5
    """Reject steps with KL > ``kl_tolerance * max_kl`` (baselines trpo_mpi 1.5; inf = InfoGAIL, no check)."""
    advantage_norm: str = "std"
    """"std": A / std(A) (InfoGAIL: mean subtraction commented out), "mean_std", or "none"."""
    value_lr: float = 1e-4
    """Adam learning rate of the value baseline (InfoGAIL ``--lr_baseline``)."""
    value_epochs: int = 5
    """Passes over the batch per value fit (baselines trpo_mpi ``vf_iters``)."""
    value_batch_size: int = 64
    """Minibatch of the value fit (baselines trpo_mpi)."""

    def __post_init__(self) -> None:
        if self.advantage_norm not in ADVANTAGE_NORMS:
            raise ValueError(f"advantage_norm must be one of {ADVANTAGE_NORMS}, got {self.advantage_norm!r}")
        if not 0.0 < self.fvp_subsample <= 1.0:
            raise ValueError(f"fvp_subsample must lie in (0, 1], got {self.fvp_subsample!r}")
        for name in ("max_kl", "value_lr", "kl_tolerance"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        for name in ("cg_iters", "line_search_steps", "value_epochs", "value_batch_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be a positive integer, got {getattr(self, name)!r}")


def check_finite(name: str, value: float | torch.Tensor | np.ndarray) -> None:
    """Raise ``FloatingPointError`` naming ``name`` if ``value`` holds NaN or Inf."""
    arr = value.detach().cpu().numpy() if isinstance(value, torch.Tensor) else np.asarray(value)
    if not np.isfinite(arr).all():
        raise FloatingPointError(f"{name} is not finite ({arr if arr.size == 1 else 'NaN/Inf present'})")


def gae(
    rewards: np.ndarray,
    values: np.ndarray,
    next_values: np.ndarray,
    terminated: np.ndarray,
    truncated: np.ndarray,
    gamma: float,
    lam: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Generalized advantage estimates over ``(T, N)`` arrays (Schulman et al. 2016, eq. 16).

    ``next_values[t]`` is ``V`` of the state that followed step ``t``: the true last
    observation of the episode where step ``t`` ended one (``RolloutBatch.final_obs``),
    else ``s_{t+1}``. With ``done_t = terminated_t or truncated_t``::

        delta_t = r_t + gamma * (1 - terminated_t) * next_values_t - values_t
        A_t     = delta_t + gamma * lam * (1 - done_t) * A_{t+1},   A_T = 0
        R_t     = A_t + values_t                                     (the value target)

    so nothing is bootstrapped past a terminal state, a truncated episode bootstraps from
    its final observation, and the last step of the batch from the next observation.
    Returns float32 ``(advantages, returns)``.
    """
    r = np.asarray(rewards, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    nv = np.asarray(next_values, dtype=np.float64)
    term = np.asarray(terminated, dtype=bool)
    done = term | np.asarray(truncated, dtype=bool)
    if not (r.shape == v.shape == nv.shape == term.shape == done.shape) or r.ndim != 2:
        raise ValueError(f"gae needs equal (T, N) shapes, got {r.shape}, {v.shape}, {nv.shape}, {term.shape}")
    delta = r + gamma * (~term) * nv - v
    adv = np.zeros_like(r)
    running = np.zeros(r.shape[1])
    for t in reversed(range(r.shape[0])):
        running = delta[t] + gamma * lam * (~done[t]) * running
        adv[t] = running
    return adv.astype(np.float32), (adv + v).astype(np.float32)


@dataclass(frozen=True)
class LineSearchResult:
    """Outcome of ``line_search``."""

    params: torch.Tensor
    """Accepted parameters, or the starting ones if no try was accepted."""
    accepted: bool
    """Whether a try was accepted."""
    step_fraction: float
    """Fraction of the full step taken (0 if none)."""
    tries: int
    """Evaluations made."""


def line_search(
    evaluate: Callable[[torch.Tensor], tuple[float, float]],
    x0: torch.Tensor,
    full_step: torch.Tensor,
    expected_improve: float,
    *,
    max_kl: float,
    kl_tolerance: float = 1.5,
    steps: int = 10,
    shrink: float = 0.5,
    accept_ratio: float = 0.1,
    f0: float | None = None,
) -> LineSearchResult:
    """Backtracking line search that *maximises* a surrogate under a KL bound.

    ``evaluate(x)`` returns ``(surrogate, kl)`` at parameters ``x``; ``expected_improve``
    is the first-order gain ``g . full_step`` of the full step. Tries ``x0 + f * full_step``
    for ``f = shrink^j``, ``j < steps``, and accepts the first with ``actual > 0``,
    ``actual / (f * expected_improve) > accept_ratio`` (InfoGAIL ``utils.linesearch``) and
    ``kl <= kl_tolerance * max_kl`` (baselines ``trpo_mpi``; spinningup uses 1.0).
    ``f0``: the surrogate at ``x0`` if the caller has it (else ``evaluate(x0)`` gives it);
    ``tries`` counts that evaluation either way.
    """
    if f0 is None:
        f0, _ = evaluate(x0)
    frac = 1.0
    for j in range(steps):
        x = x0 + frac * full_step
        f, kl = evaluate(x)
        actual = f - f0
        if actual > 0 and actual / (frac * expected_improve) > accept_ratio and kl <= kl_tolerance * max_kl:
            return LineSearchResult(x, True, frac, j + 2)
        frac *= shrink
    return LineSearchResult(x0, False, 0.0, steps + 1)


def normalise_advantages(adv: torch.Tensor, mode: str) -> torch.Tensor:
    """``"std"``: ``A / (std + 1e-8)``; ``"mean_std"``: also minus the mean; ``"none"``."""
    if mode == "std":
        return adv / (adv.std() + 1e-8)
    if mode == "mean_std":
        return (adv - adv.mean()) / (adv.std() + 1e-8)
    if mode == "none":
        return adv
    raise ValueError(f"advantage_norm must be one of {ADVANTAGE_NORMS}, got {mode!r}")


def _detached(dist: Distribution) -> Distribution | None:
    """``dist`` with its parameters detached (a categorical or a diagonal Gaussian),
    or None for other distributions."""
    if isinstance(dist, Categorical):
        return Categorical(logits=dist.logits.detach())
    if isinstance(dist, Independent) and isinstance(dist.base_dist, Normal):
        base = dist.base_dist
        return Independent(Normal(base.loc.detach(), base.scale.detach()), dist.reinterpreted_batch_ndims)
    return None


def trpo_step(
    policy: nn.Module,
    obs: torch.Tensor,
    actions: torch.Tensor,
    advantages: torch.Tensor,
    old_log_probs: torch.Tensor | None,
    config: TRPOConfig,
    *,
    generator: torch.Generator | None = None,
) -> dict[str, float]:
    """One TRPO update of ``policy`` in place, on a flat batch of ``B`` samples.

    Args:
        obs: ``(B, *obs_shape)``; actions: ``(B,)`` long or ``(B, act_dim)`` float.
        advantages: ``(B,)``, larger is better; normalised per ``config.advantage_norm``.
        old_log_probs: ``(B,)`` log-probabilities under the policy that sampled the
            actions (the ratio's denominator), or None to use the current policy's
            (InfoGAIL recomputes them). The KL bound is always measured from the
            parameters at the start of this step.
        generator: draws the Fisher subsample.

    Under bfloat16 autocast (``visgail.learn.precision``) only the policy gradient's
    forward and backward run in bfloat16; the Fisher products, CG, line search and KL run
    in float32.

    Returns ``surrogate_before``/``after``, ``kl`` and ``entropy`` (after the step),
    ``accepted``, ``step_fraction``, ``grad_norm``, ``expected_improve``. Raises
    ``FloatingPointError`` naming the first non-finite quantity.
    """
    check_finite("advantages", advantages)
    params = trainable(policy)
    theta0 = get_flat_params(params)
    dist0 = policy(obs)  # pi_k, with the graph for the policy gradient
    old = _detached(dist0)
    if old is None:
        with torch.no_grad():
            old = policy(obs)
    logp = dist0.log_prob(actions)
    logp0 = logp.detach() if old_log_probs is None else old_log_probs.to(theta0.dtype)
    adv = normalise_advantages(advantages.to(theta0.dtype), config.advantage_norm)

    surr = (torch.exp(logp - logp0) * adv).mean()
    check_finite("surrogate", surr)
    g = flat_grad(surr, params)
    check_finite("policy gradient", g)
    stats = {"surrogate_before": float(surr.detach()), "grad_norm": float(g.norm()), "expected_improve": 0.0}
    # (surrogate, distribution) at the parameters the policy holds at the end
    final = (stats["surrogate_before"], old)
    with full_precision():  # the trust region's arithmetic in float32 under any autocast
        if float(g.norm()) > 0:
            fvp = make_fvp(policy, obs, config.cg_damping, config.fvp_subsample, generator)
            step_dir = conjugate_gradient(fvp, g, config.cg_iters, config.cg_residual_tol)
            shs = step_dir.dot(fvp(step_dir))
            check_finite("s'Fs", shs)
            if not shs > 0:
                raise FloatingPointError(f"s'Fs must be positive for a step to the KL boundary, got {float(shs)}")
            full_step = torch.sqrt(2 * config.max_kl / shs) * step_dir
            expected = float(g.dot(full_step))
            stats["expected_improve"] = expected
            last: list = []

            @torch.no_grad()
            def evaluate(theta: torch.Tensor) -> tuple[float, float]:
                set_flat_params(params, theta)
                dist = policy(obs)
                s = float((torch.exp(dist.log_prob(actions) - logp0) * adv).mean())
                last[:] = [s, dist]
                return s, float(kl_divergence(old, dist).mean())

            result = line_search(
                evaluate,
                theta0,
                full_step,
                expected,
                max_kl=config.max_kl,
                kl_tolerance=config.kl_tolerance,
                steps=config.line_search_steps,
                shrink=config.line_search_shrink,
                accept_ratio=config.line_search_accept,
                f0=stats["surrogate_before"],
            )
            set_flat_params(params, result.params)
            if result.accepted:  # the search returns right after evaluating the accepted try
                final = (last[0], last[1])
            stats |= {"accepted": float(result.accepted), "step_fraction": result.step_fraction}
        else:
            stats |= {"accepted": 0.0, "step_fraction": 0.0}
        with torch.no_grad():
            surrogate_after, dist = final
            stats["surrogate_after"] = surrogate_after
            stats["kl"] = float(kl_divergence(old, dist).mean())
            stats["entropy"] = float(dist.entropy().mean())
        for name, value in stats.items():
            check_finite(name, value)
        return stats


def value_step(
    value_net: nn.Module,
    optimizer: torch.optim.Optimizer,
    obs: torch.Tensor,
    returns: torch.Tensor,
    *,
    epochs: int,
    batch_size: int,
    generator: torch.Generator | None = None,
    values: torch.Tensor | None = None,
) -> dict[str, float]:
    """Fit ``V(s)`` to ``returns`` by mean squared error: ``epochs`` shuffled passes of
    minibatches of ``batch_size`` (the last one partial). Returns the full-batch
    ``value_loss_before`` and ``value_loss_after``. ``values``: ``value_net(obs)`` as the
    caller already has it (e.g. GAE's baseline), which spares a forward for the loss before."""
    returns = returns.float()
    if values is None:
        with torch.no_grad():
            values = value_net(obs)
    if values.shape != returns.shape:
        raise ValueError(f"values must have the returns' shape {tuple(returns.shape)}, got {tuple(values.shape)}")
    before = float(((values.detach().to(returns) - returns) ** 2).mean())
    check_finite("value_loss_before", before)
    n = obs.shape[0]
    for _ in range(epochs):
        perm = torch.randperm(n, generator=generator, device=generator_device(generator, obs)).to(obs.device)
        for start in range(0, n, batch_size):
            idx = perm[start : start + batch_size]
            loss = ((value_net(obs[idx]) - returns[idx]) ** 2).mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
    with torch.no_grad():
        after = float(((value_net(obs) - returns) ** 2).mean())
    check_finite("value_loss_after", after)
    return {"value_loss_before": before, "value_loss_after": after}
