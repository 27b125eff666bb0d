import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")
if os.environ.get("PYTEST_XDIST_WORKER"):
    # `make test` runs two pytest-xdist workers on this 2-core machine: each on one torch
    # thread, or the workers' thread pools fight (a 4 s test took 35 s)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)


@pytest.fixture
def one_thread():
    """Run torch on one thread for the test: tiny networks are several times faster on
    one thread than on two threads fighting over a shared 2-core machine."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


SLOWEST_FIRST = (
    "test_notebook_06.py",
    "test_precision.py",
    "test_notebook_07.py",
    "test_ppo.py",
    "test_benchmarks.py",
    "test_notebook_08.py",
    "test_recurrent_bc.py",
    "test_cartpole.py",
    "test_sweep_ray.py",
    "test_bc.py",
    "test_notebook_04.py",
    "test_browser.py",
)
"""Test files by their serial time in `make test` (longest first; 2026-12-17, 25-140 s each).
With `pytest -n 2 --dist loadfile` a file runs on one worker, in collection order, so the
long ones start first and the short ones fill the gaps instead of leaving one worker a
long tail. pytest-xdist hands each worker two files to start with, the 1st and 3rd to one
and the 2nd and 4th to the other: so notebooks 06 and 07, each with two sweep workers of
its own, run one after the other rather than side by side. Files not listed keep their
order after these."""


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(SLOWEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: the rest keep their order
