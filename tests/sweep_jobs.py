"""Jobs for the Ray sweep tests, in a module of their own so that Ray's worker processes
can import them (the tests put this folder on the workers' PYTHONPATH)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def noisy_mean(seed: int, n: int) -> dict:
    """A seeded computation whose result depends only on its arguments."""
    return {"seed": seed, "mean": float(np.random.default_rng(seed).normal(size=n).mean())}


def die_once(seed: int, marker_dir: str) -> dict:
    """Kill the worker process the first time a seed runs (as an OOM kill or a lost node
    would); on the retry, return normally."""
    marker = Path(marker_dir) / f"{seed}.started"
    if not marker.exists():
        marker.write_text(str(os.getpid()))
        os._exit(1)
    return {"seed": seed, "first_pid": int(marker.read_text()), "pid": os.getpid()}


def torch_threads(seed: int) -> dict:
    """Whether torch was loaded in this worker before the job, and its intra-op threads
    once the job imports it."""
    import sys

    loaded = "torch" in sys.modules
    import torch

    return {"seed": seed, "loaded_before": loaded, "threads": torch.get_num_threads()}


def mark_and_sleep(seed: int, marker_dir: str) -> dict:
    """Write this worker's pid to ``marker_dir/<seed>.pid``, then sleep far longer than a test."""
    import time

    (Path(marker_dir) / f"{seed}.pid").write_text(str(os.getpid()))
    time.sleep(600)
    return {"seed": seed}
