"""Regularisers of a discriminator or critic (beyond the paper, which clips the WGAN
critic's weights, Section 3.3): gradient penalties and spectral normalisation.

Gradient penalties differentiate the discriminator's score with respect to its head's
input, ``z = [representation, action]`` (``Discriminator.features``; a discrete action
one-hot), not the raw frame: frames are uint8 and discrete actions are indices, so
neither can be interpolated. ``z`` is detached, so a penalty shapes the head (and,
through the head's weights, every score) but sends no gradient into the encoder.

- ``"gp"`` (WGAN-GP, Gulrajani et al. 2017): ``E[(|grad_z f(z_hat)| - 1)^2]`` at
  ``z_hat = u z_E + (1 - u) z_pi``, ``u ~ U(0, 1)`` per pair (weight 10 in the paper);
- ``"r1"`` (Mescheder et al. 2018): ``E[|grad_z f(z_E)|^2]`` at the expert's pairs only,
  zero-centred (the loss adds ``weight / 2`` times it, as in the paper's ``gamma / 2``).

``spectral_norm`` (Miyato et al. 2018) rescales each of the head's linear layers by its
largest singular value (one power iteration per forward), keeping the head 1-Lipschitz.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

PENALTIES: tuple[str, ...] = ("gp", "r1")
"""The gradient penalties ``gradient_penalty`` knows."""


def _grad_norms(head: nn.Module, z: torch.Tensor) -> torch.Tensor:
    z = z.detach().requires_grad_(True)
    (grad,) = torch.autograd.grad(head(z).sum(), z, create_graph=True)
    return grad.flatten(1).norm(2, dim=1)


def gradient_penalty(
    head: nn.Module, z_expert: torch.Tensor, z_policy: torch.Tensor, kind: str, rng: np.random.Generator
) -> torch.Tensor:
    """The penalty ``kind`` (module docstring) of ``head`` on ``(B, D)`` feature rows, a
    scalar with a graph into ``head``'s parameters; ``rng`` draws the interpolation."""
    if kind not in PENALTIES:
        raise ValueError(f"unknown gradient penalty {kind!r}: choose one of {list(PENALTIES)}")
    if kind == "r1":
        return (_grad_norms(head, z_expert) ** 2).mean()
    n = min(len(z_expert), len(z_policy))
    u = torch.from_numpy(rng.random((n, 1), dtype=np.float32)).to(z_expert.device)
    z_hat = u * z_expert[:n].detach() + (1.0 - u) * z_policy[:n].detach()
    return ((_grad_norms(head, z_hat) - 1.0) ** 2).mean()


def spectral_norm(module: nn.Module) -> nn.Module:
    """``module`` with every ``nn.Linear`` inside it spectrally normalised, in place."""
    for name, child in module.named_children():
        if isinstance(child, nn.Linear):
            setattr(module, name, nn.utils.parametrizations.spectral_norm(child))
        else:
            spectral_norm(child)
    return module
