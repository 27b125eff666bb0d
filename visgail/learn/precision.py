"""Mixed precision for GAIL (issue 12): ``precision="fp32"`` (the paper's, the default) or
``"bf16"``.

``"bf16"`` runs the encoders, the discriminator or critic, the policy and the value net
under ``torch.autocast("cpu", dtype=torch.bfloat16)``, forward and backward: matrix
products and convolutions take bfloat16 copies of the weights and give bfloat16
activations. Everything that is kept stays float32:

- the weights (master weights), their gradients and the optimisers' state;
- every network's output, cast back to float32 where it leaves the network (the policy's
  distribution parameters, the discriminator's scores, the values), so that losses,
  log-probabilities, rewards and advantages are float32;
- TRPO's Fisher-vector products, conjugate gradient, line search and KL
  (``visgail.learn.trpo.trpo_step`` runs them under ``full_precision``): only the policy
  gradient's forward and backward run in bfloat16.

The speed-up needs bfloat16 units: on a CPU with AMX (``amx_bf16`` in ``lscpu``'s flags)
oneDNN's bfloat16 kernels run several times faster than float32; on one without them
they are emulated and slower. ``benchmarks/bench_train.py`` measures both side by side.
"""

from __future__ import annotations

import torch

PRECISIONS: tuple[str, ...] = ("fp32", "bf16")


def check_precision(precision: str) -> str:
    """``precision`` if it is one of ``PRECISIONS``, else a ``ValueError`` naming the choices."""
    if precision not in PRECISIONS:
        raise ValueError(f"unknown precision {precision!r}: choose one of {list(PRECISIONS)}")
    return precision


def autocast(precision: str) -> torch.autocast:
    """The autocast context of ``precision`` (a no-op context for ``"fp32"``).

    Its weight cache is off: autocast otherwise keeps the first bfloat16 copy of each
    weight until the outermost context exits, and a GAIL iteration, which runs many
    optimiser steps inside one context, would keep computing with the weights as they were
    at its start (measured: a critic that never moved in 60 steps)."""
    return torch.autocast(
        "cpu", dtype=torch.bfloat16, enabled=check_precision(precision) == "bf16", cache_enabled=False
    )


def full_precision() -> torch.autocast:
    """A context that turns autocast off: float32 inside, whatever encloses it."""
    return torch.autocast("cpu", enabled=False)
