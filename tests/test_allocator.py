"""``reuse_freed_memory``: after it, a large tensor freed and allocated again reuses the
heap's pages instead of faulting in fresh ones (glibc on Linux, as here and in CI)."""

import resource
import statistics
import sys

import pytest
import torch

from visgail.learn.allocator import reuse_freed_memory

MB64 = 16 * 1024 * 1024  # float32 elements in 64 MiB: above glibc's largest default mmap threshold


def faults_per_alloc(x: torch.Tensor, warmup: int = 6, repeats: int = 9) -> float:
    """Median minor page faults of an out-of-place op on ``x``, after ``warmup`` of them.
    glibc settles on reusing the block within the first few (measured: at most 6), and an
    odd later one still faults its pages in afresh, hence the median."""
    counts = []
    for _ in range(warmup + repeats):
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        y = x * 2.0
        del y
        counts.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
    return statistics.median(counts[warmup:])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_large_blocks_are_reused_without_page_faults():
    x = torch.ones(MB64)
    assert reuse_freed_memory() is True
    assert reuse_freed_memory() is True  # idempotent
    # a fresh 64 MiB block faults in 16,384 pages of 4 KiB (every time, without the call)
    assert faults_per_alloc(x) < 1_000


@pytest.mark.parametrize("bad", [0, -1, 2**31, 1.5, True, "1GB"])
def test_bad_thresholds_are_refused_by_name(bad):
    with pytest.raises(ValueError, match="threshold"):
        reuse_freed_memory(bad)
