"""The natural-gradient machinery of TRPO: flat parameter vectors, Fisher-vector
products and the conjugate-gradient solve of ``F s = g`` (Schulman et al. 2015, Appendix C).

``visgail.learn.trpo`` uses these to turn a policy gradient ``g`` into the step direction
``s = F^-1 g`` without forming ``F`` (the Hessian of the mean KL between the old and the
new policy); ``make_fvp`` builds the product ``v -> F v`` once per step.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import torch
from torch import nn
from torch.distributions import Categorical, Distribution, Independent, Normal, kl_divergence

FVP_METHODS = ("gauss_newton", "double_backward")
"""How ``make_fvp`` applies the KL Hessian (see there)."""


def conjugate_gradient(
    Avp: Callable[[torch.Tensor], torch.Tensor], b: torch.Tensor, iters: int = 10, residual_tol: float = 1e-10
) -> torch.Tensor:
    """Approximate ``A^-1 b`` for symmetric positive-definite ``A`` given only ``v -> A v``."""
    x = torch.zeros_like(b)
    r = b.clone()
    p = b.clone()
    rr = r.dot(r)
    for _ in range(iters):
        if rr <= residual_tol:
            break
        Ap = Avp(p)
        alpha = float(rr / p.dot(Ap))
        x.add_(p, alpha=alpha)  # in place: these vectors are as long as the policy
        r.sub_(Ap, alpha=alpha)
        rr_new = r.dot(r)
        p = p.mul_(float(rr_new / rr)).add_(r)
        rr = rr_new
    return x


def trainable(module: nn.Module) -> list[nn.Parameter]:
    """The parameters of ``module`` that require gradients (a shared encoder's included)."""
    return [p for p in module.parameters() if p.requires_grad]


def flat_grad(
    output: torch.Tensor,
    params: Sequence[torch.Tensor],
    *,
    retain_graph: bool | None = None,
    create_graph: bool = False,
) -> torch.Tensor:
    """``d output / d params`` as one flat vector; unused parameters get zeros.
    ``retain_graph`` defaults to ``create_graph``, as in ``torch.autograd.grad``."""
    grads = torch.autograd.grad(output, params, retain_graph=retain_graph, create_graph=create_graph, allow_unused=True)
    return torch.cat([(torch.zeros_like(p) if g is None else g).reshape(-1) for g, p in zip(grads, params)])


def get_flat_params(params: Sequence[torch.Tensor]) -> torch.Tensor:
    """The parameters concatenated into one flat (detached) vector."""
    return torch.cat([p.detach().reshape(-1) for p in params])


@torch.no_grad()
def set_flat_params(params: Sequence[torch.Tensor], flat: torch.Tensor) -> None:
    """Write the flat vector ``flat`` back into ``params`` in place."""
    total = sum(p.numel() for p in params)
    if flat.numel() != total:
        raise ValueError(f"flat vector has {flat.numel()} entries for {total} parameters")
    start = 0
    for p in params:
        p.copy_(flat[start : start + p.numel()].view_as(p))
        start += p.numel()


def generator_device(generator: torch.Generator | None, like: torch.Tensor) -> torch.device:
    return generator.device if generator is not None else like.device


def _fisher_outputs(dist: Distribution) -> tuple[torch.Tensor, ...] | None:
    """The tensors that parameterise ``dist`` (the Gauss-Newton products' outputs), or
    None for a distribution ``_fisher_weight`` does not know: a categorical's logits,
    a diagonal Gaussian's mean and scale."""
    if isinstance(dist, Categorical):
        return (dist.logits,)
    if isinstance(dist, Independent) and isinstance(dist.base_dist, Normal):
        return (dist.base_dist.loc, dist.base_dist.scale)
    return None


def _fisher_weight(old: tuple[torch.Tensor, ...], u: tuple[torch.Tensor, ...]) -> tuple[torch.Tensor, ...]:
    """``M u``, ``M`` the Fisher matrix of one sample's distribution in the parameters
    ``_fisher_outputs`` returns, at their values ``old``: ``diag(p) - p p'`` on a
    categorical's logits; ``1 / sigma^2`` on a Gaussian's mean and ``2 / sigma^2`` on its
    scale (per dimension)."""
    if len(old) == 1:
        p = old[0].softmax(-1)
        pu = p * u[0]
        return (pu - p * pu.sum(-1, keepdim=True),)
    var = old[1] ** 2
    return (u[0] / var, 2.0 * u[1] / var)


def make_fvp(
    policy: nn.Module,
    obs: torch.Tensor,
    damping: float,
    subsample: float = 1.0,
    generator: torch.Generator | None = None,
    *,
    method: str = "gauss_newton",
) -> Callable[[torch.Tensor], torch.Tensor]:
    """``v -> (H + damping I) v`` with ``H`` the Hessian of ``mean KL(pi_k || pi_theta)`` at
    ``theta = theta_k`` (the current parameters), i.e. the Fisher matrix of the policy.

    ``subsample < 1`` evaluates it on ``ceil(subsample * B)`` observations drawn once
    (without replacement, from ``generator``), as openai/imitation ``optim.py`` (10%).

    ``method``:

    - ``"gauss_newton"`` (default): ``H = J' M J / B``, ``J`` the Jacobian of the
      distribution's parameters (logits; or mean and scale) with respect to ``theta``
      and ``M`` their Fisher matrix (``_fisher_weight``). At ``theta_k`` the KL's gradient
      in those parameters is zero, so this is the Hessian exactly, not an approximation.
      One product is one ``torch.func.jvp`` (``J v``) and one ``vjp`` (``J' u``) whose
      forward is computed once here: about half the cost of a double backward. Falls
      back to ``"double_backward"`` for distributions other than a ``Categorical`` or an
      ``Independent(Normal)``.
    - ``"double_backward"``: the gradient of ``grad(KL) . v`` (Schulman et al.'s code).
    """
    if method not in FVP_METHODS:
        raise ValueError(f"method must be one of {FVP_METHODS}, got {method!r}")
    params = trainable(policy)
    if subsample < 1.0:
        k = max(1, math.ceil(subsample * obs.shape[0]))
        idx = torch.randperm(obs.shape[0], generator=generator, device=generator_device(generator, obs))[:k]
        idx = idx.to(obs.device)
        obs = obs[idx]
    with torch.no_grad():
        old = policy(obs)
    old_out = _fisher_outputs(old) if method == "gauss_newton" else None

    if old_out is None:

        def fvp(v: torch.Tensor) -> torch.Tensor:
            kl = kl_divergence(old, policy(obs)).mean()
            g = flat_grad(kl, params, create_graph=True)
            return flat_grad(g.dot(v), params) + damping * v

        return fvp

    names = [name for name, p in policy.named_parameters() if p.requires_grad]
    shapes = [p.shape for p in params]
    sizes = [p.numel() for p in params]
    batch = obs.shape[0]

    def outputs(flat: torch.Tensor) -> tuple[torch.Tensor, ...]:
        views = {n: t.view(shape) for n, t, shape in zip(names, flat.split(sizes), shapes)}
        return _fisher_outputs(torch.func.functional_call(policy, views, (obs,)))

    theta = get_flat_params(params)
    _, vjp_fn = torch.func.vjp(outputs, theta)

    def fvp(v: torch.Tensor) -> torch.Tensor:
        _, jv = torch.func.jvp(outputs, (theta,), (v,))
        (out,) = vjp_fn(_fisher_weight(old_out, jv))
        return out.div_(batch).add_(v, alpha=damping)

    return fvp


def fisher_vector_product(
    policy: nn.Module,
    obs: torch.Tensor,
    v: torch.Tensor,
    damping: float,
    subsample: float = 1.0,
    generator: torch.Generator | None = None,
    *,
    method: str = "gauss_newton",
) -> torch.Tensor:
    """One product ``(H + damping I) v``; see ``make_fvp``."""
    return make_fvp(policy, obs, damping, subsample, generator, method=method)(v)
