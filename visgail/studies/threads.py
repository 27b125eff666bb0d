"""One torch thread in a sweep's worker process, without importing torch for it.

A sweep runs one job per core (``visgail.studies.sweep``, ``visgail.studies.ray_executor``),
so each worker's torch must use one intra-op thread, or the workers' thread pools fight
over the cores. Importing torch only to set that costs about 2.5 CPU-s a process on this
machine, which a job that never uses torch (a test's, a results reader's) need not pay.
"""

from __future__ import annotations

import os
import sys


def use_one_torch_thread() -> None:
    """Torch in this process runs on one intra-op thread: set now where it is loaded, and
    through ``OMP_NUM_THREADS`` (which torch reads when it is imported) where it is not."""
    os.environ["OMP_NUM_THREADS"] = "1"
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)
