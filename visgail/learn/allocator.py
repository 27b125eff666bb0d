"""Keep freed large blocks in the process's heap (glibc), so that training reuses them.

A GAIL iteration on images allocates activations of 20-65 MB per critic step (the first
convolution's output at batch 500 is 500 x 32 x 25 x 25 float32, 40 MB). glibc's malloc
serves any block above its mmap threshold (dynamic, at most 32 MB by default) with a fresh
``mmap`` and returns it to the system on ``free``, so every step touches new pages and pays
a page fault per 4 KiB on first write: an out-of-place LeakyReLU on such a tensor took
41 ms with 9,766 faults, and 7.4 ms with none once the blocks were reused (2 threads,
Intel Xeon @ 2.00GHz). PyTorch's CPU tuning guide suggests preloading jemalloc or tcmalloc
for this; ``reuse_freed_memory`` gets the same effect from glibc itself, with no library to
install and no environment variable to set before Python starts: it raises the mmap and
trim thresholds with ``mallopt``, so large blocks come from the heap and stay there after
``free``.

Results do not change (the allocator decides where tensors live, not what they hold);
the process keeps its peak memory instead of giving it back between steps.
``visgail.learn.gail.train_gail`` and ``benchmarks/bench_train.py`` call it.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

M_TRIM_THRESHOLD: int = -1
M_MMAP_THRESHOLD: int = -3
"""glibc's ``mallopt`` parameter numbers (``malloc.h``)."""
REUSE_THRESHOLD: int = 1 << 30
"""Blocks up to 1 GiB come from the heap, and up to 1 GiB of free heap top is kept."""


def reuse_freed_memory(threshold: int = REUSE_THRESHOLD) -> bool:
    """Raise glibc's mmap and trim thresholds to ``threshold`` bytes for this process.

    Returns True if both were set, False where the C library is not glibc (macOS, musl) or
    refused: then nothing changed. Safe to call more than once."""
    if isinstance(threshold, bool) or not isinstance(threshold, int) or not 0 < threshold < 2**31:
        raise ValueError(f"threshold must be an int of bytes in [1, 2**31 - 1], got {threshold!r}")
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, threshold)) and bool(mallopt(M_TRIM_THRESHOLD, threshold))
