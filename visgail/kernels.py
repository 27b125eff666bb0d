"""Torch's CPU kernels pinned to one instruction set, so that a seed gives the same numbers
on every x86-64 host.

ATen, torch's operator library, picks its vectorised CPU kernels by what the processor
offers: AVX2 or AVX-512 on x86-64. The two round some operations differently: softmax,
log-softmax and softmax's backward, and the GRU cell (measured 2026-12-24 on an AMD EPYC
with AVX-512: matrix products, sums, means, standard deviations, exp and leaky ReLU
agreed bit for bit, those four did not).

A training run amplifies a last-bit difference: notebook 08's agent (seeds 0 and 1) trained on
that host with its AVX-512 kernels differed from the committed results, computed on AVX2
hosts, in 29 and 26 of its 56 numbers (Game 3's seed 1 1.34x the expert's steps against
1.02x), and with the kernels pinned to AVX2 equalled all 56, in the same CPU time (649 and
673 CPU-s against 649 and 666). The convolutions of the paper's image encoder (oneDNN's
kernels) differed there too.

So importing ``visgail`` asks, on x86-64, for the kernels an AVX2 host runs (``PINS``),
unless the environment already names a choice: ``ATEN_CPU_CAPABILITY=avx512
ONEDNN_MAX_CPU_ISA=ALL`` gives an AVX-512 processor its own kernels, and results that differ
from other hosts' (ATen's ``default`` means its unvectorised kernels, not the processor's
best). On other processors nothing is set.
"""

from __future__ import annotations

import os
import platform
import sys
import warnings

PINS: dict[str, str] = {"ATEN_CPU_CAPABILITY": "avx2", "ONEDNN_MAX_CPU_ISA": "AVX2"}
"""What ``pin_kernels`` sets on x86-64, each unless already set: ATen's vectorised kernels
(read the first time torch dispatches an operator) and oneDNN's, which torch's CPU
convolutions run on (read at its first use). Both are the kernels an AVX2 host runs by
default, the committed results' kernels. Intel MKL's matrix products are left alone:
``MKL_CBWR=AVX2`` changed a BC run's weights on the AVX-512 host above, where without it
notebook 08's numbers came out as committed."""
ATEN = "ATEN_CPU_CAPABILITY"
X86_64 = ("x86_64", "amd64")
"""``platform.machine()`` names (lower case) of the processors that have AVX2 kernels."""


def requested_kernels() -> str:
    """The kernels this process asks for, as ``NAME=value`` of each of ``PINS`` that is set
    (comma-separated; ``"unset"``: none, so the processor's best). Read without importing
    torch, so the sweep's cache keys (``visgail.studies.sweep.job_key``) can hold it."""
    named = [f"{name}={os.environ[name]}" for name in PINS if name in os.environ]
    return ",".join(named) or "unset"


def pin_kernels() -> None:
    """On x86-64, set each of ``PINS`` unless it is set already. Called on ``import
    visgail``. If torch has already dispatched an operator in this process, ATen's choice
    is made: then this warns, naming the kernels it uses, where those are not AVX2."""
    if platform.machine().lower() not in X86_64:
        return
    for name, value in PINS.items():
        os.environ.setdefault(name, value)
    torch = sys.modules.get("torch")
    if torch is None or os.environ[ATEN] != PINS[ATEN]:
        return
    used = torch.backends.cpu.get_cpu_capability()
    if used != PINS[ATEN].upper():
        warnings.warn(
            f"torch runs its {used} CPU kernels, not the AVX2 ones visgail's results were computed with: "
            "an operator ran before visgail was imported (or this CPU lacks AVX2). Import visgail before "
            f"using torch, or start Python with {ATEN}={PINS[ATEN]}.",
            RuntimeWarning,
            stacklevel=3,
        )
